//! D0 discontinuities: where one polygon touches or pierces another (a box
//! standing on a floor, a wall going through a table), the radiosity of the
//! receiver jumps.

use super::visibility::{RawSegment, plane_section};
use super::{Order, Segment};
use crate::scene::{PolygonId, Scene};
use crate::trace::Tracer;

/// The D0 segments on receiver `a`: for every polygon `b` whose box
/// overlaps `a`'s, the section of `b` by `a`'s plane clipped to `a`, when
/// `b` reaches `a`'s front side. Segments on `a`'s boundary are removed
/// later by the clean-up.
pub(crate) fn contacts_on(
    scene: &Scene,
    tracer: &Tracer,
    a: PolygonId,
    eps: f64,
    out: &mut Vec<RawSegment>,
) {
    let pa = &scene.polygons[a];
    for b in tracer.query_aabb(&pa.bounds()) {
        if b == a {
            continue;
        }
        let pb = &scene.polygons[b];
        let hs: Vec<f64> = pb.vertices.iter().map(|&x| pa.frame.height(x)).collect();
        let Some((p, q, pos, _neg)) = plane_section(&pb.vertices, &hs, eps) else {
            continue;
        };
        // A polygon lying in a's plane, or touching it only from behind,
        // changes nothing on a's front.
        if !pos {
            continue;
        }
        let (p2, q2) = (pa.frame.to_local(p), pa.frame.to_local(q));
        let Some((t0, t1)) = pa.outline.clip_segment(p2, q2, 0.0) else {
            continue;
        };
        if t1 <= t0 {
            continue;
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
}
