//! The model-predictive control in the stepper (`docs/model.md` 5.14,
//! [`crate::control::mpc`]): at every control period, each vehicle's state and the rail ahead
//! go to its QP, and the correction it returns is held over the period as a voltage step.

use super::{Model, Simulation};
use crate::control::lqr::{state, STATES};
use crate::control::mpc::MpcDesign;
use crate::params::PreviewSource;
use clarabel::solver::DefaultSolver;

/// Each vehicle's Clarabel solver, made on first use; a clone starts without (its solvers
/// give the same solutions: [`MpcDesign`] sets every solver up on the same reference).
#[derive(Default)]
pub(super) struct Solvers(Vec<Option<DefaultSolver<f64>>>);

impl Clone for Solvers {
    fn clone(&self) -> Self {
        Solvers(Vec::new())
    }
}

impl std::fmt::Debug for Solvers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Solvers({})",
            self.0.iter().filter(|s| s.is_some()).count()
        )
    }
}

/// What the MPC keeps between periods: its solvers, scratch and counters.
#[derive(Debug, Clone, Default)]
pub(super) struct MpcRuntime {
    /// The solvers per vehicle.
    solvers: Solvers,
    /// The mean rail rates of the periods ahead (m/s), scratch.
    w: Vec<f64>,
    /// The corrections of this period (V), scratch.
    corrections: Vec<f64>,
    /// Solves so far.
    pub solves: u64,
    /// Solves that fell back to the plain `lqr` action.
    pub fallbacks: u64,
    /// Wall time of each solve (s), in order.
    pub seconds: Vec<f64>,
}

impl MpcRuntime {
    /// Back to no solve, keeping the buffers.
    pub fn reset(&mut self) {
        self.solvers.0.clear();
        self.solves = 0;
        self.fallbacks = 0;
        self.seconds.clear();
    }
}

impl Simulation {
    /// The design state x = (z, dh, s, y1', y2', e) of vehicle k at the committed time, the
    /// gap integral z from the law's voltage (`docs/model.md` 5.14).
    fn mpc_state(&self, k: usize, design: &MpcDesign) -> [f64; STATES] {
        let v = &self.model.vehicle;
        let d = &self.state.vehicles[k];
        let mut x = [0.0; STATES];
        x[state::GAP] = self.gap(k) - v.h0;
        x[state::STROKE] = d.u[1] - d.u[0];
        x[state::MAGNET_VELOCITY] = d.ud[0];
        x[state::BODY_VELOCITY] = d.ud[1];
        x[state::FLUX] = d.u[2];
        let rest: f64 = (1..STATES).map(|i| design.k[i] * x[i]).sum();
        let law = v.r0 * v.i0 + self.state.voltage[k] - self.voltage(k);
        x[state::INTEGRAL] = (law - rest) / design.k[state::INTEGRAL];
        x
    }

    /// At the start of a control period: solve every vehicle's QP and put its correction in
    /// force (a voltage step, as [`Simulation::set_voltage_correction`]). Nothing without MPC
    /// or between periods.
    pub(super) fn mpc_update(&mut self, model: &Model) {
        let Some(design) = &model.mpc else {
            return;
        };
        if self.index().rem_euclid(design.period_steps as i64) != 0 {
            return;
        }
        let n = model.count;
        let t = self.state.time;
        let map = model.params.control.preview == PreviewSource::Map;
        let mut w = std::mem::take(&mut self.mpc.w);
        let mut corrections = std::mem::take(&mut self.mpc.corrections);
        w.resize(design.horizon, 0.0);
        corrections.resize(n, 0.0);
        if self.mpc.solvers.0.len() != n {
            self.mpc.solvers.0 = (0..n).map(|_| None).collect();
        }
        for (k, correction) in corrections.iter_mut().enumerate() {
            for (j, wj) in w.iter_mut().enumerate() {
                *wj = 0.0;
                if map {
                    let x0 = model.position(k, t + j as f64 * design.period);
                    let x1 = model.position(k, t + (j + 1) as f64 * design.period);
                    if model.profile.covers(x0) && model.profile.covers(x1) {
                        // rho = -r: the mean rail rate over the period.
                        *wj = -(model.profile.at(x1)[0] - model.profile.at(x0)[0]) / design.period;
                    }
                }
            }
            let x = self.mpc_state(k, design);
            // The rail rate beyond the horizon, for the preview term of the cost-to-go.
            let t_n = t + design.horizon as f64 * design.period;
            let terminal = design.terminal_costate(|s| {
                let x0 = model.position(k, t_n + s);
                if !model.profile.covers(x0) {
                    return 0.0;
                }
                -model.speed * model.profile.at(x0)[1]
            });
            let action = design.solve(&x, &w, &terminal, &mut self.mpc.solvers.0[k]);
            self.mpc.solves += 1;
            self.mpc.fallbacks += u64::from(action.fallback);
            self.mpc.seconds.push(action.seconds);
            *correction = action.correction;
        }
        for (k, &new) in corrections.iter().enumerate() {
            self.correct_voltage(k, new);
        }
        self.mpc.w = w;
        self.mpc.corrections = corrections;
        self.apply_amplifier_limit();
        self.refresh_vehicle_accelerations();
    }

    /// The wall time of every MPC solve so far (s; empty without MPC).
    pub fn mpc_solve_seconds(&self) -> &[f64] {
        &self.mpc.seconds
    }
}

#[cfg(test)]
mod tests {
    use crate::params::{ControlLaw, IrregularityKind, Params, PreviewSource};
    use crate::simulation::Simulation;

    /// `lqr` on the true gap with MPC (horizon 0.2 s) and the map, on the printed-Av track of
    /// seed 1 at `speed` (km/h): the soft design (q_a 3e7, q_h 1e4, q_I 1e7) that loses
    /// levitation without MPC at 300 km/h.
    pub(crate) fn soft_mpc(speed: f64) -> Params {
        let mut p = Params::resonance();
        p.control.law = ControlLaw::Lqr;
        p.control.track_wavelength = 0.0;
        p.control.lqr_body_weight = 3e7;
        p.control.lqr_gap_weight = 1e4;
        p.control.lqr_integral_weight = 1e7;
        p.control.preview = PreviewSource::Map;
        p.control.mpc_horizon = 0.2;
        p.irregularity.kind = IrregularityKind::Psd;
        p.irregularity.seed = 1;
        p.train.speed_kmh = speed;
        p
    }

    /// On a smooth rigid approach and span with no rail ahead, the MPC never corrects the
    /// `lqr` law by more than round-off (its gap-integral estimate from the voltage is
    /// consistent): the passage's a_v,max and gaps equal the plain law's within 1e-9
    /// relative; every solve is counted, none falls back.
    #[test]
    fn on_a_smooth_track_the_mpc_is_the_lqr_law() {
        let mut p = soft_mpc(360.0);
        p.irregularity.kind = IrregularityKind::None;
        p.control.preview = PreviewSource::None;
        p.control.mpc_horizon = 0.1;
        let mut plain = p.clone();
        plain.control.mpc_horizon = 0.0;
        let a = Simulation::from_params(&p).unwrap().run_to_end();
        let b = Simulation::from_params(&plain).unwrap().run_to_end();
        let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
        assert!(
            rel(a.a_v_max, b.a_v_max) < 1e-9,
            "{} vs {}",
            a.a_v_max,
            b.a_v_max
        );
        assert!(rel(a.gap_min.unwrap(), b.gap_min.unwrap()) < 1e-9);
        let periods = a.steps.div_ceil(10) as u64;
        assert_eq!(a.mpc_solves, Some(periods * 12));
        assert_eq!(a.mpc_fallbacks, Some(0));
        assert_eq!(b.mpc_solves, None);
    }

    /// The soft design loses levitation on the printed-Av track without MPC (300 km/h, seed
    /// 1, the first second, launched riding the profile at t = 0: `train.run_in = 0`); with it (horizon 0.1 s) the passage completes with the smallest
    /// gap above 0.2 h0 (measured 0.257 h0: the MPC holds 0.6 h0 in its model, and what the
    /// model leaves out, the span's deflection ahead, the force's nonlinearity and the gap
    /// between the period points, costs the rest; `docs/model.md` 5.14), and no solve falls
    /// back; a clone taken mid-passage (which makes its own solvers) continues bit for bit.
    #[test]
    fn mpc_holds_the_soft_design_and_clones_continue() {
        let mut p = soft_mpc(300.0);
        // The paper's launch riding the profile (no run-in), which the plain design does not
        // survive.
        p.train.run_in = 0.0;
        p.control.mpc_horizon = 0.1;
        p.solver.t_end = Some(1.0);
        let mut plain = p.clone();
        plain.control.mpc_horizon = 0.0;
        let b = Simulation::from_params(&plain).unwrap().run_to_end();
        assert_ne!(
            b.status,
            crate::Status::Ok,
            "the plain soft design fails here"
        );
        let mut sim = Simulation::from_params(&p).unwrap();
        sim.advance(400);
        let mut copy = sim.clone();
        let (a, c) = (sim.run_to_end(), copy.run_to_end());
        assert_eq!(a, c);
        let h0 = p.vehicle.h0;
        eprintln!(
            "gaps {:.3}..{:.3} h0",
            a.gap_min.unwrap() / h0,
            a.gap_max.unwrap() / h0
        );
        assert_eq!(a.status, crate::Status::Ok);
        assert!(a.gap_min.unwrap() > 0.2 * h0 && a.gap_max.unwrap() < 1.8 * h0);
        assert_eq!(a.mpc_fallbacks, Some(0));
    }
}
