//! Form factors: the exact unoccluded point-to-polygon form factor
//! (Lambert's contour formula with horizon clipping), the kernel every other
//! estimate and every shading method is built from.

use crate::geom::DVec3;
use std::f64::consts::PI;

/// Exact unoccluded form factor from a differential area at `x` with unit
/// normal `n` to the planar polygon `vertices` (counter-clockwise about its
/// front normal `polygon_normal`).
///
/// The polygon is first clipped to the half-space in front of `x`, so parts
/// below the horizon do not contribute; a polygon that shows its back to
/// `x` gives 0. Lambert's formula: F = (1/2π) Σ θᵢ (n · ûᵢ), with θᵢ the
/// angle subtended by edge i and ûᵢ the unit normal of the triangle
/// (x, pᵢ, pᵢ₊₁).
pub fn point_polygon(x: DVec3, n: DVec3, vertices: &[DVec3], polygon_normal: DVec3) -> f64 {
    if vertices.len() < 3 {
        return 0.0;
    }
    // Back side (or edge-on) seen from x: no light leaves towards x.
    if (x - vertices[0]).dot(polygon_normal) <= 0.0 {
        return 0.0;
    }
    let mut rel: Vec<DVec3> = Vec::with_capacity(vertices.len() + 2);
    clip_to_horizon(vertices, x, n, &mut rel);
    if rel.len() < 3 {
        return 0.0;
    }
    contour_integral(&rel, n).max(0.0)
}

/// Signed Lambert contour integral from a differential area at `x` (unit
/// normal `n`) over one closed ring lying in a plane with front normal
/// `polygon_normal`: positive when the ring runs counter-clockwise about
/// that normal, negative when clockwise, horizon clipped, not clamped.
///
/// The integral is additive over regions, so the form factor of a planar
/// region with holes is the sum over its rings with the outer ring
/// counter-clockwise and the holes clockwise (the local pass's visible part
/// of a source). A plane that shows its back to `x` gives 0 for every ring.
pub fn point_polygon_signed_contour(
    x: DVec3,
    n: DVec3,
    ring: &[DVec3],
    polygon_normal: DVec3,
) -> f64 {
    if ring.len() < 3 || (x - ring[0]).dot(polygon_normal) <= 0.0 {
        return 0.0;
    }
    let mut rel: Vec<DVec3> = Vec::with_capacity(ring.len() + 2);
    clip_to_horizon(ring, x, n, &mut rel);
    if rel.len() < 3 {
        return 0.0;
    }
    contour_integral(&rel, n)
}

/// Lambert's sum over a polygon given relative to the point (vertex − x),
/// ordered counter-clockwise about the polygon's front normal, which faces x.
fn contour_integral(rel: &[DVec3], n: DVec3) -> f64 {
    let k = rel.len();
    let mut sum = 0.0;
    for i in 0..k {
        let a = rel[i];
        let b = rel[(i + 1) % k];
        let c = a.cross(b);
        let cl = c.length();
        if cl == 0.0 {
            continue;
        }
        let theta = cl.atan2(a.dot(b));
        sum += theta * n.dot(c) / cl;
    }
    // Seen from x the front-facing ring runs clockwise, so the raw sum is
    // negative.
    -sum / (2.0 * PI)
}

/// Sutherland–Hodgman clip of the polygon to {p : (p − x)·n ≥ 0}, writing
/// vertices relative to x.
fn clip_to_horizon(vertices: &[DVec3], x: DVec3, n: DVec3, out: &mut Vec<DVec3>) {
    let k = vertices.len();
    let scale = vertices
        .iter()
        .map(|&p| (p - x).length())
        .fold(0.0, f64::max);
    // Points within a hair of the horizon plane count as on it: they
    // contribute nothing, and keeping them avoids spurious slivers.
    let eps = 1e-14 * scale;
    for i in 0..k {
        let p = vertices[i] - x;
        let q = vertices[(i + 1) % k] - x;
        let hp = p.dot(n);
        let hq = q.dot(n);
        if hp >= -eps {
            out.push(p);
        }
        if (hp > eps && hq < -eps) || (hp < -eps && hq > eps) {
            let t = hp / (hp - hq);
            let mut m = p + (q - p) * t;
            m -= n * m.dot(n);
            out.push(m);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Howell's catalog, plane element to a parallel rectangle, the element's
    /// normal through one corner: a × b rectangle at distance c.
    fn howell_parallel(a: f64, b: f64, c: f64) -> f64 {
        let (x, y) = (a / c, b / c);
        let sx = (1.0 + x * x).sqrt();
        let sy = (1.0 + y * y).sqrt();
        (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
    }

    /// Howell's catalog, plane element to a rectangle in a perpendicular
    /// plane: the rectangle has one edge (length a) on the intersection line,
    /// extends b away from it, and the element lies at distance c from that
    /// line, opposite one corner.
    fn howell_perpendicular(a: f64, b: f64, c: f64) -> f64 {
        let (x, y) = (b / a, c / a);
        let r = (x * x + y * y).sqrt();
        ((1.0 / y).atan() - y / r * (1.0 / r).atan()) / (2.0 * PI)
    }

    fn rel_err(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn parallel_rectangle_matches_howell() {
        for &(a, b, c) in &[
            (1.0, 1.0, 1.0),
            (2.0, 0.5, 1.0),
            (0.1, 3.0, 0.7),
            (5.0, 5.0, 0.2),
        ] {
            // Rectangle at height c, facing down, corner above the origin.
            let verts = [
                DVec3::new(0.0, 0.0, c),
                DVec3::new(0.0, b, c),
                DVec3::new(a, b, c),
                DVec3::new(a, 0.0, c),
            ];
            let f = point_polygon(DVec3::ZERO, DVec3::Z, &verts, -DVec3::Z);
            let exact = howell_parallel(a, b, c);
            assert!(rel_err(f, exact) < 1e-9, "{a} {b} {c}: {f} vs {exact}");
        }
    }

    #[test]
    fn perpendicular_rectangle_matches_howell() {
        for &(a, b, c) in &[(1.0, 1.0, 1.0), (2.0, 1.0, 0.5), (0.3, 2.0, 1.5)] {
            // Element at (0, c, 0) on the floor z = 0 with normal +z; the
            // rectangle stands in the plane y = 0: x ∈ [0, a], z ∈ [0, b],
            // facing +y towards the element.
            let verts = [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(0.0, 0.0, b),
                DVec3::new(a, 0.0, b),
                DVec3::new(a, 0.0, 0.0),
            ];
            let normal = DVec3::Y;
            let f = point_polygon(DVec3::new(0.0, c, 0.0), DVec3::Z, &verts, normal);
            let exact = howell_perpendicular(a, b, c);
            assert!(rel_err(f, exact) < 1e-9, "{a} {b} {c}: {f} vs {exact}");
        }
    }

    #[test]
    fn horizon_clipping_halves_a_symmetric_polygon() {
        // A vertical square straddling the horizon of an upward element:
        // only the upper half counts, which equals the perpendicular case.
        let verts = [
            DVec3::new(-1.0, 2.0, -1.0),
            DVec3::new(1.0, 2.0, -1.0),
            DVec3::new(1.0, 2.0, 1.0),
            DVec3::new(-1.0, 2.0, 1.0),
        ];
        let f = point_polygon(DVec3::ZERO, DVec3::Z, &verts, -DVec3::Y);
        let exact = 2.0 * howell_perpendicular(1.0, 1.0, 2.0);
        // (each half: edge 1 on the horizon line, extending 1 up, at distance 2)
        assert!(rel_err(f, exact) < 1e-9, "{f} vs {exact}");
    }

    #[test]
    fn back_facing_polygon_gives_zero() {
        let verts = [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        ];
        assert_eq!(point_polygon(DVec3::ZERO, DVec3::Z, &verts, DVec3::Z), 0.0);
    }

    #[test]
    fn hemisphere_covering_polygon_gives_one() {
        let h = 1e4;
        let verts = [
            DVec3::new(-h, -h, 1.0),
            DVec3::new(-h, h, 1.0),
            DVec3::new(h, h, 1.0),
            DVec3::new(h, -h, 1.0),
        ];
        let f = point_polygon(DVec3::ZERO, DVec3::Z, &verts, -DVec3::Z);
        assert!((f - 1.0).abs() < 1e-3);
    }
}
