//! The sandboxed script context both script targets (`script`,
//! `script_api`) run their inputs in: files confined to a temporary
//! folder, `eval` disabled, and operation, call-depth, size and image
//! limits tight enough that every input finishes quickly.

use penumbra::script::{Limits, ScriptContext, Settings};
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

/// The start of each process's folder name in the temporary directory,
/// followed by its pid: `remove_dead_folders` reads the pid back.
const FOLDER_PREFIX: &str = "penumbra-fuzz-";

/// The temporary root (scripts may write only under its `out/`) and the
/// context, made once per process.
pub fn context() -> &'static (PathBuf, ScriptContext) {
    static CTX: OnceLock<(PathBuf, ScriptContext)> = OnceLock::new();
    CTX.get_or_init(|| {
        // One rayon worker. With a worker per core, which thread steals
        // which job is part of each input's coverage, so campaigns kept
        // "finding" schedules: the same 233 inputs replayed twice covered
        // 20,726 and 20,739 edges, or 20,703 and 20,611 under different
        // load (96 of the 99 per-function differences in rayon-core,
        // crossbeam and std); with one worker 20,328 and 20,323. penumbra's
        // results do not depend on the thread count (tests/it/reliability.rs
        // checks 1 against 2), and with `-fork=1` a job has one core anyway.
        // Fails only if the pool already exists, which is then the one used.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build_global();
        let tmp = std::env::temp_dir();
        remove_dead_folders(&tmp);
        let root = tmp.join(format!("{FOLDER_PREFIX}{}", std::process::id()));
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
        std::fs::write(work.join("cycle.rhai"), "import \"cycle\" as c;\n").expect("a module file");
        let settings = Settings {
            out_dir: Some(root.join("out")),
            // Not quiet: the warnings (coincident polygons, no emitter) and
            // `debug` are code paths too; they go to a sink, not stderr.
            quiet: false,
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
            diagnostics: Some(Arc::new(|_: &str| {})),
            ..Settings::default()
        };
        let ctx = ScriptContext::for_dir(&work, settings).expect("a script context");
        (root, ctx)
    })
}

/// Removes the folders of processes that have exited. With `-fork`, each
/// libFuzzer job is a process that exits without dropping statics, so
/// each left its folder behind (up to 1 MB of outputs): 68 folders in the
/// first 14 minutes of a session-20 campaign, and 1,362 over session 19.
/// Only where `/proc` tells which processes live; elsewhere nothing is
/// removed, rather than a running process's folder.
fn remove_dead_folders(tmp: &Path) {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(tmp) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let pid = name
            .to_str()
            .and_then(|n| n.strip_prefix(FOLDER_PREFIX))
            .and_then(|p| p.parse::<u32>().ok());
        if let Some(pid) = pid {
            if pid != std::process::id() && !proc.join(pid.to_string()).exists() {
                // Best effort: another process may be removing it too.
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
    }
}
