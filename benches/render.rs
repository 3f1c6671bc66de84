//! Render benchmark: 512 × 512 at 4 samples per pixel of a room holding a
//! grid of boxes (~1,700 polygons), with a trivial radiosity closure, so the
//! time is the ray casting and sampling of the renderer itself.

use criterion::{Criterion, criterion_group, criterion_main};
use penumbra::control::Control;
use penumbra::geom::DVec3;
use penumbra::render::{Camera, RenderOptions, render};
use penumbra::scene::{Material, Scene, Spectrum};
use penumbra::trace::Tracer;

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

criterion_group!(benches, bench);
criterion_main!(benches);
