//! Bindings for the `render` stage (see API.md); registered by
//! [`super::create_engine`]. Empty until the stage lands.

use super::ScriptContext;
use rhai::Engine;

/// Registers the `render` stage's types and functions.
pub fn register(_engine: &mut Engine, _ctx: &ScriptContext) {}
