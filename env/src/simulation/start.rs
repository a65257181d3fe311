//! Starting a run: the constructors, the start at t = 0 (state, observers, controller and
//! matrices, the start on the profile or the run-in to the window), [`Simulation::reset`] to a
//! new passage, and [`Simulation::record_history`], which starts a passage that runs in over.

use super::observe::Observer;
use super::workspace::{LawMatrices, Workspace};
use super::{mpc, Model, Simulation, State};
use crate::control;
use crate::metrics::{History, Status};
use crate::params::{ConfigError, IrregularityKind, Params};
use std::sync::Arc;

impl Simulation {
    /// Build a model from `params` and start a simulation at rest at t = 0.
    pub fn from_params(params: &Params) -> Result<Simulation, ConfigError> {
        Ok(Simulation::new(Arc::new(Model::new(params)?)))
    }

    /// Start a simulation of `model` at rest (static equilibrium) at t = 0.
    pub fn new(model: Arc<Model>) -> Simulation {
        Simulation::build(model, false, Vec::new())
    }

    /// [`Simulation::new`], recording the history from the start when `history`, keeping the
    /// run-in's states of vehicle 0 at the steps `taps` (ascending).
    pub(super) fn build(model: Arc<Model>, history: bool, taps: Vec<i64>) -> Simulation {
        let modes = model.guideway.modes();
        let n = model.count;
        let mut sim = Simulation {
            controller: model.controller,
            law: LawMatrices::default(),
            // Validated masses and Gamma0 > 0 make the open-coil matrices regular.
            law_sat: LawMatrices::new(&model.newmark, control::saturated_matrices(&model.vehicle))
                .unwrap_or_default(),
            rail_filter: None,
            beam_k_eq_inv: Vec::with_capacity(modes),
            state: State::new(modes, n),
            work: Workspace::new(modes, n),
            observer: Observer::new(n),
            status: Status::Ok,
            failure: None,
            mpc: mpc::MpcRuntime::default(),
            skip_resting: true,
            clock: 0,
            run_in: None,
            lead_run_in: true,
            taps_taken: Vec::with_capacity(taps.len()),
            taps,
            model,
        };
        if history {
            let guard = sim.model.guard.is_some();
            sim.observer.history = Some(History::new(sim.model.count, 0, guard));
        }
        sim.start();
        sim
    }

    /// Start over at t = 0 on `model`'s configuration: state, observers, controller (the
    /// configured gains) and status. Buffers are reused when the sizes are unchanged.
    pub(super) fn start(&mut self) {
        let model = Arc::clone(&self.model);
        let (modes, n) = (model.guideway.modes(), model.count);
        if self.state.modal.q.len() != modes || self.state.vehicles.len() != n {
            self.state = State::new(modes, n);
            self.work = Workspace::new(modes, n);
            self.observer.a_v_max = vec![0.0; n];
            self.observer.rail = vec![[0.0; 2]; n];
        }
        self.state.reset();
        // The trial modal state too: the run-in does not step the modes, and the kinematics
        // of a vehicle at the support read it (at rest, as in a fresh simulation).
        self.work.modal.reset();
        self.observer.reset();
        self.controller = model.controller;
        let (g, nm) = (&model.guideway, model.newmark);
        self.beam_k_eq_inv.clear();
        self.beam_k_eq_inv.extend(
            g.stiffness
                .iter()
                .map(|k| 1.0 / (nm.a0 * g.mass + nm.a1 * g.damping + k)),
        );
        self.law_sat =
            LawMatrices::new(&nm, control::saturated_matrices(&model.vehicle)).unwrap_or_default();
        self.status = Status::Ok;
        self.failure = None;
        self.mpc.reset();
        if let Err(e) = self.rebuild_matrices() {
            self.fail(Status::NotConverged, None, e.to_string());
        }
        self.rebuild_rail_filter();
        let run_in = model.run_in_steps;
        self.clock = -(run_in as i64);
        self.state.time = self.clock as f64 * model.newmark.dt;
        self.run_in = None;
        self.update_contacts_committed();
        if run_in == 0 {
            self.start_on_profile();
            self.update_contacts_committed();
        }
        self.start_preview();
        self.refresh_vehicle_accelerations();
        if self.model.preview.is_some() {
            // V_ff(0) may ask for more than the amplifier gives.
            self.apply_amplifier_limit();
        }
        for k in 0..n {
            self.work.volts[k] = self.voltage(k);
        }
        self.observe_start();
        self.record_row();
        if run_in > 0 {
            if self.taps.is_empty() {
                self.run_in_to_window(run_in);
            } else {
                self.run_in_tapped(run_in);
            }
        }
    }

    /// Start a new passage at `speed_kmh` (km/h) and, on an irregular guideway, with the
    /// profile of `seed` scaled by `av_scale` (`irregularity.av_scale`, Eq. 26; ignored on a
    /// smooth guideway), at t = 0 with the configured gains; a history being recorded starts
    /// over. Every buffer of the simulation is reused; the model is rebuilt only when the speed
    /// or the profile changes (in place when this simulation is its only owner).
    pub fn reset(&mut self, speed_kmh: f64, seed: u64, av_scale: f64) -> Result<(), ConfigError> {
        let p = &self.model.params;
        let psd = p.irregularity.kind == IrregularityKind::Psd;
        if speed_kmh != p.train.speed_kmh
            || (psd && (seed != p.irregularity.seed || av_scale != p.irregularity.av_scale))
        {
            let mut params = p.clone();
            params.train.speed_kmh = speed_kmh;
            if psd {
                params.irregularity.seed = seed;
                params.irregularity.av_scale = av_scale;
            }
            params.validate()?;
            self.model = Arc::new(Model::new(&params)?);
        }
        self.start();
        Ok(())
    }

    /// Record time histories from now on (one row per step, plus the current state). A
    /// passage that runs in is started over so that its history carries the run-in (rows of
    /// t < 0; the window starts at row [`History::window_start`]); the start is deterministic,
    /// so the state is the same.
    pub fn record_history(&mut self) {
        let rows = self.model.run_in_steps + self.model.steps + 1;
        let guard = self.model.guard.is_some();
        self.observer.history = Some(History::new(self.model.count, rows, guard));
        if self.model.run_in_steps > 0 && (self.state.steps == 0 || self.clock < 0) {
            self.start();
        } else {
            self.record_row();
        }
    }
}
