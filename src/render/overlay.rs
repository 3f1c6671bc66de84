//! Overlays: 3D line segments (mesh edges, discontinuities, leaf outlines)
//! drawn over a rendered image where they are visible from the camera, in
//! the colours of the paper's Figure 8 (D0 red, D1/D2 yellow, other mesh
//! edges thin grey) and Figure 6 (outlined flat leaves).
//!
//! Visibility is tested per sample point of a segment by casting a ray from
//! the eye to the point: the point is visible when nothing is hit clearly
//! before it. This needs no depth buffer and treats edges shared by two
//! polygons, silhouettes and contact lines alike.

use rayon::prelude::*;

use super::RenderError;
use super::camera::{Camera, CameraBasis};
use super::image::Image;
use crate::control::Control;
use crate::disc::{DiscontinuitySet, Order};
use crate::geom::{DVec2, DVec3};
use crate::scene::{PolygonId, Scene};
use crate::trace::Tracer;

/// What an overlay segment shows; decides its colour, width and drawing
/// order (later classes are drawn over earlier ones).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum EdgeClass {
    /// An ordinary mesh or polygon edge: thin grey.
    Mesh,
    /// The outline of a flat global-pass leaf: thin black.
    Outline,
    /// A D2 discontinuity: yellow.
    D2,
    /// A D1 discontinuity: yellow.
    D1,
    /// A D0 discontinuity: red, drawn widest and last.
    D0,
}

impl EdgeClass {
    /// The class of a discontinuity order.
    pub fn from_order(order: Order) -> EdgeClass {
        match order {
            Order::D0 => EdgeClass::D0,
            Order::D1 => EdgeClass::D1,
            Order::D2 => EdgeClass::D2,
        }
    }

    /// Display-space linear colour.
    pub fn colour(self) -> [f32; 3] {
        match self {
            EdgeClass::Mesh => [0.35, 0.35, 0.35],
            EdgeClass::Outline => [0.0, 0.0, 0.0],
            EdgeClass::D2 | EdgeClass::D1 => [1.0, 1.0, 0.0],
            EdgeClass::D0 => [1.0, 0.0, 0.0],
        }
    }

    /// Line width in pixels.
    pub fn width(self) -> f64 {
        match self {
            EdgeClass::Mesh | EdgeClass::Outline => 1.0,
            EdgeClass::D2 | EdgeClass::D1 => 1.5,
            EdgeClass::D0 => 2.0,
        }
    }
}

/// A world-space segment to draw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlaySegment {
    /// First end.
    pub a: DVec3,
    /// Second end.
    pub b: DVec3,
    /// What it shows.
    pub class: EdgeClass,
}

/// The boundary edges of every polygon of `scene`, as [`EdgeClass::Mesh`].
pub fn polygon_edge_segments(scene: &Scene) -> Vec<OverlaySegment> {
    scene
        .polygons
        .iter()
        .flat_map(|p| {
            let k = p.vertices.len();
            (0..k).map(move |i| OverlaySegment {
                a: p.vertices[i],
                b: p.vertices[(i + 1) % k],
                class: EdgeClass::Mesh,
            })
        })
        .collect()
}

/// The discontinuity segments of `set`, mapped from their receivers' frames
/// to world space (segments of unknown receivers are skipped).
pub fn segments_from_discontinuities(scene: &Scene, set: &DiscontinuitySet) -> Vec<OverlaySegment> {
    let mut out = Vec::new();
    for (id, segs) in set.per_polygon.iter().enumerate() {
        let Some(p) = scene.polygons.get(id) else {
            continue;
        };
        out.extend(segs.iter().map(|s| OverlaySegment {
            a: p.frame.to_world(s.a),
            b: p.frame.to_world(s.b),
            class: EdgeClass::from_order(s.order),
        }));
    }
    out
}

/// The closed outlines (world-space rings, e.g. the leaves of a global
/// solution) as segments of one class.
pub fn leaf_outline_segments(outlines: &[Vec<DVec3>], class: EdgeClass) -> Vec<OverlaySegment> {
    outlines
        .iter()
        .flat_map(|ring| {
            let k = ring.len();
            (0..if k > 1 { k } else { 0 }).map(move |i| OverlaySegment {
                a: ring[i],
                b: ring[(i + 1) % k],
                class,
            })
        })
        .collect()
}

/// Pixels covered by a line of `width` pixels through screen point `p`.
fn splat(p: DVec2, width: f64, out: &mut Vec<(i64, i64)>) {
    let r = 0.5 * width;
    if r <= 0.5 {
        out.push((p.x.floor() as i64, p.y.floor() as i64));
        return;
    }
    let (x0, x1) = ((p.x - r).floor() as i64, (p.x + r).ceil() as i64);
    let (y0, y1) = ((p.y - r).floor() as i64, (p.y + r).ceil() as i64);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let c = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            if (c - p).length_squared() <= r * r {
                out.push((x, y));
            }
        }
    }
}

/// Pixels of the 2D screen segment a–b (pixel coordinates), sampled every
/// quarter pixel.
pub(crate) fn raster_segment_2d(a: DVec2, b: DVec2, width: f64, out: &mut Vec<(i64, i64)>) {
    let len = (b - a).length();
    if !len.is_finite() {
        return;
    }
    let n = ((len * 4.0).ceil() as usize).clamp(1, 1 << 20);
    for i in 0..=n {
        splat(a.lerp(b, i as f64 / n as f64), width, out);
    }
}

/// Paints pixels with a class colour, fully opaque.
pub(crate) fn paint(image: &mut Image, pixels: &[(i64, i64)], class: EdgeClass) {
    let c = class.colour();
    for &(x, y) in pixels {
        image.paint_overlay(x, y, c, 1.0);
    }
}

/// Clips a world segment to the part in front of the eye (depth > `near`).
fn clip_near(basis: &CameraBasis, a: DVec3, b: DVec3, near: f64) -> Option<(DVec3, DVec3)> {
    let za = (a - basis.eye).dot(basis.forward);
    let zb = (b - basis.eye).dot(basis.forward);
    if za <= near && zb <= near {
        return None;
    }
    let lerp = |t: f64| a.lerp(b, t);
    let t = (near - za) / (zb - za);
    Some(match (za > near, zb > near) {
        (true, true) => (a, b),
        (true, false) => (a, lerp(t)),
        _ => (lerp(t), b),
    })
}

/// Visible pixels of one world segment.
fn visible_pixels(
    seg: &OverlaySegment,
    basis: &CameraBasis,
    tracer: &Tracer,
    size: f64,
) -> Vec<(i64, i64)> {
    let mut out = Vec::new();
    let Some((a, b)) = clip_near(basis, seg.a, seg.b, 1e-6 * size) else {
        return out;
    };
    let (Some((pa, _)), Some((pb, _))) = (basis.project(a), basis.project(b)) else {
        return out;
    };
    // Off-screen segments are skipped cheaply; long ones are capped.
    let (w, h) = (basis.width, basis.height);
    if (pa.x < 0.0 && pb.x < 0.0)
        || (pa.y < 0.0 && pb.y < 0.0)
        || (pa.x > w && pb.x > w)
        || (pa.y > h && pb.y > h)
    {
        return out;
    }
    let len = (pb - pa).length().min(4.0 * (w + h));
    let n = ((len * 3.0).ceil() as usize).max(1);
    for i in 0..=n {
        let p = a.lerp(b, i as f64 / n as f64);
        let Some((px, _)) = basis.project(p) else {
            continue;
        };
        if px.x < -2.0 || px.y < -2.0 || px.x > w + 2.0 || px.y > h + 2.0 {
            continue;
        }
        let d = p - basis.eye;
        let dist = d.length();
        if dist.is_nan() || dist <= 0.0 {
            continue;
        }
        let tol = 1e-6 * size + 1e-5 * dist;
        let visible = match tracer.closest_hit(basis.eye, d / dist, dist + tol, &[]) {
            None => true,
            Some(hit) => hit.t >= dist - tol,
        };
        if visible {
            splat(px, seg.class.width(), &mut out);
        }
    }
    out
}

/// Segments whose visible pixels are found (in parallel) before they are
/// painted (in order).
const OVERLAY_BATCH: usize = 1024;

/// Draws the visible parts of `segments` over `image` as seen by `camera`
/// (the image must have the camera's size), lowest class first so D0 lines
/// end on top. Visibility rays run in parallel; painting is serial in a
/// fixed order, so the result does not depend on the thread count.
pub fn draw_overlay(
    image: &mut Image,
    tracer: &Tracer,
    camera: &Camera,
    segments: &[OverlaySegment],
    control: &Control,
) -> Result<(), RenderError> {
    let basis = camera.basis()?;
    if (image.width(), image.height()) != (camera.width, camera.height) {
        return Err(RenderError::Image(super::ImageError::SizeMismatch {
            a: (image.width(), image.height()),
            b: (camera.width, camera.height),
        }));
    }
    let size = tracer.scene_size();
    let mut order: Vec<usize> = (0..segments.len()).collect();
    order.sort_by_key(|&i| segments[i].class);
    // In batches, painted in order: every segment's pixels held at once
    // was 16 bytes per sample of every line (100,000 screen-long lines,
    // some 14 GB).
    for batch in order.chunks(OVERLAY_BATCH) {
        let pixels: Result<Vec<Vec<(i64, i64)>>, RenderError> = batch
            .par_iter()
            .map(|&i| {
                control.check()?;
                Ok(visible_pixels(&segments[i], &basis, tracer, size))
            })
            .collect();
        for (px, &i) in pixels?.iter().zip(batch) {
            paint(image, px, segments[i].class);
        }
    }
    Ok(())
}

/// Unused-id guard shared with the plane view.
pub(crate) fn check_polygon(scene: &Scene, id: PolygonId) -> Result<(), RenderError> {
    if id >= scene.polygon_count() {
        return Err(RenderError::UnknownPolygon {
            id,
            count: scene.polygon_count(),
        });
    }
    Ok(())
}
