//! Benchmarks: initial linking and the global pass at medium accuracy on a
//! generated ~1,700-polygon room with boxes (tiled walls, a grid of boxes,
//! two area lights), the size of the paper's exhibit room (§7).

use criterion::{Criterion, criterion_group, criterion_main};
use penumbra::control::Control;
use penumbra::geom::DVec3;
use penumbra::global::{GlobalOptions, global_pass_with_links};
use penumbra::linking::{LinkingOptions, initial_links};
use penumbra::scene::{Material, Scene, Spectrum};
use penumbra::trace::Tracer;
use std::time::Duration;

/// A 10 × 3 × 8 room: floor, ceiling and walls tiled (inward), a grid of
/// boxes on the floor and two lights under the ceiling. About 1,700
/// polygons.
fn room() -> Scene {
    let mut s = Scene::new();
    let wall = Material::diffuse(Spectrum::new(0.6, 0.6, 0.55));
    let boxm = Material::diffuse(Spectrum::new(0.4, 0.45, 0.5));
    let (w, h, d) = (10.0, 3.0, 8.0);
    let tiles = 14usize;
    // (origin, u, v) with u × v pointing into the room.
    let faces = [
        (
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, d),
            DVec3::new(w, 0.0, 0.0),
        ), // floor
        (
            DVec3::new(0.0, h, 0.0),
            DVec3::new(w, 0.0, 0.0),
            DVec3::new(0.0, 0.0, d),
        ), // ceiling
        (
            DVec3::ZERO,
            DVec3::new(0.0, h, 0.0),
            DVec3::new(0.0, 0.0, d),
        ), // −x
        (
            DVec3::new(w, 0.0, 0.0),
            DVec3::new(0.0, 0.0, d),
            DVec3::new(0.0, h, 0.0),
        ), // +x
        (
            DVec3::ZERO,
            DVec3::new(w, 0.0, 0.0),
            DVec3::new(0.0, h, 0.0),
        ), // −z
        (
            DVec3::new(0.0, 0.0, d),
            DVec3::new(0.0, h, 0.0),
            DVec3::new(w, 0.0, 0.0),
        ), // +z
    ];
    for (o, u, v) in faces {
        for i in 0..tiles {
            for j in 0..tiles {
                let (du, dv) = (u / tiles as f64, v / tiles as f64);
                let _ = s.add_quad(o + du * i as f64 + dv * j as f64, du, dv, wall);
            }
        }
    }
    // 10 × 8 boxes, 5 faces visible each (bottom faces on the floor too).
    for i in 0..10 {
        for j in 0..8 {
            let lo = DVec3::new(0.5 + i as f64 * 0.95, 0.0, 0.5 + j as f64 * 0.9);
            let hi = lo + DVec3::new(0.4, 0.3 + 0.1 * ((i + j) % 5) as f64, 0.4);
            let _ = s.add_box(lo, hi, boxm);
        }
    }
    for x in [3.0, 7.0] {
        let _ = s.add_quad(
            DVec3::new(x, h - 0.01, 3.5),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 1.0),
            Material::emitter(Spectrum::splat(20.0)),
        );
    }
    s
}

/// A box, a prism against its +x face and a lamp whose plane cuts that
/// face (tests/it/global.rs, lamp_plane_cutting_a_shadowed_face): 15
/// polygons whose global pass at low took 10 s while a dark link set the
/// tolerance scale (session 18), 0.3 s after.
fn lamp_plane_cutting_a_shadowed_face() -> Scene {
    let v = DVec3::new;
    let mut s = Scene::new();
    let grey = Material::diffuse(Spectrum::splat(0.5));
    let _ = s.add_box(v(-2.0, -1.75, -0.75), v(-1.5, 0.5, 0.75), grey);
    let _ = s.add_prism(
        &[
            v(-1.0, -1.25, 1.75),
            v(-0.75, 0.25, 1.25),
            v(-1.5, 0.75, -0.75),
            v(-1.5, 0.75, 1.25),
        ],
        v(0.0, -1.25, 0.0),
        grey,
    );
    let lamp = Material {
        reflectance: Spectrum::new(0.99, 0.2, 0.8),
        emission: Spectrum::splat(1e6),
    };
    let _ = s.add_quad(
        v(1.0, -0.75, -0.5),
        v(0.0, 1.75, -1.25),
        v(-1.75, 0.25, 0.25),
        lamp,
    );
    s
}

/// Two prisms of blue ρ = 0.99 (tests/it/global.rs,
/// rows_reuse_leaf_visibility_when_redescending): the second glows with
/// E = 1, so the light reflected in blue is about 100 times the emitted
/// power and almost every row term counts as significant, with the most
/// rays per estimate. Found by the `script_api` fuzzer (session 18): 200
/// leaves whose global pass at medium took 5.0 s, 3.0 s once the final
/// re-descent reused the rows' leaf visibilities (session 19).
fn bright_blue_prisms() -> Scene {
    let v = DVec3::new;
    let mut s = Scene::new();
    let blue = Material::diffuse(Spectrum::new(0.2, 0.5, 0.99));
    // What a prism on a base with a repeated point left before builders
    // were all-or-nothing: base and top (two triangles each) and three of
    // its four sides, open on the fourth.
    let faces = [
        [
            v(-2.0, 1.25, -2.0),
            v(-2.0, -2.0, -2.0),
            v(1.75, 0.5, -0.25),
        ]
        .to_vec(),
        [v(1.75, 0.5, -0.25), v(2.0, 0.0, 1.25), v(-2.0, 1.25, -2.0)].to_vec(),
        [
            v(-2.0, -0.75, -2.0),
            v(2.0, -2.0, 1.25),
            v(1.75, -1.5, -0.25),
        ]
        .to_vec(),
        [
            v(-2.0, -0.75, -2.0),
            v(1.75, -1.5, -0.25),
            v(-2.0, -4.0, -2.0),
        ]
        .to_vec(),
        [
            v(-2.0, 1.25, -2.0),
            v(2.0, 0.0, 1.25),
            v(2.0, -2.0, 1.25),
            v(-2.0, -0.75, -2.0),
        ]
        .to_vec(),
        [
            v(2.0, 0.0, 1.25),
            v(1.75, 0.5, -0.25),
            v(1.75, -1.5, -0.25),
            v(2.0, -2.0, 1.25),
        ]
        .to_vec(),
        [
            v(1.75, 0.5, -0.25),
            v(-2.0, -2.0, -2.0),
            v(-2.0, -4.0, -2.0),
            v(1.75, -1.5, -0.25),
        ]
        .to_vec(),
    ];
    for face in &faces {
        let _ = s.add_polygon(face, blue);
    }
    let glowing = Material {
        reflectance: Spectrum::new(0.2, 0.2, 0.99),
        emission: Spectrum::splat(1.0),
    };
    let _ = s.add_prism(
        &[
            v(1.25, 0.5, 0.0),
            v(1.25, 1.0, -0.25),
            v(2.0, 2.0, -0.25),
            v(1.5, 1.0, 1.25),
            v(-1.5, 2.0, 0.0),
        ],
        v(0.0, 0.25, 0.0),
        glowing,
    );
    s
}

fn bench(c: &mut Criterion) {
    let scene = room();
    let tracer = Tracer::new(&scene);
    let control = Control::none();
    let lopts = LinkingOptions {
        cull_threshold: 1e-3,
        ..Default::default()
    };
    let opts = GlobalOptions {
        linking: lopts.clone(),
        ..Default::default()
    };
    // One run up front prints the paper-style statistics.
    let t = std::time::Instant::now();
    let links = initial_links(&scene, &tracer, &lopts, &control).expect("linking");
    let tl = t.elapsed().as_secs_f64();
    let g = global_pass_with_links(&scene, &tracer, &links, None, &opts, &control)
        .expect("global pass");
    eprintln!(
        "room: {} polygons, linking {:.2} s, global {:.2} s; {:?}",
        scene.polygons.len(),
        tl,
        g.stats.seconds_total - g.stats.seconds_linking,
        g.stats
    );
    let mut group = c.benchmark_group("global");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));
    group.bench_function("initial_links_room", |b| {
        b.iter(|| initial_links(&scene, &tracer, &lopts, &control).expect("linking"))
    });
    group.bench_function("global_pass_medium_room", |b| {
        b.iter(|| {
            global_pass_with_links(&scene, &tracer, &links, None, &opts, &control)
                .expect("global pass")
        })
    });
    let small = lamp_plane_cutting_a_shadowed_face();
    let small_tracer = Tracer::new(&small);
    let low = GlobalOptions::with_accuracy(penumbra::global::Accuracy::Low);
    group.bench_function("global_pass_low_lamp_plane_cutting_a_face", |b| {
        b.iter(|| {
            penumbra::global::global_pass(&small, &small_tracer, None, &low, &control)
                .expect("global pass")
        })
    });
    let blue = bright_blue_prisms();
    let blue_tracer = Tracer::new(&blue);
    let blue_opts = GlobalOptions {
        min_area: Some(0.05),
        linking: LinkingOptions {
            primary_sources: Some(Vec::new()),
            cull_threshold: 0.0,
            ..Default::default()
        },
        ..Default::default()
    };
    let g = penumbra::global::global_pass(&blue, &blue_tracer, None, &blue_opts, &control)
        .expect("global pass");
    eprintln!(
        "bright blue prisms: {} polygons, {} leaves, {} links, global {:.2} s",
        blue.polygons.len(),
        g.stats.leaf_nodes,
        g.stats.total_links,
        g.stats.seconds_total - g.stats.seconds_linking
    );
    group.bench_function("global_pass_medium_bright_blue_prisms", |b| {
        b.iter(|| {
            penumbra::global::global_pass(&blue, &blue_tracer, None, &blue_opts, &control)
                .expect("global pass")
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
