//! Awkward scenes through the whole pipeline (issue 8 item 1, the scene
//! rows of `tests/BAD_INPUTS.md`): an empty scene, a scene of one polygon,
//! a scene without emitters, coincident (z-fighting) polygons, polygons
//! piercing each other, and a polygon with thousands of vertices. Each
//! runs discontinuities → global pass → local pass (method D) → render
//! without a panic and gives the answer physics expects.

use penumbra::control::Control;
use penumbra::disc::{DiscontinuityOptions, DiscontinuitySet, Order, locate};
use penumbra::geom::DVec3;
use penumbra::global::{Accuracy, GlobalOptions, GlobalSolution, global_pass};
use penumbra::local::{LocalOptions, LocalSolution, local_pass};
use penumbra::render::{Camera, Image, RenderOptions, render};
use penumbra::scene::{Material, Scene, Spectrum};
use penumbra::trace::Tracer;
use std::time::Instant;

struct Run {
    disc: DiscontinuitySet,
    global: GlobalSolution,
    local: LocalSolution,
    image: Image,
    /// Seconds per stage: discontinuities, global, local, render.
    seconds: [f64; 4],
}

/// Every stage with default options (low accuracy), a 32 × 24 image from
/// `eye` towards `target`.
fn pipeline(scene: &Scene, eye: DVec3, target: DVec3) -> Run {
    let c = Control::none();
    let tracer = Tracer::new(scene);
    let mut clock = Instant::now();
    let mut lap = || {
        let t = clock.elapsed().as_secs_f64();
        clock = Instant::now();
        t
    };
    let disc = locate(scene, &tracer, &DiscontinuityOptions::default(), &c).unwrap();
    let t_disc = lap();
    let global = global_pass(
        scene,
        &tracer,
        Some(&disc),
        &GlobalOptions::with_accuracy(Accuracy::Low),
        &c,
    )
    .unwrap();
    let t_global = lap();
    let local = local_pass(
        scene,
        &tracer,
        &global,
        Some(&disc),
        &LocalOptions::default(),
        &c,
    )
    .unwrap();
    let t_local = lap();
    let cam = Camera::new(eye, target, DVec3::Y, 60.0, 32, 24).unwrap();
    let image = render(
        &tracer,
        scene,
        &cam,
        &RenderOptions::default(),
        |id, x| local.radiosity(id, x).unwrap_or(Spectrum::splat(-1.0)),
        &c,
    )
    .unwrap();
    let t_render = lap();
    Run {
        disc,
        global,
        local,
        image,
        seconds: [t_disc, t_global, t_local, t_render],
    }
}

fn grey(r: f64) -> Material {
    Material::diffuse(Spectrum::splat(r))
}

fn lamp(e: f64) -> Material {
    Material::emitter(Spectrum::splat(e))
}

/// A 2 × 2 floor at y = 0 facing up.
fn floor(s: &mut Scene, m: Material) -> usize {
    s.add_quad(
        DVec3::ZERO,
        DVec3::new(0.0, 0.0, 2.0),
        DVec3::new(2.0, 0.0, 0.0),
        m,
    )
    .unwrap()
}

/// A lamp 0.5 × 0.5 centred over the floor at height `y`, facing down.
fn ceiling_lamp(s: &mut Scene, y: f64, e: f64) -> usize {
    s.add_quad(
        DVec3::new(0.75, y, 0.75),
        DVec3::new(0.5, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 0.5),
        lamp(e),
    )
    .unwrap()
}

fn all_pixels_finite_and_non_negative(img: &Image) -> bool {
    img.pixels()
        .iter()
        .all(|p| p.iter().all(|&c| c.is_finite() && c >= 0.0))
}

#[test]
fn empty_scene_runs_every_stage_and_renders_black() {
    let s = Scene::new();
    let r = pipeline(&s, DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO);
    assert_eq!(r.disc.count(), 0);
    assert_eq!(r.global.stats.total_nodes, 0);
    assert_eq!(r.local.stats.elements, 0);
    assert!(r.image.pixels().iter().all(|p| *p == [0.0; 3]));
    assert_eq!(r.global.average_radiosity(0), None);
    assert_eq!(r.local.radiosity(0, DVec3::ZERO), None);
}

#[test]
fn single_polygon_scenes_run_every_stage() {
    // A lone lamp: nothing to light, its radiosity is its emission.
    let mut s = Scene::new();
    let id = floor(&mut s, lamp(3.0));
    let r = pipeline(&s, DVec3::new(1.0, 2.0, 3.0), DVec3::new(1.0, 0.0, 1.0));
    assert_eq!(r.disc.count(), 0);
    assert_eq!(r.global.average_radiosity(id), Some(Spectrum::splat(3.0)));
    let x = DVec3::new(0.3, 0.0, 1.7);
    assert_eq!(r.local.radiosity(id, x), Some(Spectrum::splat(3.0)));
    // The floor fills the middle of the image at B/π.
    let mid = r.image.pixel(16, 12).unwrap();
    assert!(
        (f64::from(mid[0]) - 3.0 / std::f64::consts::PI).abs() < 1e-3,
        "{mid:?}"
    );
    assert!(all_pixels_finite_and_non_negative(&r.image));

    // A lone reflector: black.
    let mut s = Scene::new();
    let id = floor(&mut s, grey(0.5));
    let r = pipeline(&s, DVec3::new(1.0, 2.0, 3.0), DVec3::new(1.0, 0.0, 1.0));
    assert_eq!(r.global.average_radiosity(id), Some(Spectrum::ZERO));
    assert_eq!(r.local.radiosity(id, x), Some(Spectrum::ZERO));
}

#[test]
fn scene_without_emitters_is_black_everywhere() {
    let mut s = Scene::new();
    s.add_room(DVec3::ZERO, DVec3::new(3.0, 2.0, 3.0), grey(0.7))
        .unwrap();
    s.add_box(DVec3::splat(1.0), DVec3::new(2.0, 1.5, 2.0), grey(0.5))
        .unwrap();
    assert!(s.emitters().is_empty());
    let r = pipeline(&s, DVec3::new(0.5, 1.5, 2.5), DVec3::new(1.5, 0.5, 1.5));
    // No primary source: no D1/D2 lines, only the box's contact with the
    // floor (D0).
    assert_eq!(
        r.disc.count_order(Order::D1) + r.disc.count_order(Order::D2),
        0
    );
    for id in 0..s.polygons.len() {
        assert_eq!(r.global.average_radiosity(id), Some(Spectrum::ZERO));
        for t in r.local.triangles(id) {
            assert!(t.values.iter().all(|v| *v == Spectrum::ZERO), "{id}");
        }
    }
    assert!(r.image.pixels().iter().all(|p| *p == [0.0; 3]));
}

/// Polygons in the same plane overlapping each other (z-fighting), once
/// stacked (`Scene::stack_coincident`, as the script layer does before it
/// solves): the later lies on the earlier, so the floor is dark under the
/// quad and the quad gets what the floor gets without it; a coincident
/// polygon facing the other way stays dark, and the camera sees the quad.
#[test]
fn a_coincident_polygon_lies_on_the_earlier_one() {
    let build = |with_quad: bool| {
        let mut s = Scene::new();
        let f = floor(&mut s, grey(0.5));
        // Same plane, same facing, overlapping the floor's middle.
        let same = with_quad.then(|| {
            s.add_quad(
                DVec3::new(0.5, 0.0, 0.5),
                DVec3::new(0.0, 0.0, 1.0),
                DVec3::new(1.0, 0.0, 0.0),
                grey(0.5),
            )
            .unwrap()
        });
        // Same plane, facing down (its back to the lamp), beside the quad:
        // it lies face down on the floor, as a box's bottom does.
        let flipped = s
            .add_quad(
                DVec3::new(1.3, 0.0, 0.05),
                DVec3::new(0.6, 0.0, 0.0),
                DVec3::new(0.0, 0.0, 0.4),
                grey(0.5),
            )
            .unwrap();
        let l = ceiling_lamp(&mut s, 1.0, 10.0);
        assert_eq!(s.stack_coincident(), usize::from(with_quad));
        (s, f, same, flipped, l)
    };
    let (s, f, same, flipped, l) = build(true);
    let same = same.unwrap();
    let (eye, target) = (DVec3::new(1.0, 1.5, 3.5), DVec3::new(1.0, 0.0, 1.0));
    let r = pipeline(&s, eye, target);
    let (s0, f0, _, _, _) = build(false);
    let r0 = pipeline(&s0, eye, target);
    assert!(all_pixels_finite_and_non_negative(&r.image));
    for x in [DVec3::new(1.0, 0.0, 1.0), DVec3::new(0.6, 0.0, 1.1)] {
        let alone = r0.local.radiosity(f0, x).unwrap()[0];
        let bf = r.local.radiosity(f, x).unwrap()[0];
        let bs = r.local.radiosity(same, x).unwrap()[0];
        // ρ E F with F ≈ 0.074 under the lamp's centre.
        assert!(alone > 0.15, "floor alone {alone}");
        assert!(
            (bs - alone).abs() < 0.02 * alone,
            "quad {bs}, floor without it {alone} at {x}"
        );
        assert!(bf < 1e-3 * alone, "floor under the quad {bf} at {x}");
    }
    assert_eq!(r.global.average_radiosity(flipped), Some(Spectrum::ZERO));
    // The floor beneath the face-down quad sees nothing through it, in
    // both passes, while the floor beside it is lit (the global pass's
    // leaf there also covers some floor beside the quad; without the
    // contact rule both read about `lit`).
    let (under, beside) = (DVec3::new(1.6, 0.0, 0.25), DVec3::new(1.6, 0.0, 0.6));
    assert_eq!(r.local.radiosity(flipped, under), Some(Spectrum::ZERO));
    let lit = r0.local.radiosity(f0, beside).unwrap()[0];
    assert!(lit > 0.05, "floor beside the face-down quad {lit}");
    for (what, b, bound) in [
        ("local", r0.local.radiosity(f0, under).unwrap()[0], 0.02),
        ("global", r0.global.radiosity(f0, under).unwrap()[0], 0.3),
    ] {
        assert!(
            b < bound * lit,
            "{what}: floor under the face-down quad {b}, beside it {lit}"
        );
    }
    assert!(r.global.average_radiosity(l).unwrap()[0] >= 10.0);
    // The image's centre looks at the quad's middle: lit, as without it.
    let (w, h) = (r.image.width(), r.image.height());
    let centre = |img: &Image| img.pixels()[(h / 2 * w + w / 2) as usize][0];
    let (lit, alone) = (centre(&r.image), centre(&r0.image));
    assert!(
        alone > 0.0 && (lit - alone).abs() < 0.05 * alone,
        "centre pixel {lit}, without the quad {alone}"
    );
}

/// Z-fighting is reported and stacked: an overlapping same-facing quad in
/// the floor's plane is found; a tile sharing only an edge, a quad facing
/// the other way and one lifted 1 mm are not. The OBJ importer turns each
/// pair into a diagnostic naming both polygons.
#[test]
fn coincident_overlapping_polygons_are_reported() {
    let mut s = Scene::new();
    let f = floor(&mut s, grey(0.5));
    let quad = |s: &mut Scene, o: DVec3, up: bool| {
        let (u, v) = (DVec3::new(0.0, 0.0, 1.0), DVec3::new(1.0, 0.0, 0.0));
        let (u, v) = if up { (u, v) } else { (v, u) };
        s.add_quad(o, u, v, grey(0.5)).unwrap()
    };
    let same = quad(&mut s, DVec3::new(0.5, 0.0, 0.5), true);
    let _edge = quad(&mut s, DVec3::new(2.0, 0.0, 0.0), true);
    let _flipped = quad(&mut s, DVec3::new(0.2, 0.0, 0.2), false);
    let _lifted = quad(&mut s, DVec3::new(0.2, 0.001, 0.2), true);
    assert!(s.polygons[same].normal().y > 0.0);
    assert_eq!(s.coincident_overlaps().unwrap(), vec![(f, same)]);

    // Stacking lifts the later of the pair by STACK_LIFT of the scene size,
    // records the pair and leaves nothing coincident; a second call has
    // nothing to do. A third quad over both goes one lift higher.
    let top = quad(&mut s, DVec3::new(0.7, 0.0, 0.7), true);
    let before: Vec<Vec<DVec3>> = s.polygons.iter().map(|p| p.vertices.clone()).collect();
    let lift = penumbra::scene::STACK_LIFT * s.size();
    assert_eq!(s.stack_coincident(), 3);
    assert_eq!(s.stacked, vec![(f, same), (f, top), (same, top)]);
    assert!(s.coincident_overlaps().unwrap().is_empty());
    assert_eq!(s.stack_coincident(), 0);
    for (id, p) in s.polygons.iter().enumerate() {
        let up = match id {
            _ if id == same => lift,
            _ if id == top => 2.0 * lift,
            _ => 0.0,
        };
        for (v, w) in p.vertices.iter().zip(&before[id]) {
            assert!(
                (*v - *w - DVec3::Y * up).length() < 1e-15,
                "{id}: {v} from {w}"
            );
        }
        assert!((p.frame.origin - p.vertices[0]).length() < 1e-15);
    }

    let obj = "v 0 0 0\nv 2 0 0\nv 2 0 -2\nv 0 0 -2\nv 0.5 0 -0.5\nv 1.5 0 -0.5\nv 1.5 0 -1.5\nv 0.5 0 -1.5\n\
               f 1 2 3 4\nf 5 6 7 8\n";
    let scene = penumbra::scene::obj::load_obj_from_str(obj, None, "zfight.obj").unwrap();
    let notes: Vec<String> = scene
        .diagnostics
        .iter()
        .map(|d| format!("{}: {}", d.location, d.message))
        .collect();
    assert!(
        notes
            .iter()
            .any(|n| n.contains("polygons 0 and 1") && n.contains("1, the later face, lies on 0")),
        "{notes:?}"
    );
    // The importer stacks them itself: face order decides.
    assert_eq!(scene.stacked, vec![(0, 1)]);
    assert!(scene.coincident_overlaps().unwrap().is_empty());
}

/// Two upright quads piercing each other (an X) on a floor under a lamp:
/// each gets a D0 line where the other passes through it, and the solution
/// is finite and non-negative.
#[test]
fn polygons_piercing_each_other_get_d0_lines_and_solve() {
    let mut s = Scene::new();
    let f = floor(&mut s, grey(0.5));
    let a = s
        .add_quad(
            DVec3::new(0.5, 0.1, 0.5),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(0.0, 0.6, 0.0),
            grey(0.6),
        )
        .unwrap();
    let b = s
        .add_quad(
            DVec3::new(1.5, 0.1, 0.5),
            DVec3::new(0.0, 0.6, 0.0),
            DVec3::new(-1.0, 0.0, 1.0),
            grey(0.6),
        )
        .unwrap();
    ceiling_lamp(&mut s, 1.5, 10.0);
    let r = pipeline(&s, DVec3::new(1.0, 1.5, 3.5), DVec3::new(1.0, 0.3, 1.0));
    let d0 = |id: usize| {
        r.disc
            .segments(id)
            .iter()
            .filter(|g| g.order == Order::D0)
            .count()
    };
    assert!(
        d0(a) > 0 && d0(b) > 0,
        "D0 on a: {}, on b: {}",
        d0(a),
        d0(b)
    );
    assert!(all_pixels_finite_and_non_negative(&r.image));
    for id in [f, a, b] {
        for t in r.local.triangles(id) {
            for v in t.values {
                assert!(v.is_finite() && v.min_channel() >= 0.0, "{id}: {v:?}");
            }
        }
        assert!(r.global.average_radiosity(id).unwrap()[0] > 0.0, "{id}");
    }
}

/// A convex floor of `n` vertices (a fine circle) under a lamp, with a
/// box on it: every stage finishes, and the lit middle is what a square
/// floor would give.
fn many_vertex_floor(n: usize) -> Run {
    let mut s = Scene::new();
    let circle: Vec<DVec3> = (0..n)
        .map(|i| {
            // Counter-clockwise about +y.
            let a = -std::f64::consts::TAU * i as f64 / n as f64;
            DVec3::new(1.0 + 1.2 * a.cos(), 0.0, 1.0 + 1.2 * a.sin())
        })
        .collect();
    let ids = s.add_polygon(&circle, grey(0.5)).unwrap();
    assert_eq!(ids.len(), 1);
    assert_eq!(s.polygons[0].vertices.len(), n);
    s.add_box(
        DVec3::new(1.3, 0.0, 1.3),
        DVec3::new(1.6, 0.3, 1.6),
        grey(0.5),
    )
    .unwrap();
    ceiling_lamp(&mut s, 1.0, 10.0);
    let start = Instant::now();
    let r = pipeline(&s, DVec3::new(1.0, 1.5, 3.5), DVec3::new(1.0, 0.0, 1.0));
    eprintln!(
        "{n}-vertex floor: {:?}; seconds per stage (disc, global, local, render) {:?}; {:?}",
        start.elapsed(),
        r.seconds,
        r.local.stats
    );
    assert!(all_pixels_finite_and_non_negative(&r.image));
    let b = r.local.radiosity(0, DVec3::new(1.0, 0.0, 1.0)).unwrap()[0];
    // ρ E F, F ≈ 0.074 for a 0.5 m square 1 m above (plus the box's bit).
    assert!(b > 0.5 * 10.0 * 0.065 && b < 0.5 * 10.0 * 0.09, "{b}");
    assert!(r.disc.count_order(Order::D0) >= 4);
    r
}

/// 1,000 vertices: 0.37 s in all (1.6 s before shafts between large
/// polygons took their planes from a subsample; 2 cores, fuzzers running).
#[test]
fn polygon_with_a_thousand_vertices_runs_every_stage() {
    many_vertex_floor(1_000);
}

/// 5,000 vertices: 1.6–1.7 s, the global pass 0.44 s of it (it was 1.8–2.0
/// s while every shaft tried all 5,000 × 4 hull planes against every
/// vertex; same machine and load). No longer ignored as slow.
#[test]
fn polygon_with_five_thousand_vertices_runs_every_stage() {
    many_vertex_floor(5_000);
}

/// The coincident-pair search (a grid per plane) against every pair
/// compared directly: random tiles, rugs, posters and floors spanning many
/// tiles, in three planes, some tilted; the same pairs come out.
#[test]
fn coincident_search_finds_the_pairs_a_search_of_all_pairs_finds() {
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    for round in 0..6 {
        let mut s = Scene::new();
        let tilt = if round % 2 == 0 { 0.0 } else { 0.3 };
        for _ in 0..400 {
            let plane = (next() * 3.0) as usize;
            let (x, z) = (next() * 10.0, next() * 10.0);
            let (w, d) = if next() < 0.05 {
                (2.0 + next() * 6.0, 2.0 + next() * 6.0) // a floor under tiles
            } else {
                (0.05 + next() * 0.6, 0.05 + next() * 0.6)
            };
            let h = plane as f64 * 2.0;
            let o = DVec3::new(x, h + tilt * x, z);
            let u = DVec3::new(0.0, 0.0, d);
            let v = DVec3::new(w, tilt * w, 0.0);
            s.add_quad(o, u, v, grey(0.5)).unwrap();
        }
        let found = s.coincident_overlaps().unwrap();
        let mut all = Vec::new();
        for a in 0..s.polygons.len() {
            for b in a + 1..s.polygons.len() {
                let (pa, pb) = (&s.polygons[a], &s.polygons[b]);
                let same_plane = (pa.normal() - pb.normal()).length() < 1e-9
                    && (pa.normal().dot(pa.vertices[0] - pb.vertices[0])).abs() < 1e-9;
                if same_plane && s.coincident_overlap_area(a, b) > 1e-6 * pa.area.min(pb.area) {
                    all.push((a, b));
                }
            }
        }
        assert!(all.len() > 20, "round {round}: only {} pairs", all.len());
        assert_eq!(found, all, "round {round}");
    }
}

/// 50,000 copies of one face are 1.25e9 coincident pairs, which filled
/// 20 GB before the search had budgets: the search now fails at
/// 100,000 + 16 per polygon = 900,000 with a message naming two of them,
/// the importer notes it and keeps the scene, and a 200 × 200 tiled floor
/// of triangles (80,000 polygons in one plane, none overlapping, each
/// pair's bounds the same square) stays within budget.
#[test]
fn a_pile_of_coincident_copies_is_refused_not_an_out_of_memory() {
    let mut obj = String::from("v 0 0 0\nv 1 0 0\nv 0 0 1\n");
    for _ in 0..50_000 {
        obj.push_str("f 1 3 2\n");
    }
    let scene = penumbra::scene::obj::load_obj_from_str(&obj, None, "pile.obj").unwrap();
    assert_eq!(scene.polygons.len(), 50_000);
    let e = scene.coincident_overlaps().unwrap_err().to_string();
    assert!(
        e.contains("more than 900000 overlapping pairs among coincident polygons in one plane")
            && e.contains("remove the duplicated faces"),
        "{e}"
    );
    assert!(
        scene
            .diagnostics
            .iter()
            .any(|d| d.location.contains("pile.obj") && d.message.contains("not stacked")),
        "{:?}",
        scene.diagnostics.first()
    );
    // A stage stacks the loaded scene again: the kept outcome answers,
    // and the note is not given twice.
    let mut staged = scene.clone();
    let notes = staged.diagnostics.len();
    staged.mark_edited();
    assert_eq!(staged.stack_coincident(), 0);
    assert_eq!(staged.diagnostics.len(), notes);
    assert_eq!(
        staged.coincident_overlaps().unwrap_err().to_string(),
        e.to_string()
    );

    let mut tiles = Scene::new();
    for i in 0..200 {
        for j in 0..200 {
            let p =
                |a: usize, b: usize| DVec3::new((i + a) as f64 * 0.1, 0.0, (j + b) as f64 * 0.1);
            tiles
                .add_polygon(&[p(0, 0), p(0, 1), p(1, 1)], grey(0.5))
                .unwrap();
            tiles
                .add_polygon(&[p(0, 0), p(1, 1), p(1, 0)], grey(0.5))
                .unwrap();
        }
    }
    assert_eq!(tiles.polygons.len(), 80_000);
    assert!(tiles.polygons.iter().all(|t| t.normal().y > 0.99));
    assert!(tiles.coincident_overlaps().unwrap().is_empty());
}

/// A disc of 3,000 fan triangles (a cylinder's cap): every triangle's box
/// holds the centre, so every pair's boxes overlap, but no two interiors
/// do. Not one coincident pair, and no note telling the user to remove
/// duplicated faces (the search clipped every pair of boxes and ran over
/// its budget of 148,000 before it tested the interiors first). A second
/// disc laid on part of it does overlap.
#[test]
fn a_fan_of_thin_triangles_is_not_a_pile_of_coincident_copies() {
    let n = 3_000;
    let obj = fan_obj(n);
    let scene = penumbra::scene::obj::load_obj_from_str(&obj, None, "fan.obj").unwrap();
    assert_eq!(scene.polygons.len(), n);
    assert!(scene.coincident_overlaps().unwrap().is_empty());
    assert!(scene.diagnostics.is_empty(), "{:?}", scene.diagnostics);

    let mut covered = scene.clone();
    let cover = covered
        .add_polygon(
            &[
                DVec3::new(0.1, 0.0, 0.1),
                DVec3::new(0.3, 0.0, 0.1),
                DVec3::new(0.3, 0.0, -0.1),
            ],
            grey(0.5),
        )
        .unwrap()[0];
    let pairs = covered.coincident_overlaps().unwrap();
    assert!(
        !pairs.is_empty() && pairs.iter().all(|&(_, b)| b == cover),
        "{pairs:?}"
    );
}

/// The outcome of the coincident search that stacking last made is kept,
/// so loading, stacking, a stage's warning and `stats` search once; but
/// polygons are public, so a change made to them directly, with no edit
/// flag set, must still be searched.
#[test]
fn a_kept_coincident_search_is_dropped_when_the_geometry_changes() {
    let mut s = Scene::new();
    let floor = s
        .add_quad(
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, 2.0),
            DVec3::new(2.0, 0.0, 0.0),
            grey(0.5),
        )
        .unwrap();
    let rug = s
        .add_quad(
            DVec3::new(0.5, 0.0, 0.5),
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 0.0),
            grey(0.5),
        )
        .unwrap();
    assert_eq!(s.coincident_overlaps().unwrap(), vec![(floor, rug)]);
    assert_eq!(s.stack_coincident(), 1);
    assert!(s.coincident_overlaps().unwrap().is_empty());

    // Put the rug back on the floor by hand: the pair is found again.
    s.polygons[rug] = {
        let mut again = s.clone();
        again
            .add_quad(
                DVec3::new(0.5, 0.0, 0.5),
                DVec3::new(0.0, 0.0, 1.0),
                DVec3::new(1.0, 0.0, 0.0),
                grey(0.5),
            )
            .unwrap();
        again.polygons.pop().unwrap()
    };
    assert_eq!(s.coincident_overlaps().unwrap(), vec![(floor, rug)]);
    // Stacked again (the pair was recorded once), it is clear again.
    assert_eq!(s.stack_coincident(), 0);
    assert!(s.coincident_overlaps().unwrap().is_empty());
}

/// An OBJ disc of `n` fan triangles around its centre (a cylinder's cap):
/// at 20,000 the coincident search tests 2·10⁸ pairs of boxes, about 4 s,
/// before its budget stops it.
pub(crate) fn fan_obj(n: usize) -> String {
    let mut obj = String::from("v 0 0 0\n");
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        obj.push_str(&format!("v {} 0 {}\n", a.cos(), -a.sin()));
    }
    for k in 0..n {
        obj.push_str(&format!("f 1 {} {}\n", 2 + k, 2 + (k + 1) % n));
    }
    obj
}
