//! Integration tests: obj.
