//! # maglev-trainer
//!
//! The `trainer` command's library: the command line ([`cli`]), atomic file output ([`io`]),
//! the neural gain models in burn ([`nn`]) and the supervised database baseline ([`baseline`]).
//! The physics lives in `maglev_env`; nothing here re-implements a formula of the model.

pub mod baseline;
pub mod cli;
pub mod database;
pub mod io;
pub mod neuro_pi;
pub mod nn;
pub mod plots;
pub mod report;
