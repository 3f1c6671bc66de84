//! Stage module: local (see ARCHITECTURE.md).
