//! Integration tests: initial linking and the global pass, against exact
//! configuration factors (Howell), the closed-cube furnace, energy balance,
//! thread-count determinism, discontinuity-driven splits and budgets.

use penumbra::control::Control;
use penumbra::disc::{DiscontinuitySet, Order, Segment};
use penumbra::geom::{ConvexPolygon2, DVec2, DVec3};
use penumbra::global::{Accuracy, GlobalError, GlobalOptions, Subdivision, Tree, global_pass};
use penumbra::linking::{LinkingOptions, initial_links};
use penumbra::scene::{Material, Scene, Spectrum};
use penumbra::trace::Tracer;
use std::f64::consts::PI;

fn grey(r: f64) -> Material {
    Material::diffuse(Spectrum::splat(r))
}

fn light(e: f64) -> Material {
    Material::emitter(Spectrum::splat(e))
}

/// Howell C-11: parallel directly opposed rectangles a × b at distance c.
fn howell_parallel_plates(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (2.0 / (PI * x * y))
        * (((1.0 + x * x) * (1.0 + y * y) / (1.0 + x * x + y * y))
            .sqrt()
            .ln()
            + x * sy * (x / sy).atan()
            + y * sx * (y / sx).atan()
            - x * x.atan()
            - y * y.atan())
}

/// Howell C-14: perpendicular rectangles with a common edge of length l;
/// from the w × l rectangle to the h × l one.
fn howell_perpendicular_plates(w: f64, h: f64, l: f64) -> f64 {
    let (ww, hh) = (w / l, h / l);
    let (w2, h2) = (ww * ww, hh * hh);
    let s = (w2 + h2).sqrt();
    let log = 0.25
        * (((1.0 + w2) * (1.0 + h2) / (1.0 + w2 + h2)).ln()
            + w2 * (w2 * (1.0 + w2 + h2) / ((1.0 + w2) * (w2 + h2))).ln()
            + h2 * (h2 * (1.0 + h2 + w2) / ((1.0 + h2) * (h2 + w2))).ln());
    (ww * (1.0 / ww).atan() + hh * (1.0 / hh).atan() - s * (1.0 / s).atan() + log) / (PI * ww)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn run(
    scene: &Scene,
    disc: Option<&DiscontinuitySet>,
    opts: &GlobalOptions,
) -> penumbra::global::GlobalSolution {
    let tracer = Tracer::new(scene);
    match global_pass(scene, &tracer, disc, opts, &Control::none()) {
        Ok(g) => g,
        Err(e) => panic!("global pass failed: {e}"),
    }
}

#[test]
fn parallel_unit_squares_match_howell() {
    let mut s = Scene::new();
    // Receiver z = 0 facing +z, emitter z = 1 facing −z.
    let r = s
        .add_quad(DVec3::ZERO, DVec3::X, DVec3::Y, grey(0.5))
        .unwrap();
    s.add_quad(DVec3::Z, DVec3::Y, DVec3::X, light(1.0))
        .unwrap();
    let g = run(&s, None, &GlobalOptions::default());
    let exact = 0.5 * howell_parallel_plates(1.0, 1.0, 1.0);
    assert!((howell_parallel_plates(1.0, 1.0, 1.0) - 0.19982).abs() < 1e-5);
    let b = g.average_radiosity(r).unwrap()[0];
    let err = rel(b, exact);
    eprintln!(
        "parallel: B = {b:.6}, exact {exact:.6}, rel err {err:.2e}, {:?}",
        g.stats
    );
    assert!(err < 0.005, "B = {b}, exact {exact}");
    assert_eq!(g.stats.links_after_culling, 2);
}

#[test]
fn perpendicular_unit_squares_match_howell() {
    let mut s = Scene::new();
    // Floor y = 0 facing +y, wall z = 0 facing +z, sharing the x axis edge.
    let r = s
        .add_quad(DVec3::ZERO, DVec3::Z, DVec3::X, grey(0.5))
        .unwrap();
    s.add_quad(DVec3::ZERO, DVec3::X, DVec3::Y, light(1.0))
        .unwrap();
    assert!(s.polygons[r].normal().y > 0.99);
    let g = run(&s, None, &GlobalOptions::default());
    let f = howell_perpendicular_plates(1.0, 1.0, 1.0);
    assert!((f - 0.20004).abs() < 1e-5, "{f}");
    let b = g.average_radiosity(r).unwrap()[0];
    let err = rel(b, 0.5 * f);
    eprintln!(
        "perpendicular: B = {b:.6}, exact {:.6}, rel err {err:.2e}",
        0.5 * f
    );
    assert!(err < 0.005, "B = {b}, exact {}", 0.5 * f);
}

#[test]
fn closed_cube_furnace() {
    let mut s = Scene::new();
    let m = Material {
        reflectance: Spectrum::splat(0.5),
        emission: Spectrum::splat(1.0),
    };
    s.add_room(DVec3::ZERO, DVec3::ONE, m).unwrap();
    let tracer = Tracer::new(&s);
    let links = initial_links(&s, &tracer, &LinkingOptions::default(), &Control::none()).unwrap();
    assert_eq!(links.stats.partially_visible, 0);
    assert_eq!(links.stats.fully_visible, 30);
    let g = run(&s, None, &GlobalOptions::default());
    let mut worst = 0.0f64;
    for id in 0..6 {
        for (_, b) in g.leaves(id) {
            for c in 0..3 {
                worst = worst.max(rel(b[c], 2.0));
            }
        }
        let p = g.radiosity(id, s.polygons[id].centroid).unwrap();
        worst = worst.max(rel(p[0], 2.0));
    }
    eprintln!("furnace: worst rel err {worst:.2e}, {:?}", g.stats);
    assert!(worst < 1e-3, "worst {worst}");
}

/// In a closed room every emitted watt is absorbed somewhere: Σ A E =
/// Σ A (1 − ρ) H with irradiance H = (B − E)/ρ on each leaf.
#[test]
fn closed_room_energy_balance() {
    let mut s = Scene::new();
    let ids = s
        .add_room(DVec3::ZERO, DVec3::new(2.0, 1.0, 1.5), grey(0.5))
        .unwrap();
    let rhos = [0.3, 0.2, 0.5, 0.6, 0.7, 0.4];
    for (k, &id) in ids.iter().enumerate() {
        s.polygons[id].material.reflectance = Spectrum::splat(rhos[k]);
    }
    // The ceiling emits.
    s.polygons[ids[1]].material.emission = Spectrum::splat(1.0);
    let g = run(&s, None, &GlobalOptions::with_accuracy(Accuracy::High));
    let mut emitted = 0.0;
    let mut absorbed = 0.0;
    for id in 0..s.polygons.len() {
        let m = s.polygons[id].material;
        emitted += s.polygons[id].area * m.emission[0];
        let tree = g.tree(id).unwrap();
        for leaf in tree.leaves() {
            let n = &tree.nodes[leaf as usize];
            let h = (n.radiosity[0] - m.emission[0]) / m.reflectance[0];
            absorbed += n.area * (1.0 - m.reflectance[0]) * h;
        }
    }
    let err = rel(absorbed, emitted);
    eprintln!("energy: emitted {emitted:.6}, absorbed {absorbed:.6}, rel {err:.2e}");
    assert!(err < 0.005, "emitted {emitted}, absorbed {absorbed}");
}

/// A box on a floor under an area light, with a hand-made D0 square around
/// the box's footprint and a few D2 lines.
fn shadow_scene() -> (Scene, DiscontinuitySet) {
    let mut s = Scene::new();
    let floor = s
        .add_quad(
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, 4.0),
            DVec3::new(4.0, 0.0, 0.0),
            grey(0.6),
        )
        .unwrap();
    s.add_box(
        DVec3::new(1.5, 0.0, 1.5),
        DVec3::new(2.5, 1.0, 2.5),
        grey(0.4),
    )
    .unwrap();
    s.add_quad(
        DVec3::new(1.5, 3.0, 1.5),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 1.0),
        light(10.0),
    )
    .unwrap();
    let frame = s.polygons[floor].frame;
    let mut d = DiscontinuitySet::empty(s.polygons.len());
    let corners = [
        DVec3::new(1.5, 0.0, 1.5),
        DVec3::new(2.5, 0.0, 1.5),
        DVec3::new(2.5, 0.0, 2.5),
        DVec3::new(1.5, 0.0, 2.5),
    ];
    for i in 0..4 {
        d.per_polygon[floor].push(Segment {
            a: frame.to_local(corners[i]),
            b: frame.to_local(corners[(i + 1) % 4]),
            order: Order::D0,
            source: 1,
            occluder: 1,
        });
        d.per_polygon[floor].push(Segment {
            a: frame.to_local(corners[i]),
            b: frame.to_local(corners[i] + (corners[i] - DVec3::new(2.0, 0.0, 2.0)) * 1.5),
            order: Order::D2,
            source: 7,
            occluder: 1,
        });
    }
    d.sources = vec![s.polygons.len() - 1];
    (s, d)
}

#[test]
fn same_numbers_for_one_and_two_threads() {
    let (s, d) = shadow_scene();
    let opts = GlobalOptions {
        tolerance: Some(0.002),
        ..GlobalOptions::with_accuracy(Accuracy::Low)
    };
    let solve_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run(&s, Some(&d), &opts))
    };
    let a = solve_with(1);
    let b = solve_with(2);
    assert_eq!(a.hierarchy, b.hierarchy);
    assert_eq!(a.stats.total_links, b.stats.total_links);
    assert!(a.stats.total_nodes > s.polygons.len());
    assert!(a.stats.discontinuity_segments > 0);
    // Something is in shadow next to the box and lit further away.
    let near = a.radiosity(0, DVec3::new(1.45, 0.0, 2.0)).unwrap()[0];
    let far = a.radiosity(0, DVec3::new(2.0, 0.0, 3.9)).unwrap()[0];
    assert!(near >= 0.0 && far > 0.0);
    let mut path = a.path_links(0, DVec2::new(2.0, 3.9)).peekable();
    assert!(path.peek().is_some());
}

fn unit_square() -> ConvexPolygon2 {
    ConvexPolygon2::new(vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(1.0, 0.0),
        DVec2::new(1.0, 1.0),
        DVec2::new(0.0, 1.0),
    ])
}

fn seg(a: (f64, f64), b: (f64, f64), order: Order) -> Segment {
    Segment {
        a: DVec2::new(a.0, a.1),
        b: DVec2::new(b.0, b.1),
        order,
        source: 0,
        occluder: 0,
    }
}

#[test]
fn d0_segment_drives_the_split() {
    let mut s = Scene::new();
    s.add_quad(DVec3::ZERO, DVec3::X, DVec3::Y, grey(0.5))
        .unwrap();
    let frame = s.polygons[0].frame;
    let outline = unit_square();
    // A balanced D2 line and an unbalanced D0 line: D0 wins.
    let segs = [
        seg((0.5, -1.0), (0.5, 2.0), Order::D2),
        seg((0.2, 0.3), (0.9, 0.3), Order::D0),
        seg((0.0, 0.0), (1.0, 1.0), Order::D1),
    ];
    let mut t = Tree::new(0, frame, outline, &segs);
    assert_eq!(t.nodes[0].segments.len(), 3);
    assert!(t.subdivide(0, 1e-6, Subdivision::Discontinuity));
    let [l, r] = t.nodes[0].children.unwrap();
    let (al, ar) = (t.nodes[l as usize].area, t.nodes[r as usize].area);
    assert!((al.min(ar) - 0.3).abs() < 1e-12 && (al.max(ar) - 0.7).abs() < 1e-12);
    let cut = t.nodes[0].cut.unwrap();
    for c in [l, r] {
        let on_cut = t.nodes[c as usize]
            .region
            .points
            .iter()
            .filter(|p| cut.signed_distance(**p).abs() < 1e-15 && (p.y - 0.3).abs() < 1e-15)
            .count();
        assert_eq!(on_cut, 2);
        // The D0 is consumed; the D2 and D1 go to both children, clipped.
        let segs = &t.nodes[c as usize].segments;
        assert_eq!(segs.len(), 2, "{segs:?}");
        assert!(segs.iter().all(|s| s.order != Order::D0));
    }
    // Next split of the larger child: D1 before D2.
    let big = if al > ar { l } else { r };
    assert!(t.subdivide(big, 1e-6, Subdivision::Discontinuity));
    let cut = t.nodes[big as usize].cut.unwrap();
    assert!(cut.signed_distance(DVec2::new(0.8, 0.8)).abs() < 1e-12);
}

#[test]
fn regular_split_halves_and_ignores_segments() {
    let mut s = Scene::new();
    s.add_quad(DVec3::ZERO, DVec3::X, DVec3::Y, grey(0.5))
        .unwrap();
    let tri = ConvexPolygon2::new(vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(3.0, 0.0),
        DVec2::new(0.5, 1.0),
    ]);
    let mut t = Tree::new(
        0,
        s.polygons[0].frame,
        tri,
        &[seg((0.1, 0.1), (0.2, 0.9), Order::D0)],
    );
    assert!(t.subdivide(0, 1e-6, Subdivision::Regular));
    let [l, r] = t.nodes[0].children.unwrap();
    assert!((t.nodes[l as usize].area - t.nodes[r as usize].area).abs() < 1e-12);
    // Below the minimum area nothing splits.
    assert!(!t.subdivide(l, 10.0, Subdivision::Regular));
}

#[test]
fn budget_is_a_clear_error() {
    let mut s = Scene::new();
    s.add_quad(DVec3::ZERO, DVec3::X, DVec3::Y, grey(0.5))
        .unwrap();
    s.add_quad(DVec3::new(0.0, 0.0, 0.1), DVec3::Y, DVec3::X, light(1.0))
        .unwrap();
    let tracer = Tracer::new(&s);
    let opts = GlobalOptions {
        tolerance: Some(1e-5),
        min_area: Some(0.0),
        max_nodes: 50,
        ..Default::default()
    };
    let e = global_pass(&s, &tracer, None, &opts, &Control::none()).unwrap_err();
    assert_eq!(
        e,
        GlobalError::Budget {
            what: "nodes",
            limit: 50
        }
    );
    assert!(e.to_string().contains("50"));
}

#[test]
fn occluded_primary_links_are_kept_apart_and_culling_drops_weak_links() {
    let mut s = Scene::new();
    let r = s
        .add_quad(DVec3::ZERO, DVec3::X, DVec3::Y, grey(0.5))
        .unwrap();
    let e = s
        .add_quad(DVec3::new(0.0, 0.0, 2.0), DVec3::Y, DVec3::X, light(1.0))
        .unwrap();
    // A large blocker between them (two-sided for rays).
    s.add_quad(
        DVec3::new(-5.0, -5.0, 1.0),
        DVec3::new(10.0, 0.0, 0.0),
        DVec3::new(0.0, 10.0, 0.0),
        grey(0.5),
    )
    .unwrap();
    // A far, tiny reflector facing the receiver.
    s.add_quad(
        DVec3::new(0.0, 0.0, 0.5),
        DVec3::new(0.0, 0.01, 0.0),
        DVec3::new(0.01, 0.0, 0.0),
        grey(0.5),
    )
    .unwrap();
    let tracer = Tracer::new(&s);
    let l = initial_links(&s, &tracer, &LinkingOptions::default(), &Control::none()).unwrap();
    assert!(l.per_receiver[r].iter().all(|k| k.source.polygon != e));
    assert!(
        l.occluded_primary
            .iter()
            .any(|k| k.receiver.polygon == r && k.source.polygon == e)
    );
    assert!(
        l.occluded_primary
            .iter()
            .any(|k| k.receiver.polygon == e && k.source.polygon == r)
    );
    let culled = initial_links(
        &s,
        &tracer,
        &LinkingOptions {
            cull_threshold: 1e-3,
            ..Default::default()
        },
        &Control::none(),
    )
    .unwrap();
    assert!(culled.stats.culled > 0);
    assert!(culled.count() < l.count());
}

#[test]
fn cancelled_control_stops_the_pass() {
    let mut s = Scene::new();
    s.add_room(DVec3::ZERO, DVec3::ONE, grey(0.5)).unwrap();
    let tracer = Tracer::new(&s);
    let c = Control::none();
    c.cancel();
    let e = global_pass(&s, &tracer, None, &GlobalOptions::default(), &c).unwrap_err();
    assert!(matches!(e, GlobalError::Cancelled(_)));
}

/// The exact direct power through a slit: a unit lamp (exitance `e`) at
/// height 1 over a unit floor, black plates at height 1/2 leaving open the
/// strip |x − 1/2| < w/2. A segment from floor x to lamp y crosses the
/// plates at the midpoint, so with u = (x₁ + x₂)/2, d = x₁ − x₂ and
/// t = y₁ − y₂ (the y extent folds to the weight 1 − |t|):
/// Φ = e/π ∫_slit du ∫_{|d| ≤ 2 min(u, 1−u)} dd ∫_{−1}^{1} (1 − |t|) /
/// (d² + t² + 1)² dt, by the midpoint rule on a fine grid.
fn slit_power(e: f64, w: f64) -> f64 {
    let (nu, nd, nt) = (40, 400, 400);
    let mut total = 0.0;
    for i in 0..nu {
        let u = 0.5 - w / 2.0 + (i as f64 + 0.5) * w / nu as f64;
        let half = 2.0 * u.min(1.0 - u);
        let mut inner = 0.0;
        for j in 0..nd {
            let d = -half + (j as f64 + 0.5) * 2.0 * half / nd as f64;
            let mut s = 0.0;
            for k in 0..nt {
                let t = -1.0 + (k as f64 + 0.5) * 2.0 / nt as f64;
                s += (1.0 - t.abs()) / (d * d + t * t + 1.0).powi(2);
            }
            inner += s * 2.0 / nt as f64;
        }
        total += inner * 2.0 * half / nd as f64;
    }
    e / PI * total * w / nu as f64
}

#[test]
fn light_through_a_narrow_slit_reaches_the_floor() {
    // At a visible fraction of about 2 %, 16 rays all miss the slit two
    // times in three. Both the lamp–floor pair at linking and the links of
    // the floor's leaves after refinement read as occluded here: without
    // the second test of either, the floor got no light at all (measured).
    // With both, 0.00310 against the exact 0.00330 (−6 %).
    let w = 0.01;
    let mut s = Scene::new();
    let floor = s
        .add_quad(DVec3::ZERO, DVec3::X, DVec3::Y, grey(0.5))
        .unwrap();
    s.add_quad(DVec3::new(0.0, 0.0, 1.0), DVec3::Y, DVec3::X, light(1.0))
        .unwrap();
    for (x0, x1) in [(-1.0, 0.5 - w / 2.0), (0.5 + w / 2.0, 2.0)] {
        for (o, a, b) in [
            (
                DVec3::new(x0, -1.0, 0.5),
                DVec3::new(x1 - x0, 0.0, 0.0),
                DVec3::new(0.0, 3.0, 0.0),
            ),
            (
                DVec3::new(x0, -1.0, 0.5),
                DVec3::new(0.0, 3.0, 0.0),
                DVec3::new(x1 - x0, 0.0, 0.0),
            ),
        ] {
            s.add_quad(o, a, b, grey(0.0)).unwrap();
        }
    }
    let exact = slit_power(1.0, w);
    for accuracy in [Accuracy::Low, Accuracy::Medium] {
        let g = run(&s, None, &GlobalOptions::with_accuracy(accuracy));
        let tree = g.tree(floor).unwrap();
        let arrived: f64 = tree
            .leaves()
            .map(|l| {
                let n = &tree.nodes[l as usize];
                n.radiosity[0] / 0.5 * n.area
            })
            .sum();
        assert!(
            rel(arrived, exact) < 0.15,
            "{accuracy:?}: floor receives {arrived:.5}, exact {exact:.5}"
        );
    }
}

/// A 4 × 4 square and a 1 × 2 rectangle inside it, in a frame's coordinates.
fn square_and_contact() -> (ConvexPolygon2, ConvexPolygon2) {
    let p = |x: f64, y: f64| DVec2::new(x, y);
    (
        ConvexPolygon2::new(vec![p(0.0, 0.0), p(4.0, 0.0), p(4.0, 4.0), p(0.0, 4.0)]),
        ConvexPolygon2::new(vec![p(1.0, 1.0), p(2.0, 1.0), p(2.0, 3.0), p(1.0, 3.0)]),
    )
}

#[test]
fn split_around_a_contact_leaves_every_leaf_inside_or_outside_it() {
    let mut s = Scene::new();
    s.add_quad(DVec3::ZERO, DVec3::X, DVec3::Y, grey(0.5))
        .unwrap();
    let (square, contact) = square_and_contact();
    let mut t = Tree::new(0, s.polygons[0].frame, square, &[]);
    // One cut per edge of the rectangle.
    assert_eq!(t.split_around(&contact), 4);
    let mut covered = 0.0;
    for l in t.leaves() {
        let n = &t.nodes[l as usize];
        if n.is_covered() {
            assert!(n.region.points.iter().all(|&q| contact.contains(q, 1e-12)));
            covered += n.area;
        } else {
            assert_eq!(n.exposed_area, n.area);
            assert!(!contact.contains(n.region.centroid(), -1e-12), "{n:?}");
        }
    }
    assert!((covered - 2.0).abs() < 1e-12, "{covered}");
    assert!((t.nodes[0].exposed_area - 14.0).abs() < 1e-12);
    // Parts of a covered leaf stay covered; a second pass changes nothing.
    let c = t
        .leaves()
        .find(|&l| t.nodes[l as usize].is_covered())
        .unwrap();
    assert!(t.subdivide(c, 0.0, Subdivision::Regular));
    let [a, b] = t.nodes[c as usize].children.unwrap();
    assert!(t.nodes[a as usize].is_covered() && t.nodes[b as usize].is_covered());
    assert_eq!(t.split_around(&contact), 0);
}

#[test]
fn cover_by_area_leaves_the_covered_part_out_of_every_leaf_split_later() {
    let mut s = Scene::new();
    s.add_quad(DVec3::ZERO, DVec3::X, DVec3::Y, grey(0.5))
        .unwrap();
    let (square, _) = square_and_contact();
    // Off the lines of the regular splits below: 1.2 × 1.8.
    let p = |x: f64, y: f64| DVec2::new(x, y);
    let contact = ConvexPolygon2::new(vec![p(1.1, 0.9), p(2.3, 0.9), p(2.3, 2.7), p(1.1, 2.7)]);
    let mut t = Tree::new(0, s.polygons[0].frame, square, &[]);
    // Given twice (two boxes standing in each other), counted once.
    t.cover_by_area(vec![contact.clone(), contact.clone()]);
    assert!(t.nodes[0].is_leaf(), "no splits");
    assert!((t.nodes[0].exposed_area - 13.84).abs() < 1e-12);
    // Six levels of regular splits (64 leaves, some inside the rectangle,
    // some outside, some across its edges).
    for _ in 0..6 {
        let leaves: Vec<_> = t.leaves().collect();
        for l in leaves {
            assert!(t.subdivide(l, 0.0, Subdivision::Regular));
        }
    }
    // Each leaf's covered part against a count of grid points: 400 × 400
    // cell centres over the square, each 1e-4 m².
    let (mut inside, mut straddling, mut total) = (0, 0, 0.0);
    for l in t.leaves() {
        let n = &t.nodes[l as usize];
        let cell = 4.0 / 400.0;
        let mut hidden = 0usize;
        for i in 0..400 {
            for j in 0..400 {
                let q = DVec2::new((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                if n.region.contains(q, 0.0) && contact.contains(q, 0.0) {
                    hidden += 1;
                }
            }
        }
        let counted = hidden as f64 * cell * cell;
        let covered = n.area - n.exposed_area;
        assert!(
            (covered - counted).abs() < 0.02 * n.area.max(1e-3) + 4.0 * cell * n.area.sqrt(),
            "leaf {l}: covered {covered}, counted {counted}, area {}",
            n.area
        );
        if n.is_covered() {
            inside += 1;
        } else if covered > 0.0 {
            straddling += 1;
        }
        total += n.exposed_area;
    }
    assert!(inside > 0 && straddling > 0, "{inside} {straddling}");
    assert!((total - 13.84).abs() < 1e-9, "{total}");
    assert!((t.nodes[0].exposed_area - 13.84).abs() < 1e-12);
}

#[test]
fn the_floor_under_a_box_bottom_gathers_nothing_and_the_rest_does_not_share_it() {
    // A 4 × 4 floor facing up, a box's 1 × 2 bottom lying on it facing
    // down, and a lamp over the whole floor.
    let v = DVec3::new;
    let mut s = Scene::new();
    s.add_quad(
        v(0.0, 0.0, 0.0),
        v(0.0, 0.0, 4.0),
        v(4.0, 0.0, 0.0),
        grey(0.5),
    )
    .unwrap();
    s.add_quad(
        v(1.0, 0.0, 1.0),
        v(1.0, 0.0, 0.0),
        v(0.0, 0.0, 2.0),
        grey(0.5),
    )
    .unwrap();
    s.add_quad(
        v(0.0, 3.0, 0.0),
        v(4.0, 0.0, 0.0),
        v(0.0, 0.0, 4.0),
        light(1.0),
    )
    .unwrap();
    let tracer = Tracer::new(&s);
    assert_eq!(tracer.contacts(0), &[1]);
    let opts = GlobalOptions::with_accuracy(Accuracy::Low);
    let g = global_pass(&s, &tracer, None, &opts, &Control::none()).unwrap();
    let floor = g.tree(0).unwrap();
    let mut covered = 0.0;
    for l in floor.leaves() {
        let n = &floor.nodes[l as usize];
        if n.is_covered() {
            assert_eq!(n.radiosity, Spectrum::ZERO);
            covered += n.area;
        } else {
            assert!(n.radiosity.max_channel() > 0.0, "{n:?}");
        }
    }
    assert!((covered - 2.0).abs() < 1e-9, "{covered}");
    // The root's radiosity is the exposed part's average, not diluted by
    // the covered part.
    let exposed: f64 = floor
        .leaves()
        .map(|l| &floor.nodes[l as usize])
        .map(|n| n.radiosity.max_channel() * n.exposed_area)
        .sum::<f64>()
        / 14.0;
    assert!((floor.nodes[0].radiosity.max_channel() - exposed).abs() < 1e-12 * exposed);
    // The bottom lies wholly on the floor: covered, dark.
    let bottom = g.tree(1).unwrap();
    assert!(
        bottom
            .leaves()
            .all(|l| bottom.nodes[l as usize].is_covered())
    );
    assert_eq!(bottom.nodes[0].radiosity, Spectrum::ZERO);
}

/// Initial linking makes two links per facing pair, n² of them in a large
/// scene, and held them all before any budget was checked (a tessellated
/// room of 20,000 faces: 2e8 pairs, tens of GB). It now counts them as it
/// goes: a 30 × 30 tiled floor under a 30 × 30 tiled ceiling (810,000
/// facing pairs) stops at a budget of 10,000 links, from `initial_links`
/// and from `global_pass`, with the budget's message; with room to spare
/// the count is two per facing pair.
#[test]
fn initial_linking_stops_at_max_links_before_storing_them() {
    let tiles = |s: &mut Scene, n: usize, y: f64, up: bool, m: Material| {
        for i in 0..n {
            for j in 0..n {
                let o = DVec3::new(i as f64, y, j as f64);
                let (u, v) = (DVec3::Z, DVec3::X);
                let (u, v) = if up { (u, v) } else { (v, u) };
                s.add_quad(o, u, v, m).unwrap();
            }
        }
    };
    let mut s = Scene::new();
    tiles(&mut s, 30, 0.0, true, grey(0.5));
    tiles(&mut s, 30, 3.0, false, light(1.0));
    let tracer = Tracer::new(&s);
    let small = LinkingOptions {
        max_links: 10_000,
        ..Default::default()
    };
    let e = initial_links(&s, &tracer, &small, &Control::none()).unwrap_err();
    assert!(
        matches!(
            e,
            GlobalError::Budget {
                what: "links",
                limit: 10_000
            }
        ),
        "{e}"
    );
    let opts = GlobalOptions {
        max_links: 10_000,
        ..GlobalOptions::with_accuracy(Accuracy::Low)
    };
    let e = global_pass(&s, &tracer, None, &opts, &Control::none()).unwrap_err();
    assert!(
        e.to_string()
            .contains("more than 10000 links; raise max_links"),
        "{e}"
    );

    let mut few = Scene::new();
    tiles(&mut few, 3, 0.0, true, grey(0.5));
    tiles(&mut few, 3, 3.0, false, light(1.0));
    let t = Tracer::new(&few);
    let l = initial_links(&few, &t, &LinkingOptions::default(), &Control::none()).unwrap();
    assert_eq!(l.stats.initial_links, 2 * 81);
}

/// Each leaf gathers every link of its ancestors, so the gather rows can
/// outgrow the links many times over (a root holding 1,000 links over a
/// million leaves: 1e9 entries, 40 GB); they are counted before they are
/// built and held to 16 per link of `max_links`. The exhibit room at high
/// has 18.9 entries per link it holds: with `max_links` just above its
/// link count the rows are refused with their own message, not built.
#[test]
fn gather_rows_beyond_their_budget_are_refused_before_they_are_built() {
    let mut s = penumbra::scene::library::exhibit_room().unwrap();
    s.stack_coincident();
    let tracer = Tracer::new(&s);
    let opts = GlobalOptions::with_accuracy(Accuracy::High);
    let g = global_pass(&s, &tracer, None, &opts, &Control::none()).unwrap();
    let links = g.stats.total_links;
    let tight = GlobalOptions {
        max_links: links + 10,
        ..opts
    };
    let e = global_pass(&s, &tracer, None, &tight, &Control::none()).unwrap_err();
    match e {
        GlobalError::GatherBudget { entries, limit } => {
            assert_eq!(limit, 16 * (links + 10));
            assert!(entries > limit);
        }
        e => panic!("expected the gather budget, got {e}"),
    }
}

/// 20,000 small covers on one polygon (boxes' bottoms on a floor), a few
/// of them overlapping in pairs: the exposed area is the floor's minus the
/// covers' union, exactly (inclusion–exclusion to the second order is exact
/// when no three meet). The pairwise step sweeps the covers by x: this took
/// 24 s when it clipped all 2·10⁸ pairs, and 26 ms with the sweep.
#[test]
fn exposed_area_under_thousands_of_covers_is_the_uncovered_area() {
    use penumbra::geom::Frame;
    let side = 300.0;
    let square = |x: f64, y: f64, s: f64| {
        ConvexPolygon2::new(vec![
            DVec2::new(x, y),
            DVec2::new(x + s, y),
            DVec2::new(x + s, y + s),
            DVec2::new(x, y + s),
        ])
    };
    let frame = Frame::new(DVec3::ZERO, DVec3::Z, DVec3::X);
    let mut tree = Tree::new(0, frame, square(0.0, 0.0, side), &[]);
    let mut covers = Vec::new();
    let mut union = 0.0;
    for i in 0..142 {
        for j in 0..141 {
            let (x, y) = (2.0 * i as f64 + 0.5, 2.0 * j as f64 + 0.5);
            covers.push(square(x, y, 1.0));
            union += 1.0;
            if (i + j) % 50 == 0 {
                // A second box standing half in the first.
                covers.push(square(x + 0.5, y + 0.5, 1.0));
                union += 1.0 - 0.25;
            }
        }
    }
    assert!(covers.len() > 20_000);
    tree.cover_by_area(covers);
    let exposed = tree.nodes[0].exposed_area;
    let want = side * side - union;
    assert!(
        (exposed - want).abs() <= 1e-9 * side * side,
        "exposed {exposed}, want {want}"
    );
}

/// Brightest reflected radiosity (B − E, largest channel) of any leaf.
fn brightest_reflected_leaf(g: &penumbra::global::GlobalSolution, scene: &Scene) -> f64 {
    g.hierarchy.brightest_reflected(
        &scene
            .polygons
            .iter()
            .map(|p| p.material.emission)
            .collect::<Vec<_>>(),
    )
}

#[test]
fn a_link_whose_first_rays_weighed_nothing_does_not_set_the_tolerance_scale() {
    let (s, face, e) = crate::found_scenes::lamp_plane_cutting_a_shadowed_face();
    let tracer = Tracer::new(&s);
    // Initial linking tests such a primary pair again with more rays.
    let l = initial_links(&s, &tracer, &LinkingOptions::default(), &Control::none()).unwrap();
    let lit = l.per_receiver[face]
        .iter()
        .find(|k| k.source.polygon == e)
        .expect("the face is linked to the lamp");
    assert!(lit.v > 0.0, "V of face ← lamp is {}", lit.v);
    // The global pass checks the scale itself: with no primary source
    // linking retests nothing, and the face's link starts at V = 0.
    for primary in [None, Some(vec![])] {
        let opts = GlobalOptions {
            accuracy: Accuracy::Low,
            linking: LinkingOptions {
                primary_sources: primary.clone(),
                ..Default::default()
            },
            ..Default::default()
        };
        let g = run(&s, None, &opts);
        let brightest = brightest_reflected_leaf(&g, &s);
        let scale = g.tolerance_scale.value();
        let links = g.hierarchy.link_count();
        // Measured: scale 198, brightest leaf 4,782 and 1,609 links; before
        // the fix, 0.64, 4,782 and 123,818.
        assert!(
            brightest < 50.0 * scale && links < 10_000,
            "primary {primary:?}: scale {scale}, brightest leaf {brightest}, {links} links"
        );
    }
}

#[test]
fn rows_reuse_leaf_visibility_when_redescending() {
    let s = crate::found_scenes::bright_blue_prisms();
    let opts = crate::found_scenes::bright_blue_prisms_options();
    let g = run(&s, None, &opts);
    let st = &g.stats;
    eprintln!(
        "{} polygons, {} leaves, {} links, {} row rays, solve {:.2} s of {:.2} s",
        s.polygons.len(),
        st.leaf_nodes,
        st.total_links,
        st.row_rays,
        st.seconds_solve,
        st.seconds_total
    );
    // The final re-descent of every row asked again for the leaves'
    // visibilities of their ancestors' partial links, with the same seeds:
    // 14.5 M rays in all, 10.1 M when it reuses them.
    assert!(st.row_rays < 12_000_000, "{} row rays", st.row_rays);
}
