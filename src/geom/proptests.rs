//! Property tests of the 2D polygon kernels: splitting conserves area and
//! convexity, intersection is symmetric and additive and agrees with the overlap test, decomposition of simple polygons conserves area with convex
//! pieces, and segment clipping stays inside.

use super::polygon::signed_area;
use super::{ConvexPolygon2, DVec2, Line2, convex_decompose};
use proptest::prelude::*;

/// A convex polygon: points on an ellipse at sorted, distinct angles.
fn convex_polygon() -> impl Strategy<Value = ConvexPolygon2> {
    (
        prop::collection::vec(0.05f64..1.0, 3..16),
        0.1f64..10.0,
        0.1f64..10.0,
        -5.0f64..5.0,
        -5.0f64..5.0,
        0.0f64..std::f64::consts::TAU,
    )
        .prop_map(|(steps, a, b, cx, cy, rot)| {
            let total: f64 = steps.iter().sum();
            let mut angle: f64 = 0.0;
            let (s, c) = rot.sin_cos();
            let pts = steps
                .iter()
                .map(|st| {
                    let p = DVec2::new(a * angle.cos(), b * angle.sin());
                    angle += st / total * std::f64::consts::TAU;
                    DVec2::new(cx + c * p.x - s * p.y, cy + s * p.x + c * p.y)
                })
                .collect();
            ConvexPolygon2::new(pts)
        })
}

/// A star-shaped (hence simple) counter-clockwise polygon about the origin:
/// every angular step is below half a turn, so the origin stays inside.
fn star_polygon() -> impl Strategy<Value = Vec<DVec2>> {
    prop::collection::vec((1.0f64..1.9, 0.1f64..1.0), 3..40).prop_map(|v| {
        let total: f64 = v.iter().map(|x| x.0).sum();
        let mut angle: f64 = 0.0;
        v.iter()
            .map(|&(st, r)| {
                let p = DVec2::new(r * angle.cos(), r * angle.sin());
                angle += st / total * std::f64::consts::TAU;
                p
            })
            .collect()
    })
}

fn point() -> impl Strategy<Value = DVec2> {
    (-12.0f64..12.0, -12.0f64..12.0).prop_map(|(x, y)| DVec2::new(x, y))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn split_conserves_area_and_convexity(poly in convex_polygon(), a in point(), b in point()) {
        prop_assume!((a - b).length() > 1e-3);
        let line = Line2::through(a, b).unwrap();
        let eps = 1e-12 * poly.size();
        let (l, r) = poly.split(&line, eps);
        let area = poly.area();
        let sum = l.as_ref().map_or(0.0, |p| p.area()) + r.as_ref().map_or(0.0, |p| p.area());
        prop_assert!((sum - area).abs() <= 1e-9 * area, "area {} vs {}", sum, area);
        for (half, side) in [(&l, 1.0), (&r, -1.0)] {
            if let Some(h) = half {
                prop_assert!(h.is_convex(), "{:?}", h);
                prop_assert!(h.area() > 0.0);
                for &p in &h.points {
                    prop_assert!(side * line.signed_distance(p) >= -1e-9 * poly.size());
                }
            }
        }
    }

    #[test]
    fn decompose_star_conserves_area_with_convex_pieces(pts in star_polygon()) {
        let pieces = convex_decompose(&pts);
        prop_assert!(pieces.is_some());
        let pieces = pieces.unwrap();
        prop_assert!(pieces.len() <= pts.len() - 2);
        let mut sum = 0.0;
        let mut used = vec![false; pts.len()];
        for p in &pieces {
            let poly = ConvexPolygon2::new(p.iter().map(|&i| pts[i]).collect());
            prop_assert!(poly.is_convex(), "{:?}", poly);
            prop_assert!(poly.area() > 0.0);
            sum += poly.area();
            for &i in p {
                used[i] = true;
            }
        }
        let area = signed_area(&pts);
        prop_assert!((sum - area).abs() <= 1e-12 * area.max(1.0), "{} vs {}", sum, area);
        // Ear clipping may only drop straight-angle vertices.
        let n = pts.len();
        for (i, u) in used.iter().enumerate() {
            if !u {
                let o = super::orient2d(pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
                prop_assert!(o == 0.0, "vertex {} dropped", i);
            }
        }
    }

    #[test]
    fn intersection_is_convex_symmetric_and_additive(
        a in convex_polygon(),
        b in convex_polygon(),
        p in point(),
        q in point(),
    ) {
        prop_assume!((p - q).length() > 1e-3);
        let eps = 1e-12 * a.size().max(b.size());
        let area = |x: Option<ConvexPolygon2>| x.map_or(0.0, |x| x.area());
        let ab = a.intersection(&b, eps);
        if let Some(x) = &ab {
            prop_assert!(x.is_convex(), "{:?}", x);
        }
        let (s_ab, s_ba) = (area(ab), area(b.intersection(&a, eps)));
        let tol = 1e-9 * a.area().max(b.area());
        prop_assert!(s_ab <= a.area().min(b.area()) + tol);
        prop_assert!((s_ab - s_ba).abs() <= tol, "{} vs {}", s_ab, s_ba);
        // Cutting `b` in two cuts its overlap with `a` in two.
        let line = Line2::through(p, q).unwrap();
        let (l, r) = b.split(&line, eps);
        let parts: f64 = [l, r].into_iter().flatten().map(|h| area(a.intersection(&h, eps))).sum();
        prop_assert!((parts - s_ab).abs() <= tol, "{} vs {}", parts, s_ab);
        prop_assert!((area(a.intersection(&a, eps)) - a.area()).abs() <= tol);
    }

    #[test]
    fn interiors_overlap_agrees_with_the_intersection(
        a in convex_polygon(),
        b in convex_polygon(),
        shift in point(),
    ) {
        let b = ConvexPolygon2::new(b.points.iter().map(|&p| p + shift * 0.5).collect());
        let eps = 1e-9 * a.size().max(b.size());
        let overlap = a.intersection(&b, eps).map_or(0.0, |x| x.area());
        let test = a.interiors_overlap(&b, eps);
        prop_assert_eq!(test, b.interiors_overlap(&a, eps));
        if overlap > 1e-6 * a.area().min(b.area()) {
            prop_assert!(test, "overlap {} not seen", overlap);
        }
        if !test {
            prop_assert!(overlap <= 1e-6 * a.area().max(b.area()), "separated, yet {} overlap", overlap);
        }
        // Moved apart along the line between their centroids, past both
        // sizes, they are separated.
        let d = (b.centroid() - a.centroid()).normalize_or(DVec2::X) * (a.size() + b.size());
        let far = ConvexPolygon2::new(b.points.iter().map(|&p| p + d).collect());
        prop_assert!(!a.interiors_overlap(&far, eps));
    }

    #[test]
    fn clip_segment_stays_inside(poly in convex_polygon(), a in point(), b in point()) {
        let size = poly.size();
        let tol = 1e-9 * size;
        match poly.clip_segment(a, b, 0.0) {
            Some((t0, t1)) => {
                prop_assert!((0.0..=1.0).contains(&t0) && (0.0..=1.0).contains(&t1) && t0 <= t1);
                for t in [t0, 0.5 * (t0 + t1), t1] {
                    prop_assert!(poly.contains(a + (b - a) * t, tol), "t = {}", t);
                }
                // Just outside the range the segment is outside (when the range ends inside the segment).
                let d = (b - a).length();
                if d > 0.0 {
                    let step = 1e-6 * size / d;
                    if t0 - step > 0.0 {
                        prop_assert!(!poly.contains(a + (b - a) * (t0 - step), -tol));
                    }
                    if t1 + step < 1.0 {
                        prop_assert!(!poly.contains(a + (b - a) * (t1 + step), -tol));
                    }
                }
            }
            None => {
                for k in 0..=64 {
                    let p = a + (b - a) * (k as f64 / 64.0);
                    prop_assert!(!poly.contains(p, -tol), "sample {} inside", k);
                }
            }
        }
    }
}
