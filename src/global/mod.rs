//! Stage module: global (see ARCHITECTURE.md).
