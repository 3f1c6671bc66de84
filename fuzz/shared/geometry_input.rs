//! The `geometry` fuzz target's input decoding and the kernels it drives,
//! shared by `fuzz_targets/geometry.rs` and the normal test suite's corpus
//! replay (`tests/it/reliability.rs`), so both run exactly the same code.
//!
//! Input: little-endian f64s, consumed as a polygon (first byte = vertex
//! count), a line (4 numbers), then constraint segments (4 numbers each).

use penumbra::geom::{ConvexPolygon2, DVec2, Line2};
use penumbra::local::{EdgeClass, MeshConstraint, MeshOptions, build_mesh};

/// Splits and clips a polygon by a line, clips a segment, intersects the
/// polygon and a square both ways (clipped, and by the separating-axis
/// overlap test), and meshes the square and the polygon
/// with the constraint segments, all from `data`.
/// Must never panic (errors are fine).
pub fn exercise(data: &[u8]) {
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
    let _ = poly.intersection(&square, 1e-9).map(|p| p.area());
    let _ = square.intersection(&poly, 1e-9).map(|p| p.area());
    let _ = poly.interiors_overlap(&square, 1e-9);
    let _ = square.interiors_overlap(&poly, 1e-9);
    let _ = build_mesh(&square, &constraints, &[a, b], &options);
    let _ = build_mesh(&poly, &constraints, &[], &options);
}
