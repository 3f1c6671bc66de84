//! Bindings for the `global` stage (see API.md); registered by
//! [`super::create_engine`]. Empty until the stage lands.

use super::ScriptContext;
use rhai::Engine;

/// Registers the `global` stage's types and functions.
pub fn register(_engine: &mut Engine, _ctx: &ScriptContext) {}
