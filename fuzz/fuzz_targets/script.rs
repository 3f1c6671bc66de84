//! The script engine must never panic, hang or escape its sandbox on
//! arbitrary UTF-8 source: the sandbox is on (files confined to a
//! temporary folder, `eval` disabled) and the operation, call-depth, size
//! and image limits are tight, so every input finishes quickly.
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

use libfuzzer_sys::fuzz_target;
use penumbra::script::{Limits, ScriptContext, Settings, run_source};
use std::sync::{Arc, OnceLock};

fn context() -> &'static (std::path::PathBuf, ScriptContext) {
    static CTX: OnceLock<(std::path::PathBuf, ScriptContext)> = OnceLock::new();
    CTX.get_or_init(|| {
        let root = std::env::temp_dir().join(format!("penumbra-fuzz-{}", std::process::id()));
        let work = root.join("work");
        std::fs::create_dir_all(&work).expect("a temporary folder");
        // Modules resolve only inside the script's folder, which a sandboxed
        // script cannot write to: without these two no input could reach
        // the resolver (`import "lib" as m;`, and a cycle that must be
        // refused, `import "cycle" as c;`).
        std::fs::write(
            work.join("lib.rhai"),
            "export const K = 3;\nfn twice(x) { x * 2 }\n",
        )
        .expect("a module file");
        std::fs::write(work.join("cycle.rhai"), "import \"cycle\" as c;\n")
            .expect("a module file");
        let settings = Settings {
            out_dir: Some(root.join("out")),
            quiet: true,
            limits: Limits {
                max_operations: 20_000,
                max_call_levels: 16,
                max_string_size: 10_000,
                max_array_size: 10_000,
                max_map_size: 1_000,
                max_image_pixels: 10_000,
                max_import_depth: 4,
                stack_size: 16 * 1024 * 1024,
                ..Limits::default()
            },
            output: Some(Arc::new(|_: &str| {})),
            ..Settings::default()
        };
        let ctx = ScriptContext::for_dir(&work, settings).expect("a script context");
        (root, ctx)
    })
}

/// As in `geometry.rs`: the default panic hook instead of libfuzzer-sys's
/// aborting one, so the spade panics the mesh builder catches are not
/// reported; uncaught panics still abort in libfuzzer-sys's wrapper.
static HOOK: std::sync::Once = std::sync::Once::new();

fuzz_target!(|data: &[u8]| {
    HOOK.call_once(|| drop(std::panic::take_hook()));
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    let (root, ctx) = context();
    // Errors are fine; panics, hangs and files outside `root` are not.
    let _ = run_source(ctx, "fuzz.rhai", src, &[]);
    assert!(
        !root.join("y").exists(),
        "a script wrote outside its sandbox"
    );
});
