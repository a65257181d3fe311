//! [`Model`]: the constants of one run (guideway, vehicle, irregularity profile, Newmark
//! constants, the configured controller), built once from validated [`Params`] and shared by
//! every (re)start of a [`super::Simulation`].

use crate::control::guard::GuardDesign;
use crate::control::mpc::MpcDesign;
use crate::control::preview::PreviewPlan;
use crate::control::{self, Controller};
use crate::guideway::{pier_settlements, Guideway};
use crate::irregularity::{span_quality, Profile};
use crate::params::{ConfigError, IrregularityKind, Params};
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
    /// How far the last vehicle runs beyond a span's end before the span stops being stepped,
    /// max(d, v T_1) (m; [`super::Simulation`]'s `stepped_spans`, `docs/model.md` 2.1).
    pub ring_down: f64,
    /// Number of steps of a full run (the window, t = 0 to t_end).
    pub steps: usize,
    /// Number of steps of the run-in before t = 0 (`train.run_in`; 0 without one).
    pub run_in_steps: usize,
    /// Where the approach's irregularity starts to fade in (m; [`Model::fade_start`]), when
    /// the passage runs in: the rail is an exact zero before it.
    pub fade_from: Option<f64>,
    /// The configured controller (its gains derived once per model: the `lqr` design solves a
    /// Riccati equation); every (re)start of a simulation begins with it.
    pub controller: Controller,
    /// The `lqr` law's preview feed-forward (`control.preview`, `docs/model.md` 5.13), when on.
    pub preview: Option<PreviewPlan>,
    /// The model-predictive control on top of the `lqr` law (`control.mpc_horizon`,
    /// `docs/model.md` 5.14), when on.
    pub mpc: Option<MpcDesign>,
    /// The gap guard (`control.guard`, `docs/model.md` 5.16), when on.
    pub guard: Option<GuardDesign>,
}

impl Model {
    /// Validate `params` and precompute everything constant during a run.
    pub fn new(params: &Params) -> Result<Model, ConfigError> {
        params.validate()?;
        let profile = match params.irregularity.kind {
            IrregularityKind::None => Profile::smooth(),
            IrregularityKind::Psd => {
                let (from, to) = Model::track_range(params);
                Model::profile(params, from, to)
            }
        };
        Model::with_profile(params, Arc::new(profile))
    }

    /// As [`Model::new`] with a given irregularity profile (shared between runs).
    pub fn with_profile(params: &Params, profile: Arc<Profile>) -> Result<Model, ConfigError> {
        params.validate()?;
        control::check(params)?;
        let guideway = Guideway::settled(
            &params.guideway,
            &pier_settlements(&params.guideway, params.irregularity.seed),
        );
        let period = 1.0 / guideway.fundamental_hz();
        Ok(Model {
            params: params.clone(),
            ring_down: params.train.spacing.max(params.speed() * period),
            guideway,
            vehicle: Vehicle::new(params),
            profile,
            newmark: Newmark::new(&params.solver),
            speed: params.speed(),
            count: params.train.count,
            spacing: params.train.spacing,
            steps: params.steps(),
            run_in_steps: params.run_in_steps(),
            fade_from: Model::fade_start(params),
            controller: Controller::new(params),
            preview: PreviewPlan::of(params)?,
            mpc: MpcDesign::of(params)?,
            guard: GuardDesign::of(params),
        })
    }

    /// The PSD profile of `params` drawn over [from, to] (m), graded span by span on a line of
    /// varying quality ([`span_quality`], [`Profile::grade_spans`]), faded in over the approach when
    /// the passage runs in ([`Model::fade_start`], [`Profile::fade_in`]).
    pub fn profile(params: &Params, from: f64, to: f64) -> Profile {
        let mut profile = Profile::generate(&params.irregularity, from, to);
        profile.grade_spans(
            &span_quality(&params.guideway, &params.irregularity),
            params.guideway.length,
        );
        if let Some(start) = Model::fade_start(params) {
            profile.fade_in(start, params.fade_length());
        }
        profile
    }

    /// Where the approach's irregularity starts to fade in (m) when the passage runs in:
    /// x_a = -(R + (N - 1) d), whatever the speed, so that every vehicle has run at least R
    /// metres of rail at t = 0 (the lead vehicle starts at rest within one step before it).
    pub fn fade_start(params: &Params) -> Option<f64> {
        params.has_run_in().then(|| {
            -(params.train.run_in + (params.train.count as f64 - 1.0) * params.train.spacing)
        })
    }

    /// The stretch of track [x_min, x_max] (m) that any vehicle visits during the run, and
    /// with `map` preview the horizon beyond it that the lead vehicle previews. With a run-in
    /// it starts 1 m before the fade-in ([`Model::fade_start`]), on the grid of the profile
    /// without one, so that the samples on the span lie where they lie without a run-in.
    pub fn track_range(params: &Params) -> (f64, f64) {
        let n = params.train.count as f64;
        // With MPC the map is read to the horizon's end and the preview beyond it.
        let ahead = params.lookahead();
        let from = -(n - 1.0) * params.train.spacing - 1.0;
        let from = match Model::fade_start(params) {
            Some(_) => {
                // Where the lead starts its run-in, with every vehicle behind it.
                let start = params.run_in_start() - (n - 1.0) * params.train.spacing;
                let dx = Profile::grid_spacing(&params.irregularity);
                from - ((from - (start - 1.0)) / dx).ceil().max(0.0) * dx
            }
            None => from,
        };
        (from, params.speed() * (params.t_end() + ahead) + 1.0)
    }

    /// Position x_k (m) of vehicle k (0-based) at time t: it enters at t_k = k d / v.
    #[inline]
    pub fn position(&self, k: usize, t: f64) -> f64 {
        self.speed * t - k as f64 * self.spacing
    }
}
