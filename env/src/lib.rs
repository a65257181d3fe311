//! # maglev-env
//!
//! A series of identical maglev vehicles crossing a simply supported flexible guideway at
//! constant speed, after J.D. Yau, "Vibration control of maglev vehicles traveling over a
//! flexible guideway" (Sections 2, 3 and 5). Pure Rust: parameters ([`params`]), the modal
//! guideway ([`guideway`]), the vehicle models ([`vehicle`]), the control laws, one file each,
//! with the vehicle's equations under a law and their stability ([`control`]), the dense
//! Riccati and Lyapunov solvers of the `lqr` design ([`linalg`]), guideway irregularity
//! ([`irregularity`]), the Newmark constants ([`solver`]), the stepper ([`simulation`]), what a
//! run reports ([`metrics`]), how it is judged ([`outcome`]: the gap band, feasibility) and its
//! ride comfort ([`comfort`]); the one runner of batches of passages ([`batch`]), parameter
//! studies on it ([`study`]), the benchmark's cases, defaults and result rows ([`benchmark`]) and
//! the reinforcement-learning environment with its vector env
//! ([`rl`]) build on them, and so does the clairvoyant bound of a passage ([`bound`]: the least
//! peak car-body acceleration any control could reach knowing the rail, a Clarabel LP).
//!
//! ```
//! use maglev_env::{Params, Simulation};
//! let mut p = Params::preset("resonance").unwrap();
//! p.train.speed_kmh = 200.0;
//! let summary = Simulation::from_params(&p).unwrap().run_to_end();
//! assert_eq!(summary.status.as_str(), "ok");
//! ```
//!
//! The derivation of every equation as implemented is in `docs/model.md`.

#![warn(missing_docs)]
// Numeric kernels index several flat arrays in lockstep; index loops read like the equations.
#![allow(clippy::needless_range_loop)]

pub mod batch;
pub mod benchmark;
pub mod bound;
pub mod comfort;
pub mod control;
pub mod guideway;
pub mod irregularity;
pub mod linalg;
pub mod metrics;
pub mod outcome;
pub mod params;
pub mod rl;
pub mod simulation;
pub mod solver;
pub mod study;
pub mod vehicle;

pub use comfort::Comfort;
pub use control::stability::{stability, StabilityReport};
pub use control::Controller;
pub use metrics::{History, Status, Summary};
pub use outcome::{GapBand, Outcome, GAP_BAND};
pub use params::{
    ConfigError, ControlLaw, GuardMode, IrregularityKind, Params, PreviewSource, Support,
    VehicleModel,
};
pub use simulation::{Maxima, Model, Simulation, State, StepOutcome};

/// Run `params` to the end and summarise (validation errors are returned, never panics).
pub fn simulate(params: &Params) -> Result<Summary, ConfigError> {
    Ok(Simulation::from_params(params)?.run_to_end())
}
