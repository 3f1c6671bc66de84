//! The exact f64 ray–polygon test shared by the BVH traversal and the
//! brute-force reference, so both answer bit-identically for the same
//! candidate set.

use crate::geom::DVec3;

/// One convex polygon prepared for ray tests: its plane and inward edge
/// planes (in-plane normals), all in world space.
#[derive(Clone, Debug)]
pub(crate) struct Prim {
    /// Front normal (unit).
    pub n: DVec3,
    /// A point of the plane (the polygon frame's origin).
    pub origin: DVec3,
    /// First edge plane in [`PrimSet::edges`].
    pub first_edge: u32,
    /// Number of edges.
    pub edge_count: u32,
    /// The polygon's id, or [`DUMMY`] for the padding boxes of the build.
    pub id: u32,
}

/// Id of a padding primitive that is never reported.
pub(crate) const DUMMY: u32 = u32::MAX;

/// An inward edge plane: `m · x ≥ c` inside, `m` unit and in the polygon's
/// plane.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Edge {
    pub m: DVec3,
    pub c: f64,
}

/// The ray parameters a test accepts: the open interval (lo, hi), plus,
/// when `contact` is set, the parameters within `lo` of either end on a
/// polygon the ray enters through its front (origin end) or leaves through
/// its back (target end, a segment's, at `hi + lo`). Occlusion segments
/// use it; closest hits do not (see `Tracer::closest_hit`).
///
/// A polygon lying face to face on another at zero distance (a box's
/// bottom on the floor) has every ray leaving it cross the other at t ≈ 0,
/// below any positive tolerance: without the contact ends it saw through
/// the floor whatever lay beneath, a lamp poking through it included (soak
/// seeds 420 and 484). The side rule keeps rays leaving a polygon through
/// a coplanar neighbour's front side (tiles of one floor, a cover left
/// coincident) unblocked, and makes a segment's answer the same in both
/// directions.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Span {
    pub lo: f64,
    pub hi: f64,
    /// Whether hits at the ends count as above.
    pub contact: bool,
    /// Whether the target end is a point (a segment's) rather than open.
    pub target: bool,
}

impl Span {
    /// Whether parameter `t`, where the ray meets a plane with
    /// `denom` = dir · normal, is in the span.
    #[inline]
    pub fn accepts(&self, t: f64, denom: f64) -> bool {
        if t > self.lo && t < self.hi {
            return true;
        }
        if !self.contact {
            return false;
        }
        let at_origin = t > -self.lo && t <= self.lo && denom < 0.0;
        let at_target = self.target && t >= self.hi && t < self.hi + 2.0 * self.lo && denom > 0.0;
        at_origin || at_target
    }

    /// The parameter range the candidate search must cover.
    pub fn range(&self) -> (f64, f64) {
        if !self.contact {
            (self.lo, self.hi)
        } else if self.target {
            (-self.lo, self.hi + 2.0 * self.lo)
        } else {
            (-self.lo, self.hi)
        }
    }
}

/// Prepared polygons plus their edge planes.
#[derive(Clone, Debug, Default)]
pub(crate) struct PrimSet {
    pub prims: Vec<Prim>,
    pub edges: Vec<Edge>,
    /// Absolute edge tolerance: a hit this close outside an edge still
    /// counts, so shared edges of adjacent polygons do not leak rays.
    pub edge_tol: f64,
}

impl PrimSet {
    /// Appends one polygon; `vertices` counter-clockwise about `n`.
    pub fn push(&mut self, id: u32, vertices: &[DVec3], n: DVec3, origin: DVec3) {
        let first_edge = self.edges.len() as u32;
        let k = vertices.len();
        for i in 0..k {
            let a = vertices[i];
            let b = vertices[(i + 1) % k];
            let m = n.cross(b - a);
            let len = m.length();
            if len == 0.0 || !len.is_finite() {
                continue;
            }
            let m = m / len;
            self.edges.push(Edge { m, c: m.dot(a) });
        }
        let edge_count = self.edges.len() as u32 - first_edge;
        self.prims.push(Prim {
            n,
            origin,
            first_edge,
            edge_count: if k < 3 { 0 } else { edge_count },
            id,
        });
    }

    /// A padding primitive that never reports a hit.
    pub fn push_dummy(&mut self) {
        self.prims.push(Prim {
            n: DVec3::Z,
            origin: DVec3::ZERO,
            first_edge: 0,
            edge_count: 0,
            id: DUMMY,
        });
    }

    /// Two-sided intersection parameter of `origin + t·dir` with primitive
    /// `k`, for `t` in `span` (see [`Span`]).
    #[inline]
    pub fn intersect(&self, k: usize, origin: DVec3, dir: DVec3, span: &Span) -> Option<f64> {
        let p = &self.prims[k];
        if p.edge_count == 0 {
            return None;
        }
        let denom = dir.dot(p.n);
        if denom == 0.0 {
            return None;
        }
        // Same formula as `Frame::height`, so t does not depend on layout.
        let t = -(origin - p.origin).dot(p.n) / denom;
        if !span.accepts(t, denom) {
            return None;
        }
        let x = origin + dir * t;
        let s = p.first_edge as usize;
        let e = s + p.edge_count as usize;
        for edge in &self.edges[s..e] {
            if edge.m.dot(x) - edge.c < -self.edge_tol {
                return None;
            }
        }
        Some(t)
    }
}
