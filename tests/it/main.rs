//! The integration-test binary: one module per stage, plus the script
//! acceptance harness.

mod disc;
mod global;
mod local;
mod obj;
mod reliability;
mod render;
mod scripts;
mod trace;
