//! Integration tests: disc.
