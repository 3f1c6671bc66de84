//! Exact point-to-polygon visibility (shading method C, paper §6): the form
//! factor from a point to the part of a source polygon actually visible from
//! it.
//!
//! The candidate occluders are clipped to the cone from `x` over the source
//! and to the slab between `x` and the source plane (nothing behind `x` or
//! beyond the source can block it) and projected centrally from `x` onto
//! the source plane, where each becomes a convex "shadow" inside the source.
//! The shadows are subtracted from the (convex) source one at a time by
//! half-plane clipping, which keeps the visible region as disjoint convex
//! pieces; Lambert's contour formula summed over the pieces is the form
//! factor of the visible region.
//!
//! This replaced a single i_overlay boolean (`Difference`, i64 engine):
//! projections of adjacent occluder faces share edges up to rounding, and
//! on such near-coincident edges its snapping split solver sometimes ran
//! for seconds on one point (10 s for 14 shadows of four or five vertices;
//! method C on the exhibit room did not finish in 15 minutes). Convex
//! clipping has no degenerate case that can stall, needs no integer grid,
//! and is exact up to double rounding.

use crate::formfactor::{point_polygon, point_polygon_signed_contour};
use crate::geom::{DVec2, DVec3, newell_normal};
use crate::scene::Polygon;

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
    /// to double rounding).
    pub visible: f64,
    /// Number of occluders that reached the source after clipping (0 means
    /// no subtraction was needed).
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

/// Pieces of the visible region smaller than this fraction of the source's
/// area are dropped: they are rounding slivers along shared occluder edges,
/// and their form factor is far below the double-precision noise of the
/// contour sums.
const SLIVER: f64 = 1e-14;

/// Whether `occluder` (vertices counter-clockwise about its front) lies in
/// contact with `x`, face to face with the side `toward` is on: `x` in its
/// plane and inside it, and `toward` behind its front. Every ray from `x`
/// to that side then crosses it at once, as a box's bottom lying on the
/// floor hides everything beneath the floor (the tracer's rule for
/// occlusion segments, `trace::prim::Span`).
fn in_contact(x: DVec3, toward: DVec3, occluder: &[DVec3]) -> bool {
    if occluder.len() < 3 {
        return false;
    }
    let normal = newell_normal(occluder);
    let len = normal.length();
    if !(len > 0.0 && len.is_finite()) {
        return false;
    }
    let normal = normal / len;
    let reach = (toward - x).length();
    let tol = 1e-9 * reach;
    if (x - occluder[0]).dot(normal).abs() > tol || (toward - x).dot(normal) >= 0.0 {
        return false;
    }
    let k = occluder.len();
    (0..k).all(|i| {
        let (a, b) = (occluder[i], occluder[(i + 1) % k]);
        let edge = b - a;
        let inward = normal.cross(edge);
        let el = inward.length();
        el == 0.0 || inward.dot(x - a) / el >= -tol
    })
}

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
    if occluders.iter().any(|o| in_contact(x, source.centroid, o)) {
        return VisibleFormFactor {
            unoccluded,
            visible: 0.0,
            blocking: 1,
        };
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

    let mut visible_part = VisiblePart::new(&source.outline.points, SLIVER * source.area);
    // Every constraint as f(p) = m · (p − q) − offset ≥ 0: the slab first
    // (it rejects most candidates: everything behind x or beyond the
    // source), then the cone's sides.
    let mut cons: Vec<(DVec3, DVec3, f64)> = Vec::with_capacity(planes.len() + 2);
    cons.push((frame.n, frame.origin, h_lo));
    cons.push((-frame.n, frame.origin, -h_hi));
    cons.extend(planes.iter().map(|&m| (m, x, 0.0)));
    let f = |c: &(DVec3, DVec3, f64), p: DVec3| c.0.dot(p - c.1) - c.2;
    let mut shadows: Vec<Shadow> = Vec::with_capacity(occluders.len());
    let mut poly: Vec<DVec3> = Vec::with_capacity(16);
    let mut tmp: Vec<DVec3> = Vec::with_capacity(16);
    'occluders: for occ in occluders {
        if occ.len() < 3 {
            continue;
        }
        // Classify first, without copying: a candidate wholly outside one
        // constraint is dropped, and only the constraints it straddles
        // clip it (clipping keeps the vertices inside the others, as every
        // new vertex lies between two old ones).
        let mut straddles = 0u64;
        for (j, c) in cons.iter().enumerate() {
            let outside = occ.iter().filter(|&&p| f(c, p) < 0.0).count();
            if outside == occ.len() {
                continue 'occluders;
            }
            if outside > 0 && j < 63 {
                straddles |= 1 << j;
            }
        }
        poly.clear();
        poly.extend_from_slice(occ);
        for (j, c) in cons.iter().enumerate() {
            // (Past 63 constraints, clip unconditionally.)
            if j >= 63 || straddles & (1 << j) != 0 {
                clip_by(&mut poly, &mut tmp, |p| f(c, p));
                if poly.len() < 3 {
                    continue 'occluders;
                }
            }
        }
        let mut ring: Vec<DVec2> = poly
            .iter()
            .map(|&p| {
                let t = dx / (dx - frame.height(p));
                frame.to_local(x + (p - x) * t)
            })
            .collect();
        let area = signed_area(&ring);
        if area.abs() <= visible_part.sliver || !area.is_finite() {
            continue;
        }
        if area < 0.0 {
            ring.reverse();
        }
        shadows.push(Shadow {
            area: area.abs(),
            ring,
        });
    }
    let blocking = shadows.len();
    if blocking == 0 {
        return none;
    }
    // Big shadows first: they remove most of the source while it is still
    // one piece, so the small ones cut fewer pieces.
    shadows.sort_by(|a, b| b.area.total_cmp(&a.area));
    for sh in &shadows {
        visible_part.subtract(&sh.ring);
        if visible_part.pieces.is_empty() {
            break;
        }
    }

    let mut visible = 0.0;
    let mut world: Vec<DVec3> = Vec::with_capacity(16);
    for piece in &visible_part.pieces {
        world.clear();
        world.extend(piece.iter().map(|&p| frame.to_world(p)));
        visible += point_polygon_signed_contour(x, n, &world, normal);
    }
    VisibleFormFactor {
        unoccluded,
        visible: visible.clamp(0.0, unoccluded),
        blocking,
    }
}

/// One occluder's central projection onto the source plane: a convex ring,
/// counter-clockwise in the source's frame.
struct Shadow {
    area: f64,
    ring: Vec<DVec2>,
}

/// The part of a convex source not yet covered by shadows, as disjoint
/// convex pieces (counter-clockwise in the source's frame).
///
/// Subtracting a convex shadow C from a convex piece P splits P along C's
/// edge lines: for edge i, the part of P outside edge i but inside edges
/// 0..i is one new piece; what is inside every edge lies in C and goes.
/// Everything is a half-plane clip in floating point, so there is no
/// snapping, no integer grid and no degenerate case that can stall; the
/// pieces tile the exact difference up to rounding, and their contour
/// integrals add up to the form factor of the visible region.
struct VisiblePart {
    pieces: Vec<Vec<DVec2>>,
    /// Pieces with less area than this are dropped.
    sliver: f64,
    next: Vec<Vec<DVec2>>,
    rest: Vec<DVec2>,
    out: Vec<DVec2>,
    tmp: Vec<DVec2>,
}

impl VisiblePart {
    fn new(source: &[DVec2], sliver: f64) -> VisiblePart {
        let mut first = source.to_vec();
        if signed_area(&first) < 0.0 {
            first.reverse();
        }
        VisiblePart {
            pieces: vec![first],
            sliver,
            next: Vec::new(),
            rest: Vec::new(),
            out: Vec::new(),
            tmp: Vec::new(),
        }
    }

    /// Removes the convex counter-clockwise `shadow` from every piece.
    fn subtract(&mut self, shadow: &[DVec2]) {
        let (lo, hi) = ring_bounds(shadow);
        let k = shadow.len();
        self.next.clear();
        for piece in self.pieces.drain(..) {
            let (plo, phi) = ring_bounds(&piece);
            if plo.x >= hi.x || plo.y >= hi.y || phi.x <= lo.x || phi.y <= lo.y {
                self.next.push(piece);
                continue;
            }
            self.rest.clear();
            self.rest.extend_from_slice(&piece);
            for i in 0..k {
                let a = shadow[i];
                let e = shadow[(i + 1) % k] - a;
                // Outside edge i: a new piece (unless it is a sliver).
                self.out.clear();
                self.out.extend_from_slice(&self.rest);
                clip_by_2d(&mut self.out, &mut self.tmp, |p| -e.perp_dot(p - a));
                if self.out.len() >= 3 && signed_area(&self.out) > self.sliver {
                    self.next.push(self.out.clone());
                }
                // Inside edge i: go on with the next edge.
                clip_by_2d(&mut self.rest, &mut self.tmp, |p| e.perp_dot(p - a));
                if self.rest.len() < 3 || signed_area(&self.rest) <= self.sliver {
                    break;
                }
            }
        }
        std::mem::swap(&mut self.pieces, &mut self.next);
    }
}

fn ring_bounds(points: &[DVec2]) -> (DVec2, DVec2) {
    points.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

/// [`clip_by`] in the plane.
fn clip_by_2d(poly: &mut Vec<DVec2>, tmp: &mut Vec<DVec2>, f: impl Fn(DVec2) -> f64) {
    let k = poly.len();
    if k == 0 {
        return;
    }
    tmp.clear();
    let mut all_in = true;
    // f once per vertex: the value at q is the next edge's fp.
    let f0 = f(poly[0]);
    let mut fp = f0;
    for i in 0..k {
        let p = poly[i];
        let q = poly[(i + 1) % k];
        let fq = if i + 1 == k { f0 } else { f(q) };
        if fp >= 0.0 {
            tmp.push(p);
        } else {
            all_in = false;
        }
        if (fp >= 0.0) != (fq >= 0.0) {
            let t = fp / (fp - fq);
            tmp.push(p + (q - p) * t);
        }
        fp = fq;
    }
    if !all_in {
        std::mem::swap(poly, tmp);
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
    // f once per vertex: the value at q is the next edge's fp.
    let f0 = f(poly[0]);
    let mut fp = f0;
    for i in 0..k {
        let p = poly[i];
        let q = poly[(i + 1) % k];
        let fq = if i + 1 == k { f0 } else { f(q) };
        if fp >= 0.0 {
            tmp.push(p);
        } else {
            all_in = false;
        }
        if (fp >= 0.0) != (fq >= 0.0) {
            let t = fp / (fp - fq);
            tmp.push(p + (q - p) * t);
        }
        fp = fq;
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
