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

use crate::comfort::Comfort;
use crate::control::Controller;
use crate::guideway::Guideway;
use crate::irregularity::Profile;
use crate::metrics::{Failure, History, Status, Summary};
use crate::params::{ConfigError, ControlLaw, IrregularityKind, Params, VehicleModel};
use crate::solver::Newmark;
use crate::vehicle::{inverse, Mat3, Vehicle};
use std::sync::Arc;

mod coil;
mod iteration;
mod observe;

use iteration::equivalent_stiffness;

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
        })
    }

    /// The stretch of track [x_min, x_max] (m) that any vehicle visits during the run.
    pub fn track_range(params: &Params) -> (f64, f64) {
        let n = params.train.count as f64;
        (
            -(n - 1.0) * params.train.spacing - 1.0,
            params.speed() * params.t_end() + 1.0,
        )
    }

    /// Position x_k (m) of vehicle k (0-based) at time t: it enters at t_k = k d / v.
    #[inline]
    pub fn position(&self, k: usize, t: f64) -> f64 {
        self.speed * t - k as f64 * self.spacing
    }
}

/// Guideway and irregularity kinematics under one vehicle (all along the moving point).
#[derive(Debug, Clone, Copy, Default)]
struct Contact {
    /// u_d(x_k) (m).
    u: f64,
    /// Total rate du_d/dt + v du_d/dx (m/s).
    u_rate: f64,
    /// Total second derivative along the moving point (m/s^2).
    u_acc: f64,
    /// r(x_k) (m).
    r: f64,
    /// v r'(x_k) (m/s).
    r_rate: f64,
    /// v^2 r''(x_k) (m/s^2).
    r_acc: f64,
}

/// State, scratch and stepper of one run.
#[derive(Debug, Clone)]
pub struct Simulation {
    model: Arc<Model>,
    controller: Controller,
    m: Mat3,
    c: Mat3,
    k: Mat3,
    m_inv: Mat3,
    k_eq_inv: Mat3,
    /// The matrices of a coil at its voltage limit (V' = 0), `docs/model.md` 5.6.
    m_sat: Mat3,
    c_sat: Mat3,
    k_sat: Mat3,
    m_inv_sat: Mat3,
    k_eq_inv_sat: Mat3,
    /// Rail filter per vehicle (`docs/model.md` 5.4): the low-passed rail position rho_f
    /// (m, positive down) and its rates, committed and trial.
    rail: Vec<[f64; 3]>,
    rail1: Vec<[f64; 3]>,
    /// Rail filter constants (omega_f^2, 2 zeta_f omega_f, 1 / K_eq), when the filter is on.
    rail_filter: Option<[f64; 3]>,
    /// Amplifier state per vehicle: 0 linear, +1 / -1 held at +V_max / -V_max.
    saturation: Vec<i8>,
    /// Largest |V| over the committed steps (V).
    v_max_used: f64,
    /// Vehicle-steps with the amplifier at its limit.
    saturated_steps: usize,
    beam_k_eq_inv: Vec<f64>,
    /// Committed modal state at t: q, q', q'' (flat, `modes` each).
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    /// Trial modal state at t + dt.
    q1: Vec<f64>,
    qd1: Vec<f64>,
    qdd1: Vec<f64>,
    /// Committed vehicle state (3 per vehicle: y1, y2, e).
    u: Vec<f64>,
    ud: Vec<f64>,
    udd: Vec<f64>,
    /// Trial vehicle state.
    u1: Vec<f64>,
    ud1: Vec<f64>,
    udd1: Vec<f64>,
    /// Mode shapes and slopes under each vehicle (flat, `modes` per vehicle).
    shape: Vec<f64>,
    slope: Vec<f64>,
    on_span: Vec<bool>,
    /// On-span flags and total guideway rate under each vehicle at the committed time t.
    was_on_span: Vec<bool>,
    u_rate_old: Vec<f64>,
    contact: Vec<Contact>,
    force: Vec<f64>,
    /// Voltage correction per vehicle (V), added to the control law's output.
    voltage: Vec<f64>,
    time: f64,
    step_index: usize,
    iterations: usize,
    status: Status,
    failure: Option<Failure>,
    a_v_max: Vec<f64>,
    a_g_max: f64,
    u_mid_max: f64,
    gap_min: f64,
    gap_max: f64,
    history: Option<History>,
}

impl Simulation {
    /// Build a model from `params` and start a simulation at rest at t = 0.
    pub fn from_params(params: &Params) -> Result<Simulation, ConfigError> {
        Ok(Simulation::new(Arc::new(Model::new(params)?)))
    }

    /// Start a simulation of `model` at rest (static equilibrium) at t = 0.
    pub fn new(model: Arc<Model>) -> Simulation {
        let modes = model.guideway.modes();
        let n = model.count;
        let controller = Controller::new(&model.params);
        let g = &model.guideway;
        let nm = model.newmark;
        let beam_k_eq_inv = g
            .stiffness
            .iter()
            .map(|k| 1.0 / (nm.a0 * g.mass + nm.a1 * g.damping + k))
            .collect();
        let (m_sat, c_sat, k_sat) = model.vehicle.saturated_matrices();
        let mut sim = Simulation {
            controller,
            m: [[0.0; 3]; 3],
            c: [[0.0; 3]; 3],
            k: [[0.0; 3]; 3],
            m_inv: [[0.0; 3]; 3],
            k_eq_inv: [[0.0; 3]; 3],
            // Validated masses and Gamma0 > 0 make the open-coil matrices regular.
            m_inv_sat: inverse(&m_sat).unwrap_or([[0.0; 3]; 3]),
            k_eq_inv_sat: inverse(&equivalent_stiffness(&nm, &m_sat, &c_sat, &k_sat))
                .unwrap_or([[0.0; 3]; 3]),
            m_sat,
            c_sat,
            k_sat,
            rail: vec![[0.0; 3]; n],
            rail1: vec![[0.0; 3]; n],
            rail_filter: None,
            saturation: vec![0; n],
            v_max_used: 0.0,
            saturated_steps: 0,
            beam_k_eq_inv,
            q: vec![0.0; modes],
            qd: vec![0.0; modes],
            qdd: vec![0.0; modes],
            q1: vec![0.0; modes],
            qd1: vec![0.0; modes],
            qdd1: vec![0.0; modes],
            u: vec![0.0; 3 * n],
            ud: vec![0.0; 3 * n],
            udd: vec![0.0; 3 * n],
            u1: vec![0.0; 3 * n],
            ud1: vec![0.0; 3 * n],
            udd1: vec![0.0; 3 * n],
            shape: vec![0.0; modes * n],
            slope: vec![0.0; modes * n],
            on_span: vec![false; n],
            was_on_span: vec![false; n],
            u_rate_old: vec![0.0; n],
            contact: vec![Contact::default(); n],
            force: vec![0.0; n],
            voltage: vec![0.0; n],
            time: 0.0,
            step_index: 0,
            iterations: 0,
            status: Status::Ok,
            failure: None,
            a_v_max: vec![0.0; n],
            a_g_max: 0.0,
            u_mid_max: 0.0,
            gap_min: f64::INFINITY,
            gap_max: f64::NEG_INFINITY,
            history: None,
            model,
        };
        if let Err(e) = sim.rebuild_matrices() {
            sim.fail(Status::NotConverged, None, e.to_string());
        }
        sim.rebuild_rail_filter();
        sim.update_contacts_committed();
        sim.start_on_profile();
        sim.update_contacts_committed();
        sim.refresh_vehicle_accelerations();
        sim.observe_gaps();
        sim.observe_voltages();
        sim
    }

    /// Record time histories from now on (one row per step, plus the current state).
    pub fn record_history(&mut self) {
        let mut h = History {
            vehicles: self.model.count,
            data: Vec::with_capacity((self.model.steps + 1) * (3 + 3 * self.model.count)),
        };
        self.push_history_row(&mut h);
        self.history = Some(h);
    }

    /// The recorded histories, if [`Simulation::record_history`] was called.
    pub fn history(&self) -> Option<&History> {
        self.history.as_ref()
    }

    /// The model being simulated.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The controller gains in force.
    pub fn controller(&self) -> Controller {
        self.controller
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
        let model = Arc::clone(&self.model);
        let previous = self.controller;
        self.controller.set_pi(&model.vehicle, kp, ki);
        if let Err(e) = self.rebuild_matrices() {
            self.controller = previous;
            // The previous gains were regular: restoring them cannot fail.
            let _ = self.rebuild_matrices();
            return Err(e);
        }
        self.refresh_vehicle_accelerations();
        Ok(())
    }

    /// The law's matrices and their inverses; an error (and nothing changed) when [m_v] or
    /// K_eq is singular for the gains in force.
    fn rebuild_matrices(&mut self) -> Result<(), ConfigError> {
        let (m, c, k) = self.model.vehicle.matrices(&self.controller);
        let k_eq = equivalent_stiffness(&self.model.newmark, &m, &c, &k);
        let singular = || {
            ConfigError::new(
                "control",
                format!("Kp = {}, Ki = {}", self.controller.kp, self.controller.ki),
                "gains for which the vehicle's mass matrix and equivalent stiffness are regular",
            )
        };
        let m_inv = inverse(&m).ok_or_else(singular)?;
        let k_eq_inv = inverse(&k_eq).ok_or_else(singular)?;
        (self.m, self.c, self.k, self.m_inv, self.k_eq_inv) = (m, c, k, m_inv, k_eq_inv);
        Ok(())
    }

    /// Simulated time t (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken so far.
    pub fn steps_taken(&self) -> usize {
        self.step_index
    }

    /// Current status.
    pub fn status(&self) -> Status {
        self.status
    }

    /// Whether the run is over: failed, or the passage complete (t >= t_end).
    pub fn is_done(&self) -> bool {
        self.status != Status::Ok || self.step_index >= self.model.steps
    }

    /// Whether the passage is complete without failure.
    pub fn is_complete(&self) -> bool {
        self.status == Status::Ok && self.step_index >= self.model.steps
    }

    /// Position of the first vehicle v t (m).
    pub fn lead_position(&self) -> f64 {
        self.model.speed * self.time
    }

    /// Mid-span deflection u_d(L/2) (m), positive downward.
    pub fn mid_span_deflection(&self) -> f64 {
        self.model.guideway.mid_span(&self.q)
    }

    /// Mid-span acceleration (m/s^2).
    pub fn mid_span_acceleration(&self) -> f64 {
        self.model.guideway.mid_span(&self.qdd)
    }

    /// Modal coordinates q_n (m).
    pub fn modal_displacement(&self) -> &[f64] {
        &self.q
    }

    /// Guideway deflection u_d(x) (m) at any x in [0, L] by Eq. 13.
    pub fn deflection_at(&self, x: f64) -> f64 {
        if !(0.0..=self.model.guideway.length).contains(&x) {
            return 0.0;
        }
        let kx = std::f64::consts::PI * x / self.model.guideway.length;
        self.q
            .iter()
            .enumerate()
            .map(|(n, q)| q * ((n + 1) as f64 * kx).sin())
            .sum()
    }

    /// Levitation gap h_k = h0 + y1 - u_d(x_k) + r(x_k) (m) of vehicle k.
    pub fn gap(&self, k: usize) -> f64 {
        let c = &self.contact[k];
        self.model.vehicle.h0 + self.u[3 * k] - c.u + c.r
    }

    /// Car-body acceleration y2'' (m/s^2) of vehicle k, positive downward.
    pub fn car_body_acceleration(&self, k: usize) -> f64 {
        self.udd[3 * k + 1]
    }

    /// Flux error e = gamma0 - i/h (A/m) of vehicle k, Eq. 9.
    pub fn flux_error(&self, k: usize) -> f64 {
        self.u[3 * k + 2]
    }

    /// Coil current i = h gamma = h (gamma0 - e) (A) of vehicle k.
    pub fn current(&self, k: usize) -> f64 {
        self.gap(k) * (self.model.vehicle.gamma0 - self.flux_error(k))
    }

    /// Whether vehicle k is on the span.
    pub fn on_span(&self, k: usize) -> bool {
        self.on_span[k]
    }

    /// Magnet force on the guideway G_k (N) of vehicle k (p0 for the moving force).
    pub fn guideway_force(&self, k: usize) -> f64 {
        self.force[k]
    }

    /// Vehicle state (y1, y2, e) of vehicle k and its rates.
    pub fn vehicle_state(&self, k: usize) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let s = |v: &[f64]| [v[3 * k], v[3 * k + 1], v[3 * k + 2]];
        (s(&self.u), s(&self.ud), s(&self.udd))
    }

    /// The voltage corrections in force (V).
    pub fn voltage_correction(&self) -> &[f64] {
        &self.voltage
    }

    /// Coil voltage V_k = R0 h gamma + Gamma0 gamma' = R0 h gamma - Gamma0 e' (V), Eq. 8 with
    /// gamma = gamma0 - e; R0 i0 in static equilibrium.
    pub fn voltage(&self, k: usize) -> f64 {
        let v = &self.model.vehicle;
        let gamma = v.gamma0 - self.u[3 * k + 2];
        v.r0 * self.gap(k) * gamma - v.inductance * self.ud[3 * k + 2]
    }

    /// Whether vehicle k's coil amplifier is at its voltage limit.
    pub fn is_saturated(&self, k: usize) -> bool {
        self.saturation[k] != 0
    }

    /// Advance up to `n` steps (fewer if the run ends); returns the status.
    pub fn advance(&mut self, n: usize) -> Status {
        for _ in 0..n {
            if self.is_done() {
                break;
            }
            self.step();
        }
        self.status
    }

    /// Run to the end of the passage (or the first failure) and summarise.
    pub fn run_to_end(&mut self) -> Summary {
        while !self.is_done() {
            self.step();
        }
        self.summary()
    }

    /// The metrics so far.
    pub fn summary(&self) -> Summary {
        let has_gap = self.model.vehicle.model == VehicleModel::Maglev;
        let a_v_max = self.a_v_max.iter().copied().fold(0.0, f64::max);
        Summary {
            status: self.status,
            a_v_max,
            a_g_max: self.a_g_max,
            u_mid_max: self.u_mid_max,
            gap_min: has_gap.then_some(self.gap_min).filter(|x| x.is_finite()),
            gap_max: has_gap.then_some(self.gap_max).filter(|x| x.is_finite()),
            t_end: self.time,
            steps: self.step_index,
            mean_iterations: if self.step_index > 0 {
                self.iterations as f64 / self.step_index as f64
            } else {
                0.0
            },
            a_v_max_per_vehicle: self.a_v_max.clone(),
            a_v_max_first: self.a_v_max[0],
            a_v_max_last: self.a_v_max[self.model.count - 1],
            v_max_used: has_gap.then_some(self.v_max_used),
            saturated_fraction: if has_gap && self.step_index > 0 {
                self.saturated_steps as f64 / (self.step_index * self.model.count) as f64
            } else {
                0.0
            },
            comfort: self
                .history
                .as_ref()
                .and_then(|h| Comfort::of_history(h, self.model.newmark.dt)),
            failure: self.failure.clone(),
        }
    }

    /// One Newmark step t -> t + dt by the incremental-iterative scheme. Does nothing once the
    /// run has failed. Allocation-free.
    pub fn step(&mut self) -> Status {
        if self.status != Status::Ok {
            return self.status;
        }
        let model = Arc::clone(&self.model);
        let nm = model.newmark;
        let t1 = (self.step_index + 1) as f64 * nm.dt;
        for k in 0..model.count {
            self.was_on_span[k] = self.on_span[k];
            self.u_rate_old[k] = self.contact[k].u_rate;
        }
        self.locate_vehicles(&model, t1);
        // Predictor with zero increment (the i = 1 branch of Eq. 21).
        for n in 0..self.q.len() {
            (self.q1[n], self.qd1[n], self.qdd1[n]) =
                nm.predict(self.q[n], self.qd[n], self.qdd[n]);
        }
        for j in 0..self.u.len() {
            (self.u1[j], self.ud1[j], self.udd1[j]) =
                nm.predict(self.u[j], self.ud[j], self.udd[j]);
        }
        for (trial, r) in self.rail1.iter_mut().zip(&self.rail) {
            let (a, b, c) = nm.predict(r[0], r[1], r[2]);
            *trial = [a, b, c];
        }
        let tol2 = model.params.solver.tolerance.powi(2);
        let mut converged = false;
        let mut norm2 = 0.0;
        for _ in 0..model.params.solver.max_iterations {
            self.iterations += 1;
            self.update_contacts(&model, true);
            self.correct_rail_filter();
            norm2 = self.correct_vehicles(&model) + self.correct_guideway(&model);
            if !norm2.is_finite() {
                break;
            }
            if norm2 <= tol2 {
                converged = true;
                break;
            }
        }
        // Commit t + dt.
        std::mem::swap(&mut self.q, &mut self.q1);
        std::mem::swap(&mut self.qd, &mut self.qd1);
        std::mem::swap(&mut self.qdd, &mut self.qdd1);
        std::mem::swap(&mut self.u, &mut self.u1);
        std::mem::swap(&mut self.ud, &mut self.ud1);
        std::mem::swap(&mut self.udd, &mut self.udd1);
        std::mem::swap(&mut self.rail, &mut self.rail1);
        self.time = t1;
        self.step_index += 1;
        self.update_contacts(&model, false);
        self.apply_support_kinks(&model);
        self.apply_amplifier_limit();
        if !norm2.is_finite() {
            self.fail(
                Status::LevitationLost,
                None,
                "a state became non-finite".to_string(),
            );
        } else if !converged {
            self.fail(
                Status::NotConverged,
                None,
                format!(
                    "unbalance {:.3e} m/s^2 above tolerance {:.3e} after {} iterations",
                    norm2.sqrt(),
                    model.params.solver.tolerance,
                    model.params.solver.max_iterations
                ),
            );
        }
        if self.status == Status::Ok {
            self.observe(&model);
        }
        if self.history.is_some() {
            let mut h = self.history.take().unwrap_or_default();
            self.push_history_row(&mut h);
            self.history = Some(h);
        }
        self.status
    }

    fn fail(&mut self, status: Status, vehicle: Option<usize>, reason: String) {
        self.status = status;
        self.failure = Some(Failure {
            time: self.time,
            vehicle,
            reason,
        });
    }

    /// The law in force.
    pub fn law(&self) -> ControlLaw {
        self.controller.law
    }
}
