//! Observers of the committed steps: the running extremes (a small `Copy` record and the
//! per-vehicle maxima), the levitation check, the amplifier use, and the history recorder.

use super::{Model, Simulation};
use crate::metrics::{History, Status};
use crate::params::VehicleModel;

/// Running extremes and counters of a run so far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Maxima {
    /// Largest car-body acceleration |y2''| over all vehicles (m/s^2), a_v,max.
    pub a_v_max: f64,
    /// Largest mid-span acceleration |u_d''(L/2)| (m/s^2), a_g,max.
    pub a_g_max: f64,
    /// Largest mid-span deflection |u_d(L/2)| (m).
    pub u_mid_max: f64,
    /// Smallest gap h over all vehicles (m); +inf before any gap.
    pub gap_min: f64,
    /// Largest gap h over all vehicles (m); -inf before any gap.
    pub gap_max: f64,
    /// Largest |V| over the committed states (V).
    pub v_max_used: f64,
    /// Vehicle-steps with the amplifier at its limit.
    pub saturated_steps: usize,
    /// Vehicle-steps in which the gap guard acted (a non-zero guard voltage, `docs/model.md` 5.16).
    pub guarded_steps: usize,
    /// Electrical energy delivered to the magnets so far, sum_k int V_k i_k dt (J, trapezoid).
    pub energy: f64,
    /// Total magnet power sum_k V_k i_k at the last committed state (W).
    pub power: f64,
    /// Sum over vehicles and committed states of (V_k - R0 i0)^2 (V^2), and the count of terms.
    pub voltage_deviation_sq: f64,
    /// Number of (vehicle, state) voltage samples in `voltage_deviation_sq`.
    pub voltage_samples: usize,
    /// Iterations of the incremental-iterative scheme summed over the steps.
    pub iterations: usize,
    /// Sum over vehicles and committed states (from the third on) of the squared sensed rail
    /// acceleration (m^2/s^4), the second time difference of rho = y1 - (h - h0)
    /// ([`Maxima::roughness_index`]).
    pub rail_acceleration_sq: f64,
    /// Number of (vehicle, state) terms in `rail_acceleration_sq`.
    pub rail_acceleration_samples: usize,
    /// Committed states whose sensed rail positions have been observed (t = 0 included).
    pub rail_states: usize,
    /// Largest |y2''| over the vehicles at the last committed state (m/s^2); 0 at t = 0.
    pub a_v_now: f64,
    /// Largest gap deviation |h - h0| over the vehicles at the last committed state (m); 0 at
    /// t = 0 and without a gap.
    pub gap_deviation_now: f64,
}

impl Maxima {
    /// The roughness index (m/s^2): the RMS over the vehicles and the committed states so far
    /// of the second time difference of the rail position every magnet senses,
    /// rho_k = y1_k - (h_k - h0) (accelerometer-integrated magnet position less the measured
    /// gap deviation: the rail surface u_d(x_k) - r(x_k) under the magnet, positive down),
    /// (rho_k(t) - 2 rho_k(t - dt) + rho_k(t - 2 dt)) / dt^2. On a rigid rail it is v^2 r'' as
    /// a sampled sensor sees it; the control law moves it only through the span's
    /// deflection (`docs/model.md` 5.10). 0 before the third state.
    pub fn roughness_index(&self) -> f64 {
        if self.rail_acceleration_samples == 0 {
            0.0
        } else {
            (self.rail_acceleration_sq / self.rail_acceleration_samples as f64).sqrt()
        }
    }

    /// The share of `steps` steps of `vehicles` vehicles that the gap guard held (0 before a
    /// step).
    pub fn guarded_fraction(&self, steps: usize, vehicles: usize) -> f64 {
        if steps == 0 {
            0.0
        } else {
            self.guarded_steps as f64 / (steps * vehicles) as f64
        }
    }

    /// One vehicle's coil voltage `volts` (V) and current `current` (A) at a committed state:
    /// the largest |V|, the squared deviation from the nominal `nominal` = R0 i0 (V), the
    /// saturated count; returns its power V i (W), which the caller sums over the vehicles.
    #[inline]
    fn observe_voltage(&mut self, volts: f64, current: f64, nominal: f64, saturated: bool) -> f64 {
        self.v_max_used = self.v_max_used.max(volts.abs());
        self.voltage_deviation_sq += (volts - nominal).powi(2);
        if saturated {
            self.saturated_steps += 1;
        }
        volts * current
    }

    /// The vehicles' total power `power` (W) at a committed state of `vehicles` voltage
    /// samples, and the energy over the step dt (s) before it by the trapezoid (none at t = 0).
    #[inline]
    fn observe_power(&mut self, power: f64, vehicles: usize, dt: Option<f64>) {
        self.voltage_samples += vehicles;
        if let Some(dt) = dt {
            self.energy += 0.5 * dt * (self.power + power);
        }
        self.power = power;
    }
}

impl Default for Maxima {
    fn default() -> Maxima {
        Maxima {
            a_v_max: 0.0,
            a_g_max: 0.0,
            u_mid_max: 0.0,
            gap_min: f64::INFINITY,
            gap_max: f64::NEG_INFINITY,
            v_max_used: 0.0,
            saturated_steps: 0,
            guarded_steps: 0,
            energy: 0.0,
            power: 0.0,
            voltage_deviation_sq: 0.0,
            voltage_samples: 0,
            iterations: 0,
            rail_acceleration_sq: 0.0,
            rail_acceleration_samples: 0,
            rail_states: 0,
            a_v_now: 0.0,
            gap_deviation_now: 0.0,
        }
    }
}

/// The roughness index over the last W metres the train ran (`control.roughness_window`,
/// `docs/model.md` 5.10): a ring of the last ceil(W / (v dt)) committed states' sums of the
/// squared sensed rail accelerations over the vehicles, and their counts. The running sums
/// are recomputed from the ring each time it wraps, so no round-off accumulates.
#[derive(Debug, Clone, Default)]
pub(super) struct RoughnessWindow {
    /// Sum over the vehicles of a^2 (m^2/s^4) per state of the window, oldest overwritten.
    squares: Vec<f64>,
    /// Number of terms of each entry of `squares`.
    terms: Vec<u32>,
    /// The entry the next state overwrites.
    head: usize,
    /// Sum of `squares` (m^2/s^4) and of `terms`.
    sum: f64,
    count: u64,
}

impl RoughnessWindow {
    /// The states of a window of W = `window` metres at `speed` (m/s) and steps of `dt` (s):
    /// ceil(W / (v dt)), 0 for W = 0.
    pub fn states(window: f64, speed: f64, dt: f64) -> usize {
        (window / (speed * dt)).ceil() as usize
    }

    /// The number of states the window holds.
    pub fn len(&self) -> usize {
        self.squares.len()
    }

    /// Hold `states` states from now on, emptied; the buffers grow only beyond their capacity
    /// (a reset at another speed allocates nothing once the longest window was held).
    pub fn resize(&mut self, states: usize) {
        self.squares.resize(states, 0.0);
        self.terms.resize(states, 0);
        self.clear();
    }

    /// Whether a window is kept (W > 0).
    pub fn is_on(&self) -> bool {
        !self.squares.is_empty()
    }

    fn clear(&mut self) {
        self.squares.iter_mut().for_each(|a| *a = 0.0);
        self.terms.iter_mut().for_each(|n| *n = 0);
        (self.head, self.sum, self.count) = (0, 0.0, 0);
    }

    /// One committed state's sum of squares `squares` of `terms` terms.
    fn push(&mut self, squares: f64, terms: u32) {
        if !self.is_on() {
            return;
        }
        let i = self.head;
        self.sum += squares - self.squares[i];
        self.count = self.count + u64::from(terms) - u64::from(self.terms[i]);
        (self.squares[i], self.terms[i]) = (squares, terms);
        self.head = (i + 1) % self.squares.len();
        if self.head == 0 {
            self.sum = self.squares.iter().sum();
        }
    }

    /// The RMS over the window (m/s^2); 0 without terms.
    pub fn index(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            (self.sum.max(0.0) / self.count as f64).sqrt()
        }
    }
}

/// What the observers keep: the extremes, the per-vehicle a_v,max, the optional history.
#[derive(Debug, Clone, Default)]
pub(super) struct Observer {
    pub maxima: Maxima,
    /// The roughness index over the last W metres ([`RoughnessWindow`]).
    pub window: RoughnessWindow,
    /// Largest |y2''| of each vehicle (m/s^2).
    pub a_v_max: Vec<f64>,
    /// The sensed rail position rho_k (m) of each vehicle at the last two committed states,
    /// latest first (the roughness index's second difference).
    pub rail: Vec<[f64; 2]>,
    pub history: Option<History>,
}

impl Observer {
    pub fn new(n: usize) -> Observer {
        Observer {
            maxima: Maxima::default(),
            window: RoughnessWindow::default(),
            a_v_max: vec![0.0; n],
            rail: vec![[0.0; 2]; n],
            history: None,
        }
    }

    /// Forget everything observed, keeping the buffers (a recording history stays on, empty).
    pub fn reset(&mut self) {
        self.reset_extremes();
        if let Some(h) = &mut self.history {
            h.data.clear();
            h.window_start = 0;
        }
    }

    /// Start the window's observations (t = 0 after a run-in): the extremes and counters
    /// start over; the history goes on, its window starting at the row of t = 0 (the last
    /// recorded).
    pub fn reset_window(&mut self) {
        self.reset_extremes();
        if let Some(h) = &mut self.history {
            h.window_start = h.rows().saturating_sub(1);
        }
    }

    fn reset_extremes(&mut self) {
        self.maxima = Maxima::default();
        self.window.clear();
        self.a_v_max.iter_mut().for_each(|a| *a = 0.0);
    }

    /// Vehicle k's sensed rail position `rho` (m) at a committed state after `states` earlier
    /// ones: its second time difference (times `inv_dt2` = 1/dt^2) into the roughness index;
    /// returns its square (m^2/s^4; 0 before the third state).
    #[inline]
    fn observe_rail(&mut self, k: usize, rho: f64, states: usize, inv_dt2: f64) -> f64 {
        let [last, before] = self.rail[k];
        self.rail[k] = [rho, last];
        if states >= 2 {
            let a = (rho - 2.0 * last + before) * inv_dt2;
            self.maxima.rail_acceleration_sq += a * a;
            self.maxima.rail_acceleration_samples += 1;
            a * a
        } else {
            0.0
        }
    }

    /// The roughness index as the train measures it (m/s^2): over the last W metres with a
    /// window, else over the whole passage so far ([`Maxima::roughness_index`]).
    pub fn roughness_index(&self) -> f64 {
        if self.window.is_on() {
            self.window.index()
        } else {
            self.maxima.roughness_index()
        }
    }
}

/// Why levitation was lost at a gap `h` (m) out of (0, 2 h0), `when` appended (" in the
/// run-in" or nothing).
fn gap_lost(h: f64, h0: f64, when: &str) -> String {
    if h.is_finite() {
        format!("gap {h:.5} m left (0, {:.5}) m{when}", 2.0 * h0)
    } else {
        format!("gap became non-finite{when}")
    }
}

impl Simulation {
    /// The state at t = 0: the gap extremes, the sensed rail positions and the coil voltages
    /// (left in the workspace by [`Simulation::apply_amplifier_limit`]).
    pub(super) fn observe_start(&mut self) {
        let v = &self.model.vehicle;
        let (maglev, h0, nominal) = (v.model == VehicleModel::Maglev, v.h0, v.r0 * v.i0);
        let inv_dt2 = 1.0 / (self.model.newmark.dt * self.model.newmark.dt);
        let states = self.observer.maxima.rail_states;
        let mut power = 0.0;
        let mut squares = 0.0;
        for k in 0..self.model.count {
            let h = self.gap(k);
            let d = &self.state.vehicles[k];
            let obs = &mut self.observer;
            squares += obs.observe_rail(k, d.u[0] - (h - h0), states, inv_dt2);
            if maglev {
                let m = &mut obs.maxima;
                m.gap_min = m.gap_min.min(h);
                m.gap_max = m.gap_max.max(h);
                let current = h * (v.gamma0 - d.u[2]);
                let saturated = self.state.saturation[k] != 0;
                power += m.observe_voltage(self.work.volts[k], current, nominal, saturated);
            }
        }
        let terms = if states >= 2 {
            self.model.count as u32
        } else {
            0
        };
        self.observer.window.push(squares, terms);
        let m = &mut self.observer.maxima;
        m.rail_states += 1;
        if maglev {
            m.observe_power(power, self.model.count, None);
        }
    }

    /// Observe the committed state after a step: the running maxima, the roughness index, the
    /// coil voltages and energy, and the levitation check, in one pass over the vehicles (the
    /// gap computed once per vehicle). A gap outside (0, 2 h0) fails the run at the first such
    /// vehicle: the gap extremes keep the vehicles before it, and the voltages of this state
    /// are not observed.
    pub(super) fn observe(&mut self, model: &Model) {
        let v = &model.vehicle;
        let (maglev, h0, nominal) = (v.model == VehicleModel::Maglev, v.h0, v.r0 * v.i0);
        let inv_dt2 = 1.0 / (model.newmark.dt * model.newmark.dt);
        let states = self.observer.maxima.rail_states;
        // The voltage observations of this state, committed only if no vehicle lost
        // levitation (each accumulator summed in the order of the vehicles).
        let mut volts = self.observer.maxima;
        let mut power = 0.0;
        let (mut a_v_now, mut gap_deviation_now) = (0.0f64, 0.0f64);
        let mut lost = None;
        let mut squares = 0.0;
        for k in 0..model.count {
            let h = self.gap(k);
            let d = &self.state.vehicles[k];
            let obs = &mut self.observer;
            squares += obs.observe_rail(k, d.u[0] - (h - h0), states, inv_dt2);
            let a = d.udd[1].abs();
            if a > obs.a_v_max[k] {
                obs.a_v_max[k] = a;
            }
            obs.maxima.a_v_max = obs.maxima.a_v_max.max(a);
            a_v_now = a_v_now.max(a);
            if !maglev || lost.is_some() {
                continue;
            }
            if !(h > 0.0 && h < 2.0 * h0) {
                lost = Some((k, h));
                continue;
            }
            let m = &mut obs.maxima;
            m.gap_min = m.gap_min.min(h);
            m.gap_max = m.gap_max.max(h);
            gap_deviation_now = gap_deviation_now.max((h - h0).abs());
            let current = h * (v.gamma0 - d.u[2]);
            let saturated = self.state.saturation[k] != 0;
            power += volts.observe_voltage(self.work.volts[k], current, nominal, saturated);
        }
        let obs = &mut self.observer;
        let terms = if states >= 2 { model.count as u32 } else { 0 };
        obs.window.push(squares, terms);
        obs.maxima.rail_states += 1;
        obs.maxima.a_v_now = a_v_now;
        obs.maxima.gap_deviation_now = gap_deviation_now;
        let g = &model.guideway;
        let m = &mut obs.maxima;
        let modal = &self.state.modal;
        for j in self.work.stepped.clone() {
            let r = g.span_range(j);
            m.a_g_max = m
                .a_g_max
                .max(g.mid_span_acceleration(j, &modal.qdd[r.clone()]).abs());
            m.u_mid_max = m.u_mid_max.max(g.mid_span(j, &modal.q[r]).abs());
        }
        if let Some((k, h)) = lost {
            self.fail(Status::LevitationLost, Some(k), gap_lost(h, h0, ""));
        } else if maglev {
            let m = &mut self.observer.maxima;
            (m.v_max_used, m.voltage_deviation_sq) = (volts.v_max_used, volts.voltage_deviation_sq);
            m.saturated_steps = volts.saturated_steps;
            m.observe_power(power, model.count, Some(model.newmark.dt));
        }
    }

    /// Observe a committed state of the run-in: what [`crate::RunIn`] reports (a_v,max and
    /// the gap extremes) and the levitation check, nothing of the window's indices.
    /// The values at the last committed state (`a_v_now`, `gap_deviation_now`) are kept too,
    /// for a caller stepping a handed-over run-in.
    pub(super) fn observe_run_in(&mut self, model: &Model) {
        let v = &model.vehicle;
        let (maglev, h0) = (v.model == VehicleModel::Maglev, v.h0);
        let (mut a_v_now, mut gap_deviation_now) = (0.0f64, 0.0f64);
        for k in 0..model.count {
            let a = self.state.vehicles[k].udd[1].abs();
            let obs = &mut self.observer;
            if a > obs.a_v_max[k] {
                obs.a_v_max[k] = a;
            }
            obs.maxima.a_v_max = obs.maxima.a_v_max.max(a);
            a_v_now = a_v_now.max(a);
            if !maglev {
                continue;
            }
            let h = self.gap(k);
            if !(h > 0.0 && h < 2.0 * h0) {
                self.fail(
                    Status::LevitationLost,
                    Some(k),
                    gap_lost(h, h0, " in the run-in"),
                );
                return;
            }
            let m = &mut self.observer.maxima;
            m.gap_min = m.gap_min.min(h);
            m.gap_max = m.gap_max.max(h);
            gap_deviation_now = gap_deviation_now.max((h - h0).abs());
        }
        let m = &mut self.observer.maxima;
        (m.a_v_now, m.gap_deviation_now) = (a_v_now, gap_deviation_now);
    }

    /// Append the current row (t, u_mid, a_mid, roughness index, then gap, y2'', e per
    /// vehicle) to the history.
    pub(super) fn record_row(&mut self) {
        let Some(mut h) = self.observer.history.take() else {
            return;
        };
        h.data.push(self.state.time);
        h.data.push(self.mid_span_deflection());
        h.data.push(self.mid_span_acceleration());
        h.data.push(self.observer.roughness_index());
        for k in 0..self.model.count {
            h.data.push(self.gap(k));
            h.data.push(self.car_body_acceleration(k));
            h.data.push(self.flux_error(k));
        }
        if h.guard_column {
            let held = self.state.guard_flux.iter().filter(|&&e| e != 0.0).count();
            h.data.push(held as f64);
        }
        self.observer.history = Some(h);
    }
}
