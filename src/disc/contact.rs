//! D0 discontinuities: where one polygon touches or pierces another (a box
//! standing on a floor, a wall going through a table), the radiosity of the
//! receiver jumps.
//!
//! So it does, for display, under a polygon parallel to the receiver and
//! hugging it (a luminaire mounted just under a ceiling, a rug on a floor,
//! a picture on a wall): the footprint is dark from every source, and the
//! light returns within a few gap widths of its outline. Without the
//! outline as a discontinuity the hierarchy's leaves straddle it, and their
//! visibility averages the footprint's darkness into the lit surface around
//! it (the Cornell box ceiling, whose light hangs 0.1 mm below it).

use super::visibility::{RawSegment, plane_section};
use super::{Order, Segment};
use crate::geom::{Aabb, DVec3};
use crate::scene::{Polygon, PolygonId, Scene};
use crate::trace::Tracer;

/// Largest gap, as a fraction of the hugging polygon's own size (its
/// bounding-box diagonal), at which its footprint counts as a D0
/// discontinuity: at 2 % a source 45° above the horizon moves the shadow's
/// edge by 2 % of the polygon, while the gaps this is for (fittings, rugs,
/// pictures) are well below it.
pub const HUG_RATIO: f64 = 0.02;

/// `1 − |cos|` of the angle between two normals below which the planes
/// count as parallel.
const PARALLEL: f64 = 1e-9;

/// The D0 segments on receiver `a`: for every polygon `b` whose box
/// overlaps `a`'s, the section of `b` by `a`'s plane clipped to `a`, when
/// `b` reaches `a`'s front side. Segments on `a`'s boundary are removed
/// later by the clean-up. Also the footprints of polygons hugging `a`
/// (see [`footprint_on`]); `reach` is [`hug_reach`].
pub(crate) fn contacts_on(
    scene: &Scene,
    tracer: &Tracer,
    a: PolygonId,
    eps: f64,
    reach: f64,
    out: &mut Vec<RawSegment>,
) {
    let pa = &scene.polygons[a];
    let hug_box = {
        let b = pa.bounds();
        let pad = DVec3::splat(reach);
        Aabb {
            min: b.min - pad,
            max: b.max + pad,
        }
    };
    for b in tracer.query_aabb(&hug_box) {
        if b == a {
            continue;
        }
        let pb = &scene.polygons[b];
        if footprint_on(pa, pb, a, b, eps, out) {
            continue;
        }
        let hs: Vec<f64> = pb.vertices.iter().map(|&x| pa.frame.height(x)).collect();
        let Some((p, q, pos, _neg)) = plane_section(&pb.vertices, &hs, eps) else {
            continue;
        };
        // A polygon lying in a's plane, or touching it only from behind,
        // changes nothing on a's front.
        if !pos {
            continue;
        }
        push_clipped(pa, a, b, p, q, out);
    }
}

/// Pushes the world segment p–q, clipped to `pa`, as a D0 segment of `a`
/// caused by `b` (nothing when it misses `pa`).
fn push_clipped(
    pa: &Polygon,
    a: PolygonId,
    b: PolygonId,
    p: DVec3,
    q: DVec3,
    out: &mut Vec<RawSegment>,
) {
    let (p2, q2) = (pa.frame.to_local(p), pa.frame.to_local(q));
    let Some((t0, t1)) = pa.outline.clip_segment(p2, q2, 0.0) else {
        return;
    };
    if t1 <= t0 {
        return;
    }
    let d = q2 - p2;
    out.push(RawSegment {
        receiver: a,
        segment: Segment {
            a: p2 + d * t0,
            b: p2 + d * t1,
            order: Order::D0,
            source: b,
            occluder: b,
        },
    });
}

/// The largest gap any polygon of `scene` can hug another at
/// ([`HUG_RATIO`] of the largest polygon).
pub(crate) fn hug_reach(scene: &Scene) -> f64 {
    HUG_RATIO
        * scene
            .polygons
            .iter()
            .map(|p| p.bounds().diagonal())
            .fold(0.0, f64::max)
}

/// When `pb` lies parallel to `pa`, in front of it and within [`HUG_RATIO`]
/// of its own size, pushes the edges of its footprint on `pa` (clipped to
/// `pa`) as D0 segments and returns true.
fn footprint_on(
    pa: &Polygon,
    pb: &Polygon,
    a: PolygonId,
    b: PolygonId,
    eps: f64,
    out: &mut Vec<RawSegment>,
) -> bool {
    if 1.0 - pa.frame.n.dot(pb.frame.n).abs() > PARALLEL {
        return false;
    }
    let gap = pb
        .vertices
        .iter()
        .map(|&x| pa.frame.height(x))
        .fold(f64::INFINITY, f64::min);
    if !(gap > eps && gap <= HUG_RATIO * pb.bounds().diagonal()) {
        return false;
    }
    let k = pb.vertices.len();
    for i in 0..k {
        push_clipped(pa, a, b, pb.vertices[i], pb.vertices[(i + 1) % k], out);
    }
    true
}
