//! The coupled run: [`Model`] (immutable constants of a run) and [`Simulation`] (state, scratch,
//! stepper). One [`Simulation::step`] advances every guideway mode and every vehicle by dt with
//! the incremental-iterative Newmark scheme of Eq. 16-22; it allocates nothing.
//!
//! Within a step the partitioned iteration alternates (Gauss-Seidel) between
//! 1. the guideway kinematics under each vehicle from the current modal iterate,
//! 2. the vehicles: unbalanced force = pseudo-force - ([m_v] u'' + [c_v] u' + [k_v] u) (Eq. 21c-d),
//!    correction [K_v,eq]^-1 times it (Eq. 19b-20b),
//! 3. the guideway modes: unbalanced force p_n - (m q'' + c q' + k_n q) (Eq. 21a-b), correction
//!    divided by K_n,eq (Eq. 19a-20a),
//!
//! until the acceleration-equivalent norm of the corrections (Eq. 22, `docs/model.md`) is below
//! the tolerance.
//!
//! The files: this one the [`Simulation`] and its accessors; `start.rs` its start at t = 0 and
//! [`Simulation::reset`]; `step.rs` the step itself ([`Simulation::step`], [`StepOutcome`]);
//! the others the parts a step calls, each said in its module doc.

use crate::control::Controller;
use crate::metrics::{Failure, History, RunIn, Status, Summary};
use crate::params::{ConfigError, ControlLaw, VehicleModel};
use crate::vehicle::Dofs;
use std::sync::Arc;

mod coil;
mod guard;
mod iteration;
mod model;
mod mpc;
mod observe;
mod preview;
mod run_in;
mod start;
mod state;
mod step;
mod workspace;

pub use model::Model;
pub use observe::Maxima;
use observe::Observer;
pub use state::{Increments, ModalState, State};
pub use step::StepOutcome;
use workspace::{LawMatrices, Workspace};

/// One run: the model (constants), the controller in force, the committed [`State`], the step
/// workspace and the observers. [`Simulation::step`] allocates nothing;
/// [`Simulation::reset`] starts over and reuses every buffer.
#[derive(Debug, Clone)]
pub struct Simulation {
    model: Arc<Model>,
    controller: Controller,
    /// The law's matrices, and those of a coil at its voltage limit (V' = 0, `docs/model.md`
    /// 5.6).
    law: LawMatrices,
    law_sat: LawMatrices,
    /// Rail filter constants (omega_f^2, 2 zeta_f omega_f, 1 / K_eq), when the filter is on.
    rail_filter: Option<[f64; 3]>,
    /// 1 / K_n,eq per mode (Eq. 20a).
    beam_k_eq_inv: Vec<f64>,
    state: State,
    work: Workspace,
    observer: Observer,
    status: Status,
    failure: Option<Failure>,
    /// The MPC's scratch and counters (`docs/model.md` 5.14).
    mpc: mpc::MpcRuntime,
    /// Whether [`Simulation::step`] leaves out the vehicles at rest before the span
    /// ([`Simulation::resting_from`]); off only to test that leaving them out changes nothing.
    skip_resting: bool,
    /// The step index of the committed state less `state.steps`: -(run-in steps) during the
    /// run-in, whose steps have negative times, and 0 in the window (t >= 0).
    clock: i64,
    /// What the run-in of this passage did (`None` without one).
    run_in: Option<RunIn>,
    /// Whether the run-in may step the lead vehicle alone ([`run_in`]); off only to test it
    /// against the whole train's.
    lead_run_in: bool,
    /// The steps of the run-in whose state of vehicle 0 is kept (the lead vehicle's run-in
    /// of [`run_in`]), ascending, and the states kept.
    taps: Vec<i64>,
    taps_taken: Vec<run_in::Tap>,
    /// The last steps of the run-in that the caller steps itself (the RL environment's
    /// hand-over, [`Simulation::set_hand_over`]): the start stops the run-in this many steps
    /// before t = 0.
    hand_over: usize,
    /// Whether the run-in is paused for the hand-over or being stepped through it: the step
    /// that reaches t = 0 (or fails) ends the run-in ([`Simulation::end_run_in`]).
    in_hand_over: bool,
    /// Whether the start leaves the run-in to [`Simulation::play_run_in`] (at rest at its
    /// first step, [`Simulation::defer_run_in`]).
    defer_run_in: bool,
    /// Whether the run-in waits for [`Simulation::play_run_in`].
    run_in_pending: bool,
}

impl Simulation {
    /// What the run-in did: its extremes and any failure (`None` without a run-in).
    pub fn run_in(&self) -> Option<&RunIn> {
        self.run_in.as_ref()
    }

    /// The step index of the committed state: negative during the run-in, 0 at t = 0.
    #[inline]
    fn index(&self) -> i64 {
        self.state.steps as i64 + self.clock
    }

    /// The recorded histories, if [`Simulation::record_history`] was called.
    pub fn history(&self) -> Option<&History> {
        self.observer.history.as_ref()
    }

    /// The model being simulated.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The committed state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The running extremes and counters (a small copy; [`Simulation::summary`] has the rest).
    pub fn maxima(&self) -> Maxima {
        self.observer.maxima
    }

    /// The roughness index as the train measures it (m/s^2, `docs/model.md` 5.10): over the
    /// last `control.roughness_window` metres run, or over the whole passage so far when
    /// that is 0 (then [`Maxima::roughness_index`]); what the history, the RL observation and
    /// `info` report.
    pub fn roughness_index(&self) -> f64 {
        self.observer.roughness_index()
    }

    /// The controller gains in force.
    pub fn controller(&self) -> Controller {
        self.controller
    }

    /// Put `controller` (of the law in force) in force between steps: a gain vector set by
    /// an RL policy (`crate::control::gains`). The law's matrices are rebuilt and, when the
    /// rail filter's wavelength changed, the filter too, its acceleration re-derived from its
    /// equation at the current state (its position and rate are kept); the state is kept, so
    /// the coil voltage stays continuous (velocity form, bumpless), and the vehicle
    /// accelerations are re-derived as in [`Simulation::set_gains`]. The same controller is a
    /// no-op; another law, or singular matrices, an error with nothing changed.
    pub fn set_controller(&mut self, controller: Controller) -> Result<(), ConfigError> {
        if controller == self.controller {
            return Ok(());
        }
        if controller.law != self.controller.law {
            return Err(ConfigError::new(
                "control.law",
                controller.law.name(),
                format!("the law in force, {}", self.controller.law.name()),
            ));
        }
        if self.model.mpc.is_some() && controller.outer != self.controller.outer {
            return Err(ConfigError::new(
                "control.mpc_horizon",
                self.model.params.control.mpc_horizon,
                "0 for a change of the lqr gains between steps (the MPC is that of the \
                 configured design)",
            ));
        }
        if self.model.preview.is_some() && controller.outer != self.controller.outer {
            return Err(ConfigError::new(
                "control.preview",
                self.model.params.control.preview.name(),
                "none for a change of the lqr gains between steps (the preview feed-forward is \
                 that of the configured design)",
            ));
        }
        let previous = self.controller;
        self.controller = controller;
        if let Err(e) = self.rebuild_matrices() {
            self.controller = previous;
            return Err(e);
        }
        if controller.track_wavelength != previous.track_wavelength {
            self.rebuild_rail_filter();
            self.settle_rail_filter_acceleration();
        }
        self.refresh_vehicle_accelerations();
        Ok(())
    }

    /// Change Kp and Ki (and keep kg, kd) between steps; unchanged gains are a no-op. The velocity form keeps the coil
    /// voltage continuous (bumpless); the vehicle accelerations are re-derived from the
    /// equations of motion at the current state with the new gains.
    pub fn set_gains(&mut self, kp: f64, ki: f64) -> Result<(), ConfigError> {
        if !(kp.is_finite() && kp >= 0.0) {
            return Err(ConfigError::new("control.kp", kp, "a finite number >= 0"));
        }
        if !(ki.is_finite() && ki > 0.0) {
            return Err(ConfigError::new("control.ki", ki, "a finite number > 0"));
        }
        if kp == self.controller.kp && ki == self.controller.ki {
            return Ok(());
        }
        let previous = self.controller;
        self.controller.set_pi(&self.model.vehicle, kp, ki);
        if let Err(e) = self.rebuild_matrices() {
            // The previous gains were regular and their matrices are still in force.
            self.controller = previous;
            return Err(e);
        }
        self.refresh_vehicle_accelerations();
        Ok(())
    }

    /// The law's matrices and their inverses; an error (and nothing changed) when [m_v] or
    /// K_eq is singular for the gains in force.
    fn rebuild_matrices(&mut self) -> Result<(), ConfigError> {
        self.law = LawMatrices::of_law(&self.model.newmark, &self.model.vehicle, &self.controller)?;
        Ok(())
    }

    /// Simulated time t (s).
    pub fn time(&self) -> f64 {
        self.state.time
    }

    /// Steps taken so far.
    pub fn steps_taken(&self) -> usize {
        self.state.steps
    }

    /// Steps from the committed state to the end of the window (a handed-over run-in's rest
    /// included).
    pub fn steps_to_end(&self) -> usize {
        (self.model.steps as i64 - self.index()).max(0) as usize
    }

    /// Current status.
    pub fn status(&self) -> Status {
        self.status
    }

    /// Whether the run is over: failed, or the passage complete (t >= t_end).
    pub fn is_done(&self) -> bool {
        self.status != Status::Ok || self.index() >= self.model.steps as i64
    }

    /// Whether the passage is complete without failure.
    pub fn is_complete(&self) -> bool {
        self.status == Status::Ok && self.index() >= self.model.steps as i64
    }

    /// The outcome of the run so far, as [`Simulation::step`] would report it now.
    pub fn outcome(&self) -> StepOutcome {
        match self.status {
            Status::LevitationLost => StepOutcome::LevitationLost,
            Status::NotConverged => StepOutcome::NotConverged,
            Status::Ok if self.index() >= self.model.steps as i64 => StepOutcome::Complete,
            Status::Ok => StepOutcome::Advanced,
        }
    }

    /// Position of the first vehicle v t (m).
    pub fn lead_position(&self) -> f64 {
        self.model.speed * self.state.time
    }

    /// The span whose mid-span the history and the accessors report: the one under the lead
    /// vehicle (the first before the line, the last after it); 0 for the single span.
    pub fn reported_span(&self) -> usize {
        let g = &self.model.guideway;
        let x = self.lead_position().max(0.0);
        ((x / g.length) as usize).min(g.spans - 1)
    }

    /// Mid-span deflection u_d(L/2) (m), positive downward, of the [`Simulation::reported_span`].
    pub fn mid_span_deflection(&self) -> f64 {
        let g = &self.model.guideway;
        let j = self.reported_span();
        g.mid_span(j, &self.state.modal.q[g.span_range(j)])
    }

    /// Reported mid-span acceleration a_g (m/s^2) of the [`Simulation::reported_span`]: the
    /// modes up to the cut-off of [`crate::guideway::Guideway::mid_span_acceleration`].
    pub fn mid_span_acceleration(&self) -> f64 {
        let g = &self.model.guideway;
        let j = self.reported_span();
        g.mid_span_acceleration(j, &self.state.modal.qdd[g.span_range(j)])
    }

    /// Mid-span deflection u_d of span j (m), positive downward.
    pub fn span_mid_deflection(&self, j: usize) -> f64 {
        let g = &self.model.guideway;
        g.mid_span(j, &self.state.modal.q[g.span_range(j)])
    }

    /// Modal coordinates q_n (m), span after span.
    pub fn modal_displacement(&self) -> &[f64] {
        &self.state.modal.q
    }

    /// Guideway deflection u_d(x) (m) at any x of the line by Eq. 13 (0 off the line), the
    /// dynamic part only (without the static settlement).
    pub fn deflection_at(&self, x: f64) -> f64 {
        self.model.guideway.deflection_at(&self.state.modal.q, x)
    }

    /// Levitation gap h_k = h0 + y1 - u(x_k) + r(x_k) (m) of vehicle k, Eq. 5: u = u_d, plus
    /// the static settlement s(x_k) on a settled line (`docs/model.md` 2.1).
    pub fn gap(&self, k: usize) -> f64 {
        let c = &self.work.contact[k];
        self.model.vehicle.h0 + self.state.vehicles[k].u[0] - c.u + c.r
    }

    /// Car-body acceleration y2'' (m/s^2) of vehicle k, positive downward.
    pub fn car_body_acceleration(&self, k: usize) -> f64 {
        self.state.vehicles[k].udd[1]
    }

    /// Car-body absolute velocity y2' (m/s) of vehicle k, positive downward.
    pub fn car_body_velocity(&self, k: usize) -> f64 {
        self.state.vehicles[k].ud[1]
    }

    /// Magnet absolute velocity y1' (m/s) of vehicle k, positive downward.
    pub fn magnet_velocity(&self, k: usize) -> f64 {
        self.state.vehicles[k].ud[0]
    }

    /// Suspension stroke y2 - y1 (m) of vehicle k (car body relative to the magnet).
    pub fn suspension_stroke(&self, k: usize) -> f64 {
        let u = &self.state.vehicles[k].u;
        u[1] - u[0]
    }

    /// Flux error e = gamma0 - i/h (A/m) of vehicle k, Eq. 9.
    pub fn flux_error(&self, k: usize) -> f64 {
        self.state.vehicles[k].u[2]
    }

    /// Coil current i = h gamma = h (gamma0 - e) (A) of vehicle k.
    pub fn current(&self, k: usize) -> f64 {
        self.gap(k) * (self.model.vehicle.gamma0 - self.flux_error(k))
    }

    /// Whether vehicle k is on the line (on a span).
    pub fn on_span(&self, k: usize) -> bool {
        self.work.on_span[k]
    }

    /// Magnet force on the guideway G_k (N) of vehicle k (p0 for the moving force).
    pub fn guideway_force(&self, k: usize) -> f64 {
        self.work.force[k]
    }

    /// Vehicle state (y1, y2, e) of vehicle k and its rates.
    pub fn vehicle_state(&self, k: usize) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let Dofs { u, ud, udd } = self.state.vehicles[k];
        (u, ud, udd)
    }

    /// The voltage corrections in force (V).
    pub fn voltage_correction(&self) -> &[f64] {
        &self.state.voltage
    }

    /// Coil voltage V_k = R0 h gamma + Gamma0 gamma' = R0 h gamma - Gamma0 e' (V), Eq. 8 with
    /// gamma = gamma0 - e; R0 i0 in static equilibrium.
    pub fn voltage(&self, k: usize) -> f64 {
        let v = &self.model.vehicle;
        let d = &self.state.vehicles[k];
        let gamma = v.gamma0 - d.u[2];
        v.r0 * self.gap(k) * gamma - v.inductance * d.ud[2]
    }

    /// Whether vehicle k's coil amplifier is at its voltage limit.
    pub fn is_saturated(&self, k: usize) -> bool {
        self.state.saturation[k] != 0
    }

    /// Advance up to `n` steps (fewer if the run ends); returns the status.
    pub fn advance(&mut self, n: usize) -> Status {
        for _ in 0..n {
            if !self.step().is_running() {
                break;
            }
        }
        self.status
    }

    /// Run to the end of the passage (or the first failure) and summarise.
    pub fn run_to_end(&mut self) -> Summary {
        while self.step().is_running() {}
        self.summary()
    }

    /// The metrics so far.
    pub fn summary(&self) -> Summary {
        let has_gap = self.model.vehicle.model == VehicleModel::Maglev;
        let m = &self.observer.maxima;
        let steps = self.state.steps;
        let a_v_max = &self.observer.a_v_max;
        Summary {
            status: self.status,
            a_v_max: m.a_v_max,
            a_g_max: m.a_g_max,
            u_mid_max: m.u_mid_max,
            gap_min: has_gap.then_some(m.gap_min).filter(|x| x.is_finite()),
            gap_max: has_gap.then_some(m.gap_max).filter(|x| x.is_finite()),
            t_end: self.state.time,
            steps,
            mean_iterations: if steps > 0 {
                m.iterations as f64 / steps as f64
            } else {
                0.0
            },
            a_v_max_per_vehicle: a_v_max.clone(),
            a_v_max_first: a_v_max[0],
            a_v_max_last: a_v_max[self.model.count - 1],
            v_max_used: has_gap.then_some(m.v_max_used),
            saturated_fraction: if has_gap && steps > 0 {
                m.saturated_steps as f64 / (steps * self.model.count) as f64
            } else {
                0.0
            },
            guard_interventions: self
                .model
                .guard
                .map(|_| m.guarded_fraction(steps, self.model.count)),
            energy_j: has_gap.then_some(m.energy),
            v_rms_dev: (has_gap && m.voltage_samples > 0)
                .then(|| (m.voltage_deviation_sq / m.voltage_samples as f64).sqrt()),
            roughness_index: m.roughness_index(),
            comfort: self
                .observer
                .history
                .as_ref()
                .and_then(|h| h.comfort(self.model.newmark.dt)),
            failure: self.failure.clone(),
            run_in: self.run_in.clone(),
            mpc_solves: self.model.mpc.is_some().then_some(self.mpc.solves),
            mpc_fallbacks: self.model.mpc.is_some().then_some(self.mpc.fallbacks),
        }
    }

    fn fail(&mut self, status: Status, vehicle: Option<usize>, reason: String) {
        self.status = status;
        self.failure = Some(Failure {
            time: self.state.time,
            vehicle,
            reason,
        });
    }

    /// The law in force.
    pub fn law(&self) -> ControlLaw {
        self.controller.law
    }
}

#[cfg(test)]
impl Simulation {
    /// Step every vehicle, those at rest too (the reference of the bit-for-bit tests).
    pub(crate) fn step_resting_vehicles(&mut self) {
        self.skip_resting = false;
    }

    /// Start over with the run-in of the whole train (the reference of the lead's run-in).
    pub(crate) fn restart_with_whole_train_run_in(&mut self) {
        self.lead_run_in = false;
        self.start();
    }
}

#[cfg(test)]
mod tests;
