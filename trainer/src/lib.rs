//! # maglev-trainer
//!
//! The `trainer` command's library: the command line ([`cli`]), the result files
//! ([`results`]) and defaults ([`defaults`]), the studies ([`studies`], each on the frame of
//! [`study`]): the paper's ([`studies::paper`]: the learning database, the neural gain models
//! in burn, the evaluations of every method and their summary), graded and rough; and the
//! report ([`report`], drawn with [`plots`]; files written atomically by [`io`]).
//! The physics lives in `maglev_env`; nothing here re-implements a formula of the model.
#![warn(missing_docs)]

pub mod cli;
pub mod defaults;
pub mod io;
pub mod plots;
pub mod report;
pub mod results;
pub mod studies;
pub mod study;
