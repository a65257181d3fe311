//! The `lqr` preview in the stepper (`docs/model.md` 5.13, [`crate::control::preview`]): the
//! memory of the rail ahead, and the feed-forward voltage rate V_ff' each step adds to the law.

use super::{Model, Simulation};
use crate::control::preview::PreviewPlan;
use crate::params::PreviewSource;

/// The samples per vehicle that `plan` keeps: J + 1 for `map`; for `train` the lags
/// 0..=last plus the newest step, so that the record holds the steps the next feed-forward
/// reads both at t = 0 and after every commit.
fn ring_len(plan: &PreviewPlan) -> usize {
    match plan.source {
        PreviewSource::Map => plan.len(),
        PreviewSource::Train => plan.len() + 1,
        PreviewSource::None => 0,
    }
}

/// Slot of step `m` (which may be negative: the record before t = 0) in a ring of `len`.
#[inline]
fn slot(m: i64, len: usize) -> usize {
    m.rem_euclid(len as i64) as usize
}

/// The feed-forward of vehicle k at step `target` from the ring `ring` (its own for `map`, the
/// vehicle ahead's for `train`): sum_i c_i sample_i[component] (component 0: V_ff in V, from
/// the rail rates; 1: V_ff' in V/s, from the rail accelerations).
#[inline]
fn feedforward(plan: &PreviewPlan, ring: &[[f64; 2]], target: i64, component: usize) -> f64 {
    let len = ring.len();
    let mut sum = 0.0;
    match plan.source {
        PreviewSource::Map => {
            // s_j = j dt: the steps target..target + J.
            let mut s = slot(target, len);
            for c in &plan.weights {
                sum += c * ring[s][component];
                s += 1;
                if s == len {
                    s = 0;
                }
            }
        }
        PreviewSource::Train => {
            // Lag i: the step target - 1 - i of the vehicle ahead.
            let mut s = slot(target - 1, len);
            for c in &plan.weights {
                sum += c * ring[s][component];
                s = if s == 0 { len - 1 } else { s - 1 };
            }
        }
        PreviewSource::None => {}
    }
    sum
}

impl Simulation {
    /// The preview sample (rho', rho'') (m/s, m/s^2) of the surveyed map for vehicle k at step
    /// m: the irregularity alone, rho = -r (zero past the profile's end).
    fn map_sample(model: &Model, k: usize, m: i64) -> [f64; 2] {
        let x = model.position(k, m as f64 * model.newmark.dt);
        if !model.profile.covers(x) {
            return [0.0; 2];
        }
        let [_, dr, ddr] = model.profile.at(x);
        [-model.speed * dr, -model.speed * model.speed * ddr]
    }

    /// At t = 0 (after the vehicles are placed on the profile): size and fill the preview
    /// memory, put the feed-forward's rate at t = 0 in force and step each coil's voltage by
    /// its V_ff(0) (the law's voltage at t = 0 includes it; the velocity form carries only its
    /// rate afterwards). Nothing without preview.
    pub(super) fn start_preview(&mut self) {
        self.fill_preview(true);
    }

    /// At t = 0 after a run-in by the lead vehicle: the preview memory and the feed-forward
    /// rates, the coil voltages left as they are (the states carry the feed-forward).
    pub(super) fn start_preview_memory(&mut self) {
        self.fill_preview(false);
    }

    /// Size and fill the preview memory at the committed step and put the feed-forward rate
    /// in force; step each coil's voltage by its V_ff when `step_voltage`.
    fn fill_preview(&mut self, step_voltage: bool) {
        let model = std::sync::Arc::clone(&self.model);
        let n = model.count;
        self.state
            .feedforward_rate
            .iter_mut()
            .for_each(|v| *v = 0.0);
        self.work.feedforward_rate.iter_mut().for_each(|v| *v = 0.0);
        let Some(plan) = &model.preview else {
            self.state.preview.clear();
            return;
        };
        let len = ring_len(plan);
        self.state.preview.clear();
        self.state.preview.resize(n * len, [0.0; 2]);
        // The step of the start: 0, or the first of the run-in (negative).
        let base = self.index();
        for k in 0..n {
            let ring = &mut self.state.preview[k * len..(k + 1) * len];
            match plan.source {
                PreviewSource::Map => {
                    for m in base..base + len as i64 {
                        ring[slot(m, len)] = Simulation::map_sample(&model, k, m);
                    }
                }
                PreviewSource::Train => {
                    // Before the start the vehicle rode the rigid approach in equilibrium on
                    // the profile (at rest on the zero rail before a run-in): what it sensed
                    // is the profile; at the start its own contact.
                    for m in base + 1 - len as i64..base {
                        ring[slot(m, len)] = Simulation::map_sample(&model, k, m);
                    }
                    let c = &self.work.contact[k];
                    ring[slot(base, len)] = [c.u_rate - c.r_rate, c.u_acc - c.r_acc];
                }
                PreviewSource::None => {}
            }
        }
        for k in 0..n {
            let Some((v0, rate)) = self.preview_ring_of(plan, k, len).map(|ring| {
                (
                    feedforward(plan, ring, base, 0),
                    feedforward(plan, ring, base, 1),
                )
            }) else {
                continue;
            };
            self.state.feedforward_rate[k] = rate;
            if step_voltage && v0 != 0.0 {
                self.step_voltage(k, v0);
            }
        }
    }

    /// The ring vehicle k's feed-forward reads: its own (`map`), the vehicle ahead's
    /// (`train`; none for the lead vehicle).
    fn preview_ring_of<'a>(
        &'a self,
        plan: &PreviewPlan,
        k: usize,
        len: usize,
    ) -> Option<&'a [[f64; 2]]> {
        let source = match plan.source {
            PreviewSource::Map => k,
            PreviewSource::Train if k > 0 => k - 1,
            _ => return None,
        };
        Some(&self.state.preview[source * len..(source + 1) * len])
    }

    /// Before the iteration of the step to t_(n+1) = `target` dt: the map sample that enters
    /// the horizon, and each vehicle's feed-forward rate at t_(n+1) (fixed during the
    /// iteration: it reads committed records and the map only).
    pub(super) fn prepare_preview(&mut self, model: &Model, target: i64) {
        let Some(plan) = &model.preview else {
            return;
        };
        let len = ring_len(plan);
        if plan.source == PreviewSource::Map {
            let newest = target + len as i64 - 1;
            for k in 0..model.count {
                self.state.preview[k * len + slot(newest, len)] =
                    Simulation::map_sample(model, k, newest);
            }
        }
        for k in 0..model.count {
            self.work.feedforward_rate[k] = self
                .preview_ring_of(plan, k, len)
                .map_or(0.0, |ring| feedforward(plan, ring, target, 1));
        }
    }

    /// After the commit of step `steps` (the contacts at the committed state): for `train`,
    /// record what each vehicle sensed; the feed-forward rate of the step becomes the
    /// committed one.
    pub(super) fn record_preview(&mut self, model: &Model) {
        let Some(plan) = &model.preview else {
            return;
        };
        if plan.source == PreviewSource::Train {
            let len = ring_len(plan);
            let s = slot(self.index(), len);
            for (k, c) in self.work.contact.iter().enumerate() {
                self.state.preview[k * len + s] = [c.u_rate - c.r_rate, c.u_acc - c.r_acc];
            }
        }
        self.state
            .feedforward_rate
            .copy_from_slice(&self.work.feedforward_rate);
    }

    /// The preview feed-forward voltage V_ff (V) of vehicle k at the committed time, as the
    /// plan's sum over the rail ahead (zero without preview or for the lead vehicle under
    /// `train`). The coil integrates its rate, so the applied feed-forward differs from this
    /// sum by the time-integration error (and, under `train`, by the slope jumps of the
    /// deflected rail at the supports, which carry no rate: `docs/model.md` 5.13).
    pub fn preview_voltage(&self, k: usize) -> f64 {
        let Some(plan) = &self.model.preview else {
            return 0.0;
        };
        let len = ring_len(plan);
        let target = self.index();
        self.preview_ring_of(plan, k, len)
            .map_or(0.0, |ring| feedforward(plan, ring, target, 0))
    }
}

#[cfg(test)]
mod tests {
    use crate::params::{ControlLaw, IrregularityKind, Params, PreviewSource};
    use crate::simulation::{Simulation, StepOutcome};

    /// `lqr` on the true gap (no rail filter, the design's own measurement) at q_a = 1e7 over
    /// the irregular track of seed 1, scaled by `av_scale`, with `preview`.
    fn lqr(preview: PreviewSource, speed: f64, av_scale: f64) -> Params {
        let mut p = Params::resonance();
        p.control.law = ControlLaw::Lqr;
        p.control.lqr_body_weight = 1e7;
        p.control.track_wavelength = 0.0;
        p.control.preview = preview;
        p.irregularity.kind = IrregularityKind::Psd;
        p.irregularity.seed = 1;
        p.irregularity.av_scale = av_scale;
        p.train.speed_kmh = speed;
        p
    }

    /// The design's cost J = int [q_a a2^2 + q_h (dh/h0)^2 + q_I (z/h0)^2 + (dV/(R0 i0))^2] dt
    /// of vehicle `k` over a whole passage (rectangle rule at the stepper's points; z the gap
    /// integral), from the public accessors: an evaluation that does not read the preview.
    fn cost(p: &Params, k: usize) -> f64 {
        let mut sim = Simulation::from_params(p).unwrap();
        let v = sim.model().vehicle.clone();
        let (dt, c) = (p.solver.dt, &p.control);
        let (mut j, mut z) = (0.0, 0.0);
        loop {
            let dh = sim.gap(k) - v.h0;
            z += dh * dt;
            let dv = (sim.voltage(k) - v.r0 * v.i0) / (v.r0 * v.i0);
            let a2 = sim.car_body_acceleration(k);
            j += dt
                * (c.lqr_body_weight * a2 * a2
                    + c.lqr_gap_weight * (dh / v.h0).powi(2)
                    + c.lqr_integral_weight * (z / v.h0).powi(2)
                    + dv * dv);
            match sim.step() {
                StepOutcome::Advanced => {}
                StepOutcome::Complete => return j,
                o => panic!("{o:?} at {} s", sim.time()),
            }
        }
    }

    /// The preview is optimal for the design's cost, so on a track rough enough to matter but
    /// smooth enough for the linearised model (Av x 0.01: the gap stays within 5 % of h0, no
    /// saturation) and a span 1000x stiffer (the deflection, which `map` does not know and the
    /// design does not model, negligible), the coupled nonlinear passage's cost J of the lead
    /// vehicle falls with `map` preview, and that of a following vehicle (the 6th) with `map`
    /// and `train` preview; the lead vehicle's under `train` (no preview) is that of the law
    /// alone within 1e-6 (only through the span). Measured at 200 and 500 km/h: the 6th
    /// vehicle's J falls by 49-63 % (asked 40 %), the lead's by 27-38 % (asked 15 %: the
    /// default horizon of 0.5 s leaves out the kernel's slow tail, which its stretch of rail,
    /// with more long wavelengths, feels more).
    #[test]
    fn preview_lowers_the_design_cost_of_a_passage() {
        for speed in [200.0, 500.0] {
            let stiff = |mut p: Params| {
                p.guideway.ei *= 1000.0;
                p
            };
            let none = stiff(lqr(PreviewSource::None, speed, 0.01));
            let map = stiff(lqr(PreviewSource::Map, speed, 0.01));
            let train = stiff(lqr(PreviewSource::Train, speed, 0.01));
            let (j0, j_map) = (cost(&none, 0), cost(&map, 0));
            let (j5, j_train5) = (cost(&none, 5), cost(&train, 5));
            let j_train0 = cost(&train, 0);
            let j_map5 = cost(&map, 5);
            eprintln!(
                "{speed} km/h: lead {j0:.4e} -> map {j_map:.4e}; vehicle 6 {j5:.4e} -> map \
                 {j_map5:.4e}, train {j_train5:.4e}; lead under train {j_train0:.4e}"
            );
            assert!(j_map < 0.85 * j0, "{speed}: map {j_map} vs {j0}");
            assert!(j_map5 < 0.6 * j5, "{speed}: map {j_map5} vs {j5}");
            assert!(j_train5 < 0.6 * j5, "{speed}: train {j_train5} vs {j5}");
            assert!((j_train0 - j0).abs() <= 1e-6 * j0, "{j_train0} vs {j0}");
        }
    }

    /// `train` reads what the vehicle ahead sensed, the rail under it with the span's
    /// deflection; `map` reads the irregularity. On a span 1000x stiffer the two are the same
    /// rail, so a following vehicle's feed-forward voltage V_ff agrees between them within the
    /// difference of their grids (the train's points lie a fraction of dt off the map's, and
    /// its horizon ends at d/v - dt): measured 1.0e-3 of the RMS of V_ff, asked 1e-2. On the
    /// flexible span the train's record also holds the deflection and the two differ more.
    /// The lead vehicle has no `train` preview at any step.
    #[test]
    fn train_preview_is_the_rail_the_vehicle_ahead_sensed() {
        let mut map = lqr(PreviewSource::Map, 360.0, 0.01);
        map.guideway.ei *= 1000.0;
        map.control.preview_horizon = 0.2;
        let mut train = map.clone();
        train.control.preview = PreviewSource::Train;
        let mut a = Simulation::from_params(&map).unwrap();
        let mut b = Simulation::from_params(&train).unwrap();
        let (mut diff2, mut norm2) = (0.0, 0.0);
        loop {
            let (x, y) = (a.step(), b.step());
            assert_eq!(x, y);
            if !x.is_running() {
                break;
            }
            for k in [3, 11] {
                let (x, y) = (a.preview_voltage(k), b.preview_voltage(k));
                diff2 += (x - y).powi(2);
                norm2 += x * x;
            }
            assert_eq!(b.preview_voltage(0), 0.0);
            assert_eq!(b.state.feedforward_rate[0], 0.0);
        }
        assert!(a.is_complete() && b.is_complete());
        let rel = (diff2 / norm2).sqrt();
        eprintln!("train vs map feed-forward: {rel:.3e} of its RMS");
        assert!(norm2 > 0.0 && rel < 1e-2, "{rel}");
    }

    /// The preview memory is part of the state: a clone taken mid-passage continues bit for
    /// bit, and a reset starts the memory over as a fresh simulation does.
    #[test]
    fn preview_state_clones_and_resets() {
        for preview in [PreviewSource::Map, PreviewSource::Train] {
            let p = lqr(preview, 300.0, 0.1);
            let mut sim = Simulation::from_params(&p).unwrap();
            sim.advance(400);
            let mut copy = sim.clone();
            assert_eq!(sim.run_to_end(), copy.run_to_end());
            sim.reset(300.0, 1, 0.1).unwrap();
            let fresh = Simulation::from_params(&p).unwrap();
            assert_eq!(sim.state(), fresh.state());
        }
    }

    /// A gain change between steps would leave the feed-forward of another design: refused
    /// with the field named, nothing changed.
    #[test]
    fn gain_change_with_preview_is_refused() {
        let p = lqr(PreviewSource::Map, 300.0, 0.1);
        let mut sim = Simulation::from_params(&p).unwrap();
        let mut q = p.clone();
        q.control.lqr_body_weight = 1e8;
        let other = crate::control::Controller::new(&q);
        let before = sim.state().clone();
        let e = sim.set_controller(other).unwrap_err();
        assert_eq!(e.field, "control.preview");
        assert_eq!(sim.state(), &before);
    }
}
