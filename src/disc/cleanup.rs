//! Per-receiver clean-up of located segments: clip to the outline, merge
//! collinear overlaps keeping the lowest order, snap ends near the boundary
//! onto it, drop pieces on the boundary and pieces too short to matter.
//!
//! Ends are never moved except by snapping: a merged piece ends at an end of
//! one of the pieces it came from, so exact inputs give exact outputs.

use super::{Order, Segment};
use crate::control::{Cancelled, Control};
use crate::geom::{ConvexPolygon2, DVec2};

/// Tolerances of the clean-up, in the receiver's units.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CleanupTolerances {
    /// Distance within which segments are collinear (merged).
    pub collinear: f64,
    /// Shortest piece kept; also the snapping distance to the boundary.
    pub length: f64,
}

/// One end of an interval on a cluster's reference line.
#[derive(Clone, Copy, Debug)]
struct End {
    t: f64,
    p: DVec2,
}

#[derive(Clone, Copy, Debug)]
struct Piece {
    lo: End,
    hi: End,
    order: Order,
    source: usize,
    occluder: usize,
}

/// Cleans the segments of one receiver with outline `outline`.
pub(crate) fn clean(
    outline: &ConvexPolygon2,
    segments: &[Segment],
    tol: CleanupTolerances,
    control: &Control,
) -> Result<Vec<Segment>, Cancelled> {
    // Clip to the outline.
    let mut clipped: Vec<Segment> = Vec::with_capacity(segments.len());
    for s in segments {
        let Some((t0, t1)) = outline.clip_segment(s.a, s.b, 0.0) else {
            continue;
        };
        let d = s.b - s.a;
        let c = Segment {
            a: if t0 > 0.0 { s.a + d * t0 } else { s.a },
            b: if t1 < 1.0 { s.a + d * t1 } else { s.b },
            ..*s
        };
        if c.length() > tol.collinear && c.a.is_finite() && c.b.is_finite() {
            clipped.push(c);
        }
    }
    // Cluster collinear segments (greedy, in input order: deterministic).
    let mut clusters: Vec<(DVec2, DVec2, Vec<usize>)> = Vec::new();
    for (i, s) in clipped.iter().enumerate() {
        // Segments × clusters: a floor under a million traces is 1e11 steps.
        if i % 1024 == 1023 {
            control.check()?;
        }
        let found = clusters.iter_mut().find(|(o, dir, _)| {
            let off = |p: DVec2| (p - *o).perp_dot(*dir).abs();
            off(s.a) <= tol.collinear && off(s.b) <= tol.collinear
        });
        match found {
            Some(c) => c.2.push(i),
            None => {
                let dir = (s.b - s.a).normalize();
                clusters.push((s.a, dir, vec![i]));
            }
        }
    }
    let mut merged: Vec<Segment> = Vec::with_capacity(clipped.len());
    for (o, dir, members) in &clusters {
        if members.len() == 1 {
            merged.push(clipped[members[0]]);
            continue;
        }
        let mut pieces: Vec<Piece> = members
            .iter()
            .map(|&i| {
                let s = &clipped[i];
                let (ta, tb) = ((s.a - *o).dot(*dir), (s.b - *o).dot(*dir));
                let (lo, hi) = if ta <= tb {
                    (End { t: ta, p: s.a }, End { t: tb, p: s.b })
                } else {
                    (End { t: tb, p: s.b }, End { t: ta, p: s.a })
                };
                Piece {
                    lo,
                    hi,
                    order: s.order,
                    source: s.source,
                    occluder: s.occluder,
                }
            })
            .collect();
        pieces.sort_by(|x, y| x.order.cmp(&y.order).then(x.lo.t.total_cmp(&y.lo.t)));
        // Coverage by lower orders, sorted and disjoint.
        let mut covered: Vec<(End, End)> = Vec::new();
        for order in [Order::D0, Order::D1, Order::D2] {
            let mut unions: Vec<Piece> = Vec::new();
            for p in pieces.iter().filter(|p| p.order == order) {
                match unions.last_mut() {
                    Some(u) if p.lo.t <= u.hi.t + tol.collinear => {
                        if p.hi.t > u.hi.t {
                            u.hi = p.hi;
                        }
                    }
                    _ => unions.push(*p),
                }
            }
            for u in &unions {
                for (lo, hi) in subtract(u.lo, u.hi, &covered, tol.collinear) {
                    merged.push(Segment {
                        a: lo.p,
                        b: hi.p,
                        order: u.order,
                        source: u.source,
                        occluder: u.occluder,
                    });
                }
            }
            for u in unions {
                covered.push((u.lo, u.hi));
            }
            covered.sort_by(|x, y| x.0.t.total_cmp(&y.0.t));
            let mut c2: Vec<(End, End)> = Vec::with_capacity(covered.len());
            for c in covered {
                match c2.last_mut() {
                    Some(l) if c.0.t <= l.1.t => {
                        if c.1.t > l.1.t {
                            l.1 = c.1;
                        }
                    }
                    _ => c2.push(c),
                }
            }
            covered = c2;
        }
    }
    // Snap, drop boundary and short pieces.
    let k = outline.points.len();
    let edges: Vec<(DVec2, DVec2)> = (0..k)
        .map(|i| (outline.points[i], outline.points[(i + 1) % k]))
        .collect();
    let mut out: Vec<Segment> = Vec::with_capacity(merged.len());
    for mut s in merged {
        s.a = snap(s.a, &edges, tol.length);
        s.b = snap(s.b, &edges, tol.length);
        let l = s.length();
        if l.is_nan() || l < tol.length || l <= 0.0 {
            continue;
        }
        let on_boundary = edges.iter().any(|&(p, q)| {
            let d = q - p;
            let l = d.length();
            l > 0.0
                && (s.a - p).perp_dot(d).abs() / l <= tol.length
                && (s.b - p).perp_dot(d).abs() / l <= tol.length
        });
        if on_boundary {
            continue;
        }
        // A canonical direction, so the output does not depend on which
        // wedge found a segment first.
        if (s.b.x, s.b.y) < (s.a.x, s.a.y) {
            std::mem::swap(&mut s.a, &mut s.b);
        }
        out.push(s);
    }
    out.sort_by(|x, y| {
        x.order
            .cmp(&y.order)
            .then(x.a.x.total_cmp(&y.a.x))
            .then(x.a.y.total_cmp(&y.a.y))
            .then(x.b.x.total_cmp(&y.b.x))
            .then(x.b.y.total_cmp(&y.b.y))
            .then(x.source.cmp(&y.source))
            .then(x.occluder.cmp(&y.occluder))
    });
    Ok(out)
}

/// The parts of `[lo, hi]` not covered by the sorted disjoint `covered`.
fn subtract(lo: End, hi: End, covered: &[(End, End)], tol: f64) -> Vec<(End, End)> {
    let mut out = Vec::new();
    let mut cur = lo;
    for &(c0, c1) in covered {
        if c1.t <= cur.t || c0.t >= hi.t {
            continue;
        }
        if c0.t > cur.t + tol {
            out.push((cur, c0));
        }
        if c1.t > cur.t {
            cur = c1;
        }
        if cur.t >= hi.t {
            break;
        }
    }
    if hi.t > cur.t + tol {
        out.push((cur, hi));
    }
    out
}

/// Moves `p` onto the nearest outline edge when closer than `tol`.
fn snap(p: DVec2, edges: &[(DVec2, DVec2)], tol: f64) -> DVec2 {
    let mut best = (tol, p);
    for &(a, b) in edges {
        let d = b - a;
        let l2 = d.length_squared();
        if l2 == 0.0 {
            continue;
        }
        let t = ((p - a).dot(d) / l2).clamp(0.0, 1.0);
        let q = a + d * t;
        let dist = (p - q).length();
        if dist > 0.0 && dist <= best.0 {
            best = (dist, q);
        }
    }
    best.1
}
