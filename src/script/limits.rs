//! Sandbox settings: how much a script may compute, nest and allocate.
//!
//! The defaults are generous enough for real scenes (a sweep over many
//! solves, a table of a million samples) and small enough that a runaway
//! loop or recursion stops with a clear error instead of hanging or
//! exhausting memory. The command line can change each of them.

use rhai::Engine;

/// Resource limits applied to every script engine.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Most Rhai operations in one run (0 = unlimited). About 10⁹ is
    /// roughly a minute of pure script work; real work happens in Rust.
    pub max_operations: u64,
    /// Deepest nesting of script function calls.
    pub max_call_levels: usize,
    /// Deepest expression nesting at the top level.
    pub max_expr_depth: usize,
    /// Deepest expression nesting inside functions.
    pub max_function_expr_depth: usize,
    /// Longest string, in bytes.
    pub max_string_size: usize,
    /// Largest array, in elements.
    pub max_array_size: usize,
    /// Largest object map, in entries.
    pub max_map_size: usize,
    /// Most modules one run may load.
    pub max_modules: usize,
    /// Deepest chain of nested imports (a module importing a module …).
    /// Cycles are refused whatever this is.
    pub max_import_depth: usize,
    /// Most pixels (width × height) of one image a script may ask for:
    /// cameras and in-plane polygon images. 64 Mpixel is a 12 bytes/pixel,
    /// 768 MB linear buffer.
    pub max_image_pixels: u64,
    /// Stack reserved for the thread that runs scripts (bytes): Rhai
    /// recurses on the native stack, so deep call levels need room.
    pub stack_size: usize,
    /// Most resident memory of the process while a script runs (bytes;
    /// 0 = unlimited), checked every [`MEMORY_CHECK_OPERATIONS`] script
    /// operations: a net under Rhai's size limits, which an index
    /// assignment into a map (`m[k] = v`) escapes (rhai 1.27 checks the
    /// value assigned, not the map: 2 million entries grew 154 MB past a
    /// 1-million-entry limit). Stages are held to their own budgets.
    pub max_memory: u64,
}

/// Script operations between two memory checks ([`Limits::max_memory`]).
/// The reads of `/proc/self/status` cost nothing measurable: a loop of
/// 60 million operations ran 4.02–4.16 s with them and 4.18–4.32 s
/// without (2 cores, beside a fuzzer).
pub const MEMORY_CHECK_OPERATIONS: u64 = 1 << 16;

/// Three quarters of the machine's physical memory (Linux), or 0 (no
/// limit) where it cannot be read.
pub fn default_max_memory() -> u64 {
    proc_kib("/proc/meminfo", "MemTotal:").map_or(0, |kib| kib * 1024 / 4 * 3)
}

/// The process's resident memory in bytes (Linux), or `None`.
pub fn resident_bytes() -> Option<u64> {
    proc_kib("/proc/self/status", "VmRSS:").map(|kib| kib * 1024)
}

/// The `key` line of a `/proc` file, `key   N kB`, as N.
fn proc_kib(path: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    line[key.len()..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            max_operations: 1_000_000_000,
            max_call_levels: 128,
            max_expr_depth: 256,
            max_function_expr_depth: 128,
            max_string_size: 16 * 1024 * 1024,
            max_array_size: 10_000_000,
            max_map_size: 1_000_000,
            max_modules: 1_000,
            max_import_depth: 32,
            max_image_pixels: 64 * 1024 * 1024,
            stack_size: 256 * 1024 * 1024,
            max_memory: default_max_memory(),
        }
    }
}

impl Limits {
    /// `Err` with a message naming `call`, the size asked for and the limit
    /// when a `width` × `height` image has more than
    /// [`Limits::max_image_pixels`] pixels.
    pub fn check_image_pixels(&self, call: &str, width: u32, height: u32) -> Result<(), String> {
        let pixels = u64::from(width) * u64::from(height);
        if pixels > self.max_image_pixels {
            return Err(format!(
                "{call}: {width}×{height} is {pixels} pixels, more than the sandbox limit of {} (raise it with --max-image-pixels)",
                self.max_image_pixels
            ));
        }
        Ok(())
    }

    /// `Some(message)` when the process holds more than
    /// [`Limits::max_memory`]; read every [`MEMORY_CHECK_OPERATIONS`].
    pub fn check_memory(&self, operations: u64) -> Option<String> {
        if self.max_memory == 0 || !operations.is_multiple_of(MEMORY_CHECK_OPERATIONS) {
            return None;
        }
        let used = resident_bytes()?;
        (used > self.max_memory).then(|| {
            format!(
                "the run holds {} MiB, more than the sandbox limit of {} MiB (a runaway map or array? raise it with --max-memory)",
                used.div_ceil(1 << 20),
                self.max_memory >> 20
            )
        })
    }

    /// Installs the limits on `engine`.
    pub fn apply(&self, engine: &mut Engine) {
        engine
            .set_max_operations(self.max_operations)
            .set_max_call_levels(self.max_call_levels)
            .set_max_expr_depths(self.max_expr_depth, self.max_function_expr_depth)
            .set_max_string_size(self.max_string_size)
            .set_max_array_size(self.max_array_size)
            .set_max_map_size(self.max_map_size)
            .set_max_modules(self.max_modules);
    }
}
