//! Haines–Wallace shafts between two convex polygons.
//!
//! A shaft is the bounding box of both polygons plus a set of half-spaces
//! each of which holds every vertex of both. Any segment from a point of `a`
//! to a point of `b` lies in the convex hull of the two, hence in every such
//! half-space: a polygon entirely outside one half-space cannot block it.
//! Conservativeness therefore holds by construction (each half-space is
//! bounded by the extreme vertex value, minus a tolerance); the choice of
//! normals only decides how tight the shaft is. The normals tried are those
//! of the hull faces of two convex planar polygons: each polygon's plane
//! (this is the "far side of either polygon" cull), planes through an edge of
//! one and a vertex of the other, and planes through an edge perpendicular to
//! its polygon (which bound the hull when the two are coplanar).

use crate::geom::{Aabb, DVec3, newell_normal};

/// A half-space `n · x ≥ c` holding the whole shaft.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HalfSpace {
    pub n: DVec3,
    pub c: f64,
}

/// A shaft between two convex point sets.
#[derive(Clone, Debug)]
pub(crate) struct Shaft {
    /// Bounding box of both polygons (not enlarged).
    pub bounds: Aabb,
    /// Bounding half-spaces.
    pub planes: Vec<HalfSpace>,
}

/// Above this many point tests (`|a|·|b|·(|a| + |b|)`, one per candidate
/// plane and point) the candidate planes come from [`SUBSAMPLE`] vertices
/// of each polygon: two 1,000-vertex polygons took 2 s per shaft, two at
/// 100,000 would take days.
const FULL_WORK: usize = 1 << 20;

/// Vertices per polygon whose hull faces are tried above [`FULL_WORK`].
const SUBSAMPLE: usize = 16;

/// Every `len / SUBSAMPLE`-th vertex of a convex ring (convex again, and
/// on the polygon's hull).
fn subsample(p: &[DVec3]) -> Vec<DVec3> {
    let step = p.len().div_ceil(SUBSAMPLE).max(1);
    p.iter().step_by(step).copied().collect()
}

impl Shaft {
    /// Builds the shaft between polygons `a` and `b` (vertex rings);
    /// `eps` is the absolute tolerance each half-space is loosened by.
    ///
    /// Each plane is placed at the extreme of every vertex of both, so the
    /// shaft holds them whichever normals are tried: for large polygons
    /// the normals of a subsample's hull faces keep it conservative, and
    /// nearly as tight, at O(|a| + |b|) cost.
    pub fn new(a: &[DVec3], b: &[DVec3], eps: f64) -> Shaft {
        let bounds = Aabb::of_points(a.iter().chain(b.iter()).copied());
        let mut shaft = Shaft {
            bounds,
            planes: Vec::new(),
        };
        let all: Vec<DVec3> = a.iter().chain(b.iter()).copied().collect();
        if all.iter().any(|p| !p.is_finite()) {
            return shaft;
        }
        let scale = bounds.diagonal();
        if scale == 0.0 {
            return shaft;
        }
        let work = a
            .len()
            .saturating_mul(b.len())
            .saturating_mul(a.len() + b.len());
        let (sa, sb);
        let (a, b, tol) = if work > FULL_WORK {
            (sa, sb) = (subsample(a), subsample(b));
            // A subsample's hull face is a face of the whole hull only
            // approximately: keep it when its vertex is near the extreme.
            (&sa[..], &sb[..], 1e-2 * scale)
        } else {
            (a, b, 1e-9 * scale)
        };
        // A plane through `through` with normal `n`: keep each side on which
        // `through` is (within tolerance) the extreme point of the set,
        // placed at the extreme.
        let mut add = |n: DVec3, through: DVec3| {
            let len = n.length();
            if len.is_nan() || len <= 1e-12 * scale * scale {
                return;
            }
            let n = n / len;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for p in &all {
                let s = n.dot(*p);
                lo = lo.min(s);
                hi = hi.max(s);
            }
            let c = n.dot(through);
            if c - lo <= tol {
                shaft.planes.push(HalfSpace { n, c: lo - eps });
            }
            if hi - c <= tol {
                shaft.planes.push(HalfSpace {
                    n: -n,
                    c: -hi - eps,
                });
            }
        };
        for (p, q) in [(a, b), (b, a)] {
            if p.len() < 2 {
                continue;
            }
            let np = newell_normal(p);
            if p.len() >= 3 {
                add(np, p[0]);
            }
            for i in 0..p.len() {
                let e0 = p[i];
                let e1 = p[(i + 1) % p.len()];
                let e = e1 - e0;
                for &v in q {
                    add(e.cross(v - e0), e0);
                }
                add(np.cross(e), e0);
            }
        }
        shaft
    }

    /// True when the box `[min, max]` may meet the shaft's half-spaces.
    #[inline]
    pub fn box_may_meet(&self, min: DVec3, max: DVec3) -> bool {
        let c = (min + max) * 0.5;
        let h = (max - min) * 0.5;
        self.planes
            .iter()
            .all(|p| p.n.dot(c) + p.n.abs().dot(h) >= p.c)
    }

    /// True when some vertex is inside every half-space's boundary, i.e. no
    /// single half-space has the whole polygon outside.
    #[inline]
    pub fn polygon_may_meet(&self, vertices: &[DVec3]) -> bool {
        self.planes
            .iter()
            .all(|p| vertices.iter().any(|v| p.n.dot(*v) >= p.c))
    }
}
