//! penumbra: a scriptable lighting workbench implementing "Combining
//! Hierarchical Radiosity and Discontinuity Meshing" (Lischinski, Tampieri,
//! Greenberg, SIGGRAPH 1993).
//!
//! The pipeline, one module per stage, data flowing one way:
//! [`scene`] → [`linking`] → [`disc`] → [`global`] → [`local`] → [`render`].
//! [`geom`], [`trace`] and [`formfactor`] are the kernels beneath them, and
//! [`script`] binds everything to Rhai (the solver core knows nothing of it).

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod control;
pub mod disc;
pub mod formfactor;
pub mod geom;
pub mod global;
pub mod linking;
pub mod local;
pub mod render;
pub mod scene;
pub mod script;
pub mod trace;
