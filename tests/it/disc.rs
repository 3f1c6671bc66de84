//! Integration tests: discontinuity location (D0 contacts, VE/EV wedges,
//! wedge-plane visibility, clean-up), against answers computed by hand.

use penumbra::control::Control;
use penumbra::disc::{DiscontinuityOptions, DiscontinuitySet, Order, Segment, locate};
use penumbra::geom::{DVec2, DVec3};
use penumbra::scene::{Material, PolygonId, Scene, Spectrum, library};
use penumbra::trace::Tracer;
use proptest::prelude::*;

fn grey() -> Material {
    Material::diffuse(Spectrum::splat(0.5))
}

fn light() -> Material {
    Material::emitter(Spectrum::splat(10.0))
}

/// Floor y = 0 over [-5, 5]², facing up.
fn floor(s: &mut Scene) -> PolygonId {
    s.add_quad(
        DVec3::new(-5.0, 0.0, -5.0),
        DVec3::new(0.0, 0.0, 10.0),
        DVec3::new(10.0, 0.0, 0.0),
        grey(),
    )
    .unwrap()
}

/// Horizontal square [x0, x1] × [z0, z1] at height y, facing up or down.
fn hsquare(
    s: &mut Scene,
    (x0, x1): (f64, f64),
    (z0, z1): (f64, f64),
    y: f64,
    up: bool,
    m: Material,
) -> PolygonId {
    let o = DVec3::new(x0, y, z0);
    let (u, v) = (DVec3::new(0.0, 0.0, z1 - z0), DVec3::new(x1 - x0, 0.0, 0.0));
    if up {
        s.add_quad(o, u, v, m).unwrap()
    } else {
        s.add_quad(o, v, u, m).unwrap()
    }
}

fn run(scene: &Scene, options: &DiscontinuityOptions) -> DiscontinuitySet {
    let tracer = Tracer::new(scene);
    locate(scene, &tracer, options, &Control::none()).unwrap()
}

/// True when segment `s` of polygon `id` has the world ends `p`, `q` (either
/// way round) within `tol`.
fn matches(scene: &Scene, id: PolygonId, s: &Segment, p: DVec3, q: DVec3, tol: f64) -> bool {
    let (a, b) = DiscontinuitySet::segment_world(scene, id, s).unwrap();
    ((a - p).length() <= tol && (b - q).length() <= tol)
        || ((a - q).length() <= tol && (b - p).length() <= tol)
}

/// Checks that the segments of `id` are exactly `expected` (world ends).
fn assert_segments(
    scene: &Scene,
    set: &DiscontinuitySet,
    id: PolygonId,
    expected: &[(DVec3, DVec3)],
    tol: f64,
) {
    let segs = set.segments(id);
    assert_eq!(segs.len(), expected.len(), "segments on {id}: {segs:#?}");
    for &(p, q) in expected {
        assert!(
            segs.iter().any(|s| matches(scene, id, s, p, q, tol)),
            "no segment {p} – {q} on {id}; got {:#?}",
            segs.iter()
                .map(|s| DiscontinuitySet::segment_world(scene, id, s).unwrap())
                .collect::<Vec<_>>()
        );
    }
}

/// Unit square source at height 4 over [0, 1]², a square occluder at height
/// 1.5 over [0.2, 0.7] × [0.1, 0.8], the floor below.
fn penumbra_scene() -> (Scene, PolygonId, PolygonId, PolygonId) {
    let mut s = Scene::new();
    let f = floor(&mut s);
    let src = hsquare(&mut s, (0.0, 1.0), (0.0, 1.0), 4.0, false, light());
    let occ = hsquare(&mut s, (0.2, 0.7), (0.1, 0.8), 1.5, true, grey());
    (s, f, src, occ)
}

#[test]
fn umbra_and_penumbra_lines_by_similar_triangles() {
    let (scene, f, src, occ) = penumbra_scene();
    let set = run(&scene, &DiscontinuityOptions::default());
    // A ray from the source point (xs, 4) through the occluder point (xo, 1.5)
    // reaches the floor at xs + (xo − xs)·k with k = 4 / (4 − 1.5).
    let k = 4.0 / (4.0 - 1.5);
    let hit = |s: f64, o: f64| s + (o - s) * k;
    let (xo, zo) = ([0.2, 0.7], [0.1, 0.8]);
    // Each critical plane holds a source edge and a parallel occluder edge;
    // its trace spans every line between the two edges.
    let zr = (hit(1.0, zo[0]), hit(0.0, zo[1]));
    let xr = (hit(1.0, xo[0]), hit(0.0, xo[1]));
    let mut expected = Vec::new();
    for o in xo {
        for s in [0.0, 1.0] {
            let x = hit(s, o);
            expected.push((DVec3::new(x, 0.0, zr.0), DVec3::new(x, 0.0, zr.1)));
        }
    }
    for o in zo {
        for s in [0.0, 1.0] {
            let z = hit(s, o);
            expected.push((DVec3::new(xr.0, 0.0, z), DVec3::new(xr.1, 0.0, z)));
        }
    }
    assert_segments(&scene, &set, f, &expected, 1e-9 * 10.0);
    for s in set.segments(f) {
        assert_eq!(s.order, Order::D1);
        assert_eq!((s.source, s.occluder), (src, occ));
    }
    assert_eq!(set.count(), 8, "only the floor is shadowed");
    assert_eq!(set.sources, vec![src]);
    assert!(set.stats.wedges_valid > 0 && set.stats.wedges_tried >= set.stats.wedges_valid);
    assert!(set.stats.segments_raw >= set.stats.segments);
}

#[test]
fn box_on_floor_gives_its_footprint_as_d0() {
    let mut scene = Scene::new();
    let f = floor(&mut scene);
    let (lo, hi) = (DVec3::new(1.0, 0.0, -1.0), DVec3::new(2.0, 1.0, 0.5));
    scene.add_box(lo, hi, grey()).unwrap();
    let set = run(&scene, &DiscontinuityOptions::default());
    let c = |x: f64, z: f64| DVec3::new(x, 0.0, z);
    let expected = [
        (c(1.0, -1.0), c(2.0, -1.0)),
        (c(2.0, -1.0), c(2.0, 0.5)),
        (c(2.0, 0.5), c(1.0, 0.5)),
        (c(1.0, 0.5), c(1.0, -1.0)),
    ];
    assert_segments(&scene, &set, f, &expected, 1e-12);
    assert!(set.segments(f).iter().all(|s| s.order == Order::D0));
    // The box's own faces meet the floor only on their boundaries.
    assert_eq!(set.count(), 4);
}

#[test]
fn a_polygon_hugging_the_floor_gives_its_footprint_as_d0() {
    // A rug 1 cm above the floor (0.35 % of its size), a second panel
    // 0.2 above it (7 %, above HUG_RATIO), a light over both.
    let mut scene = Scene::new();
    let f = floor(&mut scene);
    let rug = hsquare(&mut scene, (-1.0, 1.0), (-1.0, 1.0), 0.01, true, grey());
    let high = hsquare(&mut scene, (2.0, 3.0), (2.0, 3.0), 0.2, true, grey());
    // Half off the floor's edge: its footprint is clipped to the floor.
    let edge = hsquare(&mut scene, (4.0, 6.0), (-3.0, -1.0), 0.01, true, grey());
    hsquare(&mut scene, (-0.5, 0.5), (-0.5, 0.5), 4.0, false, light());
    let options = DiscontinuityOptions {
        orders: vec![Order::D0],
        ..Default::default()
    };
    let set = run(&scene, &options);
    let c = |x: f64, z: f64| DVec3::new(x, 0.0, z);
    let expected = [
        (c(-1.0, -1.0), c(1.0, -1.0)),
        (c(1.0, -1.0), c(1.0, 1.0)),
        (c(1.0, 1.0), c(-1.0, 1.0)),
        (c(-1.0, 1.0), c(-1.0, -1.0)),
        (c(4.0, -3.0), c(5.0, -3.0)),
        (c(4.0, -3.0), c(4.0, -1.0)),
        (c(4.0, -1.0), c(5.0, -1.0)),
    ];
    assert_segments(&scene, &set, f, &expected, 1e-9);
    for s in set.segments(f) {
        assert_eq!(s.order, Order::D0);
        assert!(s.occluder == rug || s.occluder == edge, "{s:?}");
        assert_ne!(s.occluder, high);
    }
    // The floor lies behind the rugs: nothing on them.
    assert!(set.segments(rug).is_empty() && set.segments(edge).is_empty());
}

#[test]
fn wall_meeting_floor_edge_gives_no_d0() {
    let mut scene = Scene::new();
    let f = floor(&mut scene);
    // Wall x = −5, facing +x, on the floor's edge.
    scene
        .add_quad(
            DVec3::new(-5.0, 0.0, -5.0),
            DVec3::new(0.0, 3.0, 0.0),
            DVec3::new(0.0, 0.0, 10.0),
            grey(),
        )
        .unwrap();
    // A wall through the middle of the floor does give one.
    scene
        .add_quad(
            DVec3::new(0.0, 0.0, -2.0),
            DVec3::new(0.0, 3.0, 0.0),
            DVec3::new(0.0, 0.0, 4.0),
            grey(),
        )
        .unwrap();
    let set = run(&scene, &DiscontinuityOptions::default());
    assert_segments(
        &scene,
        &set,
        f,
        &[(DVec3::new(0.0, 0.0, -2.0), DVec3::new(0.0, 0.0, 2.0))],
        1e-12,
    );
}

#[test]
fn hidden_occluder_casts_nothing() {
    let mut scene = Scene::new();
    let f = floor(&mut scene);
    hsquare(&mut scene, (0.0, 1.0), (0.0, 1.0), 4.0, false, light());
    // The big occluder's shadow lines fall outside the floor (k = 4).
    let big = hsquare(&mut scene, (-2.0, 3.0), (-2.0, 3.0), 3.0, true, grey());
    let small = hsquare(&mut scene, (0.3, 0.6), (0.3, 0.6), 2.0, true, grey());
    let set = run(&scene, &DiscontinuityOptions::default());
    assert!(set.segments(f).is_empty(), "{:#?}", set.segments(f));
    assert!(set.iter().all(|(_, s)| s.occluder != small));
    assert!(set.segments(small).is_empty() && set.segments(big).is_empty());
}

#[test]
fn general_position_gives_only_d2() {
    let mut scene = Scene::new();
    let f = floor(&mut scene);
    // A tilted triangle source facing down-ish and a skew triangle occluder.
    let src = scene
        .add_polygon(
            &[
                DVec3::new(-0.4, 4.1, -0.3),
                DVec3::new(0.6, 4.3, -0.5),
                DVec3::new(0.5, 3.7, 0.6),
            ],
            light(),
        )
        .unwrap()[0];
    assert!(scene.polygons[src].normal().y < 0.0);
    let occ = scene
        .add_polygon(
            &[
                DVec3::new(-0.3, 1.9, -0.2),
                DVec3::new(0.45, 2.1, 0.35),
                DVec3::new(0.2, 2.3, -0.6),
            ],
            grey(),
        )
        .unwrap()[0];
    let set = run(&scene, &DiscontinuityOptions::default());
    assert!(set.count_order(Order::D2) >= 6, "{:#?}", set.segments(f));
    assert_eq!(set.count_order(Order::D1), 0);
    assert_eq!(set.count_order(Order::D0), 0);
    assert!(
        set.iter()
            .all(|(r, s)| r == f && s.source == src && s.occluder == occ)
    );
}

#[test]
fn unshadowed_polygon_has_no_segments() {
    let (mut scene, f, _, _) = penumbra_scene();
    // A panel beyond the floor's edge, facing the source.
    let panel = scene
        .add_quad(
            DVec3::new(6.0, 0.5, 0.0),
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(0.0, 1.5, 0.0),
            grey(),
        )
        .unwrap();
    assert!(scene.polygons[panel].normal().x < 0.0);
    let set = run(&scene, &DiscontinuityOptions::default());
    assert!(set.segments(panel).is_empty(), "{:#?}", set.segments(panel));
    assert_eq!(set.segments(f).len(), 8);
}

#[test]
fn orders_and_sources_options() {
    let (scene, f, src, _) = penumbra_scene();
    let only_d2 = DiscontinuityOptions {
        orders: vec![Order::D2],
        ..Default::default()
    };
    assert_eq!(run(&scene, &only_d2).count(), 0);
    let none = DiscontinuityOptions {
        sources: Some(vec![]),
        ..Default::default()
    };
    assert_eq!(run(&scene, &none).count(), 0);
    let bad = DiscontinuityOptions {
        sources: Some(vec![99]),
        ..Default::default()
    };
    let tracer = Tracer::new(&scene);
    assert!(locate(&scene, &tracer, &bad, &Control::none()).is_err());
    let tol = DiscontinuityOptions {
        length_tolerance: f64::NAN,
        ..Default::default()
    };
    assert!(locate(&scene, &tracer, &tol, &Control::none()).is_err());
    let c = Control::none();
    c.cancel();
    assert!(locate(&scene, &tracer, &DiscontinuityOptions::default(), &c).is_err());
    let explicit = DiscontinuityOptions {
        sources: Some(vec![src]),
        ..Default::default()
    };
    assert_eq!(run(&scene, &explicit).segments(f).len(), 8);
}

fn locate_with_threads(scene: &Scene, threads: usize) -> DiscontinuitySet {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut set = pool.install(|| run(scene, &DiscontinuityOptions::default()));
    set.stats.seconds = 0.0;
    set
}

#[test]
fn same_output_for_one_and_two_threads() {
    for scene in [
        library::pyramid_floor().unwrap(),
        library::exhibit_room().unwrap(),
    ] {
        let one = locate_with_threads(&scene, 1);
        let two = locate_with_threads(&scene, 2);
        assert!(one.count() > 0);
        assert_eq!(one, two);
    }
}

#[test]
fn library_scenes() {
    let p = library::pyramid_floor().unwrap();
    assert_eq!(p.emitters().len(), 2);
    let set = run(&p, &DiscontinuityOptions::default());
    // The pyramid's base outline on the floor.
    assert_eq!(
        set.segments(0)
            .iter()
            .filter(|s| s.order == Order::D0)
            .count(),
        4
    );
    assert!(set.count_order(Order::D2) > 0);
    // The pyramid casts visible shadows on the floor (beyond its base).
    assert!(
        set.segments(0)
            .iter()
            .filter(|s| s.order != Order::D0)
            .count()
            >= 4,
        "{:?}",
        set.segments(0)
    );
    let e = library::exhibit_room().unwrap();
    assert_eq!(e.polygon_count(), 47);
    assert_eq!(e.emitters().len(), 2);
    let g = library::gallery().unwrap();
    assert!(
        (1600..1800).contains(&g.polygon_count()),
        "{}",
        g.polygon_count()
    );
    assert_eq!(g.emitters().len(), 2);
}

/// Every segment lies inside its receiver and has a positive length.
fn check_sane(scene: &Scene, set: &DiscontinuitySet) {
    for (id, s) in set.iter() {
        let o = &scene.polygons[id].outline;
        let eps = 1e-9 * scene.size();
        assert!(s.length() > 0.0, "zero-length segment on {id}");
        for p in [s.a, s.b] {
            assert!(o.contains(p, eps), "end {p} outside polygon {id}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn random_occluders_stay_inside_receivers(
        x in -2.0f64..2.0, z in -2.0f64..2.0, w in 0.1f64..2.0, d in 0.1f64..2.0,
        y in 0.2f64..3.8, tilt in -0.5f64..0.5,
    ) {
        let mut scene = Scene::new();
        floor(&mut scene);
        hsquare(&mut scene, (0.0, 1.0), (0.0, 1.0), 4.0, false, light());
        // A slightly tilted occluder, plus a box on the floor.
        scene.add_polygon(&[
            DVec3::new(x, y, z),
            DVec3::new(x, y + tilt * d, z + d),
            DVec3::new(x + w, y + tilt * d, z + d),
            DVec3::new(x + w, y, z),
        ], grey()).unwrap();
        scene.add_box(DVec3::new(z, 0.0, x), DVec3::new(z + 0.5, 0.3 + w, x + d), grey()).unwrap();
        let set = run(&scene, &DiscontinuityOptions::default());
        check_sane(&scene, &set);
        let _ = DVec2::ZERO;
    }
}

/// Prints the gallery's location figures (run with `--ignored --nocapture`;
/// the criterion bench `benches/disc.rs` is the real measurement).
#[test]
#[ignore]
fn gallery_figures() {
    let g = library::gallery().unwrap();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let set = pool.install(|| run(&g, &DiscontinuityOptions::default()));
        eprintln!(
            "gallery, {threads} thread(s): {} polygons, {} wedges tried, {} valid, {} raw, {} segments (D0 {}, D1 {}, D2 {}), {:.3} s",
            g.polygon_count(),
            set.stats.wedges_tried,
            set.stats.wedges_valid,
            set.stats.segments_raw,
            set.stats.segments,
            set.count_order(Order::D0),
            set.count_order(Order::D1),
            set.count_order(Order::D2),
            set.stats.seconds
        );
    }
}
