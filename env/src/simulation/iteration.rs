//! The partitioned iteration of one step: the rail under the vehicles, and the Newmark
//! corrections of the vehicles and of the guideway modes.

use super::workspace::OFF_LINE;
use super::{Model, Simulation};
use crate::control::equations::pseudo_force;
use crate::control::OuterGains;
use crate::solver::Newmark;
use crate::vehicle::{mul, Mat3};

/// The outer gains of an open coil (at its voltage limit): none.
const OPEN_COIL: OuterGains = OuterGains {
    kg: 0.0,
    kd: 0.0,
    kv: 0.0,
    ka: 0.0,
    kb: 0.0,
    ki_gap: 0.0,
    ks: 0.0,
    kw: 0.0,
    ke: 0.0,
};

impl Simulation {
    /// Positions at time t, the span under each vehicle, mode shapes, settlement and
    /// irregularity under the vehicles.
    pub(super) fn locate_vehicles(&mut self, model: &Model, t: f64) {
        let g = &model.guideway;
        let modes = g.modes();
        let w = &mut self.work;
        w.on_span_list.clear();
        for k in 0..model.count {
            let x = model.position(k, t);
            let on = g.span_at(x);
            w.on_span[k] = on.is_some();
            w.span[k] = on.map_or(OFF_LINE, |(j, _)| j);
            let c = &mut w.contact[k];
            if let Some((j, local)) = on {
                w.on_span_list.push(k);
                let range = k * modes..(k + 1) * modes;
                g.shapes_on(
                    j,
                    local,
                    &mut w.shape[range.clone()],
                    &mut w.slope[range.clone()],
                    &mut w.curvature[range],
                );
                if g.is_settled() {
                    let [s, ds] = g.settlement_on(j, local);
                    w.settlement[k] = [s, model.speed * ds];
                }
            } else {
                (c.u, c.u_rate, c.u_acc) = (0.0, 0.0, 0.0);
            }
            let [r, dr, ddr] = model.profile.at(x);
            c.r = r;
            c.r_rate = model.speed * dr;
            c.r_acc = model.speed * model.speed * ddr;
        }
    }

    /// Locate the vehicles at the committed time and compute the rail and forces there.
    pub(super) fn update_contacts_committed(&mut self) {
        let model = std::sync::Arc::clone(&self.model);
        self.locate_vehicles(&model, self.state.time);
        self.update_contacts(&model, false);
    }

    /// Guideway kinematics under each vehicle on the line from the trial (or committed) modal
    /// state of its span, plus the static settlement there (off the line the rail is rigid:
    /// set by [`Simulation::locate_vehicles`]); for the committed state also the forces on
    /// the guideway (during the iteration [`Simulation::correct_vehicles`] sets them from the
    /// corrected vehicle state).
    pub(super) fn update_contacts(&mut self, model: &Model, trial: bool) {
        let g = &model.guideway;
        let modes = g.modes();
        let settled = g.is_settled();
        let w = &mut self.work;
        let modal = if trial { &w.modal } else { &self.state.modal };
        for &k in &w.on_span_list {
            let range = k * modes..(k + 1) * modes;
            let span = g.span_range(w.span[k]);
            let [u, u_rate, u_acc] = g.kinematics(
                (
                    &modal.q[span.clone()],
                    &modal.qd[span.clone()],
                    &modal.qdd[span],
                ),
                (
                    &w.shape[range.clone()],
                    &w.slope[range.clone()],
                    &w.curvature[range],
                ),
                model.speed,
            );
            let c = &mut w.contact[k];
            (c.u, c.u_rate, c.u_acc) = (u, u_rate, u_acc);
            if settled {
                let [s, s_rate] = w.settlement[k];
                (c.u, c.u_rate) = (c.u + s, c.u_rate + s_rate);
            }
        }
        if !trial {
            for (k, d) in self.state.vehicles.iter().enumerate() {
                let (rho, rho_rate) = w.contact[k].rail();
                w.force[k] = model.vehicle.guideway_force(&d.u, &d.ud, rho, rho_rate);
            }
        }
    }

    /// The outer gains, filtered rail and preview feed-forward rate that vehicle k's
    /// pseudo-force sees at the committed state ([`law_inputs`]).
    #[inline]
    fn law_inputs(&self, k: usize, open: bool) -> (&OuterGains, Option<&[f64; 3]>, f64) {
        let s = &self.state;
        law_inputs(
            open,
            &self.controller.outer,
            self.rail_filter.is_some(),
            &s.rail[k],
            s.feedforward_rate[k] - self.guard_flux_gain() * s.guard_flux[k],
        )
    }

    /// The law's gain G_k on the flux error e in its rate V' (V m/(A s)): the e-entry of its
    /// e-row stiffness less the open coil's (Ki for the PI laws, 0 for `lqr`). With the gap
    /// guard's flux reference e_g the law regulates e - e_g, which adds -G_k e_g to V'
    /// (`docs/model.md` 5.16).
    #[inline]
    pub(super) fn guard_flux_gain(&self) -> f64 {
        self.law.k[2][2] - self.law_sat.k[2][2]
    }

    /// The pseudo-force of vehicle k at its committed state, `open` for the open coil.
    pub(super) fn committed_pseudo_force(&self, k: usize, open: bool) -> [f64; 3] {
        let d = &self.state.vehicles[k];
        let (g, filtered, feedforward) = self.law_inputs(k, open);
        pseudo_force(
            &self.model.vehicle,
            (&d.u, &d.ud),
            &self.work.contact[k],
            g,
            filtered,
            feedforward,
        )
    }

    /// Equilibrium check and correction of the vehicles before `active` (those behind are at
    /// rest, [`Simulation::resting_from`]); returns their part of the squared
    /// acceleration-equivalent norm. In the first iteration the unbalanced force is
    /// f - ([m_v] u'' + [c_v] u' + [k_v] u) at the trial state (Eq. 21c-d). A correction
    /// du = K_eq^-1 (f - L) makes the linear part L equal to that f (L grows by K_eq du), so in
    /// later iterations the unbalance is f(new) - f(previous), with no matrix products
    /// (`docs/model.md` 7; the same equations, rounded differently).
    pub(super) fn correct_vehicles(&mut self, model: &Model, active: usize, first: bool) -> f64 {
        let nm = model.newmark;
        let v = &model.vehicle;
        let e_to_length = v.h0 * v.inv_gamma0;
        let (outer, filter) = (&self.controller.outer, self.rail_filter.is_some());
        let flux_gain = self.guard_flux_gain();
        let (law_linear, law_open) = (&self.law, &self.law_sat);
        let w = &mut self.work;
        let rows = w.vehicles[..active]
            .iter_mut()
            .zip(&w.contact)
            .zip(&w.rail)
            .zip(w.feedforward_rate.iter().zip(&self.state.guard_flux))
            .zip(&mut w.pseudo_force)
            .zip(&mut w.force)
            .zip(&self.state.saturation);
        let mut norm2 = 0.0;
        for ((((((d, c), rail), (feedforward, e_g)), before), force), saturation) in rows {
            let open = *saturation != 0;
            let rate = *feedforward - flux_gain * e_g;
            let (g, filtered, feedforward) = law_inputs(open, outer, filter, rail, rate);
            let f = pseudo_force(v, (&d.u, &d.ud), c, g, filtered, feedforward);
            let law = if open { law_open } else { law_linear };
            let unbalanced = if first {
                let (ma, cv, ku) = (mul(&law.m, &d.udd), mul(&law.c, &d.ud), mul(&law.k, &d.u));
                [
                    f[0] - ma[0] - cv[0] - ku[0],
                    f[1] - ma[1] - cv[1] - ku[1],
                    f[2] - ma[2] - cv[2] - ku[2],
                ]
            } else {
                [f[0] - before[0], f[1] - before[1], f[2] - before[2]]
            };
            *before = f;
            let delta = mul(&law.k_eq_inv, &unbalanced);
            for (i, x) in delta.iter().enumerate() {
                d.u[i] += x;
                d.ud[i] += nm.a1 * x;
                d.udd[i] += nm.a0 * x;
            }
            let scaled = [delta[0], delta[1], delta[2] * e_to_length];
            norm2 += scaled.iter().map(|d| (nm.a0 * d).powi(2)).sum::<f64>();
            // The force on the guideway at the corrected state.
            let (rho, rho_rate) = c.rail();
            *force = v.guideway_force(&d.u, &d.ud, rho, rho_rate);
        }
        norm2
    }

    /// Equilibrium check and correction of every mode of the spans stepped
    /// ([`Simulation::stepped_spans`]): p_n = (2/L) sum over the vehicles on the span of
    /// F_k phi_n(x_k) (Eq. 15), span by span.
    pub(super) fn correct_guideway(&mut self, model: &Model) -> f64 {
        let nm = model.newmark;
        let g = &model.guideway;
        let modes = g.modes();
        let scale = 2.0 / g.unit_length();
        let w = &mut self.work;
        let stepped = g.modes_of(w.stepped.clone());
        // p_n summed vehicle by vehicle (in increasing k, as a sum per mode would), so that
        // the loops over the modes are flat.
        let load = &mut w.load[stepped.clone()];
        load.iter_mut().for_each(|p| *p = 0.0);
        for &k in &w.on_span_list {
            let f = w.force[k];
            let span = g.span_range(w.span[k]);
            let load = &mut w.load[span];
            for (p, phi) in load.iter_mut().zip(&w.shape[k * modes..(k + 1) * modes]) {
                *p += f * phi;
            }
        }
        let t = &mut w.modal;
        let mut norm2 = 0.0;
        for span in stepped.step_by(modes) {
            let range = span..span + modes;
            let (q, qd, qdd) = (
                &mut t.q[range.clone()],
                &mut t.qd[range.clone()],
                &mut t.qdd[range.clone()],
            );
            let load = &w.load[range];
            let (stiffness, k_eq_inv) = (&g.stiffness[..modes], &self.beam_k_eq_inv[..modes]);
            for n in 0..modes {
                let unbalanced =
                    scale * load[n] - (g.mass * qdd[n] + g.damping * qd[n] + stiffness[n] * q[n]);
                let d = unbalanced * k_eq_inv[n];
                q[n] += d;
                qd[n] += nm.a1 * d;
                qdd[n] += nm.a0 * d;
                norm2 += (nm.a0 * d).powi(2);
            }
        }
        norm2
    }

    /// Re-derive the committed vehicle accelerations from the equations of motion,
    /// u'' = [m_v]^-1 (f - [c_v] u' - [k_v] u), at the current state (after a gain or voltage
    /// change, and at t = 0).
    pub(super) fn refresh_vehicle_accelerations(&mut self) {
        for k in 0..self.model.count {
            let open = self.state.saturation[k] != 0;
            let f = self.committed_pseudo_force(k, open);
            let law = if open { &self.law_sat } else { &self.law };
            let d = &mut self.state.vehicles[k];
            let (cv, ku) = (mul(&law.c, &d.ud), mul(&law.k, &d.u));
            let rhs = [
                f[0] - cv[0] - ku[0],
                f[1] - cv[1] - ku[1],
                f[2] - cv[2] - ku[2],
            ];
            d.udd = mul(&law.m_inv, &rhs);
        }
    }
}

/// The outer gains, filtered rail and preview feed-forward rate (V/s) that a vehicle's
/// pseudo-force sees: none for an open coil (at its voltage limit); else the law's gains
/// `outer`, its rail filter `rail` when `filter` is on, and its feed-forward rate.
#[inline]
fn law_inputs<'a>(
    open: bool,
    outer: &'a OuterGains,
    filter: bool,
    rail: &'a [f64; 3],
    feedforward: f64,
) -> (&'a OuterGains, Option<&'a [f64; 3]>, f64) {
    if open {
        (&OPEN_COIL, None, 0.0)
    } else {
        (outer, filter.then_some(rail), feedforward)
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
