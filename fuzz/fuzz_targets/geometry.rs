//! Geometry kernels must never panic on arbitrary input: convex polygon
//! split, clip, intersection, overlap test and segment clipping against any line (including NaN,
//! infinite, huge and degenerate coordinates, and point sets that are not
//! convex at all), and the constrained Delaunay mesh builder of the local
//! pass on arbitrary constraint segments and points.
//!
//! Input and kernels: `fuzz/shared/geometry_input.rs` (the normal test
//! suite replays the corpus through the same function).
//!
//! Run: `cargo fuzz run geometry` (nightly) or `cargo fuzz run -s none
//! geometry`. The same check runs with the test suite as the proptest
//! `reliability::fuzz_like::polygon_split_and_mesh_build_never_panic`.
#![no_main]

#[path = "../shared/geometry_input.rs"]
mod geometry_input;

use libfuzzer_sys::fuzz_target;

/// libfuzzer-sys's panic hook aborts on every panic, even one the code
/// under test catches: `build_mesh` catches spade's refinement panics
/// ("Failed to locate position. This is a bug in spade.", crash a3225a71)
/// and keeps the unrefined mesh. The default hook restored, a caught panic
/// is only printed; an uncaught one still aborts in libfuzzer-sys's
/// wrapper and is reported.
static HOOK: std::sync::Once = std::sync::Once::new();

fuzz_target!(|data: &[u8]| {
    HOOK.call_once(|| drop(std::panic::take_hook()));
    geometry_input::exercise(data);
});
