//! The image type of the stage: a linear RGB float buffer with an optional
//! display-space overlay layer, saved as 8-bit sRGB PNG or linear float EXR,
//! loaded back for golden comparisons, and compared numerically.

use std::io::Cursor;
use std::path::Path;

use super::io::{atomic_write, extension};
use super::tonemap::{Tonemap, auto_exposure, srgb_decode, srgb8, stops_to_scale};

/// File extensions [`Image::save`] and [`Image::load`] understand.
pub const IMAGE_EXTENSIONS: [&str; 2] = ["png", "exr"];

/// What the pixel values of an image mean.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ImageKind {
    /// Scene-referred radiance (W/m²/sr): saving applies exposure (automatic
    /// by default) and the tone curve.
    #[default]
    Radiance,
    /// Display-referred linear values in [0, 1] (false-colour images, loaded
    /// PNGs): saved as they are unless an exposure is given explicitly.
    Display,
}

/// How an image is turned into display values when saved.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SaveOptions {
    /// Exposure in stops: values are multiplied by `2^exposure`. `None`
    /// chooses automatically for a radiance image (the log-average luminance
    /// of the lit pixels becomes mid-grey 0.18) and means 0 stops for a
    /// display image.
    pub exposure: Option<f64>,
    /// Tone curve applied after exposure (PNG only; EXR stays linear).
    pub tonemap: Tonemap,
}

/// Why an image could not be saved, loaded or compared.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImageError {
    /// The path's extension names no supported format.
    #[error(
        "cannot tell the image format of {path:?}: extension {ext:?}; expected one of {valid:?}"
    )]
    Extension {
        /// The path given.
        path: String,
        /// Its extension (lower case, may be empty).
        ext: String,
        /// The extensions understood.
        valid: &'static [&'static str],
    },
    /// Reading or writing the file failed.
    #[error("{action} {path:?} failed: {source}")]
    Io {
        /// "writing" or "reading".
        action: &'static str,
        /// The path.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The encoder or decoder reported an error.
    #[error("{format} codec failed on {path:?}: {message}")]
    Codec {
        /// "PNG" or "EXR".
        format: &'static str,
        /// The path.
        path: String,
        /// The codec's message.
        message: String,
    },
    /// Two images of different sizes were compared.
    #[error("cannot compare a {a:?} image with a {b:?} image; expected equal sizes")]
    SizeMismatch {
        /// Width and height of the first.
        a: (u32, u32),
        /// Width and height of the second.
        b: (u32, u32),
    },
    /// The pixel buffer does not match the size given.
    #[error("{got} pixels given for a {width}×{height} image; expected {}", u64::from(*width) * u64::from(*height))]
    BufferSize {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// Pixels supplied.
        got: usize,
    },
    /// A non-finite exposure.
    #[error("exposure {0} is not a finite number of stops")]
    Exposure(f64),
}

/// Numeric difference of two images, over every channel of every pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageComparison {
    /// Root mean square of the channel differences.
    pub rms: f64,
    /// Largest absolute channel difference.
    pub max: f64,
    /// Mean absolute channel difference.
    pub mean: f64,
}

/// A linear RGB image, row-major from the top-left pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    width: u32,
    height: u32,
    pixels: Vec<[f32; 3]>,
    /// Premultiplied RGBA in display space (empty when nothing was drawn),
    /// composited after exposure and tone mapping so overlay colours are
    /// exact whatever the exposure.
    overlay: Vec<[f32; 4]>,
    kind: ImageKind,
}

impl Image {
    /// A black radiance image.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            pixels: vec![[0.0; 3]; width as usize * height as usize],
            overlay: Vec::new(),
            kind: ImageKind::Radiance,
        }
    }

    /// An image over a row-major pixel buffer.
    pub fn from_pixels(
        width: u32,
        height: u32,
        pixels: Vec<[f32; 3]>,
        kind: ImageKind,
    ) -> Result<Image, ImageError> {
        if pixels.len() as u64 != u64::from(width) * u64::from(height) {
            return Err(ImageError::BufferSize {
                width,
                height,
                got: pixels.len(),
            });
        }
        Ok(Image {
            width,
            height,
            pixels,
            overlay: Vec::new(),
            kind,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// What the values mean.
    pub fn kind(&self) -> ImageKind {
        self.kind
    }

    /// The row-major linear pixels.
    pub fn pixels(&self) -> &[[f32; 3]] {
        &self.pixels
    }

    /// The linear value of pixel (x, y) (`None` outside).
    pub fn pixel(&self, x: u32, y: u32) -> Option<[f32; 3]> {
        (x < self.width && y < self.height)
            .then(|| self.pixels[y as usize * self.width as usize + x as usize])
    }

    /// Sets pixel (x, y); ignored outside the image.
    pub fn set_pixel(&mut self, x: u32, y: u32, value: [f32; 3]) {
        if x < self.width && y < self.height {
            self.pixels[y as usize * self.width as usize + x as usize] = value;
        }
    }

    /// True when an overlay was drawn.
    pub fn has_overlay(&self) -> bool {
        !self.overlay.is_empty()
    }

    /// The overlay of pixel (x, y) as premultiplied display RGBA.
    pub fn overlay_pixel(&self, x: u32, y: u32) -> Option<[f32; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        Some(
            self.overlay
                .get(y as usize * self.width as usize + x as usize)
                .copied()
                .unwrap_or([0.0; 4]),
        )
    }

    /// Paints a display-space colour with coverage `alpha` in [0, 1] over the
    /// overlay of pixel (x, y) ("over" compositing); ignored outside.
    pub fn paint_overlay(&mut self, x: i64, y: i64, color: [f32; 3], alpha: f32) {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return;
        }
        if self.overlay.is_empty() {
            self.overlay = vec![[0.0; 4]; self.pixels.len()];
        }
        let a = alpha.clamp(0.0, 1.0);
        let o = &mut self.overlay[y as usize * self.width as usize + x as usize];
        for c in 0..3 {
            o[c] = color[c] * a + o[c] * (1.0 - a);
        }
        o[3] = a + o[3] * (1.0 - a);
    }

    /// The exposure multiplier `options` give for this image.
    pub fn exposure_scale(&self, options: &SaveOptions) -> Result<f64, ImageError> {
        match options.exposure {
            Some(s) if !s.is_finite() => Err(ImageError::Exposure(s)),
            Some(s) => Ok(stops_to_scale(s)),
            None => Ok(match self.kind {
                ImageKind::Radiance => auto_exposure(&self.pixels),
                ImageKind::Display => 1.0,
            }),
        }
    }

    /// Display-referred linear values in [0, 1]: exposure, tone curve, then
    /// the overlay composited over.
    pub fn to_display(&self, options: &SaveOptions) -> Result<Image, ImageError> {
        let scale = self.exposure_scale(options)?;
        let tm = options.tonemap;
        let pixels = self
            .pixels
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut d = p.map(|c| tm.apply(f64::from(c) * scale) as f32);
                if let Some(o) = self.overlay.get(i) {
                    for c in 0..3 {
                        d[c] = o[c] + d[c] * (1.0 - o[3]);
                    }
                }
                d
            })
            .collect();
        Ok(Image {
            width: self.width,
            height: self.height,
            pixels,
            overlay: Vec::new(),
            kind: ImageKind::Display,
        })
    }

    /// The 8-bit sRGB bytes (RGB, row-major) a PNG would hold.
    pub fn to_srgb8(&self, options: &SaveOptions) -> Result<Vec<u8>, ImageError> {
        let d = self.to_display(options)?;
        Ok(d.pixels
            .iter()
            .flat_map(|p| p.map(|c| srgb8(f64::from(c))))
            .collect())
    }

    /// Saves as PNG (8-bit sRGB, exposed and tone mapped) or EXR (linear
    /// 32-bit float, multiplied by the exposure when one is given; an overlay
    /// is composited at the level that shows its colour under the chosen or
    /// automatic exposure), chosen by the extension. The write is atomic: on
    /// failure no file, partial or otherwise, is left at `path`.
    pub fn save(&self, path: impl AsRef<Path>, options: &SaveOptions) -> Result<(), ImageError> {
        let path = path.as_ref();
        let shown = path.display().to_string();
        let bytes = match extension(path).as_str() {
            "png" => self.encode_png(&shown, options)?,
            "exr" => self.encode_exr(&shown, options)?,
            ext => {
                return Err(ImageError::Extension {
                    path: shown,
                    ext: ext.to_string(),
                    valid: &IMAGE_EXTENSIONS,
                });
            }
        };
        atomic_write(path, &bytes).map_err(|source| ImageError::Io {
            action: "writing",
            path: shown,
            source,
        })
    }

    fn encode_png(&self, shown: &str, options: &SaveOptions) -> Result<Vec<u8>, ImageError> {
        use image::ImageEncoder;
        let rgb = self.to_srgb8(options)?;
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(
                &rgb,
                self.width,
                self.height,
                image::ExtendedColorType::Rgb8,
            )
            .map_err(|e| ImageError::Codec {
                format: "PNG",
                path: shown.to_string(),
                message: e.to_string(),
            })?;
        Ok(out)
    }

    fn encode_exr(&self, shown: &str, options: &SaveOptions) -> Result<Vec<u8>, ImageError> {
        use exr::prelude::{SpecificChannels, Vec2, WritableImage};
        let view_scale = self.exposure_scale(options)?;
        let scale = if options.exposure.is_some() {
            view_scale
        } else {
            1.0
        };
        let w = self.width as usize;
        let value = |x: usize, y: usize| -> (f32, f32, f32) {
            let i = y * w + x;
            let p = self.pixels[i].map(|c| (f64::from(c) * scale) as f32);
            let p = match self.overlay.get(i) {
                Some(o) => {
                    // Overlay colours are display values; divide by the view
                    // exposure so they display as drawn.
                    let k = (scale / view_scale) as f32;
                    [0, 1, 2].map(|c| o[c] * k + p[c] * (1.0 - o[3]))
                }
                None => p,
            };
            (p[0], p[1], p[2])
        };
        let channels = SpecificChannels::rgb(|Vec2(x, y)| value(x, y));
        let image = exr::prelude::Image::from_channels((w, self.height as usize), channels);
        let mut out = Cursor::new(Vec::new());
        image
            .write()
            .to_buffered(&mut out)
            .map_err(|e| ImageError::Codec {
                format: "EXR",
                path: shown.to_string(),
                message: e.to_string(),
            })?;
        Ok(out.into_inner())
    }

    /// Loads a PNG (decoded from sRGB to linear display values, kind
    /// [`ImageKind::Display`]) or an EXR (linear, kind
    /// [`ImageKind::Radiance`]; alpha ignored).
    pub fn load(path: impl AsRef<Path>) -> Result<Image, ImageError> {
        let path = path.as_ref();
        let shown = path.display().to_string();
        match extension(path).as_str() {
            "png" => {
                let bytes = std::fs::read(path).map_err(|source| ImageError::Io {
                    action: "reading",
                    path: shown.clone(),
                    source,
                })?;
                let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
                    .map_err(|e| ImageError::Codec {
                        format: "PNG",
                        path: shown,
                        message: e.to_string(),
                    })?
                    .to_rgb8();
                let (w, h) = img.dimensions();
                let pixels = img
                    .pixels()
                    .map(|p| p.0.map(|c| srgb_decode(f64::from(c) / 255.0) as f32))
                    .collect();
                Image::from_pixels(w, h, pixels, ImageKind::Display)
            }
            "exr" => {
                let img = exr::prelude::read_first_rgba_layer_from_file(
                    path,
                    |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
                    |(w, px): &mut (usize, Vec<[f32; 3]>),
                     pos: exr::prelude::Vec2<usize>,
                     (r, g, b, _a): (f32, f32, f32, f32)| {
                        px[pos.y() * *w + pos.x()] = [r, g, b];
                    },
                )
                .map_err(|e| match e {
                    exr::error::Error::Io(source) => ImageError::Io {
                        action: "reading",
                        path: shown.clone(),
                        source,
                    },
                    e => ImageError::Codec {
                        format: "EXR",
                        path: shown.clone(),
                        message: e.to_string(),
                    },
                })?;
                let size = img.layer_data.size;
                let (_, pixels) = img.layer_data.channel_data.pixels;
                Image::from_pixels(size.0 as u32, size.1 as u32, pixels, ImageKind::Radiance)
            }
            ext => Err(ImageError::Extension {
                path: shown,
                ext: ext.to_string(),
                valid: &IMAGE_EXTENSIONS,
            }),
        }
    }

    /// Channel-wise difference statistics against an image of the same size
    /// (overlays are ignored; compare [`Image::to_display`] results to
    /// include them).
    pub fn compare(&self, other: &Image) -> Result<ImageComparison, ImageError> {
        if (self.width, self.height) != (other.width, other.height) {
            return Err(ImageError::SizeMismatch {
                a: (self.width, self.height),
                b: (other.width, other.height),
            });
        }
        let (mut sq, mut abs, mut max) = (0.0f64, 0.0f64, 0.0f64);
        for (p, q) in self.pixels.iter().zip(&other.pixels) {
            for c in 0..3 {
                let d = (f64::from(p[c]) - f64::from(q[c])).abs();
                sq += d * d;
                abs += d;
                max = max.max(d);
            }
        }
        let n = (3 * self.pixels.len()).max(1) as f64;
        Ok(ImageComparison {
            rms: (sq / n).sqrt(),
            max,
            mean: abs / n,
        })
    }
}
