//! Benchmarks: discontinuity location on the gallery (paper §7.1: 18,664
//! segments on a 1,688-polygon room).

mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use penumbra::control::Control;
use penumbra::disc::{DiscontinuityOptions, locate};

fn bench_gallery(c: &mut Criterion) {
    let (scene, tracer) = common::gallery();
    let options = DiscontinuityOptions::default();
    let control = Control::none();
    match locate(&scene, &tracer, &options, &control) {
        Ok(set) => eprintln!(
            "gallery: {} polygons, {} sources, {} wedges tried, {} valid, {} raw segments, {} segments ({} D0, {} D1, {} D2), {:.3} s",
            scene.polygon_count(),
            set.sources.len(),
            set.stats.wedges_tried,
            set.stats.wedges_valid,
            set.stats.segments_raw,
            set.stats.segments,
            set.count_order(penumbra::disc::Order::D0),
            set.count_order(penumbra::disc::Order::D1),
            set.count_order(penumbra::disc::Order::D2),
            set.stats.seconds
        ),
        Err(e) => panic!("location failed: {e}"),
    }
    let mut g = c.benchmark_group("disc");
    g.sample_size(10);
    g.bench_function("locate_gallery", |b| {
        b.iter(|| locate(&scene, &tracer, &options, &control))
    });
    g.finish();
}

criterion_group!(benches, bench_gallery);
criterion_main!(benches);
