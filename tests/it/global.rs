//! Integration tests: global.
