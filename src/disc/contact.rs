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
use crate::trace::{Tracer, box_heights};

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
/// overlaps `a`'s and crosses its plane to the front, the section of `b` by
/// `a`'s plane clipped to `a`, when `b` reaches `a`'s front side. Segments on `a`'s
/// boundary are removed later by the clean-up. Also the footprints of the
/// polygons that may hug `a` (`huggers`, from [`huggers`]; see
/// [`footprint_on`]).
pub(crate) fn contacts_on(
    scene: &Scene,
    tracer: &Tracer,
    a: PolygonId,
    eps: f64,
    huggers: &[PolygonId],
    out: &mut Vec<RawSegment>,
) {
    let pa = &scene.polygons[a];
    let (n, o) = (pa.frame.n, pa.frame.origin);
    // Only a box with a corner in front of the plane and one on or behind
    // it can hold a polygon crossing to the front. The tree's boxes are
    // enlarged far beyond `eps`, so this prunes subtrees away from the
    // plane, while the triangles of a fan lying in it are dropped one by
    // one, on their own boxes. The bounds are loose by a factor of two
    // against rounding: `contacts_from` tests each candidate exactly.
    let mut candidates = tracer.query_where(&pa.bounds(), |min, max| {
        let (lo, hi) = box_heights(min, max, n, o);
        lo <= 2.0 * eps && hi > 0.5 * eps
    });
    candidates.extend_from_slice(huggers);
    candidates.sort_unstable();
    candidates.dedup();
    contacts_from(scene, a, &candidates, eps, out);
}

/// [`contacts_on`] over the given candidates (ascending).
fn contacts_from(
    scene: &Scene,
    a: PolygonId,
    candidates: &[PolygonId],
    eps: f64,
    out: &mut Vec<RawSegment>,
) {
    let pa = &scene.polygons[a];
    for &b in candidates {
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

/// The polygons parallel to `b` that `b` may hug ([`footprint_on`]): those
/// whose boxes come within [`HUG_RATIO`] of `b`'s size of its plane, and
/// are not wholly in it. Each polygon's reach is its own, so a ground plane
/// a kilometre across does not widen the search around a picture frame.
pub(crate) fn hugged_by(scene: &Scene, tracer: &Tracer, b: PolygonId, eps: f64) -> Vec<PolygonId> {
    let pb = &scene.polygons[b];
    let bounds = pb.bounds();
    // Planes parallel only to within `PARALLEL` (an angle up to
    // √(2·PARALLEL)) may lift `b`'s far side by that angle times its size
    // above the gap `footprint_on` measures at its lowest vertex.
    let reach = 1.001 * (HUG_RATIO + (2.0 * PARALLEL).sqrt()) * bounds.diagonal() + eps;
    let pad = DVec3::splat(reach);
    let hug_box = Aabb {
        min: bounds.min - pad,
        max: bounds.max + pad,
    };
    let (n, o) = (pb.frame.n, pb.frame.origin);
    let mut out = tracer.query_where(&hug_box, |min, max| {
        let (lo, hi) = box_heights(min, max, n, o);
        let within = lo <= reach && hi >= -reach;
        // Polygons in b's own plane (the other triangles of a fan) cannot
        // be hugged, and listing them would cost a list per pair.
        let in_plane = lo >= -0.5 * eps && hi <= 0.5 * eps;
        within && !in_plane
    });
    out.retain(|&a| a != b && 1.0 - n.dot(scene.polygons[a].frame.n).abs() <= PARALLEL);
    out
}

/// Per receiver, the polygons that may hug it ([`hugged_by`] inverted), each
/// list ascending.
pub(crate) fn huggers(found: Vec<(PolygonId, Vec<PolygonId>)>, n: usize) -> Vec<Vec<PolygonId>> {
    let mut by_receiver = vec![Vec::new(); n];
    for (b, receivers) in found {
        for a in receivers {
            by_receiver[a].push(b);
        }
    }
    for list in &mut by_receiver {
        list.sort_unstable();
    }
    by_receiver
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Material, Spectrum};

    fn v(x: f64, y: f64, z: f64) -> DVec3 {
        DVec3::new(x, y, z)
    }

    #[test]
    fn the_searches_find_what_testing_every_pair_finds() {
        // A kilometre of ground, boxes on it, rugs and plates at gaps
        // below and above 2 % of their own size, a fan of triangles lying
        // in the ground's plane, a wall through it and a lamp: the search
        // by plane and by each polygon's own reach must miss nothing a
        // test of every pair finds.
        let grey = Material::diffuse(Spectrum::splat(0.5));
        let mut s = Scene::new();
        s.add_quad(
            v(-500.0, 0.0, 500.0),
            v(1000.0, 0.0, 0.0),
            v(0.0, 0.0, -1000.0),
            grey,
        )
        .unwrap();
        for k in 0..6 {
            let x = 3.0 * k as f64;
            s.add_box(v(x, 0.0, 0.0), v(x + 1.0, 1.0, 1.0), grey)
                .unwrap();
            // A plate hugging the box's top at 1 % and 3 % of its size.
            let gap = if k % 2 == 0 { 0.01 } else { 0.03 };
            s.add_quad(
                v(x + 0.2, 1.0 + gap, 0.8),
                v(0.5, 0.0, 0.0),
                v(0.0, 0.0, -0.5),
                grey,
            )
            .unwrap();
            // A rug on the ground beside it, half under the box.
            s.add_quad(
                v(x + 0.5, 0.005, 1.5),
                v(1.0, 0.0, 0.0),
                v(0.0, 0.0, -1.0),
                grey,
            )
            .unwrap();
        }
        for k in 0..40 {
            let (a0, a1) = (k as f64 * 0.157, (k + 1) as f64 * 0.157);
            let rim = |a: f64| v(-10.0 + 2.0 * a.cos(), 0.0, -2.0 * a.sin());
            s.add_polygon(&[v(-10.0, 0.0, 0.0), rim(a0), rim(a1)], grey)
                .unwrap();
        }
        s.add_quad(
            v(-20.0, -1.0, 3.0),
            v(30.0, 0.0, 0.0),
            v(0.0, 3.0, 0.0),
            grey,
        )
        .unwrap();
        s.add_quad(v(0.0, 5.0, 0.0), v(0.0, 0.0, 1.0), v(1.0, 0.0, 0.0), grey)
            .unwrap();
        // A plate parallel only to within `PARALLEL` (slope 4e-5), its low
        // side just within the hug ratio of a small receiver that lies
        // under its high side: the far side is lifted past the plain ratio.
        s.add_quad(
            v(10.95, 3.0, 1.0),
            v(0.1, 0.0, 0.0),
            v(0.0, 0.0, -1.0),
            grey,
        )
        .unwrap();
        let diag = (1.0f64 + 0.36 + 1.6e-9).sqrt();
        let y0 = 3.0 + HUG_RATIO * diag * (1.0 - 1e-6);
        s.add_polygon(
            &[
                v(10.0, y0, 0.8),
                v(11.0, y0 + 4e-5, 0.8),
                v(11.0, y0 + 4e-5, 0.2),
                v(10.0, y0, 0.2),
            ],
            grey,
        )
        .unwrap();
        let tracer = Tracer::new(&s);
        let eps = 1e-9 * s.size();
        let n = s.polygon_count();
        let found: Vec<_> = (0..n)
            .map(|b| (b, hugged_by(&s, &tracer, b, eps)))
            .collect();
        let hugs = huggers(found, n);
        let all: Vec<PolygonId> = (0..n).collect();
        let mut total = 0;
        for (a, hugs_a) in hugs.iter().enumerate() {
            let (mut got, mut want) = (Vec::new(), Vec::new());
            contacts_on(&s, &tracer, a, eps, hugs_a, &mut got);
            contacts_from(&s, a, &all, eps, &mut want);
            let key = |r: &RawSegment| {
                (
                    r.segment.source,
                    r.segment.a.x,
                    r.segment.a.y,
                    r.segment.b.x,
                    r.segment.b.y,
                )
            };
            assert_eq!(
                got.iter().map(key).collect::<Vec<_>>(),
                want.iter().map(key).collect::<Vec<_>>(),
                "receiver {a}"
            );
            total += want.len();
        }
        // The ground's box footprints and rugs, the tops' plates at 1 %,
        // the wall's line, the tilted plate's three edges over the small
        // receiver: the test is not vacuous.
        assert!(total >= 6 * 4 + 6 * 4 + 3 * 4 + 3, "{total}");
    }
}
