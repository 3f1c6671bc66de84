//! Ray tracing core: one acceleration structure over all polygons serving
//! closest-hit rays (rendering), occlusion segments (visibility), shaft
//! queries (candidate occluders between two convex polygons) and box queries
//! (wedge and contact candidates).
//!
//! Every query is two-sided: a shadow ray is blocked by a polygon whichever
//! side it meets.

use crate::geom::{Aabb, ConvexPolygon2, DVec3, Frame};
use crate::scene::{PolygonId, Scene};

/// The nearest intersection along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// The polygon hit.
    pub polygon: PolygonId,
    /// Ray parameter of the hit (distance when the direction is unit).
    pub t: f64,
    /// World-space hit point.
    pub point: DVec3,
}

#[derive(Clone, Debug)]
struct TracePolygon {
    frame: Frame,
    outline: ConvexPolygon2,
    bounds: Aabb,
}

/// Ray, segment, shaft and box queries over a scene's polygons.
///
/// The tracer copies what it needs from the scene, so it has no lifetime and
/// can be shared between threads and stages.
#[derive(Clone, Debug)]
pub struct Tracer {
    polygons: Vec<TracePolygon>,
    /// Scene size (bounding-box diagonal) for relative epsilons.
    size: f64,
}

impl Tracer {
    /// Builds the structure over every polygon of `scene`.
    pub fn new(scene: &Scene) -> Tracer {
        let polygons = scene
            .polygons
            .iter()
            .map(|p| TracePolygon {
                frame: p.frame,
                outline: p.outline.clone(),
                bounds: p.bounds(),
            })
            .collect();
        Tracer {
            polygons,
            size: scene.size(),
        }
    }

    /// Number of polygons indexed.
    pub fn len(&self) -> usize {
        self.polygons.len()
    }

    /// True when no polygon is indexed.
    pub fn is_empty(&self) -> bool {
        self.polygons.is_empty()
    }

    /// The scene size the relative epsilons are based on.
    pub fn scene_size(&self) -> f64 {
        self.size
    }

    /// Intersection parameter of a ray with one polygon, two-sided.
    fn intersect(
        &self,
        i: usize,
        origin: DVec3,
        dir: DVec3,
        t_min: f64,
        t_max: f64,
    ) -> Option<f64> {
        let p = &self.polygons[i];
        let denom = dir.dot(p.frame.n);
        if denom == 0.0 {
            return None;
        }
        let t = -p.frame.height(origin) / denom;
        if !(t > t_min && t < t_max) {
            return None;
        }
        let x = origin + dir * t;
        p.outline.contains(p.frame.to_local(x), 0.0).then_some(t)
    }

    /// The closest polygon hit by `origin + t·dir` with `t` in (ε, t_max),
    /// skipping the polygons in `ignore`.
    pub fn closest_hit(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_max: f64,
        ignore: &[PolygonId],
    ) -> Option<Hit> {
        let t_min = 1e-9 * self.size / dir.length().max(f64::MIN_POSITIVE);
        let mut best: Option<Hit> = None;
        for i in 0..self.polygons.len() {
            if ignore.contains(&i) {
                continue;
            }
            let limit = best.map_or(t_max, |h| h.t);
            if let Some(t) = self.intersect(i, origin, dir, t_min, limit) {
                best = Some(Hit {
                    polygon: i,
                    t,
                    point: origin + dir * t,
                });
            }
        }
        best
    }

    /// True when some polygon not in `ignore` blocks the open segment a → b
    /// (its two ends excluded by a relative epsilon).
    pub fn occluded(&self, a: DVec3, b: DVec3, ignore: &[PolygonId]) -> bool {
        let d = b - a;
        let eps = 1e-9 * self.size / d.length().max(f64::MIN_POSITIVE);
        (0..self.polygons.len())
            .any(|i| !ignore.contains(&i) && self.intersect(i, a, d, eps, 1.0 - eps).is_some())
    }

    /// Polygons (not in `ignore`) that may block some segment from a point of
    /// convex polygon `a` to a point of convex polygon `b`: a conservative
    /// superset of the true occluders. An empty answer means the two are
    /// fully visible to each other.
    pub fn shaft_candidates(
        &self,
        a: &[DVec3],
        b: &[DVec3],
        ignore: &[PolygonId],
    ) -> Vec<PolygonId> {
        let bx = Aabb::of_points(a.iter().chain(b.iter()).copied());
        let eps = 1e-9 * self.size;
        (0..self.polygons.len())
            .filter(|&i| !ignore.contains(&i) && self.polygons[i].bounds.overlaps(&bx, eps))
            .collect()
    }

    /// Polygons whose bounding boxes overlap `bounds`.
    pub fn query_aabb(&self, bounds: &Aabb) -> Vec<PolygonId> {
        let eps = 1e-9 * self.size;
        (0..self.polygons.len())
            .filter(|&i| self.polygons[i].bounds.overlaps(bounds, eps))
            .collect()
    }
}
