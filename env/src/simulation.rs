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
use crate::control::{Controller, OuterGains};
use crate::guideway::Guideway;
use crate::irregularity::Profile;
use crate::metrics::{Failure, History, Status, Summary};
use crate::params::{ConfigError, ControlLaw, IrregularityKind, Params, VehicleModel};
use crate::solver::Newmark;
use crate::vehicle::{inverse, mul, Mat3, Vehicle};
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
        sim.rebuild_matrices();
        sim.rebuild_rail_filter();
        sim.update_contacts_committed();
        sim.start_on_profile();
        sim.update_contacts_committed();
        sim.refresh_vehicle_accelerations();
        sim.observe_gaps();
        sim.observe_voltages();
        sim
    }

    /// Vehicles start in equilibrium on the irregularity under their start positions: each
    /// mass sits at -r(x_k(0)) and moves along the profile with -v r'(x_k(0)), so the gap is h0
    /// and its rate zero (no start-up transient). On a smooth guideway this is the rest state.
    fn start_on_profile(&mut self) {
        for k in 0..self.model.count {
            // The rail filter starts settled on the rail under the vehicle.
            let c = self.contact[k];
            let rate = c.u_rate - c.r_rate;
            let damping = self.rail_filter.map_or(0.0, |f| f[1]);
            self.rail[k] = [c.u - c.r, rate, -damping * rate];
        }
        let dofs: &[usize] = match self.model.vehicle.model {
            VehicleModel::Maglev => &[0, 1],
            VehicleModel::SprungMass => &[1],
            VehicleModel::MovingForce => &[],
        };
        for k in 0..self.model.count {
            let c = self.contact[k];
            for &i in dofs {
                self.u[3 * k + i] = -c.r;
                self.ud[3 * k + i] = -c.r_rate;
            }
        }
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
        self.controller.set_pi(&model.vehicle, kp, ki);
        self.rebuild_matrices();
        self.refresh_vehicle_accelerations();
        Ok(())
    }

    /// Set the voltage correction (V) of each vehicle, added to the control law's output from
    /// now on. A step dV in the coil voltage makes the flux rate jump: e' changes by
    /// -dV / Gamma0 (the integral of Eq. 10 across the step); current and gap stay continuous.
    pub fn set_voltage_correction(&mut self, volts: &[f64]) -> Result<(), ConfigError> {
        if volts.len() != self.model.count {
            return Err(ConfigError::new(
                "voltage",
                format!("{} values", volts.len()),
                format!("exactly {} values, one per vehicle", self.model.count),
            ));
        }
        if let Some(bad) = volts.iter().find(|x| !x.is_finite()) {
            return Err(ConfigError::new("voltage", bad, "finite numbers (V)"));
        }
        if self.model.vehicle.model != VehicleModel::Maglev {
            return Ok(());
        }
        for (k, &new) in volts.iter().enumerate() {
            let jump = new - self.voltage[k];
            if jump != 0.0 {
                self.step_voltage(k, jump);
                self.voltage[k] = new;
            }
        }
        self.apply_amplifier_limit();
        self.refresh_vehicle_accelerations();
        Ok(())
    }

    /// A step `jump` (V) in vehicle k's coil voltage: an impulse in V' of Eq. 10, so the flux
    /// rate jumps, e' -= jump / Gamma0 (`docs/model.md` 5.3). The caller re-derives the
    /// accelerations afterwards.
    fn step_voltage(&mut self, k: usize, jump: f64) {
        self.ud[3 * k + 2] -= jump / self.model.vehicle.inductance;
    }

    /// The rail filter rho_f'' + 2 zeta_f omega_f rho_f' + omega_f^2 rho_f = omega_f^2 rho,
    /// zeta_f = 1 / sqrt 2, integrated by the same Newmark rule (`docs/model.md` 5.4).
    fn rebuild_rail_filter(&mut self) {
        let nm = self.model.newmark;
        self.rail_filter = self
            .controller
            .rail_filter_frequency(self.model.speed)
            .filter(|_| self.model.vehicle.model == VehicleModel::Maglev)
            .map(|w| {
                let (stiffness, damping) = (w * w, std::f64::consts::SQRT_2 * w);
                [
                    stiffness,
                    damping,
                    1.0 / (nm.a0 + nm.a1 * damping + stiffness),
                ]
            });
    }

    /// Correct the trial rail filter of every vehicle to the rail under it (the filter is
    /// linear and driven by the guideway only: one correction solves it exactly).
    fn correct_rail_filter(&mut self) {
        let Some([stiffness, damping, k_eq_inv]) = self.rail_filter else {
            return;
        };
        let nm = self.model.newmark;
        for (r, c) in self.rail1.iter_mut().zip(&self.contact) {
            let rho = c.u - c.r;
            let unbalanced = stiffness * rho - (r[2] + damping * r[1] + stiffness * r[0]);
            let d = unbalanced * k_eq_inv;
            r[0] += d;
            r[1] += nm.a1 * d;
            r[2] += nm.a0 * d;
        }
    }

    fn rebuild_matrices(&mut self) {
        let (m, c, k) = self.model.vehicle.matrices(&self.controller);
        let k_eq = equivalent_stiffness(&self.model.newmark, &m, &c, &k);
        self.m = m;
        self.c = c;
        self.k = k;
        // Validated parameters make both matrices regular (masses and Gamma0 > 0).
        self.m_inv = inverse(&m).unwrap_or([[0.0; 3]; 3]);
        self.k_eq_inv = inverse(&k_eq).unwrap_or([[0.0; 3]; 3]);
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

    /// At the supports the guideway slope is discontinuous (rigid approach, deflected span), so
    /// the gap rate h' jumps by -(jump of du_d/dt along the vehicle) when a vehicle enters or
    /// leaves the span. The law's kd h' term then steps the coil voltage by kd dh'; as for any
    /// voltage step, e' jumps by -kd dh' / Gamma0 (`docs/model.md`, "Support kinks"). Without
    /// this impulse the velocity form would silently bias the voltage by kd dh'.
    fn apply_support_kinks(&mut self, model: &Model) {
        // The rail filter's rate is continuous: a filtered law sees no kink.
        let kd = if self.rail_filter.is_some() {
            0.0
        } else {
            self.controller.outer.kd
        };
        if kd == 0.0 || model.vehicle.model != VehicleModel::Maglev {
            return;
        }
        let mut changed = false;
        for k in 0..model.count {
            if self.on_span[k] != self.was_on_span[k] {
                let gap_rate_jump = -(self.contact[k].u_rate - self.u_rate_old[k]);
                self.step_voltage(k, kd * gap_rate_jump);
                changed = true;
            }
        }
        if changed {
            self.refresh_vehicle_accelerations();
        }
    }

    /// The coil amplifier (`docs/model.md` 5.6). A linear coil whose voltage passed the limit
    /// is put back on it by a voltage step (e' jumps, current and gap stay continuous) and held
    /// there: its e-row becomes the open coil, V' = 0, so every integrator of the velocity form
    /// stops (anti-windup by clamping). It is released, bumplessly, when the law's own V' points
    /// back inside the range. Re-derives the accelerations of the vehicles it changed.
    fn apply_amplifier_limit(&mut self) {
        if self.model.vehicle.model != VehicleModel::Maglev {
            return;
        }
        let limit = self.controller.v_max;
        let mut changed = false;
        for k in 0..self.model.count {
            let v = self.voltage(k);
            let side = self.saturation[k];
            if side == 0 {
                if v.abs() > limit {
                    self.saturation[k] = if v > 0.0 { 1 } else { -1 };
                    self.step_voltage(k, limit.copysign(v) - v);
                    changed = true;
                }
            } else {
                let target = limit * f64::from(side);
                if v != target {
                    self.step_voltage(k, target - v);
                    changed = true;
                }
                if self.law_voltage_rate(k) * f64::from(side) < 0.0 {
                    self.saturation[k] = 0;
                    changed = true;
                }
            }
        }
        if changed {
            self.refresh_vehicle_accelerations();
        }
    }

    /// The rate V' (V/s) that the control law would command for vehicle k at the committed
    /// state: the e-row of the law's equations minus that of the open coil.
    fn law_voltage_rate(&self, k: usize) -> f64 {
        let model = &self.model;
        let s = 3 * k..3 * k + 3;
        let (u, ud, udd) = (&self.u[s.clone()], &self.ud[s.clone()], &self.udd[s]);
        let f_law = self.pseudo_force(model, k, (u, ud), false, false);
        let f_open = self.pseudo_force(model, k, (u, ud), true, false);
        let mut rate = f_open[2] - f_law[2];
        for j in 0..3 {
            rate += (self.m[2][j] - self.m_sat[2][j]) * udd[j]
                + (self.c[2][j] - self.c_sat[2][j]) * ud[j]
                + (self.k[2][j] - self.k_sat[2][j]) * u[j];
        }
        rate
    }

    fn fail(&mut self, status: Status, vehicle: Option<usize>, reason: String) {
        self.status = status;
        self.failure = Some(Failure {
            time: self.time,
            vehicle,
            reason,
        });
    }

    /// Positions at time t, on-span flags and mode shapes under the vehicles.
    fn locate_vehicles(&mut self, model: &Model, t: f64) {
        let modes = model.guideway.modes();
        let length = model.guideway.length;
        for k in 0..model.count {
            let x = model.position(k, t);
            let on = (0.0..=length).contains(&x);
            self.on_span[k] = on;
            if on {
                let range = k * modes..(k + 1) * modes;
                model
                    .guideway
                    .shapes_at(x, &mut self.shape[range.clone()], &mut self.slope[range]);
            }
            let [r, dr, ddr] = model.profile.at(x);
            let c = &mut self.contact[k];
            c.r = r;
            c.r_rate = model.speed * dr;
            c.r_acc = model.speed * model.speed * ddr;
        }
    }

    fn update_contacts_committed(&mut self) {
        let model = Arc::clone(&self.model);
        self.locate_vehicles(&model, self.time);
        self.update_contacts(&model, false);
    }

    /// Guideway kinematics under each vehicle from the trial (or committed) modal state; for the
    /// committed state also the forces on the guideway (during the iteration
    /// [`Simulation::correct_vehicles`] sets them from the corrected vehicle state).
    fn update_contacts(&mut self, model: &Model, trial: bool) {
        let modes = model.guideway.modes();
        let v = model.speed;
        let (q, qd, qdd, u, ud) = if trial {
            (&self.q1, &self.qd1, &self.qdd1, &self.u1, &self.ud1)
        } else {
            (&self.q, &self.qd, &self.qdd, &self.u, &self.ud)
        };
        for k in 0..model.count {
            let c = &mut self.contact[k];
            if self.on_span[k] {
                let phi = &self.shape[k * modes..(k + 1) * modes];
                let dphi = &self.slope[k * modes..(k + 1) * modes];
                let (mut uu, mut ut, mut ux, mut utt, mut uxt, mut uxx) =
                    (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
                for n in 0..modes {
                    let kn = model.guideway.wavenumber[n];
                    uu += q[n] * phi[n];
                    ut += qd[n] * phi[n];
                    ux += q[n] * dphi[n];
                    utt += qdd[n] * phi[n];
                    uxt += qd[n] * dphi[n];
                    uxx -= q[n] * kn * kn * phi[n];
                }
                c.u = uu;
                c.u_rate = ut + v * ux;
                c.u_acc = utt + 2.0 * v * uxt + v * v * uxx;
            } else {
                c.u = 0.0;
                c.u_rate = 0.0;
                c.u_acc = 0.0;
            }
            if !trial {
                let s = 3 * k..3 * k + 3;
                self.force[k] = model.vehicle.guideway_force(
                    &u[s.clone()],
                    &ud[s],
                    c.u - c.r,
                    c.u_rate - c.r_rate,
                );
            }
        }
    }

    /// The pseudo-forces {f_vk} of Eq. 12e (as implemented, `docs/model.md` 4-5) for vehicle k
    /// at displacement `u`, velocity `ud`; `open` for a coil at its voltage limit (no law);
    /// `trial` to read the trial rail filter.
    #[inline]
    fn pseudo_force(
        &self,
        model: &Model,
        k: usize,
        (u, ud): (&[f64], &[f64]),
        open: bool,
        trial: bool,
    ) -> [f64; 3] {
        let v = &model.vehicle;
        let c = &self.contact[k];
        match v.model {
            VehicleModel::Maglev => {
                let (y1, e) = (u[0], u[2]);
                let (y1d, ed) = (ud[0], ud[2]);
                let none = OuterGains::default();
                let g = if open { &none } else { &self.controller.outer };
                let gap_dev = y1 - c.u + c.r;
                let gap_rate = y1d - c.u_rate + c.r_rate;
                let f1 = -v.p0 * (e / v.gamma0).powi(2);
                let coil = -v.r0 * (gap_dev * ed + gap_rate * e);
                let mut f3 = match (&self.rail_filter, open) {
                    // The law on the filtered rail rho_f: its terms kg rho_f' + kd rho_f''
                    // + kI rho_f; the coil's own back-emf sees the true gap.
                    (Some(_), false) => {
                        let r = if trial { &self.rail1[k] } else { &self.rail[k] };
                        v.r0 * v.gamma0 * (c.r_rate - c.u_rate)
                            + g.kg * r[1]
                            + g.kd * r[2]
                            + g.ki_gap * r[0]
                            + coil
                    }
                    _ => {
                        (v.r0 * v.gamma0 - g.kg) * (c.r_rate - c.u_rate)
                            - g.kd * (c.r_acc - c.u_acc)
                            - g.ki_gap * (c.r - c.u)
                            + coil
                    }
                };
                if g.ka != 0.0 {
                    f3 += g.ka * 2.0 * v.p0 / (v.m1 * v.gamma0 * v.gamma0) * e * ed;
                }
                [f1, 0.0, f3]
            }
            VehicleModel::SprungMass => {
                let (w, w_rate) = (c.u - c.r, c.u_rate - c.r_rate);
                [0.0, v.kv * w + v.cv * w_rate, 0.0]
            }
            VehicleModel::MovingForce => [0.0; 3],
        }
    }

    /// Equilibrium check and correction of every vehicle; returns its part of the squared
    /// acceleration-equivalent norm.
    fn correct_vehicles(&mut self, model: &Model) -> f64 {
        let nm = model.newmark;
        let e_to_length = model.vehicle.h0 / model.vehicle.gamma0;
        let mut norm2 = 0.0;
        for k in 0..model.count {
            let s = 3 * k..3 * k + 3;
            let open = self.saturation[k] != 0;
            let f = self.pseudo_force(
                model,
                k,
                (&self.u1[s.clone()], &self.ud1[s.clone()]),
                open,
                true,
            );
            let (m, c, kk, k_eq_inv) = if open {
                (&self.m_sat, &self.c_sat, &self.k_sat, &self.k_eq_inv_sat)
            } else {
                (&self.m, &self.c, &self.k, &self.k_eq_inv)
            };
            let (ma, cv, ku) = (
                mul(m, &self.udd1[s.clone()]),
                mul(c, &self.ud1[s.clone()]),
                mul(kk, &self.u1[s]),
            );
            let unbalanced = [
                f[0] - ma[0] - cv[0] - ku[0],
                f[1] - ma[1] - cv[1] - ku[1],
                f[2] - ma[2] - cv[2] - ku[2],
            ];
            let delta = mul(k_eq_inv, &unbalanced);
            for (i, d) in delta.iter().enumerate() {
                let j = 3 * k + i;
                self.u1[j] += d;
                self.ud1[j] += nm.a1 * d;
                self.udd1[j] += nm.a0 * d;
            }
            let scaled = [delta[0], delta[1], delta[2] * e_to_length];
            norm2 += scaled.iter().map(|d| (nm.a0 * d).powi(2)).sum::<f64>();
            // The force on the guideway at the corrected state.
            let c = &self.contact[k];
            let s = 3 * k..3 * k + 3;
            self.force[k] = model.vehicle.guideway_force(
                &self.u1[s.clone()],
                &self.ud1[s],
                c.u - c.r,
                c.u_rate - c.r_rate,
            );
        }
        norm2
    }

    /// Equilibrium check and correction of every guideway mode.
    fn correct_guideway(&mut self, model: &Model) -> f64 {
        let nm = model.newmark;
        let g = &model.guideway;
        let modes = g.modes();
        let scale = 2.0 / g.length;
        let mut norm2 = 0.0;
        for n in 0..modes {
            let mut p = 0.0;
            for k in 0..model.count {
                if self.on_span[k] {
                    p += self.force[k] * self.shape[k * modes + n];
                }
            }
            let unbalanced = scale * p
                - (g.mass * self.qdd1[n] + g.damping * self.qd1[n] + g.stiffness[n] * self.q1[n]);
            let d = unbalanced * self.beam_k_eq_inv[n];
            self.q1[n] += d;
            self.qd1[n] += nm.a1 * d;
            self.qdd1[n] += nm.a0 * d;
            norm2 += (nm.a0 * d).powi(2);
        }
        norm2
    }

    /// Re-derive the committed vehicle accelerations from the equations of motion,
    /// u'' = [m_v]^-1 (f - [c_v] u' - [k_v] u), at the current state (after a gain or voltage
    /// change, and at t = 0).
    fn refresh_vehicle_accelerations(&mut self) {
        let model = Arc::clone(&self.model);
        for k in 0..model.count {
            let s = 3 * k..3 * k + 3;
            let open = self.saturation[k] != 0;
            let f = self.pseudo_force(
                &model,
                k,
                (&self.u[s.clone()], &self.ud[s.clone()]),
                open,
                false,
            );
            let (m_inv, c, kk) = if open {
                (&self.m_inv_sat, &self.c_sat, &self.k_sat)
            } else {
                (&self.m_inv, &self.c, &self.k)
            };
            let (cv, ku) = (mul(c, &self.ud[s.clone()]), mul(kk, &self.u[s]));
            let rhs = [
                f[0] - cv[0] - ku[0],
                f[1] - cv[1] - ku[1],
                f[2] - cv[2] - ku[2],
            ];
            let a = mul(m_inv, &rhs);
            self.udd[3 * k..3 * k + 3].copy_from_slice(&a);
        }
    }

    fn observe_voltages(&mut self) {
        if self.model.vehicle.model != VehicleModel::Maglev {
            return;
        }
        for k in 0..self.model.count {
            self.v_max_used = self.v_max_used.max(self.voltage(k).abs());
            if self.saturation[k] != 0 {
                self.saturated_steps += 1;
            }
        }
    }

    fn observe_gaps(&mut self) {
        if self.model.vehicle.model != VehicleModel::Maglev {
            return;
        }
        for k in 0..self.model.count {
            let h = self.gap(k);
            self.gap_min = self.gap_min.min(h);
            self.gap_max = self.gap_max.max(h);
        }
    }

    /// Update the running maxima and check levitation.
    fn observe(&mut self, model: &Model) {
        for k in 0..model.count {
            let a = self.udd[3 * k + 1].abs();
            if a > self.a_v_max[k] {
                self.a_v_max[k] = a;
            }
        }
        let g = &model.guideway;
        self.a_g_max = self.a_g_max.max(g.mid_span(&self.qdd).abs());
        self.u_mid_max = self.u_mid_max.max(g.mid_span(&self.q).abs());
        if model.vehicle.model == VehicleModel::Maglev {
            let h0 = model.vehicle.h0;
            for k in 0..model.count {
                let h = self.gap(k);
                if !(h > 0.0 && h < 2.0 * h0) {
                    let reason = if h.is_finite() {
                        format!("gap {h:.5} m left (0, {:.5}) m", 2.0 * h0)
                    } else {
                        "gap became non-finite".to_string()
                    };
                    self.fail(Status::LevitationLost, Some(k), reason);
                    return;
                }
                self.gap_min = self.gap_min.min(h);
                self.gap_max = self.gap_max.max(h);
            }
            self.observe_voltages();
        }
    }

    fn push_history_row(&self, h: &mut History) {
        h.data.push(self.time);
        h.data.push(self.mid_span_deflection());
        h.data.push(self.mid_span_acceleration());
        for k in 0..self.model.count {
            h.data.push(self.gap(k));
            h.data.push(self.car_body_acceleration(k));
            h.data.push(self.flux_error(k));
        }
    }

    /// The law in force.
    pub fn law(&self) -> ControlLaw {
        self.controller.law
    }
}

/// K_eq = a0 [m_v] + a1 [c_v] + [k_v] (Eq. 20b).
fn equivalent_stiffness(nm: &Newmark, m: &Mat3, c: &Mat3, k: &Mat3) -> Mat3 {
    let mut k_eq = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            k_eq[i][j] = nm.a0 * m[i][j] + nm.a1 * c[i][j] + k[i][j];
        }
    }
    k_eq
}
