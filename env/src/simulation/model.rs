//! [`Model`]: the constants of one run (guideway, vehicle, irregularity profile, Newmark
//! constants, the configured controller), built once from validated [`Params`] and shared by
//! every (re)start of a [`super::Simulation`].

use crate::control::mpc::MpcDesign;
use crate::control::preview::PreviewPlan;
use crate::control::{self, Controller};
use crate::guideway::Guideway;
use crate::irregularity::Profile;
use crate::params::{ConfigError, IrregularityKind, Params, PreviewSource};
use crate::solver::Newmark;
use crate::vehicle::Vehicle;
use std::sync::Arc;

/// The constants of one run, built once from validated [`Params`].
#[derive(Debug, Clone)]
pub struct Model {
    /// The configuration the model was built from.
    pub params: Params,
    /// Modal guideway.
    pub guideway: Guideway,
    /// Vehicle constants.
    pub vehicle: Vehicle,
    /// Irregularity profile along the track.
    pub profile: Arc<Profile>,
    /// Newmark constants.
    pub newmark: Newmark,
    /// Speed v (m/s).
    pub speed: f64,
    /// Number of vehicles N.
    pub count: usize,
    /// Spacing d (m).
    pub spacing: f64,
    /// Number of steps of a full run.
    pub steps: usize,
    /// The configured controller (its gains derived once per model: the `lqr` design solves a
    /// Riccati equation); every (re)start of a simulation begins with it.
    pub controller: Controller,
    /// The `lqr` law's preview feed-forward (`control.preview`, `docs/model.md` 5.13), when on.
    pub preview: Option<PreviewPlan>,
    /// The model-predictive control on top of the `lqr` law (`control.mpc_horizon`,
    /// `docs/model.md` 5.14), when on.
    pub mpc: Option<MpcDesign>,
}

impl Model {
    /// Validate `params` and precompute everything constant during a run.
    pub fn new(params: &Params) -> Result<Model, ConfigError> {
        params.validate()?;
        let profile = match params.irregularity.kind {
            IrregularityKind::None => Profile::smooth(),
            IrregularityKind::Psd => {
                let (from, to) = Model::track_range(params);
                Profile::generate(&params.irregularity, from, to)
            }
        };
        Model::with_profile(params, Arc::new(profile))
    }

    /// As [`Model::new`] with a given irregularity profile (shared between runs).
    pub fn with_profile(params: &Params, profile: Arc<Profile>) -> Result<Model, ConfigError> {
        params.validate()?;
        control::check(params)?;
        Ok(Model {
            params: params.clone(),
            guideway: Guideway::new(&params.guideway),
            vehicle: Vehicle::new(params),
            profile,
            newmark: Newmark::new(&params.solver),
            speed: params.speed(),
            count: params.train.count,
            spacing: params.train.spacing,
            steps: params.steps(),
            controller: Controller::new(params),
            preview: PreviewPlan::of(params)?,
            mpc: MpcDesign::of(params)?,
        })
    }

    /// The stretch of track [x_min, x_max] (m) that any vehicle visits during the run, and
    /// with `map` preview the horizon beyond it that the lead vehicle previews.
    pub fn track_range(params: &Params) -> (f64, f64) {
        let n = params.train.count as f64;
        let ahead = match params.control.preview {
            // With MPC the map is read to the horizon's end and the preview beyond it.
            PreviewSource::Map => {
                let c = &params.control;
                let mpc = if c.mpc_horizon > 0.0 {
                    c.mpc_horizon + c.mpc_period
                } else {
                    0.0
                };
                c.preview_horizon + mpc
            }
            PreviewSource::None | PreviewSource::Train => 0.0,
        };
        (
            -(n - 1.0) * params.train.spacing - 1.0,
            params.speed() * (params.t_end() + ahead) + 1.0,
        )
    }

    /// Position x_k (m) of vehicle k (0-based) at time t: it enters at t_k = k d / v.
    #[inline]
    pub fn position(&self, k: usize, t: f64) -> f64 {
        self.speed * t - k as f64 * self.spacing
    }
}
