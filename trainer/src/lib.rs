//! # maglev-trainer
//!
//! The `trainer` command's library: the command line ([`cli`]), the result files
//! ([`results`]) and defaults ([`defaults`]), the learning database ([`database`]), the neural
//! gain models in burn ([`nn`]), the supervised database baseline ([`baseline`]), the neuro-PI
//! evaluation ([`neuro_pi`]) and its summary ([`benchmark`]), and the report ([`report`],
//! drawn with [`plots`]; files written atomically by [`io`]).
//! The physics lives in `maglev_env`; nothing here re-implements a formula of the model.
#![warn(missing_docs)]

pub mod baseline;
pub mod benchmark;
pub mod best_constant;
pub mod cli;
pub mod database;
pub mod defaults;
pub mod io;
pub mod lever;
pub mod neuro_pi;
pub mod nn;
pub mod plots;
pub mod report;
pub mod results;
