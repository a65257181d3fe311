//! Observation after each committed step: running maxima, levitation check, amplifier use
//! and history rows.

use super::{Model, Simulation};
use crate::metrics::{History, Status};
use crate::params::VehicleModel;

impl Simulation {
    pub(super) fn observe_voltages(&mut self) {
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

    pub(super) fn observe_gaps(&mut self) {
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
    pub(super) fn observe(&mut self, model: &Model) {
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

    pub(super) fn push_history_row(&self, h: &mut History) {
        h.data.push(self.time);
        h.data.push(self.mid_span_deflection());
        h.data.push(self.mid_span_acceleration());
        for k in 0..self.model.count {
            h.data.push(self.gap(k));
            h.data.push(self.car_body_acceleration(k));
            h.data.push(self.flux_error(k));
        }
    }
}
