//! Exact point-to-polygon visibility (shading method C, paper §6): the form
//! factor from a point to the part of a source polygon actually visible from
//! it.
//!
//! The candidate occluders are clipped to the cone from `x` over the source
//! and to the slab between `x` and the source plane (nothing behind `x` or
//! beyond the source can block it), projected centrally from `x` onto the
//! source plane, and subtracted from the source with i_overlay's integer
//! engine in one pass (`NonZero` fill, every occluder counter-clockwise).
//! Lambert's contour formula is then summed over the rings of what remains:
//! the outer rings counter-clockwise, the holes clockwise, so the signed
//! contour integrals add up to the form factor of the region with holes
//! (no triangulation needed).

use crate::formfactor::{point_polygon, point_polygon_signed_contour};
use crate::geom::{DVec2, DVec3};
use crate::scene::Polygon;
use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay::{Overlay, ShapeType};
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::i_float::int::point::IntPoint;

/// The two form factors method C needs from one point to one source.
///
/// Shade uses `visible` directly as the form factor of method C; the
/// visibility term in the paper's sense is [`VisibleFormFactor::visibility`]
/// = `visible / unoccluded`, the fraction of the source's (projected,
/// cosine-weighted) solid angle that `x` sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VisibleFormFactor {
    /// Form factor to the whole source, ignoring occluders (exact).
    pub unoccluded: f64,
    /// Form factor to the part of the source visible from the point (exact up
    /// to the overlay's fixed-point rounding, ~1e-12 of the source size).
    pub visible: f64,
    /// Number of occluders that reached the source after clipping (0 means
    /// no polygon boolean was needed).
    pub blocking: usize,
}

impl VisibleFormFactor {
    /// V = F_visible / F_unoccluded in [0, 1]; 1 when the source is not seen
    /// at all (nothing to occlude), so `unoccluded · visibility()` always
    /// equals `visible`.
    pub fn visibility(&self) -> f64 {
        if self.unoccluded > 0.0 {
            (self.visible / self.unoccluded).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }
}

/// Fixed-point resolution of the overlay: the source's extent maps to about
/// ±2^30 integer units (1e-9 of the source size, fine enough for thin
/// slivers of light). At 2^40 i_overlay's split solver ran for minutes on
/// the exhibit room's method D (38 % in `CrossSolver::cross`; 2^30: 4 s for
/// the whole local pass).
const FIXED_BITS: i32 = 30;

/// Form factor from the point `x` (unit normal `n`) to the part of `source`
/// visible from `x`, given candidate occluders (convex planar polygons in
/// world space, any orientation — e.g. the vertices of the polygons that
/// [`crate::trace::Tracer::shaft_candidates`] returns between a tiny patch
/// around `x` and the source; the receiver and the source themselves should
/// be left out, though coplanar ones are harmless).
///
/// Occluders may straddle the plane of `x` or the source plane; only their
/// part between the two can block. The result satisfies
/// `0 ≤ visible ≤ unoccluded`.
pub fn visible_form_factor(
    x: DVec3,
    n: DVec3,
    source: &Polygon,
    occluders: &[&[DVec3]],
) -> VisibleFormFactor {
    let normal = source.normal();
    let unoccluded = point_polygon(x, n, &source.vertices, normal);
    let none = VisibleFormFactor {
        unoccluded,
        visible: unoccluded,
        blocking: 0,
    };
    if unoccluded <= 0.0 || occluders.is_empty() {
        return none;
    }
    let frame = &source.frame;
    let dx = frame.height(x);
    // The cone's side planes pass through x and each source edge; `sign`
    // orients each so that the source's centroid is inside.
    let k = source.vertices.len();
    let mut planes: Vec<DVec3> = Vec::with_capacity(k + 2);
    for i in 0..k {
        let a = source.vertices[i] - x;
        let b = source.vertices[(i + 1) % k] - x;
        let m = a.cross(b);
        let s = m.dot(source.centroid - x);
        if s == 0.0 {
            continue;
        }
        planes.push(if s > 0.0 { m } else { -m });
    }
    // Slab between the source plane and (just short of) the point: keeps the
    // central projection finite and drops coplanar polygons.
    let h_lo = 1e-12 * dx;
    let h_hi = dx * (1.0 - 1e-12);

    let (lo, hi) = source.outline.bounds();
    let center = 0.5 * (lo + hi);
    let extent = (hi - lo).max_element();
    if extent <= 0.0 || !extent.is_finite() {
        return none;
    }
    let scale = (2f64).powi(FIXED_BITS) / extent;
    let to_int = |p: DVec2| {
        let q = (p - center) * scale;
        IntPoint::new(q.x.round() as i64, q.y.round() as i64)
    };

    let mut overlay: Overlay<i64> = Overlay::new(4 * (occluders.len() + 1) + k);
    let subject: Vec<IntPoint<i64>> = source.outline.points.iter().map(|&p| to_int(p)).collect();
    overlay.add_contour(&subject, ShapeType::Subject);

    let mut poly: Vec<DVec3> = Vec::with_capacity(16);
    let mut tmp: Vec<DVec3> = Vec::with_capacity(16);
    let mut ring2: Vec<DVec2> = Vec::with_capacity(16);
    let mut blocking = 0;
    for occ in occluders {
        if occ.len() < 3 {
            continue;
        }
        poly.clear();
        poly.extend_from_slice(occ);
        // The slab first (cheap rejection of everything behind or beyond).
        clip_by(&mut poly, &mut tmp, |p| frame.height(p) - h_lo);
        clip_by(&mut poly, &mut tmp, |p| h_hi - frame.height(p));
        for m in &planes {
            if poly.len() < 3 {
                break;
            }
            clip_by(&mut poly, &mut tmp, |p| m.dot(p - x));
        }
        if poly.len() < 3 {
            continue;
        }
        ring2.clear();
        for &p in &poly {
            let h = frame.height(p);
            let t = dx / (dx - h);
            ring2.push(frame.to_local(x + (p - x) * t));
        }
        let area = signed_area(&ring2);
        if area == 0.0 || !area.is_finite() {
            continue;
        }
        if area < 0.0 {
            ring2.reverse();
        }
        let contour: Vec<IntPoint<i64>> = ring2.iter().map(|&p| to_int(p)).collect();
        overlay.add_contour(&contour, ShapeType::Clip);
        blocking += 1;
    }
    if blocking == 0 {
        return none;
    }

    let shapes = overlay.overlay(OverlayRule::Difference, FillRule::NonZero);
    let inv = 1.0 / scale;
    let mut visible = 0.0;
    let mut world: Vec<DVec3> = Vec::with_capacity(16);
    for shape in &shapes {
        for (ci, contour) in shape.iter().enumerate() {
            ring2.clear();
            ring2.extend(
                contour
                    .iter()
                    .map(|q| center + DVec2::new(q.x as f64, q.y as f64) * inv),
            );
            // Outer rings counter-clockwise, holes clockwise, whatever the
            // engine's output convention.
            let a = signed_area(&ring2);
            if (ci == 0) != (a > 0.0) {
                ring2.reverse();
            }
            world.clear();
            world.extend(ring2.iter().map(|&p| frame.to_world(p)));
            visible += point_polygon_signed_contour(x, n, &world, normal);
        }
    }
    VisibleFormFactor {
        unoccluded,
        visible: visible.clamp(0.0, unoccluded),
        blocking,
    }
}

/// Sutherland–Hodgman clip of a convex polygon to {p : f(p) ≥ 0}, in place.
fn clip_by(poly: &mut Vec<DVec3>, tmp: &mut Vec<DVec3>, f: impl Fn(DVec3) -> f64) {
    let k = poly.len();
    if k == 0 {
        return;
    }
    tmp.clear();
    let mut all_in = true;
    for i in 0..k {
        let p = poly[i];
        let q = poly[(i + 1) % k];
        let fp = f(p);
        let fq = f(q);
        if fp >= 0.0 {
            tmp.push(p);
        } else {
            all_in = false;
        }
        if (fp >= 0.0) != (fq >= 0.0) {
            let t = fp / (fp - fq);
            tmp.push(p + (q - p) * t);
        }
    }
    if !all_in {
        std::mem::swap(poly, tmp);
    }
}

/// Signed area of a closed 2D ring (positive counter-clockwise).
fn signed_area(points: &[DVec2]) -> f64 {
    let k = points.len();
    let mut a = 0.0;
    for i in 0..k {
        a += points[i].perp_dot(points[(i + 1) % k]);
    }
    0.5 * a
}
