//! The integration-test binary: one module per stage, plus the script
//! acceptance harness.

mod disc;
mod energy;
mod found_scenes;
mod global;
mod local;
mod obj;
mod reliability;
mod render;
mod scenes;
mod scripts;
mod soak;
mod trace;
