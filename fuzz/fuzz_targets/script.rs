//! The script engine must never panic, hang or escape its sandbox on
//! arbitrary UTF-8 source, run in the sandbox of
//! `fuzz/shared/script_sandbox.rs` (files confined to a temporary folder,
//! `eval` disabled, tight limits).
//!
//! Run: `cargo fuzz run script -- -dict=script.dict` (nightly) or `cargo
//! fuzz run -s none script -- -dict=script.dict` on stable. The corpus's
//! `seed_pipeline_*` scripts and the dictionary of API names take the
//! mutations through the whole pipeline (discontinuities, both passes,
//! every method, renders, meshes, CSV, OBJ import, modules, error paths): before them no input
//! reached the solver, and the corpus covered 19,360 edges; with them
//! 36,308 within three minutes. The same check runs with the test suite as the
//! proptest `reliability::fuzz_like::scripts_never_panic_or_escape`.
#![no_main]

#[path = "../shared/script_sandbox.rs"]
mod script_sandbox;

use libfuzzer_sys::fuzz_target;
use penumbra::script::run_source;

/// As in `geometry.rs`: the default panic hook instead of libfuzzer-sys's
/// aborting one, so the spade panics the mesh builder catches are not
/// reported; uncaught panics still abort in libfuzzer-sys's wrapper.
static HOOK: std::sync::Once = std::sync::Once::new();

fuzz_target!(|data: &[u8]| {
    HOOK.call_once(|| drop(std::panic::take_hook()));
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    let (root, ctx) = script_sandbox::context();
    // Errors are fine; panics, hangs and files outside `root` are not.
    let _ = run_source(ctx, "fuzz.rhai", src, &[]);
    assert!(
        !root.join("y").exists(),
        "a script wrote outside its sandbox"
    );
});
