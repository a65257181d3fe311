//! No code: this crate only depends on the workspace's shared dependencies with the union of the
//! features that the main command, the test command and the Python wheel enable, so that the
//! three builds compile each dependency once (`scripts/workspace_hack.py`, which generates its
//! `Cargo.toml` and checks it in `scripts/test-all.sh`).
