//! Empty: a build script makes cargo resolve the crate's `[build-dependencies]` (the features of
//! build scripts' and proc-macros' dependencies, which cargo resolves apart from the others).
fn main() {}
