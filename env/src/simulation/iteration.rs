//! The partitioned iteration of one step: guideway kinematics under the vehicles, the
//! pseudo-forces, and the Newmark corrections of the vehicles and the guideway modes.

use super::{Model, Simulation};
use crate::control::OuterGains;
use crate::params::VehicleModel;
use crate::solver::Newmark;
use crate::vehicle::{mul, Mat3};
use std::sync::Arc;

impl Simulation {
    /// Positions at time t, on-span flags and mode shapes under the vehicles.
    pub(super) fn locate_vehicles(&mut self, model: &Model, t: f64) {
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

    pub(super) fn update_contacts_committed(&mut self) {
        let model = Arc::clone(&self.model);
        self.locate_vehicles(&model, self.time);
        self.update_contacts(&model, false);
    }

    /// Guideway kinematics under each vehicle from the trial (or committed) modal state; for the
    /// committed state also the forces on the guideway (during the iteration
    /// [`Simulation::correct_vehicles`] sets them from the corrected vehicle state).
    pub(super) fn update_contacts(&mut self, model: &Model, trial: bool) {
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
    pub(super) fn pseudo_force(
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
    pub(super) fn correct_vehicles(&mut self, model: &Model) -> f64 {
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
    pub(super) fn correct_guideway(&mut self, model: &Model) -> f64 {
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
    pub(super) fn refresh_vehicle_accelerations(&mut self) {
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
}

/// K_eq = a0 [m_v] + a1 [c_v] + [k_v] (Eq. 20b).
pub(super) fn equivalent_stiffness(nm: &Newmark, m: &Mat3, c: &Mat3, k: &Mat3) -> Mat3 {
    let mut k_eq = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            k_eq[i][j] = nm.a0 * m[i][j] + nm.a1 * c[i][j] + k[i][j];
        }
    }
    k_eq
}
