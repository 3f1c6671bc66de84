//! Images of one polygon in its own plane, without a camera: an orthographic
//! view of the polygon's 2D frame seen from the front (u to the right, v up),
//! as the paper's floor views. Pixels outside the polygon are black.

use super::image::{Image, ImageKind};
use super::overlay::{EdgeClass, check_polygon, paint, raster_segment_2d};
use super::raster::{average, check_budget, for_each_pixel, sample_pattern};
use super::{RenderError, RenderOptions};
use crate::control::Control;
use crate::disc::Segment;
use crate::geom::{DVec2, DVec3};
use crate::scene::{PolygonId, Scene, Spectrum};

/// A segment in a polygon's frame to draw over its plane image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneSegment {
    /// First end (frame coordinates).
    pub a: DVec2,
    /// Second end (frame coordinates).
    pub b: DVec2,
    /// What it shows.
    pub class: EdgeClass,
}

/// Discontinuity segments (already in their receiver's frame) as plane
/// overlay segments of their order's class.
pub fn plane_segments(segments: &[Segment]) -> Vec<PlaneSegment> {
    segments
        .iter()
        .map(|s| PlaneSegment {
            a: s.a,
            b: s.b,
            class: EdgeClass::from_order(s.order),
        })
        .collect()
}

/// Size and sampling of a plane view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneOptions {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Sampling and budget, as for camera renders.
    pub render: RenderOptions,
    /// Empty border around the polygon, as a fraction of the image side.
    pub margin: f64,
}

impl Default for PlaneOptions {
    fn default() -> PlaneOptions {
        PlaneOptions {
            width: 256,
            height: 256,
            render: RenderOptions::default(),
            margin: 0.02,
        }
    }
}

/// The mapping between the polygon frame and pixels of a plane image
/// (uniform scale, centred, aspect ratio kept).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneView {
    /// Frame coordinates of the image centre.
    pub centre: DVec2,
    /// Pixels per frame unit.
    pub scale: f64,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
}

impl PlaneView {
    /// The view fitting `polygon`'s outline into the image.
    pub fn fit(min: DVec2, max: DVec2, width: u32, height: u32, margin: f64) -> PlaneView {
        let ext = (max - min).max(DVec2::splat(1e-300));
        let m = (1.0 - 2.0 * margin.clamp(0.0, 0.45)).max(0.05);
        let scale = (f64::from(width) * m / ext.x).min(f64::from(height) * m / ext.y);
        PlaneView {
            centre: 0.5 * (min + max),
            scale,
            width,
            height,
        }
    }

    /// Frame coordinates to continuous pixel coordinates (y down).
    pub fn to_pixel(&self, p: DVec2) -> DVec2 {
        let d = (p - self.centre) * self.scale;
        DVec2::new(
            0.5 * f64::from(self.width) + d.x,
            0.5 * f64::from(self.height) - d.y,
        )
    }

    /// Continuous pixel coordinates to frame coordinates.
    pub fn to_frame(&self, px: DVec2) -> DVec2 {
        self.centre
            + DVec2::new(
                px.x - 0.5 * f64::from(self.width),
                0.5 * f64::from(self.height) - px.y,
            ) / self.scale
    }
}

/// Renders polygon `id` in its own plane: each pixel averages
/// B/π = `radiosity(id, x)`/π over the sample points inside the polygon
/// (samples outside count as black). `overlay` holds segments in the
/// polygon's frame (for example its discontinuity segments through
/// [`plane_segments`], or mesh edges), drawn on top, lowest class first.
pub fn polygon_image<F>(
    scene: &Scene,
    id: PolygonId,
    options: &PlaneOptions,
    radiosity: F,
    overlay: &[PlaneSegment],
    control: &Control,
) -> Result<(Image, PlaneView), RenderError>
where
    F: Fn(PolygonId, DVec3) -> Spectrum + Sync,
{
    check_polygon(scene, id)?;
    check_budget(options.width, options.height, &options.render)?;
    let poly = &scene.polygons[id];
    let (min, max) = poly.outline.bounds();
    let view = PlaneView::fit(min, max, options.width, options.height, options.margin);
    let pattern = sample_pattern(options.render.samples_per_pixel);
    let eps = 1e-12 * poly.outline.size();
    let inv_pi = std::f64::consts::FRAC_1_PI;
    let pixels = for_each_pixel(
        options.width,
        options.height,
        "polygon image",
        control,
        |x, y| {
            let mut sum = Spectrum::ZERO;
            for s in &pattern {
                let q = view.to_frame(DVec2::new(f64::from(x) + s.x, f64::from(y) + s.y));
                if poly.outline.contains(q, eps) {
                    sum += radiosity(id, poly.frame.to_world(q)) * inv_pi;
                }
            }
            average(sum, pattern.len())
        },
    )?;
    let mut image = Image::from_pixels(options.width, options.height, pixels, ImageKind::Radiance)?;
    let mut order: Vec<&PlaneSegment> = overlay.iter().collect();
    order.sort_by_key(|s| s.class);
    let mut px = Vec::new();
    for s in order {
        let class = s.class;
        px.clear();
        raster_segment_2d(
            view.to_pixel(s.a),
            view.to_pixel(s.b),
            class.width(),
            &mut px,
        );
        paint(&mut image, &px, class);
    }
    Ok((image, view))
}
