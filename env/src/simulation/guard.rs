//! The gap guard's runtime (`docs/model.md` 5.16; its design is
//! [`crate::control::guard::GuardDesign`]): after each committed step, each coil's flux
//! reference e_g put in force, and the count of the vehicle-steps in which it acted. The law
//! reads e_g through [`Simulation::guard_flux_gain`] (its rate term -G_k e_g).

use super::Simulation;

impl Simulation {
    /// The gap guard after a committed step, for the vehicles before `active` (those behind are
    /// at rest): each coil's flux reference from its sensed gap and gap rate
    /// ([`crate::control::guard::GuardDesign::flux`]); a change de_g is put in force as the
    /// voltage step -G_c de_g that the law's velocity form gives it (G_c the law's gain on e';
    /// e' jumps, current and gap stay continuous, `docs/model.md` 5.5), before the amplifier
    /// limit, and the accelerations are re-derived. Reads only while every e_g stays 0, so a
    /// passage in which the guard never acts is bit for bit the passage without it.
    /// Allocation-free.
    pub(super) fn apply_guard(&mut self, active: usize) {
        let Some(guard) = self.model.guard else {
            return;
        };
        // The law's gain G_c on e' in V' (its e-row damping less the open coil's).
        let g_c = self.law.c[2][2] - self.law_sat.c[2][2];
        let mut changed = false;
        let mut acting = 0;
        for k in 0..active {
            let (c, d) = (&self.work.contact[k], &self.state.vehicles[k]);
            let dh = d.u[0] - c.u + c.r;
            let dh_rate = d.ud[0] - c.u_rate + c.r_rate;
            let new = guard.flux(dh, dh_rate);
            let jump = new - self.state.guard_flux[k];
            if jump != 0.0 {
                self.step_voltage(k, -g_c * jump);
                self.state.guard_flux[k] = new;
                changed = true;
            }
            acting += usize::from(new != 0.0);
        }
        self.observer.maxima.guarded_steps += acting;
        if changed {
            self.refresh_vehicle_accelerations();
        }
    }

    /// The gap guard's flux reference e_g (A/m) on vehicle k's coil (0 while it does not act
    /// and without the guard).
    pub fn guard_flux(&self, k: usize) -> f64 {
        self.state.guard_flux[k]
    }
}

#[cfg(test)]
mod tests {
    use crate::outcome::{Outcome, GAP_BAND};
    use crate::params::{ControlLaw, GuardMode, IrregularityKind, Params};
    use crate::simulation::Simulation;
    use crate::Summary;

    /// The comfort `lqr` design (q_a 1e10, q_h 1e7, lambda_c 100 m) on a poorer track (twice
    /// the printed Av, tuning seed 2) at `speed` km/h, with or without the guard.
    fn comfort_design_on_poor_track(speed: f64, guard: GuardMode) -> Params {
        let mut p = Params::resonance();
        p.irregularity.kind = IrregularityKind::Psd;
        (p.irregularity.seed, p.irregularity.av_scale) = (2, 2.0);
        p.train.speed_kmh = speed;
        p.control.law = ControlLaw::Lqr;
        (p.control.lqr_body_weight, p.control.lqr_gap_weight) = (1e10, 1e7);
        p.control.track_wavelength = 100.0;
        p.control.guard = guard;
        p
    }

    fn run(p: &Params) -> (Summary, Simulation) {
        let mut sim = Simulation::from_params(p).unwrap();
        sim.record_history();
        let s = sim.run_to_end();
        (s, sim)
    }

    /// A guard that never acts changes nothing, bit for bit: the paper's smooth passage and
    /// `ems` on the printed Av at 360 km/h (hold-out seed 1001: its gap stays within
    /// 0.70-1.28 h0, inside the guard's 0.4-1.6 h0) give the same summary, run-in and
    /// history as without the guard, which reports 0 interventions and a history column of
    /// zeros.
    #[test]
    fn a_guard_that_never_acts_changes_nothing() {
        let mut rough = Params::resonance();
        rough.irregularity.kind = IrregularityKind::Psd;
        rough.irregularity.seed = 1001;
        for base in [Params::resonance(), rough] {
            let mut guarded = base.clone();
            guarded.control.guard = GuardMode::Band;
            let (a, sa) = run(&base);
            let (mut b, sb) = run(&guarded);
            assert_eq!(b.guard_interventions, Some(0.0));
            if let Some(run_in) = b.run_in.as_mut() {
                assert_eq!(run_in.guard_interventions.take(), Some(0.0));
            }
            b.guard_interventions = None;
            assert_eq!(a, b);
            let (ha, hb) = (sa.history().unwrap(), sb.history().unwrap());
            assert_eq!(hb.width(), ha.width() + 1);
            assert_eq!(hb.column("guarded").unwrap().iter().sum::<f64>(), 0.0);
            let dropped: Vec<f64> = hb
                .data
                .chunks(hb.width())
                .flat_map(|r| r[..ha.width()].iter().copied())
                .collect();
            assert_eq!(ha.data, dropped);
        }
    }

    /// The guard keeps the band where the law leaves it: the comfort design at 100 km/h on
    /// twice the printed Av reaches 1.76 h0 without it (measured 0.301-1.762 h0) and stays
    /// within 0.36-1.66 h0 with it, acting in under 2 % of the vehicle-steps (measured
    /// 0.8 %); where it acts the voltage stays within the amplifier's 440 V (to 1e-9 V), and
    /// the history counts the coils it acts on.
    #[test]
    fn the_guard_keeps_the_band_where_the_law_leaves_it() {
        let (free, _) = run(&comfort_design_on_poor_track(100.0, GuardMode::None));
        let p = comfort_design_on_poor_track(100.0, GuardMode::Band);
        let (guarded, sim) = run(&p);
        let h0 = p.vehicle.h0;
        let band = |s: &Summary| (s.gap_min.unwrap() / h0, s.gap_max.unwrap() / h0);
        let (lo, hi) = band(&free);
        assert!(
            lo < GAP_BAND.lower + 0.02 && hi > GAP_BAND.upper,
            "{lo} {hi}"
        );
        let (lo, hi) = band(&guarded);
        assert!(
            lo > GAP_BAND.lower + 0.05 && hi < GAP_BAND.upper - 0.03,
            "{lo} {hi}"
        );
        let feasible = |s: &Summary| Outcome::of(s, h0).is_feasible();
        assert!(feasible(&guarded) && !feasible(&free));
        let share = guarded.guard_interventions.unwrap();
        assert!(share > 0.0 && share < 0.02, "{share}");
        assert!(guarded.v_max_used.unwrap() <= p.control.v_max + 1e-9);
        let acted = sim.history().unwrap().column("guarded").unwrap();
        assert!(acted.iter().any(|&n| n > 0.0) && acted.iter().all(|&n| n <= 12.0));
    }

    /// The run-in by the lead vehicle and that of the whole train agree with the guard acting
    /// in the run-in (the comfort design at 360 km/h: 0.4 % of the run-in's vehicle-steps): the
    /// window's a_v,max and gap extremes within 1e-6, the tolerance at a speed whose shift
    /// k d / v is a whole number of steps (`run_in.rs`; measured 7e-13).
    #[test]
    fn lead_run_in_equals_the_whole_train_run_in_with_the_guard() {
        let p = comfort_design_on_poor_track(360.0, GuardMode::Band);
        let mut sim = Simulation::from_params(&p).unwrap();
        let lead = sim.run_to_end();
        sim.restart_with_whole_train_run_in();
        let train = sim.run_to_end();
        assert!(lead.run_in.as_ref().unwrap().guard_interventions.unwrap() > 0.0);
        assert!(train.run_in.as_ref().unwrap().guard_interventions.unwrap() > 0.0);
        let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
        let worst = rel(lead.a_v_max, train.a_v_max)
            .max(rel(lead.gap_min.unwrap(), train.gap_min.unwrap()))
            .max(rel(lead.gap_max.unwrap(), train.gap_max.unwrap()));
        eprintln!("lead vs train run-in with the guard: {worst:.1e}");
        assert!(worst < 1e-6, "{worst}");
    }
}
