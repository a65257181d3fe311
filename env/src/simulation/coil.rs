//! The coil: voltage steps and corrections, the support kinks, the rail filter and the
//! amplifier limit, and the start on the irregularity profile.

use super::{Model, Simulation};
use crate::params::{ConfigError, VehicleModel};

impl Simulation {
    /// Vehicles start in equilibrium on the irregularity under their start positions: each
    /// mass sits at -r(x_k(0)) and moves along the profile with -v r'(x_k(0)), so the gap is h0
    /// and its rate zero (no start-up transient). On a smooth guideway this is the rest state.
    pub(super) fn start_on_profile(&mut self) {
        for k in 0..self.model.count {
            // The rail filter starts settled on the rail under the vehicle.
            let c = self.work.contact[k];
            let rate = c.u_rate - c.r_rate;
            let damping = self.rail_filter.map_or(0.0, |f| f[1]);
            self.state.rail[k] = [c.u - c.r, rate, -damping * rate];
        }
        let dofs: &[usize] = match self.model.vehicle.model {
            VehicleModel::Maglev => &[0, 1],
            VehicleModel::SprungMass => &[1],
            VehicleModel::MovingForce => &[],
        };
        for k in 0..self.model.count {
            let c = self.work.contact[k];
            let d = &mut self.state.vehicles[k];
            for &i in dofs {
                d.u[i] = -c.r;
                d.ud[i] = -c.r_rate;
            }
        }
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
            self.correct_voltage(k, new);
        }
        self.apply_amplifier_limit();
        self.refresh_vehicle_accelerations();
        Ok(())
    }

    /// Put vehicle k's voltage correction at `new` (V) by a voltage step of the difference. The
    /// caller applies the amplifier limit and re-derives the accelerations afterwards.
    pub(super) fn correct_voltage(&mut self, k: usize, new: f64) {
        let jump = new - self.state.voltage[k];
        if jump != 0.0 {
            self.step_voltage(k, jump);
            self.state.voltage[k] = new;
        }
    }

    /// A step `jump` (V) in vehicle k's coil voltage: an impulse in V' of Eq. 10, so the flux
    /// rate jumps, e' -= jump / Gamma0 (`docs/model.md` 5.3). The caller re-derives the
    /// accelerations afterwards.
    pub(super) fn step_voltage(&mut self, k: usize, jump: f64) {
        self.state.vehicles[k].ud[2] -= jump / self.model.vehicle.inductance;
    }

    /// The rail filter rho_f'' + 2 zeta_f omega_f rho_f' + omega_f^2 rho_f = omega_f^2 rho,
    /// zeta_f = 1 / sqrt 2, integrated by the same Newmark rule (`docs/model.md` 5.4).
    pub(super) fn rebuild_rail_filter(&mut self) {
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

    /// The committed rail filter's acceleration from its equation at its position and rate
    /// (after its frequency changed): rho_f'' = omega_f^2 (rho - rho_f) - 2 zeta_f omega_f rho_f'.
    pub(super) fn settle_rail_filter_acceleration(&mut self) {
        let Some([stiffness, damping, _]) = self.rail_filter else {
            return;
        };
        for (r, c) in self.state.rail.iter_mut().zip(&self.work.contact) {
            r[2] = stiffness * (c.u - c.r - r[0]) - damping * r[1];
        }
    }

    /// Correct the trial rail filter of the vehicles before `active` to the rail under them
    /// (the filter is linear and driven by the guideway only: one correction solves it
    /// exactly).
    pub(super) fn correct_rail_filter(&mut self, active: usize) {
        let Some([stiffness, damping, k_eq_inv]) = self.rail_filter else {
            return;
        };
        let nm = self.model.newmark;
        for (r, c) in self.work.rail[..active].iter_mut().zip(&self.work.contact) {
            let rho = c.u - c.r;
            let unbalanced = stiffness * rho - (r[2] + damping * r[1] + stiffness * r[0]);
            let d = unbalanced * k_eq_inv;
            r[0] += d;
            r[1] += nm.a1 * d;
            r[2] += nm.a0 * d;
        }
    }

    /// At the supports the guideway slope is discontinuous (rigid approach, deflected span), so
    /// the gap rate h' jumps by -(jump of du_d/dt along the vehicle) when a vehicle enters or
    /// leaves the span. The law's kd h' term then steps the coil voltage by kd dh'; as for any
    /// voltage step, e' jumps by -kd dh' / Gamma0 (`docs/model.md`, "Support kinks"). Without
    /// this impulse the velocity form would silently bias the voltage by kd dh'.
    pub(super) fn apply_support_kinks(&mut self, model: &Model) {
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
            let w = &self.work;
            if w.span[k] != w.was_span[k] {
                let gap_rate_jump = -(w.contact[k].u_rate - w.u_rate_old[k]);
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
    /// back inside the range. Re-derives the accelerations of the vehicles it changed, and
    /// leaves every coil voltage in the workspace for the observers.
    pub(super) fn apply_amplifier_limit(&mut self) {
        self.limit_amplifiers(self.model.count);
    }

    /// [`Simulation::apply_amplifier_limit`] for the vehicles before `active`; those behind
    /// are at rest ([`Simulation::resting_from`]) and keep the voltage they had.
    pub(super) fn limit_amplifiers(&mut self, active: usize) {
        if self.model.vehicle.model != VehicleModel::Maglev {
            return;
        }
        let limit = self.controller.v_max;
        let mut changed = false;
        for k in 0..active {
            let v = self.voltage(k);
            self.work.volts[k] = v;
            let side = self.state.saturation[k];
            if side == 0 {
                if v.abs() > limit {
                    self.state.saturation[k] = if v > 0.0 { 1 } else { -1 };
                    self.step_voltage(k, limit.copysign(v) - v);
                    self.work.volts[k] = self.voltage(k);
                    changed = true;
                }
            } else {
                let target = limit * f64::from(side);
                if v != target {
                    self.step_voltage(k, target - v);
                    self.work.volts[k] = self.voltage(k);
                    changed = true;
                }
                if self.law_voltage_rate(k) * f64::from(side) < 0.0 {
                    self.state.saturation[k] = 0;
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
    pub(super) fn law_voltage_rate(&self, k: usize) -> f64 {
        let d = &self.state.vehicles[k];
        let f_law = self.committed_pseudo_force(k, false);
        let f_open = self.committed_pseudo_force(k, true);
        let (law, open) = (&self.law, &self.law_sat);
        let mut rate = f_open[2] - f_law[2];
        for j in 0..3 {
            rate += (law.m[2][j] - open.m[2][j]) * d.udd[j]
                + (law.c[2][j] - open.c[2][j]) * d.ud[j]
                + (law.k[2][j] - open.k[2][j]) * d.u[j];
        }
        rate
    }
}
