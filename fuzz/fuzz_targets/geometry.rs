//! Geometry kernels must never panic on arbitrary input: convex polygon
//! split, clip and segment clipping against any line (including NaN,
//! infinite, huge and degenerate coordinates, and point sets that are not
//! convex at all), and the constrained Delaunay mesh builder of the local
//! pass on arbitrary constraint segments and points.
//!
//! Input: little-endian f64s, consumed as a polygon (first byte = vertex
//! count), a line (4 numbers), then constraint segments (4 numbers each).
//!
//! Run: `cargo fuzz run geometry` (nightly) or `cargo fuzz run -s none
//! geometry`. The same check runs with the test suite as the proptest
//! `reliability::fuzz_like::polygon_split_and_mesh_build_never_panic`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use penumbra::geom::{ConvexPolygon2, DVec2, Line2};
use penumbra::local::{EdgeClass, MeshConstraint, MeshOptions, build_mesh};

/// libfuzzer-sys's panic hook aborts on every panic, even one the code
/// under test catches: `build_mesh` catches spade's refinement panics
/// ("Failed to locate position. This is a bug in spade.", crash a3225a71)
/// and keeps the unrefined mesh. The default hook restored, a caught panic
/// is only printed; an uncaught one still aborts in libfuzzer-sys's
/// wrapper and is reported.
static HOOK: std::sync::Once = std::sync::Once::new();

fuzz_target!(|data: &[u8]| {
    HOOK.call_once(|| drop(std::panic::take_hook()));
    let Some((&count, rest)) = data.split_first() else {
        return;
    };
    let nums: Vec<f64> = rest
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
        .collect();
    let count = usize::from(count % 12);
    if nums.len() < 2 * count + 4 {
        return;
    }
    let (poly, rest) = nums.split_at(2 * count);
    let poly = ConvexPolygon2::new(
        poly.chunks_exact(2)
            .map(|p| DVec2::new(p[0], p[1]))
            .collect(),
    );
    let (a, b) = (DVec2::new(rest[0], rest[1]), DVec2::new(rest[2], rest[3]));
    if let Some(line) = Line2::through(a, b) {
        let _ = poly.split(&line, 1e-9);
        let _ = poly.clip(&line, 0.0);
    }
    let _ = poly.clip_segment(a, b, 1e-9);
    let constraints: Vec<MeshConstraint> = rest[4..]
        .chunks_exact(4)
        .take(16)
        .map(|c| MeshConstraint {
            a: DVec2::new(c[0], c[1]),
            b: DVec2::new(c[2], c[3]),
            class: EdgeClass::D1,
        })
        .collect();
    let options = MeshOptions {
        max_triangles: 256,
        ..MeshOptions::default()
    };
    let square = ConvexPolygon2::new(vec![
        DVec2::new(-1.0, -1.0),
        DVec2::new(1.0, -1.0),
        DVec2::new(1.0, 1.0),
        DVec2::new(-1.0, 1.0),
    ]);
    let _ = build_mesh(&square, &constraints, &[a, b], &options);
    let _ = build_mesh(&poly, &constraints, &[], &options);
});
