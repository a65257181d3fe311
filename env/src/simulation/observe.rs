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
            energy: 0.0,
            power: 0.0,
            voltage_deviation_sq: 0.0,
            voltage_samples: 0,
            iterations: 0,
            rail_acceleration_sq: 0.0,
            rail_acceleration_samples: 0,
            rail_states: 0,
        }
    }
}

/// What the observers keep: the extremes, the per-vehicle a_v,max, the optional history.
#[derive(Debug, Clone, Default)]
pub(super) struct Observer {
    pub maxima: Maxima,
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
            a_v_max: vec![0.0; n],
            rail: vec![[0.0; 2]; n],
            history: None,
        }
    }

    /// Forget everything observed, keeping the buffers (a recording history stays on, empty).
    pub fn reset(&mut self) {
        self.maxima = Maxima::default();
        self.a_v_max.iter_mut().for_each(|a| *a = 0.0);
        if let Some(h) = &mut self.history {
            h.data.clear();
        }
    }
}

impl Simulation {
    /// The coil voltages' extremes, the amplifier's use and the electrical energy, from the
    /// voltages that [`Simulation::apply_amplifier_limit`] left in the workspace. `first` at
    /// t = 0 (no energy interval yet).
    pub(super) fn observe_voltages(&mut self, first: bool) {
        if self.model.vehicle.model != VehicleModel::Maglev {
            return;
        }
        let v = &self.model.vehicle;
        let nominal = v.r0 * v.i0;
        let mut power = 0.0;
        for k in 0..self.model.count {
            let volts = self.work.volts[k];
            let current = self.gap(k) * (v.gamma0 - self.state.vehicles[k].u[2]);
            power += volts * current;
            let m = &mut self.observer.maxima;
            m.v_max_used = m.v_max_used.max(volts.abs());
            m.voltage_deviation_sq += (volts - nominal).powi(2);
            if self.state.saturation[k] != 0 {
                m.saturated_steps += 1;
            }
        }
        let m = &mut self.observer.maxima;
        m.voltage_samples += self.model.count;
        if !first {
            m.energy += 0.5 * self.model.newmark.dt * (m.power + power);
        }
        m.power = power;
    }

    /// The sensed rail position rho_k = y1_k - (h_k - h0) of every vehicle at the committed
    /// state, and its second time difference into the roughness index
    /// ([`Maxima::roughness_index`]).
    pub(super) fn observe_rail(&mut self) {
        let h0 = self.model.vehicle.h0;
        let inv_dt2 = 1.0 / (self.model.newmark.dt * self.model.newmark.dt);
        let states = self.observer.maxima.rail_states;
        for k in 0..self.model.count {
            let rho = self.state.vehicles[k].u[0] - (self.gap(k) - h0);
            let obs = &mut self.observer;
            let [last, before] = obs.rail[k];
            if states >= 2 {
                let a = (rho - 2.0 * last + before) * inv_dt2;
                obs.maxima.rail_acceleration_sq += a * a;
                obs.maxima.rail_acceleration_samples += 1;
            }
            obs.rail[k] = [rho, last];
        }
        self.observer.maxima.rail_states += 1;
    }

    pub(super) fn observe_gaps(&mut self) {
        if self.model.vehicle.model != VehicleModel::Maglev {
            return;
        }
        for k in 0..self.model.count {
            let h = self.gap(k);
            let m = &mut self.observer.maxima;
            m.gap_min = m.gap_min.min(h);
            m.gap_max = m.gap_max.max(h);
        }
    }

    /// Update the running maxima and check levitation.
    pub(super) fn observe(&mut self, model: &Model) {
        self.observe_rail();
        let obs = &mut self.observer;
        for (peak, d) in obs.a_v_max.iter_mut().zip(&self.state.vehicles) {
            let a = d.udd[1].abs();
            if a > *peak {
                *peak = a;
            }
            obs.maxima.a_v_max = obs.maxima.a_v_max.max(a);
        }
        let g = &model.guideway;
        let m = &mut obs.maxima;
        m.a_g_max = m
            .a_g_max
            .max(g.mid_span_acceleration(&self.state.modal.qdd).abs());
        m.u_mid_max = m.u_mid_max.max(g.mid_span(&self.state.modal.q).abs());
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
                let m = &mut self.observer.maxima;
                m.gap_min = m.gap_min.min(h);
                m.gap_max = m.gap_max.max(h);
            }
            self.observe_voltages(false);
        }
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
        h.data.push(self.observer.maxima.roughness_index());
        for k in 0..self.model.count {
            h.data.push(self.gap(k));
            h.data.push(self.car_body_acceleration(k));
            h.data.push(self.flux_error(k));
        }
        self.observer.history = Some(h);
    }
}
