//! Starting a run: the constructors, the start at t = 0 (state, observers, controller and
//! matrices, the start on the profile or the run-in to the window), [`Simulation::reset`] to a
//! new passage, and [`Simulation::record_history`], which starts a passage that runs in over.

use super::observe::{Observer, RoughnessWindow};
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
        Simulation::build(model, false, Vec::new(), 0)
    }

    /// [`Simulation::new`], recording the history from the start when `history`, keeping the
    /// run-in's states of vehicle 0 at the steps `taps` (ascending), the run-in stopped
    /// `hand_over` steps before t = 0 ([`Simulation::set_hand_over`]).
    pub(super) fn build(
        model: Arc<Model>,
        history: bool,
        taps: Vec<i64>,
        hand_over: usize,
    ) -> Simulation {
        let (modes, dofs) = (model.guideway.modes(), model.guideway.dofs());
        let n = model.count;
        let mut sim = Simulation {
            controller: model.controller,
            law: LawMatrices::default(),
            // Validated masses and Gamma0 > 0 make the open-coil matrices regular.
            law_sat: LawMatrices::new(&model.newmark, control::saturated_matrices(&model.vehicle))
                .unwrap_or_default(),
            rail_filter: None,
            beam_k_eq_inv: Vec::with_capacity(modes),
            state: State::new(dofs, n),
            work: Workspace::new(modes, dofs, n),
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
            hand_over,
            in_hand_over: false,
            defer_run_in: false,
            run_in_pending: false,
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
        let (modes, dofs, n) = (model.guideway.modes(), model.guideway.dofs(), model.count);
        if self.state.modal.q.len() != dofs
            || self.work.shape.len() != modes * n
            || self.state.vehicles.len() != n
        {
            self.state = State::new(dofs, n);
            self.work = Workspace::new(modes, dofs, n);
            self.observer.a_v_max = vec![0.0; n];
            self.observer.rail = vec![[0.0; 2]; n];
        }
        self.state.reset();
        // The trial modal state too: the run-in does not step the modes, and the kinematics
        // of a vehicle at the support read it (at rest, as in a fresh simulation).
        self.work.modal.reset();
        self.work.stepped = 0..0;
        // A window longer than the passage holds the passage's states (never more: a long
        // window at a low speed stays the size of the run).
        let window = RoughnessWindow::states(
            model.params.control.roughness_window,
            model.speed,
            model.newmark.dt,
        )
        .min(model.steps + 1);
        if self.observer.window.len() != window {
            self.observer.window.resize(window);
        }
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
        self.in_hand_over = false;
        self.run_in_pending = false;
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
            if !self.taps.is_empty() {
                self.run_in_tapped(run_in);
            } else if self.defer_run_in {
                self.run_in_pending = true;
                self.in_hand_over = true;
            } else {
                self.run_in_to_window(run_in);
            }
        }
    }

    /// Leave every run-in from the next start on to [`Simulation::play_run_in`] (`defer`), or
    /// run it in the start (the default). A caller that chooses the design the train runs in
    /// under (the RL environment's first action) puts it in force at rest, where every design
    /// has the same equilibrium, and then plays the run-in.
    pub fn defer_run_in(&mut self, defer: bool) {
        self.defer_run_in = defer;
    }

    /// Whether the run-in waits for [`Simulation::play_run_in`].
    pub fn run_in_pending(&self) -> bool {
        self.run_in_pending
    }

    /// Play a deferred run-in under the design in force, to the hand-over
    /// ([`Simulation::set_hand_over`]) or to t = 0: exactly the start's own run-in
    /// with that design configured. Does nothing when no run-in waits.
    pub fn play_run_in(&mut self) {
        if !self.run_in_pending {
            return;
        }
        self.run_in_pending = false;
        self.in_hand_over = false;
        self.run_in_to_window(self.model.run_in_steps);
    }

    /// Hand the last `seconds` (s) of every run-in from now on to the caller: the start (and
    /// [`Simulation::reset`]) runs the run-in to t = -seconds, rounded to whole steps and at
    /// most the whole run-in, and stops there; the caller's [`Simulation::step`]s run the rest,
    /// under whatever design it puts in force, and the step that reaches t = 0 starts the
    /// window exactly as the run-in's own end does (`docs/model.md` 4, "Hand-over"). 0 (the
    /// default): the start runs the whole run-in. Takes effect at the next start; without a
    /// run-in it does nothing. Returns the steps handed over at the current configuration.
    pub fn set_hand_over(&mut self, seconds: f64) -> usize {
        let steps = (seconds.max(0.0) / self.model.newmark.dt).round();
        self.hand_over = if steps.is_finite() { steps as usize } else { 0 };
        self.hand_over.min(self.model.run_in_steps)
    }

    /// Whether the run-in is handed over (or deferred) and not yet complete (t < 0).
    pub fn in_hand_over(&self) -> bool {
        self.in_hand_over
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
