//! The 2D visibility problem in a wedge's plane (paper §4): the receivers
//! the wedge crosses leave straight traces in its plane; along each ray of
//! the fan only the first trace beyond the generator receives the event, and
//! a trace between the source and the generator hides the event altogether.
//!
//! Rays are parametrised by `u ∈ [0, 1]` (the position along the occluder
//! edge or the source edge). A trace not through the apex covers a `u`
//! interval and, in that interval, two traces swap depth only where their
//! lines cross — so sorting the interval ends and splitting at crossings of
//! the current winner solves the problem exactly.

use super::Segment;
use super::wedge::{Fan, Wedge};
use crate::geom::{Aabb, DVec2, DVec3, Line2};
use crate::scene::{PolygonId, Scene};
use crate::trace::Tracer;

/// A located piece on one receiver, before clean-up.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RawSegment {
    /// The receiver polygon.
    pub receiver: PolygonId,
    /// The piece in the receiver's frame.
    pub segment: Segment,
}

/// Geometry shared by every wedge of a run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Context {
    /// Absolute coincidence tolerance (world units).
    pub eps: f64,
    /// The scene's box, slightly enlarged.
    pub bounds: Aabb,
    /// The scene's size.
    pub size: f64,
}

/// The intersection of a convex polygon with a plane, given the signed
/// heights of its vertices: the two extreme points of the section, and
/// whether vertices lie strictly above and strictly below (heights within
/// `eps` count as on the plane).
pub(crate) fn plane_section(
    vertices: &[DVec3],
    heights: &[f64],
    eps: f64,
) -> Option<(DVec3, DVec3, bool, bool)> {
    let k = vertices.len();
    let snap = |h: f64| if h.abs() <= eps { 0.0 } else { h };
    let mut pts: [DVec3; 8] = [DVec3::ZERO; 8];
    let mut n = 0usize;
    let (mut pos, mut neg) = (false, false);
    for i in 0..k {
        let j = (i + 1) % k;
        let (hi, hj) = (snap(heights[i]), snap(heights[j]));
        pos |= hi > 0.0;
        neg |= hi < 0.0;
        if hi == 0.0 && n < pts.len() {
            pts[n] = vertices[i];
            n += 1;
        }
        if ((hi > 0.0 && hj < 0.0) || (hi < 0.0 && hj > 0.0)) && n < pts.len() {
            let t = hi / (hi - hj);
            pts[n] = vertices[i] + (vertices[j] - vertices[i]) * t;
            n += 1;
        }
    }
    if n < 2 {
        return None;
    }
    let mut best = (0usize, 1usize, -1.0);
    for i in 0..n {
        for j in (i + 1)..n {
            let d = pts[i].distance_squared(pts[j]);
            if d > best.2 {
                best = (i, j, d);
            }
        }
    }
    if best.2 <= eps * eps {
        return None;
    }
    Some((pts[best.0], pts[best.1], pos, neg))
}

/// Clips the segment `p → q` to the intersection of the left sides of
/// `lines`, keeping each line's margin inside.
fn clip_halfplanes(mut p: DVec2, mut q: DVec2, lines: &[(Line2, f64)]) -> Option<(DVec2, DVec2)> {
    for (l, margin) in lines {
        let sp = l.signed_distance(p) - margin;
        let sq = l.signed_distance(q) - margin;
        if sp < 0.0 && sq < 0.0 {
            return None;
        }
        if sp < 0.0 {
            p += (q - p) * (sp / (sp - sq));
        } else if sq < 0.0 {
            q += (p - q) * (sq / (sq - sp));
        }
    }
    Some((p, q))
}

/// Clips a convex 3D polygon to an axis-aligned box.
fn clip_to_box(mut poly: Vec<DVec3>, b: &Aabb) -> Vec<DVec3> {
    for axis in 0..3 {
        for (limit, sign) in [(b.min[axis], 1.0), (b.max[axis], -1.0)] {
            if poly.is_empty() {
                return poly;
            }
            let d = |p: DVec3| sign * (p[axis] - limit);
            let mut out = Vec::with_capacity(poly.len() + 2);
            let k = poly.len();
            for i in 0..k {
                let (p, q) = (poly[i], poly[(i + 1) % k]);
                let (dp, dq) = (d(p), d(q));
                if dp >= 0.0 {
                    out.push(p);
                }
                if (dp >= 0.0) != (dq >= 0.0) {
                    out.push(p + (q - p) * (dp / (dp - dq)));
                }
            }
            poly = out;
        }
    }
    poly
}

/// Half-plane lines and 3D outlines of a wedge's near and far regions.
type RegionParts = (
    Vec<Option<Line2>>,
    Vec<Option<Line2>>,
    [DVec3; 3],
    Vec<DVec3>,
);

/// A trace clipped to the far region.
#[derive(Clone, Copy, Debug)]
struct FarTrace {
    id: PolygonId,
    p: DVec2,
    e: DVec2,
    u0: f64,
    u1: f64,
}

/// The wedge's plane frame and fan, in 2D.
struct Plane2 {
    apex: DVec3,
    ex: DVec3,
    ey: DVec3,
    d0: DVec2,
    d1: DVec2,
}

impl Plane2 {
    fn to2(&self, x: DVec3) -> DVec2 {
        let d = x - self.apex;
        DVec2::new(d.dot(self.ex), d.dot(self.ey))
    }

    /// The fan parameter of the ray (or its opposite) through `x`.
    fn u(&self, x: DVec2) -> f64 {
        let c0 = x.perp_dot(self.d0);
        let c1 = x.perp_dot(self.d1);
        let den = c0 - c1;
        if den == 0.0 { 0.0 } else { c0 / den }
    }

    fn dir(&self, u: f64) -> DVec2 {
        self.d0 + (self.d1 - self.d0) * u
    }
}

/// Solves one wedge and appends the visible pieces to `out`.
pub(crate) fn solve_wedge(
    w: &Wedge,
    scene: &Scene,
    tracer: &Tracer,
    ctx: &Context,
    out: &mut Vec<RawSegment>,
) {
    let eps = ctx.eps;
    let nrm = w.d0.cross(w.d1);
    let nl = nrm.length();
    let l0 = w.d0.length();
    if !(nl > 0.0 && l0 > 0.0) {
        return;
    }
    let n = nrm / nl;
    let ex = w.d0 / l0;
    let ey = n.cross(ex);
    let pl = Plane2 {
        apex: w.apex,
        ex,
        ey,
        d0: DVec2::new(l0, 0.0),
        d1: DVec2::new(w.d1.dot(ex), w.d1.dot(ey)),
    };
    let (d0, d1) = (pl.d0, pl.d1);
    let z = DVec2::ZERO;
    let line = |a: DVec2, b: DVec2| Line2::through(a, b);
    let (near_lines, far_lines, near3, far3): RegionParts;
    let reach = 1.0 + 2.0 * ctx.size / l0.min(w.d1.length()).max(f64::MIN_POSITIVE);
    match w.fan {
        Fan::Forward => {
            near_lines = vec![line(z, d0), line(d0, d1), line(d1, z)];
            far_lines = vec![line(z, d0), line(d1, z), line(d1, d0)];
            near3 = [w.apex, w.apex + w.d0, w.apex + w.d1];
            far3 = vec![
                w.apex + w.d0,
                w.apex + w.d1,
                w.apex + w.d1 * reach,
                w.apex + w.d0 * reach,
            ];
        }
        Fan::Pivot => {
            near_lines = vec![line(z, -d0), line(-d0, -d1), line(-d1, z)];
            far_lines = vec![line(z, d0), line(d1, z)];
            near3 = [w.apex, w.apex - w.d0, w.apex - w.d1];
            far3 = vec![w.apex, w.apex + w.d0 * reach, w.apex + w.d1 * reach];
        }
    }
    // The near part is open (what merely touches the generator hides
    // nothing); the far part starts strictly beyond the generator but keeps
    // its side rays exact, so the traces end exactly on the extremal rays.
    let Some(near_lines) = near_lines
        .into_iter()
        .map(|l| l.map(|l| (l, eps)))
        .collect::<Option<Vec<(Line2, f64)>>>()
    else {
        return;
    };
    let Some(far_lines) = far_lines
        .into_iter()
        .enumerate()
        .map(|(i, l)| l.map(|l| (l, if i == 2 { eps } else { 0.0 })))
        .collect::<Option<Vec<(Line2, f64)>>>()
    else {
        return;
    };
    let trace = |id: PolygonId| -> Option<(DVec2, DVec2)> {
        let poly = &scene.polygons[id];
        let mut hs = [0.0f64; 64];
        let k = poly.vertices.len();
        let heights: Vec<f64>;
        let hv: &[f64] = if k <= hs.len() {
            for (i, &x) in poly.vertices.iter().enumerate() {
                hs[i] = (x - w.apex).dot(n);
            }
            &hs[..k]
        } else {
            heights = poly.vertices.iter().map(|&x| (x - w.apex).dot(n)).collect();
            &heights
        };
        let (p, q, pos, neg) = plane_section(&poly.vertices, hv, eps)?;
        (pos && neg).then(|| (pl.to2(p), pl.to2(q)))
    };

    // Near part: what hides the generator from the source.
    let mut blocked: Vec<(f64, f64)> = Vec::new();
    for id in tracer.query_aabb(&Aabb::of_points(near3)) {
        if w.exclude.contains(&id) {
            continue;
        }
        let Some((p, q)) = trace(id) else { continue };
        let Some((p, q)) = clip_halfplanes(p, q, &near_lines) else {
            continue;
        };
        let (ua, ub) = (pl.u(p), pl.u(q));
        let (ua, ub) = (ua.min(ub).max(0.0), ua.max(ub).min(1.0));
        if ub > ua {
            blocked.push((ua, ub));
        }
    }
    let blocked = union(blocked);
    if blocked.iter().any(|&(a, b)| a <= 0.0 && b >= 1.0) {
        return;
    }

    // Far part: the receivers.
    let far_poly = clip_to_box(far3, &ctx.bounds);
    if far_poly.len() < 3 {
        return;
    }
    let mut traces: Vec<FarTrace> = Vec::new();
    for id in tracer.query_aabb(&Aabb::of_points(far_poly)) {
        if w.exclude.contains(&id) {
            continue;
        }
        let Some((p, q)) = trace(id) else { continue };
        let Some((p, q)) = clip_halfplanes(p, q, &far_lines) else {
            continue;
        };
        let (ua, ub) = (pl.u(p), pl.u(q));
        let (u0, u1) = (ua.min(ub).max(0.0), ua.max(ub).min(1.0));
        if u1 - u0 > 1e-12 {
            traces.push(FarTrace {
                id,
                p,
                e: q - p,
                u0,
                u1,
            });
        }
    }
    if traces.is_empty() {
        return;
    }
    let mut cuts: Vec<f64> = vec![0.0, 1.0];
    for t in &traces {
        cuts.push(t.u0);
        cuts.push(t.u1);
    }
    for &(a, b) in &blocked {
        cuts.push(a.max(0.0));
        cuts.push(b.min(1.0));
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let depth = |t: &FarTrace, u: f64| -> f64 {
        let den = pl.dir(u).perp_dot(t.e);
        if den == 0.0 {
            f64::INFINITY
        } else {
            t.p.perp_dot(t.e) / den
        }
    };
    // (u0, u1, trace index) pieces of the visible envelope.
    let mut pieces: Vec<(f64, f64, usize)> = Vec::new();
    let mut active: Vec<usize> = Vec::new();
    for win in cuts.windows(2) {
        let (a, b) = (win[0], win[1]);
        if b - a <= 1e-12 {
            continue;
        }
        let mid = 0.5 * (a + b);
        if blocked.iter().any(|&(x, y)| x <= mid && mid <= y) {
            continue;
        }
        active.clear();
        active.extend((0..traces.len()).filter(|&i| traces[i].u0 <= mid && mid <= traces[i].u1));
        if active.is_empty() {
            continue;
        }
        let mut stack = vec![(a, b)];
        let mut guard = 0usize;
        while let Some((lo, hi)) = stack.pop() {
            guard += 1;
            let m = 0.5 * (lo + hi);
            let mut best = active[0];
            let mut best_t = depth(&traces[best], m);
            for &i in &active[1..] {
                let t = depth(&traces[i], m);
                if t < best_t {
                    best = i;
                    best_t = t;
                }
            }
            let wt = traces[best];
            let mut splits: Vec<f64> = Vec::new();
            if guard < 64 * (active.len() + 1) {
                let margin = 1e-9 * (hi - lo);
                for &i in &active {
                    if i == best {
                        continue;
                    }
                    let t = &traces[i];
                    let den = wt.e.perp_dot(t.e);
                    if den == 0.0 {
                        continue;
                    }
                    let s = (t.p - wt.p).perp_dot(t.e) / den;
                    let x = wt.p + wt.e * s;
                    let uc = pl.u(x);
                    if uc > lo + margin && uc < hi - margin {
                        splits.push(uc);
                    }
                }
            }
            if splits.is_empty() {
                pieces.push((lo, hi, best));
            } else {
                splits.sort_by(f64::total_cmp);
                let mut prev = lo;
                for s in splits.into_iter().chain(std::iter::once(hi)) {
                    if s > prev {
                        stack.push((prev, s));
                    }
                    prev = s;
                }
            }
        }
    }
    pieces.sort_by(|x, y| x.0.total_cmp(&y.0));
    // Merge contiguous pieces of one trace.
    let mut merged: Vec<(f64, f64, usize)> = Vec::with_capacity(pieces.len());
    for p in pieces {
        match merged.last_mut() {
            Some(last) if last.2 == p.2 && (p.0 - last.1).abs() <= 1e-12 => last.1 = p.1,
            _ => merged.push(p),
        }
    }
    let d3 = |u: f64| w.d0 + (w.d1 - w.d0) * u;
    for (u0, u1, ti) in merged {
        let t = &traces[ti];
        let r = &scene.polygons[t.id];
        // Only a receiver facing the incoming rays can show the event.
        if d3(0.5 * (u0 + u1)).dot(r.frame.n) >= 0.0 {
            continue;
        }
        let point = |u: f64| -> DVec3 { w.apex + d3(u) * depth(t, u) };
        let (a, b) = (point(u0), point(u1));
        if !(a.is_finite() && b.is_finite()) {
            continue;
        }
        out.push(RawSegment {
            receiver: t.id,
            segment: Segment {
                a: r.frame.to_local(a),
                b: r.frame.to_local(b),
                order: w.order,
                source: w.source,
                occluder: w.occluder,
            },
        });
    }
}

/// Sorted union of intervals.
fn union(mut v: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(v.len());
    for (a, b) in v {
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}
