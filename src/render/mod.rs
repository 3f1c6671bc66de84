//! Stage module: render (see ARCHITECTURE.md).
