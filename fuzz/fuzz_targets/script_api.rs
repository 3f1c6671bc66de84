//! The script API must never panic, hang or escape its sandbox on any
//! well-formed program: bytes become a program that always parses and
//! calls only bound functions (`fuzz/shared/script_program.rs`), so the
//! mutations reach scenes, options and stage orders instead of ending in
//! Rhai's parser as most of the `script` target's do. It runs in the same
//! sandbox as `script` (`fuzz/shared/script_sandbox.rs`).
//!
//! Run the built binary from `fuzz/` on the committed corpus, whose
//! `seed_*` files are 300 random bytes each: `cargo +nightly fuzz build
//! script_api`, then `target/x86_64-unknown-linux-gnu/release/script_api
//! -max_len=512 -len_control=0 corpus/script_api`. Without the seeds and
//! `-len_control=0`, libFuzzer grows inputs from 1 byte, and programs of
//! 4 bytes are mostly zeros: a 13-minute campaign stayed at 15,562 edges
//! and never reached the global pass; with them, 31,869 in 73 s.
//!
//! Its programs run whole pipelines, so ASan's cost dominates: 1.5
//! programs a second with `-fork=2` on 2 cores (session 18), and under
//! load some pass ASan's 10 s timeout that take 0.3–2.3 s without it.
//! penumbra forbids `unsafe`, so long campaigns are better built without a
//! sanitizer (`cargo +nightly fuzz build -s none script_api`: 7.1 a
//! second), then the corpus replayed once under ASan for the dependencies'
//! `unsafe`, and the per-module coverage (`fuzz/tools/coverage_by_module.py`)
//! read from a `-s leak` build, which is as fast and, unlike `-s none`, can
//! symbolise `-print_coverage=1`.
//! The test suite runs the same generator as the proptest
//! `reliability::generated_programs_parse_and_never_panic`.
#![no_main]

#[path = "../shared/script_program.rs"]
mod script_program;
#[path = "../shared/script_sandbox.rs"]
mod script_sandbox;

use libfuzzer_sys::fuzz_target;
use penumbra::script::{ErrorKind, run_source};

/// As in `geometry.rs`: the default panic hook, so the spade panics the
/// mesh builder catches are not reported as crashes.
static HOOK: std::sync::Once = std::sync::Once::new();

fuzz_target!(|data: &[u8]| {
    HOOK.call_once(|| drop(std::panic::take_hook()));
    let src = script_program::program(data);
    let (root, ctx) = script_sandbox::context();
    if let Err(e) = run_source(ctx, "api.rhai", &src, &[]) {
        // The generator's promise: every program parses.
        assert!(e.kind != ErrorKind::Parse, "{}\n{src}", e.render());
    }
    assert!(
        !root.join("a.png").exists(),
        "a script wrote outside its output folder"
    );
});
