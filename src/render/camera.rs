//! Pinhole camera: a validated eye, look-at target, up vector, horizontal
//! field of view and image size, producing primary rays and projecting world
//! points back to pixel coordinates (for overlays).

use crate::geom::{DVec2, DVec3};

/// Largest width or height a camera accepts (the pixel-count budget of a
/// render is checked separately, see `RenderOptions::max_image_pixels`).
pub const MAX_CAMERA_SIDE: u32 = 1 << 16;

/// Why a camera was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    /// A NaN or infinite coordinate.
    #[error("camera {field} has a non-finite coordinate {value:?}")]
    NonFinite {
        /// "eye", "target", "up" or "fov".
        field: &'static str,
        /// The value given.
        value: [f64; 3],
    },
    /// Eye and target coincide, so there is no view direction.
    #[error("camera eye and target coincide at {0:?}; expected distinct points")]
    NoDirection([f64; 3]),
    /// The up vector is zero or parallel to the view direction.
    #[error(
        "camera up {0:?} is zero or parallel to the view direction; expected a vector across it"
    )]
    BadUp([f64; 3]),
    /// Field of view outside (0, 180) degrees.
    #[error("camera fov is {0} degrees; expected a horizontal angle in (0, 180)")]
    Fov(f64),
    /// Zero or huge image size.
    #[error("camera size is {width}×{height}; expected 1..={max} pixels on each side")]
    Size {
        /// Width given.
        width: u32,
        /// Height given.
        height: u32,
        /// The largest side accepted.
        max: u32,
    },
}

/// A pinhole camera. Pixel (0, 0) is the top-left corner; continuous pixel
/// coordinates run over [0, width] × [0, height] with pixel centres at
/// half-integers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Centre of projection.
    pub eye: DVec3,
    /// A point the camera looks at (it appears at the image centre).
    pub target: DVec3,
    /// Up direction (need not be perpendicular to the view direction).
    pub up: DVec3,
    /// Horizontal field of view in degrees, in (0, 180).
    pub fov: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// The camera's orthonormal basis and image-plane scale, derived once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CameraBasis {
    pub eye: DVec3,
    pub forward: DVec3,
    pub right: DVec3,
    pub up: DVec3,
    /// World units on the image plane (distance 1) per pixel.
    pub pixel: f64,
    pub width: f64,
    pub height: f64,
}

fn arr(v: DVec3) -> [f64; 3] {
    v.to_array()
}

impl Camera {
    /// A validated camera.
    pub fn new(
        eye: DVec3,
        target: DVec3,
        up: DVec3,
        fov: f64,
        width: u32,
        height: u32,
    ) -> Result<Camera, CameraError> {
        let c = Camera {
            eye,
            target,
            up,
            fov,
            width,
            height,
        };
        c.validate()?;
        Ok(c)
    }

    /// Checks every field (see [`CameraError`]).
    pub fn validate(&self) -> Result<(), CameraError> {
        self.basis().map(|_| ())
    }

    pub(crate) fn basis(&self) -> Result<CameraBasis, CameraError> {
        for (field, v) in [("eye", self.eye), ("target", self.target), ("up", self.up)] {
            if !v.is_finite() {
                return Err(CameraError::NonFinite {
                    field,
                    value: arr(v),
                });
            }
        }
        if !(self.fov > 0.0 && self.fov < 180.0) {
            return Err(CameraError::Fov(self.fov));
        }
        if self.width == 0
            || self.height == 0
            || self.width > MAX_CAMERA_SIDE
            || self.height > MAX_CAMERA_SIDE
        {
            return Err(CameraError::Size {
                width: self.width,
                height: self.height,
                max: MAX_CAMERA_SIDE,
            });
        }
        let d = self.target - self.eye;
        let len = d.length();
        if len.is_nan() || len <= 0.0 || len <= 1e-12 * self.eye.length().max(self.target.length())
        {
            return Err(CameraError::NoDirection(arr(self.eye)));
        }
        let forward = d / len;
        let r = forward.cross(self.up);
        let ul = self.up.length();
        if ul.is_nan() || ul <= 0.0 || r.length() <= 1e-9 * ul {
            return Err(CameraError::BadUp(arr(self.up)));
        }
        let right = r.normalize();
        let up = right.cross(forward);
        let half_w = (self.fov.to_radians() * 0.5).tan();
        let width = f64::from(self.width);
        Ok(CameraBasis {
            eye: self.eye,
            forward,
            right,
            up,
            pixel: 2.0 * half_w / width,
            width,
            height: f64::from(self.height),
        })
    }

    /// The primary ray through continuous pixel coordinates `(px, py)`:
    /// origin at the eye and a unit direction.
    pub fn ray(&self, px: f64, py: f64) -> Result<(DVec3, DVec3), CameraError> {
        Ok(self.basis()?.ray(px, py))
    }

    /// Continuous pixel coordinates and depth (along the view direction) of a
    /// world point; `None` when it lies behind the eye.
    pub fn project(&self, p: DVec3) -> Result<Option<(DVec2, f64)>, CameraError> {
        Ok(self.basis()?.project(p))
    }
}

impl CameraBasis {
    #[inline]
    pub fn ray(&self, px: f64, py: f64) -> (DVec3, DVec3) {
        let x = (px - 0.5 * self.width) * self.pixel;
        let y = (0.5 * self.height - py) * self.pixel;
        let d = self.forward + self.right * x + self.up * y;
        (self.eye, d.normalize())
    }

    #[inline]
    pub fn project(&self, p: DVec3) -> Option<(DVec2, f64)> {
        let d = p - self.eye;
        let z = d.dot(self.forward);
        if z.is_nan() || z <= 0.0 {
            return None;
        }
        let x = d.dot(self.right) / z;
        let y = d.dot(self.up) / z;
        Some((
            DVec2::new(
                x / self.pixel + 0.5 * self.width,
                0.5 * self.height - y / self.pixel,
            ),
            z,
        ))
    }
}
