//! Render benchmarks, 512 × 512 at 4 samples per pixel:
//! - a room holding a grid of boxes (~1,700 polygons) with a trivial
//!   radiosity closure, so the time is the ray casting and sampling of the
//!   renderer itself;
//! - the gallery (1,733 polygons) from a real local solution (low global
//!   accuracy, method D, built once outside the timed loop), so the time
//!   includes locating every hit in its polygon's mesh and evaluating the
//!   quadratic interpolant there (issue 6: goal under 0.5 s on 2 cores).

mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use penumbra::control::Control;
use penumbra::disc::{DiscontinuityOptions, locate};
use penumbra::geom::DVec3;
use penumbra::global::{Accuracy, GlobalOptions, global_pass};
use penumbra::local::{LocalOptions, LocalSolution, Method, local_pass};
use penumbra::render::{Camera, RenderOptions, render};
use penumbra::scene::{Material, Scene, Spectrum};
use penumbra::trace::Tracer;
use std::sync::OnceLock;

/// A 20 × 4 × 20 room with 283 boxes on the floor: 6 + 283 × 6 = 1,704
/// polygons.
fn room() -> Scene {
    let grey = Material::diffuse(Spectrum::splat(0.5));
    let mut s = Scene::new();
    let _ = s.add_room(DVec3::ZERO, DVec3::new(20.0, 4.0, 20.0), grey);
    let mut n = 0;
    'grid: for i in 0..17 {
        for j in 0..17 {
            if n == 283 {
                break 'grid;
            }
            let x = 1.0 + f64::from(i) * 1.1;
            let z = 1.0 + f64::from(j) * 1.1;
            let h = 0.3 + 0.1 * f64::from((i * 7 + j * 3) % 11);
            let _ = s.add_box(DVec3::new(x, 0.0, z), DVec3::new(x + 0.6, h, z + 0.6), grey);
            n += 1;
        }
    }
    s
}

fn bench(c: &mut Criterion) {
    let scene = room();
    let tracer = Tracer::new(&scene);
    let camera = Camera::new(
        DVec3::new(10.0, 3.5, 19.5),
        DVec3::new(10.0, 0.0, 8.0),
        DVec3::Y,
        75.0,
        512,
        512,
    )
    .expect("valid camera");
    let options = RenderOptions {
        samples_per_pixel: 4,
        ..RenderOptions::default()
    };
    let radiosity = |id: usize, _x: DVec3| Spectrum::splat(1.0 + (id % 7) as f64);
    let mut g = c.benchmark_group("render");
    g.sample_size(10);
    g.bench_function(
        format!("512x512x4spp_{}polys", scene.polygon_count()),
        |b| {
            b.iter(|| {
                render(
                    &tracer,
                    &scene,
                    &camera,
                    &options,
                    radiosity,
                    &Control::none(),
                )
                .expect("render")
            })
        },
    );
    g.finish();
}

/// The gallery's low-accuracy local solution (method D), with its scene and
/// tracer: built on first use, so filtering the benchmarks to the box room
/// does not pay for it.
struct Solved {
    scene: Scene,
    tracer: Tracer,
    local: LocalSolution,
}

fn solve_gallery() -> Solved {
    let (scene, tracer) = common::gallery();
    let ctl = Control::none();
    let t = std::time::Instant::now();
    let disc = match locate(&scene, &tracer, &DiscontinuityOptions::default(), &ctl) {
        Ok(d) => d,
        Err(e) => panic!("the gallery's discontinuities failed: {e}"),
    };
    let global = match global_pass(
        &scene,
        &tracer,
        Some(&disc),
        &GlobalOptions::with_accuracy(Accuracy::Low),
        &ctl,
    ) {
        Ok(g) => g,
        Err(e) => panic!("the gallery's global pass failed: {e}"),
    };
    let local_options = LocalOptions {
        method: Method::D,
        ..LocalOptions::default()
    };
    let local = match local_pass(&scene, &tracer, &global, Some(&disc), &local_options, &ctl) {
        Ok(l) => l,
        Err(e) => panic!("the gallery's local pass failed: {e}"),
    };
    eprintln!(
        "gallery solution (not timed): {} polygons, {} global leaves, {} elements, {} nodes, {:.1} s",
        scene.polygon_count(),
        global.stats.leaf_nodes,
        local.stats.elements,
        local.stats.nodes,
        t.elapsed().as_secs_f64()
    );
    Solved {
        scene,
        tracer,
        local,
    }
}

fn bench_solution(c: &mut Criterion) {
    let solved: OnceLock<Solved> = OnceLock::new();
    // From a corner near the ceiling over the tables towards the window.
    let camera = Camera::new(
        DVec3::new(13.0, 3.2, 11.3),
        DVec3::new(6.0, 0.6, 4.0),
        DVec3::Y,
        75.0,
        512,
        512,
    )
    .expect("valid camera");
    let options = RenderOptions {
        samples_per_pixel: 4,
        ..RenderOptions::default()
    };
    let ctl = Control::none();
    let mut g = c.benchmark_group("render");
    g.sample_size(10);
    // The same view with a trivial closure: the difference between the two
    // is the cost of the mesh lookups and interpolation.
    g.bench_function("512x512x4spp_gallery_flat", |b| {
        let s = solved.get_or_init(solve_gallery);
        b.iter(|| {
            render(
                &s.tracer,
                &s.scene,
                &camera,
                &options,
                |id: usize, _x: DVec3| Spectrum::splat(1.0 + (id % 7) as f64),
                &ctl,
            )
            .expect("render")
        })
    });
    g.bench_function("512x512x4spp_gallery_local_D", |b| {
        let s = solved.get_or_init(solve_gallery);
        b.iter(|| {
            render(
                &s.tracer,
                &s.scene,
                &camera,
                &options,
                |id, p| s.local.radiosity(id, p).unwrap_or(Spectrum::ZERO),
                &ctl,
            )
            .expect("render")
        })
    });
    g.finish();
}

criterion_group!(benches, bench, bench_solution);
criterion_main!(benches);
