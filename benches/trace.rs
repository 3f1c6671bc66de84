//! Benchmarks of the ray tracing core on a closed room full of boxes
//! (~105k triangles, i.e. ~52k quads): BVH build, occlusion segments (one
//! thread and rayon on two), closest-hit rays, shaft queries.
//!
//! The closed room is deliberate: it is the layout that made obvhs build a
//! bad tree before the build bounds were padded (CRATES.md).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use penumbra::geom::DVec3;
use penumbra::scene::{Material, Scene, Spectrum};
use penumbra::trace::Tracer;

/// Deterministic generator (benches need no rand crate).
struct Lcg(u64);

impl Lcg {
    fn f(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

const ROOM: f64 = 40.0;

/// A closed room with `boxes` boxes, a third of them rotated about y.
fn room_with_boxes(boxes: usize) -> Scene {
    let grey = Material::diffuse(Spectrum::splat(0.5));
    let mut s = Scene::new();
    s.add_room(DVec3::ZERO, DVec3::new(ROOM, ROOM * 0.5, ROOM), grey)
        .expect("room");
    let mut rng = Lcg(12345);
    for i in 0..boxes {
        let c = DVec3::new(
            rng.f(1.0, ROOM - 1.0),
            rng.f(0.0, ROOM * 0.5 - 1.0),
            rng.f(1.0, ROOM - 1.0),
        );
        let h = DVec3::new(rng.f(0.05, 0.5), rng.f(0.05, 0.5), rng.f(0.05, 0.5));
        if i % 3 == 0 {
            let phi: f64 = rng.f(0.0, std::f64::consts::PI);
            let (sn, cs) = phi.sin_cos();
            let corner = |x: f64, z: f64| {
                DVec3::new(c.x + cs * x + sn * z, c.y - h.y, c.z - sn * x + cs * z)
            };
            let base = [
                corner(h.x, h.z),
                corner(h.x, -h.z),
                corner(-h.x, -h.z),
                corner(-h.x, h.z),
            ];
            let _ = s.add_prism(&base, DVec3::new(0.0, 2.0 * h.y, 0.0), grey);
        } else {
            let _ = s.add_box(c - h, c + h, grey);
        }
    }
    s
}

fn random_point(rng: &mut Lcg) -> DVec3 {
    DVec3::new(rng.f(0.0, ROOM), rng.f(0.0, ROOM * 0.5), rng.f(0.0, ROOM))
}

fn bench(c: &mut Criterion) {
    let scene = room_with_boxes(8750);
    let quads = scene.polygon_count();
    eprintln!("scene: {quads} quads = {} triangles", 2 * quads);
    let tracer = Tracer::new(&scene);
    eprintln!("tracer: {:?}", tracer.stats());

    let mut rng = Lcg(777);
    const N: usize = 100_000;
    let segments: Vec<(DVec3, DVec3)> = (0..N)
        .map(|_| (random_point(&mut rng), random_point(&mut rng)))
        .collect();
    let blocked = tracer
        .occluded_many(&segments, &[])
        .iter()
        .filter(|&&b| b)
        .count();
    eprintln!("occlusion segments blocked: {blocked} of {N}");
    let rays: Vec<(DVec3, DVec3)> = (0..N)
        .map(|_| {
            let o = random_point(&mut rng);
            let d = DVec3::new(rng.f(-1.0, 1.0), rng.f(-1.0, 1.0), rng.f(-1.0, 1.0));
            (o, d.normalize_or(DVec3::X))
        })
        .collect();

    let mut g = c.benchmark_group("trace");
    g.sample_size(10);
    g.bench_function("build_105k_tris", |b| {
        b.iter(|| Tracer::new(black_box(&scene)))
    });

    g.throughput(Throughput::Elements(N as u64));
    g.bench_function("occluded_1_thread", |b| {
        b.iter(|| {
            segments
                .iter()
                .filter(|(p, q)| tracer.occluded(*p, *q, &[]))
                .count()
        })
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("thread pool");
    g.bench_function("occluded_many_2_threads", |b| {
        b.iter(|| pool.install(|| tracer.occluded_many(black_box(&segments), &[])))
    });
    g.bench_function("closest_hit_1_thread", |b| {
        b.iter(|| {
            rays.iter()
                .filter_map(|(o, d)| tracer.closest_hit(*o, *d, f64::INFINITY, &[]))
                .count()
        })
    });

    // Shafts between random pairs of box faces.
    let pairs: Vec<(usize, usize)> = (0..2000)
        .map(|_| {
            (
                rng.f(0.0, quads as f64) as usize % quads,
                rng.f(0.0, quads as f64) as usize % quads,
            )
        })
        .collect();
    g.throughput(Throughput::Elements(pairs.len() as u64));
    g.bench_function("shaft_candidates", |b| {
        b.iter(|| {
            pairs
                .iter()
                .map(|&(i, j)| {
                    tracer
                        .shaft_candidates(
                            &scene.polygons[i].vertices,
                            &scene.polygons[j].vertices,
                            &[i, j],
                        )
                        .len()
                })
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
