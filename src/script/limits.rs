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
    /// Stack reserved for the thread that runs scripts (bytes): Rhai
    /// recurses on the native stack, so deep call levels need room.
    pub stack_size: usize,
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
            stack_size: 256 * 1024 * 1024,
        }
    }
}

impl Limits {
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
