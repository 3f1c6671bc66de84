//! Geometry kernels: f64 vectors, planes, local 2D frames of polygons, convex
//! polygon splitting and clipping, robust orientation predicates.
//!
//! Nothing here knows about materials, light or the solver: it is the math
//! layer every stage stands on.

mod polygon;
#[cfg(test)]
mod proptests;

pub use glam::{DVec2, DVec3};
pub use polygon::{ConvexPolygon2, Line2, convex_decompose, orient2d};

/// An orthonormal frame attached to a planar polygon: `origin` lies in the
/// plane, `u` and `v` span it and `n = u × v` is the front normal.
///
/// Each receiver stores its discontinuity segments, BSP nodes and mesh in the
/// 2D coordinates of this frame, so 2D algorithms (splitting, CDT) see exact
/// planar data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// A point of the plane (the polygon's first vertex).
    pub origin: DVec3,
    /// First in-plane axis (unit).
    pub u: DVec3,
    /// Second in-plane axis (unit), `n × u`.
    pub v: DVec3,
    /// Front normal (unit).
    pub n: DVec3,
}

impl Frame {
    /// A frame with the given origin and unit normal; `u` follows `hint`
    /// projected into the plane (or any perpendicular when degenerate).
    pub fn new(origin: DVec3, n: DVec3, hint: DVec3) -> Frame {
        let n = n.normalize();
        let mut u = hint - n * hint.dot(n);
        if u.length_squared() < 1e-20 {
            u = n.any_orthonormal_vector();
        }
        let u = u.normalize();
        let v = n.cross(u);
        Frame { origin, u, v, n }
    }

    /// World point to frame coordinates (the normal component is dropped).
    #[inline]
    pub fn to_local(&self, p: DVec3) -> DVec2 {
        let d = p - self.origin;
        DVec2::new(d.dot(self.u), d.dot(self.v))
    }

    /// Frame coordinates to a world point in the plane.
    #[inline]
    pub fn to_world(&self, p: DVec2) -> DVec3 {
        self.origin + self.u * p.x + self.v * p.y
    }

    /// Signed distance of a world point from the plane (positive in front).
    #[inline]
    pub fn height(&self, p: DVec3) -> f64 {
        (p - self.origin).dot(self.n)
    }
}

/// Newell's normal of a polygon: its direction is the best-fit normal and its
/// length twice the (projected) area, robust for slightly non-planar input.
pub fn newell_normal(points: &[DVec3]) -> DVec3 {
    let mut n = DVec3::ZERO;
    let k = points.len();
    for i in 0..k {
        let a = points[i];
        let b = points[(i + 1) % k];
        n.x += (a.y - b.y) * (a.z + b.z);
        n.y += (a.z - b.z) * (a.x + b.x);
        n.z += (a.x - b.x) * (a.y + b.y);
    }
    n
}

/// An axis-aligned box in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Minimum corner.
    pub min: DVec3,
    /// Maximum corner.
    pub max: DVec3,
}

impl Aabb {
    /// The empty box (grows from nothing).
    pub const EMPTY: Aabb = Aabb {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    /// The box of a set of points.
    pub fn of_points(points: impl IntoIterator<Item = DVec3>) -> Aabb {
        let mut b = Aabb::EMPTY;
        for p in points {
            b.grow(p);
        }
        b
    }

    /// Extends the box to hold `p`.
    #[inline]
    pub fn grow(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The union of two boxes.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// True when the boxes overlap, each enlarged by `eps`.
    pub fn overlaps(&self, o: &Aabb, eps: f64) -> bool {
        (self.min.cmple(o.max + eps) & o.min.cmple(self.max + eps)).all()
    }

    /// Length of the diagonal (0 for an empty box).
    pub fn diagonal(&self) -> f64 {
        if self.min.x > self.max.x {
            0.0
        } else {
            (self.max - self.min).length()
        }
    }

    /// True when no point was ever added.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_round_trip() {
        let f = Frame::new(
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::X,
        );
        let p = DVec3::new(0.3, -2.0, 5.0);
        let q = f.to_world(f.to_local(p));
        let h = f.height(p);
        assert!((q + f.n * h - p).length() < 1e-12);
        assert!((f.u.cross(f.v) - f.n).length() < 1e-12);
    }

    #[test]
    fn newell_of_unit_square() {
        let sq = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        assert!((newell_normal(&sq) - DVec3::new(0.0, 0.0, 2.0)).length() < 1e-15);
    }
}
