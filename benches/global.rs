//! Benchmarks: initial linking and the global pass at medium accuracy on a
//! generated ~1,700-polygon room with boxes (tiled walls, a grid of boxes,
//! two area lights), the size of the paper's exhibit room (§7); and the
//! global pass on the small scenes the fuzzers found slow
//! (`tests/it/found_scenes.rs`).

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

#[path = "../tests/it/found_scenes.rs"]
mod found_scenes;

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
    // A box, a prism against its +x face and a lamp whose plane cuts that
    // face: 10 s at low while a dark link set the tolerance scale (session
    // 18), 0.3 s after.
    let (small, _, _) = found_scenes::lamp_plane_cutting_a_shadowed_face();
    let small_tracer = Tracer::new(&small);
    let low = GlobalOptions::with_accuracy(penumbra::global::Accuracy::Low);
    group.bench_function("global_pass_low_lamp_plane_cutting_a_face", |b| {
        b.iter(|| {
            penumbra::global::global_pass(&small, &small_tracer, None, &low, &control)
                .expect("global pass")
        })
    });
    // Blue ρ = 0.99 on every face, 11 faces glowing: 5.0 s at medium
    // while the final re-descent traced every leaf visibility again
    // (session 19), 3.0 s after.
    let blue = found_scenes::bright_blue_prisms();
    let blue_tracer = Tracer::new(&blue);
    let blue_opts = found_scenes::bright_blue_prisms_options();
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
