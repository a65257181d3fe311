//! Validation tests live in `tests/`.
