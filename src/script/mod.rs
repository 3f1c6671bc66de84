//! Stage module: script (see ARCHITECTURE.md).
