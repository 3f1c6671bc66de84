//! Benchmarks of the local pass kernels: exact visible form factor (method
//! C), the CDT mesh of a polygon with discontinuity segments, point location
//! and P2 evaluation.

use criterion::{Criterion, criterion_group, criterion_main};
use penumbra::geom::{ConvexPolygon2, DVec2, DVec3};
use penumbra::local::element::QuadraticField;
use penumbra::local::mesh::{EdgeClass, MeshConstraint, MeshOptions, build_mesh};
use penumbra::local::visible_form_factor;
use penumbra::scene::{Material, Scene, Spectrum};
use std::hint::black_box;

fn rect(x0: f64, x1: f64, y0: f64, y1: f64, z: f64) -> Vec<DVec3> {
    vec![
        DVec3::new(x0, y0, z),
        DVec3::new(x0, y1, z),
        DVec3::new(x1, y1, z),
        DVec3::new(x1, y0, z),
    ]
}

fn bench_visible(c: &mut Criterion) {
    let mut scene = Scene::new();
    let id = scene
        .add_polygon(
            &rect(-1.0, 1.0, -1.0, 1.0, 2.0),
            Material::emitter(Spectrum::ONE),
        )
        .expect("source")[0];
    let src = scene.polygons[id].clone();
    let mut g = c.benchmark_group("visible_form_factor");
    for count in [0usize, 1, 4, 16] {
        let occs: Vec<Vec<DVec3>> = (0..count)
            .map(|i| {
                let a = i as f64 * 2.399;
                let (cx, cy) = (0.4 * a.cos(), 0.4 * a.sin());
                rect(
                    cx - 0.15,
                    cx + 0.2,
                    cy - 0.1,
                    cy + 0.15,
                    0.7 + 0.05 * i as f64,
                )
            })
            .collect();
        let refs: Vec<&[DVec3]> = occs.iter().map(Vec::as_slice).collect();
        g.bench_function(format!("{count}_occluders"), |b| {
            let mut k = 0u32;
            b.iter(|| {
                k = k.wrapping_add(1);
                let x = DVec3::new(0.01 * (k % 17) as f64, 0.01 * (k % 13) as f64, 0.0);
                black_box(visible_form_factor(x, DVec3::Z, &src, &refs))
            })
        });
    }
    g.finish();
}

fn outline() -> ConvexPolygon2 {
    ConvexPolygon2::new(vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(4.0, 0.0),
        DVec2::new(4.0, 3.0),
        DVec2::new(0.0, 3.0),
    ])
}

/// About 11 segments per polygon, as in the paper's room, plus leaf corners.
fn constraints() -> (Vec<MeshConstraint>, Vec<DVec2>) {
    let mut cs = Vec::new();
    for i in 0..11 {
        let t = i as f64 / 11.0;
        let a = DVec2::new(0.3 + 3.0 * t, 0.2 + 0.1 * i as f64);
        let b = DVec2::new(1.0 + 2.5 * (1.0 - t), 2.8 - 0.15 * i as f64);
        let class = [EdgeClass::D0, EdgeClass::D1, EdgeClass::D2][i % 3];
        cs.push(MeshConstraint { a, b, class });
    }
    let pts = (0..40)
        .map(|i| DVec2::new(0.1 * (i % 8) as f64 * 4.9, 0.37 * (i / 8) as f64 * 1.6))
        .collect();
    (cs, pts)
}

fn bench_mesh(c: &mut Criterion) {
    let o = outline();
    let (cs, pts) = constraints();
    let mut g = c.benchmark_group("build_mesh");
    g.bench_function("11_segments_40_points_refined", |b| {
        b.iter(|| black_box(build_mesh(&o, &cs, &pts, &MeshOptions::default())))
    });
    let unrefined = MeshOptions {
        min_angle_deg: 0.0,
        ..Default::default()
    };
    g.bench_function("11_segments_40_points_unrefined", |b| {
        b.iter(|| black_box(build_mesh(&o, &cs, &pts, &unrefined)))
    });
    g.finish();

    let m = build_mesh(&o, &cs, &pts, &MeshOptions::default()).expect("mesh");
    let f = QuadraticField::build(&m, |p, _| Spectrum::splat(p.x * p.y));
    let mut g = c.benchmark_group("locate_eval");
    g.bench_function(format!("locate_{}_triangles", m.len()), |b| {
        let mut k = 0u64;
        b.iter(|| {
            k = k.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let p = DVec2::new(
                (k >> 40) as f64 / (1u64 << 24) as f64 * 4.0,
                ((k >> 16) & 0xff_ffff) as f64 / (1u64 << 24) as f64 * 3.0,
            );
            black_box(f.eval_at(&m, p))
        })
    });
    g.finish();
}

/// The whole local pass (method D, no discontinuities) on the library's
/// small pyramid scene over a low-accuracy global solution.
fn bench_pass(c: &mut Criterion) {
    use penumbra::control::Control;
    use penumbra::global::{Accuracy, GlobalOptions, global_pass};
    use penumbra::local::{LocalOptions, Method, local_pass};
    use penumbra::trace::Tracer;
    let Ok(scene) = penumbra::scene::library::pyramid_floor() else {
        return;
    };
    let tracer = Tracer::new(&scene);
    let ctl = Control::default();
    let Ok(global) = global_pass(
        &scene,
        &tracer,
        None,
        &GlobalOptions::with_accuracy(Accuracy::Low),
        &ctl,
    ) else {
        return;
    };
    let mut g = c.benchmark_group("local_pass");
    g.sample_size(10);
    for m in [Method::B, Method::D] {
        let o = LocalOptions {
            method: m,
            ..Default::default()
        };
        g.bench_function(format!("pyramid_floor_{m:?}"), |b| {
            b.iter(|| black_box(local_pass(&scene, &tracer, &global, None, &o, &ctl)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_visible, bench_mesh, bench_pass);
criterion_main!(benches);
