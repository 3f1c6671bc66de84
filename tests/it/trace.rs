//! Integration tests: trace. The BVH tracer against an independent
//! brute-force reference written from the scene's own frames and outlines,
//! plus analytic cases (closed room, shafts, grazing rays, empty scene).

use penumbra::geom::{Aabb, DVec3};
use penumbra::scene::{Material, Scene, Spectrum};
use penumbra::trace::Tracer;
use proptest::prelude::*;

fn grey() -> Material {
    Material::diffuse(Spectrum::splat(0.5))
}

fn v(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}

/// Brute-force closest hit from the polygons' frames and 2D outlines.
fn brute_closest(
    s: &Scene,
    o: DVec3,
    d: DVec3,
    t_max: f64,
    ignore: &[usize],
) -> Option<(f64, usize)> {
    let t_min = 1e-9 * s.size() / d.length().max(f64::MIN_POSITIVE);
    let mut best: Option<(f64, usize)> = None;
    for (i, p) in s.polygons.iter().enumerate() {
        if ignore.contains(&i) {
            continue;
        }
        let denom = d.dot(p.frame.n);
        if denom == 0.0 {
            continue;
        }
        let t = -p.frame.height(o) / denom;
        let limit = best.map_or(t_max, |b| b.0);
        if t > t_min && t < limit && p.outline.contains(p.frame.to_local(o + d * t), 0.0) {
            best = Some((t, i));
        }
    }
    best
}

fn brute_occluded(s: &Scene, a: DVec3, b: DVec3, ignore: &[usize]) -> bool {
    let d = b - a;
    let eps = 1e-9 * s.size() / d.length().max(f64::MIN_POSITIVE);
    s.polygons.iter().enumerate().any(|(i, p)| {
        if ignore.contains(&i) {
            return false;
        }
        let denom = d.dot(p.frame.n);
        if denom == 0.0 {
            return false;
        }
        let t = -p.frame.height(a) / denom;
        t > eps && t < 1.0 - eps && p.outline.contains(p.frame.to_local(a + d * t), 0.0)
    })
}

fn random_scene(seeds: &[(DVec3, DVec3, DVec3, bool)]) -> Scene {
    random_scene_scaled(seeds, 1.0)
}

/// `random_scene` with every coordinate multiplied by `k`.
fn random_scene_scaled(seeds: &[(DVec3, DVec3, DVec3, bool)], k: f64) -> Scene {
    let mut s = Scene::new();
    s.add_room(v(0.0, 0.0, 0.0), v(10.0, 10.0, 10.0) * k, grey())
        .unwrap();
    for &(o, a, b, tri) in seeds {
        if a.cross(b).length() < 1e-3 {
            continue;
        }
        let (o, a, b) = (o * k, a * k, b * k);
        let _ = if tri {
            s.add_polygon(&[o, o + a, o + b], grey()).map(|_| ())
        } else {
            s.add_quad(o, a, b, grey()).map(|_| ())
        };
    }
    s
}

fn vec_in(lo: f64, hi: f64) -> impl Strategy<Value = DVec3> {
    (lo..hi, lo..hi, lo..hi).prop_map(|(x, y, z)| v(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn tracer_matches_brute_force(
        polys in prop::collection::vec((vec_in(0.5, 9.5), vec_in(-2.0, 2.0), vec_in(-2.0, 2.0), any::<bool>()), 0..60),
        rays in prop::collection::vec((vec_in(-1.0, 11.0), vec_in(-1.0, 11.0)), 1..40),
    ) {
        let s = random_scene(&polys);
        let tr = Tracer::new(&s);
        for &(o, e) in &rays {
            let d = e - o;
            let got = tr.closest_hit(o, d, f64::INFINITY, &[]).map(|h| (h.t, h.polygon));
            let want = brute_closest(&s, o, d, f64::INFINITY, &[]);
            prop_assert_eq!(got, want);
            prop_assert_eq!(tr.occluded(o, e, &[]), brute_occluded(&s, o, e, &[]));
            let ignore = [0usize, 1, 2];
            prop_assert_eq!(tr.occluded(o, e, &ignore), brute_occluded(&s, o, e, &ignore));
        }
        // Batch answers equal one-by-one answers, in order.
        let one: Vec<bool> = rays.iter().map(|&(a, b)| tr.occluded(a, b, &[])).collect();
        prop_assert_eq!(tr.occluded_many(&rays, &[]), one);
        let one: Vec<_> = rays.iter().map(|&(o, d)| tr.closest_hit(o, d, 1.0, &[])).collect();
        prop_assert_eq!(tr.closest_hits(&rays, 1.0, &[]), one);
    }
}

#[test]
fn closed_room_walls_are_hit_at_the_right_distance() {
    let mut s = Scene::new();
    let ids = s
        .add_room(v(0.0, 0.0, 0.0), v(4.0, 3.0, 5.0), grey())
        .unwrap();
    let tr = Tracer::new(&s);
    let c = v(1.0, 1.0, 1.0);
    // floor, ceiling, −x, +x, −z, +z
    let cases = [
        (-DVec3::Y, ids[0], 1.0),
        (DVec3::Y, ids[1], 2.0),
        (-DVec3::X, ids[2], 1.0),
        (DVec3::X, ids[3], 3.0),
        (-DVec3::Z, ids[4], 1.0),
        (DVec3::Z, ids[5], 4.0),
    ];
    for (d, id, t) in cases {
        let h = tr.closest_hit(c, d, f64::INFINITY, &[]).unwrap();
        assert_eq!(h.polygon, id, "direction {d}");
        assert!((h.t - t).abs() < 1e-12, "direction {d}: t = {}", h.t);
        assert!(tr.closest_hit(c, d, t * 0.99, &[]).is_none());
    }
    // Nothing inside blocks the room's interior.
    assert!(!tr.occluded(v(0.5, 0.5, 0.5), v(3.5, 2.5, 4.5), &[]));
    // Leaving the room is blocked by a wall, from either side.
    assert!(tr.occluded(c, v(9.0, 1.0, 1.0), &[]));
    assert!(tr.occluded(v(9.0, 1.0, 1.0), c, &[]));
    assert!(!tr.occluded(c, v(9.0, 1.0, 1.0), &[ids[3]]));
}

#[test]
fn box_in_room_blocks_floor_to_ceiling() {
    let mut s = Scene::new();
    let room = s
        .add_room(v(0.0, 0.0, 0.0), v(10.0, 4.0, 10.0), grey())
        .unwrap();
    let bx = s
        .add_box(v(4.0, 1.0, 4.0), v(6.0, 2.0, 6.0), grey())
        .unwrap();
    let tr = Tracer::new(&s);
    let ignore = [room[0], room[1]];
    assert!(tr.occluded(v(5.0, 0.0, 5.0), v(5.0, 4.0, 5.0), &ignore));
    assert!(!tr.occluded(v(1.0, 0.0, 1.0), v(1.0, 4.0, 1.0), &ignore));
    let h = tr
        .closest_hit(v(5.0, 0.0, 5.0), DVec3::Y, f64::INFINITY, &[room[0]])
        .unwrap();
    assert_eq!(h.polygon, bx[2]); // bottom face, met from outside its back
    assert!((h.t - 1.0).abs() < 1e-12);

    // Shaft floor → ceiling: the box is a candidate; the walls touch the
    // shaft only at its boundary and are kept or not, but nothing else is.
    let floor = &s.polygons[room[0]].vertices;
    let ceiling = &s.polygons[room[1]].vertices;
    let cand = tr.shaft_candidates(floor, ceiling, &ignore);
    for &f in &bx {
        assert!(cand.contains(&f), "box face {f} missing from {cand:?}");
    }
}

#[test]
fn shaft_uses_hull_planes_not_just_the_box() {
    let mut s = Scene::new();
    let a = s
        .add_quad(v(0.0, 0.0, 0.0), v(0.0, 0.0, 1.0), v(1.0, 0.0, 0.0), grey())
        .unwrap();
    let b = s
        .add_quad(v(2.0, 2.0, 2.0), v(1.0, 0.0, 0.0), v(0.0, 0.0, 1.0), grey())
        .unwrap();
    // In the bounding box, outside the hull (cross-section at y = 1 is
    // [1, 2]²).
    let aside = s
        .add_quad(v(0.0, 1.0, 2.5), v(0.0, 0.0, 0.5), v(0.5, 0.0, 0.0), grey())
        .unwrap();
    // On the segment between the centres.
    let middle = s
        .add_quad(v(1.4, 1.0, 1.4), v(0.0, 0.0, 0.2), v(0.2, 0.0, 0.0), grey())
        .unwrap();
    // Below a's plane (the side away from b).
    let behind = s
        .add_quad(
            v(0.0, -0.5, 0.0),
            v(0.0, 0.0, 3.0),
            v(3.0, 0.0, 0.0),
            grey(),
        )
        .unwrap();
    let tr = Tracer::new(&s);
    let (pa, pb) = (&s.polygons[a].vertices, &s.polygons[b].vertices);
    let cand = tr.shaft_candidates(pa, pb, &[a, b]);
    assert_eq!(cand, vec![middle]);
    assert!(!cand.contains(&aside) && !cand.contains(&behind));
    // The box-only query would have kept the one aside.
    let bx = Aabb::of_points(pa.iter().chain(pb.iter()).copied());
    assert!(tr.query_aabb(&bx).contains(&aside));
    // Coplanar polygons: the shaft is flat and still finds a blocker in it.
    let mut s = Scene::new();
    let f = s
        .add_quad(v(0.0, 0.0, 0.0), v(0.0, 0.0, 1.0), v(1.0, 0.0, 0.0), grey())
        .unwrap();
    let g = s
        .add_quad(v(3.0, 0.0, 0.0), v(0.0, 0.0, 1.0), v(1.0, 0.0, 0.0), grey())
        .unwrap();
    let wall = s
        .add_quad(
            v(2.0, -1.0, -1.0),
            v(0.0, 2.0, 0.0),
            v(0.0, 0.0, 3.0),
            grey(),
        )
        .unwrap();
    let tr = Tracer::new(&s);
    let cand = tr.shaft_candidates(&s.polygons[f].vertices, &s.polygons[g].vertices, &[f, g]);
    assert_eq!(cand, vec![wall]);
}

#[test]
fn grazing_rays_do_not_panic_and_miss_the_plane() {
    let mut s = Scene::new();
    let room = s
        .add_room(v(0.0, 0.0, 0.0), v(4.0, 3.0, 5.0), grey())
        .unwrap();
    let tr = Tracer::new(&s);
    // A ray lying in the floor plane, inside the room: the floor is never
    // hit (parallel), the +x wall is.
    let h = tr
        .closest_hit(v(1.0, 0.0, 2.0), DVec3::X, f64::INFINITY, &[])
        .unwrap();
    assert_eq!(h.polygon, room[3]);
    assert!((h.t - 3.0).abs() < 1e-12);
    // Along an edge, through a vertex, outside the scene, degenerate,
    // non-finite: any answer, no panic.
    let corner = v(4.0, 3.0, 5.0);
    let _ = tr.closest_hit(v(0.0, 0.0, 0.0), corner, f64::INFINITY, &[]);
    let _ = tr.closest_hit(v(0.0, 0.0, 0.0), DVec3::X, f64::INFINITY, &[]);
    let _ = tr.occluded(v(0.0, 0.0, 0.0), v(4.0, 0.0, 0.0), &[]);
    let _ = tr.occluded(v(0.0, 0.0, 0.0), corner, &[]);
    assert!(!tr.occluded(v(1.0, 1.0, 1.0), v(1.0, 1.0, 1.0), &[]));
    assert!(
        tr.closest_hit(v(1.0, 1.0, 1.0), DVec3::ZERO, 1.0, &[])
            .is_none()
    );
    assert!(!tr.occluded(v(f64::NAN, 0.0, 0.0), corner, &[]));
    assert!(
        tr.closest_hit(v(1.0, 1.0, 1.0), v(f64::INFINITY, 0.0, 0.0), 1.0, &[])
            .is_none()
    );
    assert!(
        tr.closest_hit(v(1e9, 1.0, 1.0), DVec3::X, f64::INFINITY, &[])
            .is_none()
    );
    let h = tr
        .closest_hit(v(-1e6, 1.0, 1.0), DVec3::X, f64::INFINITY, &[])
        .unwrap();
    assert_eq!(h.polygon, room[2]);
    let _ = tr.shaft_candidates(&[corner], &[corner], &[]);
    let _ = tr.shaft_candidates(&[], &[], &[]);
    let _ = tr.shaft_candidates(&[v(f64::NAN, 0.0, 0.0)], &[corner], &[]);
}

#[test]
fn empty_and_tiny_scenes() {
    let tr = Tracer::new(&Scene::new());
    assert!(tr.is_empty());
    assert_eq!(tr.len(), 0);
    assert!(
        tr.closest_hit(DVec3::ZERO, DVec3::X, f64::INFINITY, &[])
            .is_none()
    );
    assert!(!tr.occluded(DVec3::ZERO, DVec3::X, &[]));
    assert!(tr.occluded_many(&[(DVec3::ZERO, DVec3::X)], &[]) == vec![false]);
    let mut s = Scene::new();
    let q = s
        .add_quad(
            v(0.0, 0.0, 0.0),
            v(1e-3, 0.0, 0.0),
            v(0.0, 1e-3, 0.0),
            grey(),
        )
        .unwrap();
    let tr = Tracer::new(&s);
    assert_eq!(tr.len(), 1);
    let h = tr
        .closest_hit(v(5e-4, 5e-4, 1.0), -DVec3::Z, f64::INFINITY, &[])
        .unwrap();
    assert_eq!(h.polygon, q);
    assert!((h.t - 1.0).abs() < 1e-12);
    assert!(tr.stats().nodes >= 1);
}

#[test]
fn tracer_is_shareable() {
    fn assert_sync<T: Send + Sync>() {}
    assert_sync::<Tracer>();
}

/// The visible-weighted form factor from a floor to a lamp with a plate
/// half in the way, exactly: at each floor point x the plate's shadow on the
/// lamp's plane is the plate scaled about x, so the lamp's visible part is
/// the lamp minus an axis-aligned rectangle, and Lambert's formula gives
/// both. Integrated on a 200 × 200 midpoint grid of the floor.
fn exact_plate_visibility(
    floor: [f64; 2],
    lamp: [f64; 4],
    plate: [f64; 4],
    heights: (f64, f64),
) -> f64 {
    use penumbra::formfactor::point_polygon;
    let (h_plate, h_lamp) = heights;
    let rect = |x0: f64, x1: f64, z0: f64, z1: f64| {
        // Facing down (−y): counter-clockwise about −y.
        [
            v(x0, h_lamp, z0),
            v(x1, h_lamp, z0),
            v(x1, h_lamp, z1),
            v(x0, h_lamp, z1),
        ]
    };
    let k = 200;
    let (mut fv, mut f) = (0.0, 0.0);
    for i in 0..k {
        for j in 0..k {
            let x = v(
                floor[0] * (i as f64 + 0.5) / k as f64,
                0.0,
                floor[1] * (j as f64 + 0.5) / k as f64,
            );
            let whole = point_polygon(
                x,
                DVec3::Y,
                &rect(lamp[0], lamp[1], lamp[2], lamp[3]),
                -DVec3::Y,
            );
            let s = h_lamp / h_plate;
            let (sx0, sx1) = (x.x + (plate[0] - x.x) * s, x.x + (plate[1] - x.x) * s);
            let (sz0, sz1) = (x.z + (plate[2] - x.z) * s, x.z + (plate[3] - x.z) * s);
            let (ox0, ox1) = (sx0.max(lamp[0]), sx1.min(lamp[1]));
            let (oz0, oz1) = (sz0.max(lamp[2]), sz1.min(lamp[3]));
            let hidden = if ox0 < ox1 && oz0 < oz1 {
                point_polygon(x, DVec3::Y, &rect(ox0, ox1, oz0, oz1), -DVec3::Y)
            } else {
                0.0
            };
            f += whole;
            fv += whole - hidden;
        }
    }
    fv / f
}

#[test]
fn sampled_visibility_is_unbiased_against_an_exact_occluder() {
    use penumbra::formfactor::{VisNode, ray_visibility};
    // A 2 × 2 floor, a 0.5 × 0.5 lamp 2 above its middle, a plate at
    // height 1 that hides part of it from most of the floor.
    let (floor, lamp, plate) = ([2.0, 2.0], [0.75, 1.25, 0.75, 1.25], [0.9, 1.3, 0.6, 1.1]);
    let mut s = Scene::new();
    let f = s
        .add_quad(
            v(0.0, 0.0, 0.0),
            v(0.0, 0.0, floor[1]),
            v(floor[0], 0.0, 0.0),
            grey(),
        )
        .unwrap();
    let l = s
        .add_quad(
            v(lamp[0], 2.0, lamp[2]),
            v(lamp[1] - lamp[0], 0.0, 0.0),
            v(0.0, 0.0, lamp[3] - lamp[2]),
            grey(),
        )
        .unwrap();
    s.add_quad(
        v(plate[0], 1.0, plate[2]),
        v(plate[1] - plate[0], 0.0, 0.0),
        v(0.0, 0.0, plate[3] - plate[2]),
        grey(),
    )
    .unwrap();
    let tracer = Tracer::new(&s);
    let exact = exact_plate_visibility(floor, lamp, plate, (1.0, 2.0));
    assert!(exact > 0.3 && exact < 0.9, "exact V {exact}");
    let (pf, pl) = (&s.polygons[f], &s.polygons[l]);
    for rays in [16u32, 64] {
        let seeds = 256;
        let mean: f64 = (0..seeds)
            .map(|seed| {
                ray_visibility(
                    &tracer,
                    VisNode {
                        polygon: f,
                        outline: &pf.vertices,
                        normal: pf.normal(),
                    },
                    VisNode {
                        polygon: l,
                        outline: &pl.vertices,
                        normal: pl.normal(),
                    },
                    rays,
                    seed,
                )
                .fraction(rays)
            })
            .sum::<f64>()
            / seeds as f64;
        // 256 seeds leave about ±0.006 of noise on the mean at 16 rays.
        assert!(
            (mean - exact).abs() < 0.02,
            "{rays} rays: mean V {mean} against exact {exact}"
        );
    }
}

/// Between two 2,000-vertex discs the shaft's candidate planes come from
/// a subsample of each (all 2,000 × 2,000 hull planes, each tested
/// against 4,000 points, took minutes): it stays conservative — a blocker
/// on any segment between them is a candidate, wherever it is — and still
/// cuts what lies beside the hull inside the bounding box.
#[test]
fn shaft_between_polygons_of_thousands_of_vertices_stays_conservative() {
    let disc = |n: usize, y: f64, r: f64, up: bool| -> Vec<DVec3> {
        let mut p: Vec<DVec3> = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                v(r * a.cos(), y, -r * a.sin())
            })
            .collect();
        if !up {
            p.reverse();
        }
        p
    };
    let mut s = Scene::new();
    let a = s.add_polygon(&disc(2000, 0.0, 1.0, true), grey()).unwrap()[0];
    let b = s.add_polygon(&disc(2000, 2.0, 1.0, false), grey()).unwrap()[0];
    assert_eq!(s.polygons[a].vertices.len(), 2000);
    // Small blockers on segments from a's rim to b's rim, at many angles,
    // and one beside the hull (inside the bounding box only in x and z at
    // its corner).
    let mut blockers = Vec::new();
    for k in 0..24 {
        let t = std::f64::consts::TAU * (k as f64 + 0.37) / 24.0;
        let (p, q) = (v(t.cos(), 0.0, -t.sin()), v(-t.cos(), 2.0, t.sin()));
        let m = p + (q - p) * 0.25;
        blockers.push(
            s.add_quad(
                m - v(0.01, 0.0, 0.01),
                v(0.0, 0.0, 0.02),
                v(0.02, 0.0, 0.0),
                grey(),
            )
            .unwrap(),
        );
    }
    let aside = s
        .add_quad(
            v(0.9, 1.0, 0.9),
            v(0.0, 0.0, 0.05),
            v(0.05, 0.0, 0.0),
            grey(),
        )
        .unwrap();
    let tr = Tracer::new(&s);
    let (pa, pb) = (&s.polygons[a].vertices, &s.polygons[b].vertices);
    let cand = tr.shaft_candidates(pa, pb, &[a, b]);
    for &k in &blockers {
        assert!(cand.contains(&k), "blocker {k} missing from {cand:?}");
    }
    assert!(!cand.contains(&aside), "{cand:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// The f32 tree works in a frame scaled to the scene, so answers match
    /// brute force from 1e-30 to 1e28. Unscaled, obvhs's f32 surface areas
    /// overflowed once a scene spanned about 1e20 and its builder indexed
    /// out of bounds (found by the `script_api` fuzz target).
    #[test]
    fn tracer_matches_brute_force_at_any_scale(
        polys in prop::collection::vec((vec_in(0.5, 9.5), vec_in(-2.0, 2.0), vec_in(-2.0, 2.0), any::<bool>()), 0..30),
        rays in prop::collection::vec((vec_in(-1.0, 11.0), vec_in(-1.0, 11.0)), 1..20),
        k in prop::sample::select(vec![1e-30, 1e-12, 1e12, 1e20, 1e28]),
    ) {
        let s = random_scene_scaled(&polys, k);
        let tr = Tracer::new(&s);
        for &(o, e) in &rays {
            let (o, e) = (o * k, e * k);
            let d = e - o;
            let got = tr.closest_hit(o, d, f64::INFINITY, &[]).map(|h| h.polygon);
            let want = brute_closest(&s, o, d, f64::INFINITY, &[]).map(|h| h.1);
            prop_assert_eq!(got, want);
            prop_assert_eq!(tr.occluded(o, e, &[]), brute_occluded(&s, o, e, &[]));
        }
    }
}

/// A polygon far from a unit room (up to `MAX_COORDINATE`, 1e30): from 1e20
/// on, the tracer panicked inside obvhs. It must build and answer; at 1e6
/// the room is still above the scene-relative tolerances, and rays inside
/// it agree with brute force.
#[test]
fn a_polygon_far_from_the_rest_does_not_break_the_tree() {
    for far in [1e6, 1e20, 1e30] {
        let mut s = Scene::new();
        s.add_room(v(0.0, 0.0, 0.0), v(1.0, 1.0, 1.0), grey())
            .unwrap();
        s.add_quad(v(0.4, 0.0, 0.4), v(0.2, 0.0, 0.0), v(0.0, 0.5, 0.0), grey())
            .unwrap();
        s.add_quad(v(far, 0.0, 0.0), v(0.0, 0.0, 1.0), v(0.0, 1.0, 0.0), grey())
            .unwrap();
        let tr = Tracer::new(&s);
        // A ray across the whole scene hits something. Beyond 1e20 the room
        // lies within the scene-relative tolerances of every plane through
        // it, so which polygon is first is a matter of tolerance: only at
        // 1e6 must the answer be brute force's.
        let (o, d) = (v(0.5, 0.5, 0.5), v(far, 0.0, 0.0));
        let got = tr.closest_hit(o, d, f64::INFINITY, &[]).map(|h| h.polygon);
        assert!(got.is_some(), "far {far}");
        if far == 1e6 {
            assert_eq!(
                got,
                brute_closest(&s, o, d, f64::INFINITY, &[]).map(|h| h.1)
            );
            for (a, b) in [
                (v(0.5, 0.2, 0.1), v(0.5, 0.2, 0.9)),
                (v(0.1, 0.2, 0.1), v(0.1, 0.2, 0.9)),
                (v(0.5, 0.9, 0.1), v(0.5, 0.9, 0.9)),
            ] {
                assert_eq!(
                    tr.occluded(a, b, &[]),
                    brute_occluded(&s, a, b, &[]),
                    "{a} → {b}"
                );
                let got = tr
                    .closest_hit(a, b - a, f64::INFINITY, &[])
                    .map(|h| h.polygon);
                let want = brute_closest(&s, a, b - a, f64::INFINITY, &[]).map(|h| h.1);
                assert_eq!(got, want, "{a} → {b}");
            }
            assert!(tr.occluded(v(0.5, 0.2, 0.1), v(0.5, 0.2, 0.9), &[]));
            assert!(!tr.occluded(v(0.5, 0.9, 0.1), v(0.5, 0.9, 0.9), &[]));
        }
    }
}
