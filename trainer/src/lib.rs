//! # maglev-trainer
//!
//! The `trainer` command's library: the command line ([`cli`]), the result files
//! ([`results`]) and defaults ([`defaults`]), the learning database ([`database`]), the neural
//! gain models in burn ([`nn`]), the evaluations of every method and their summary
//! ([`evaluation`]: the neuro-PI evaluation, the database baseline, the best constant pair,
//! the benchmark, the gain lever), the studies beside the paper's ([`studies`]: graded and
//! rough, on the frame of [`study`]), and the report ([`report`], drawn with [`plots`]; files
//! written atomically by [`io`]).
//! The physics lives in `maglev_env`; nothing here re-implements a formula of the model.
#![warn(missing_docs)]

pub mod cli;
pub mod database;
pub mod defaults;
pub mod evaluation;
pub mod io;
pub mod nn;
pub mod plots;
pub mod report;
pub mod results;
pub mod studies;
pub mod study;
