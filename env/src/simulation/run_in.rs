//! The run-in before the window (`train.run_in`, `docs/model.md` 4, "Start"): the train starts
//! at rest on the rigid approach, where the irregularity is faded in, and runs until the lead
//! vehicle reaches the span at t = 0.
//!
//! On the rigid approach the vehicles are decoupled (no span under them) and identical, and
//! every one of them starts at rest on the zero rail before the fade-in: vehicle k's state at
//! time t is the lead vehicle's at t - k d / v. So the run-in steps **one** vehicle, the lead,
//! from where the fade begins to the span (R + (N - 1) d), keeping its states at the steps
//! around each t = -k d / v, and gives vehicle k the lead's state there, interpolated within
//! the step (cubic Hermite on each position and rate from its rate and acceleration; the
//! accelerations then follow from the equations of motion at the interpolated state). Laws
//! whose vehicles are not alike (`train` preview: each previews the one ahead) or carry a
//! state of their own across control periods (MPC) run in the whole train instead, every
//! vehicle stepped by the same stepper ([`Simulation::run_in_whole_train`]).

use super::{Model, Simulation};
use crate::metrics::{History, RunIn, Status};
use crate::params::{PreviewSource, VehicleModel};
use crate::vehicle::Dofs;
use std::sync::Arc;

/// What the run-in keeps of the lead vehicle at one step: everything that evolves.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct Tap {
    /// The step index (negative).
    index: i64,
    dofs: Dofs,
    rail: [f64; 3],
    increments: [[f64; 3]; 2],
    saturation: i8,
    guard_flux: f64,
}

/// The fractional step index -k d / (v dt) of vehicle k's state in the lead's run-in, as a
/// bracketing pair (i0, theta): the state lies theta of the way from step i0 to i0 + 1
/// (theta = 0 when the shift is a whole number of steps, to 1e-9).
fn shift(model: &Model, k: usize) -> (i64, f64) {
    let tau = -(k as f64) * model.spacing / (model.speed * model.newmark.dt);
    let nearest = tau.round();
    if (tau - nearest).abs() < 1e-9 {
        (nearest as i64, 0.0)
    } else {
        let i0 = tau.floor();
        (i0 as i64, tau - i0)
    }
}

/// Cubic Hermite interpolation at theta in [0, 1] of a quantity with values (a, b) and rates
/// (da, db) at the ends of a step of length h.
#[inline]
fn hermite(a: f64, da: f64, b: f64, db: f64, h: f64, theta: f64) -> f64 {
    let (t, t2, t3) = (theta, theta * theta, theta * theta * theta);
    (2.0 * t3 - 3.0 * t2 + 1.0) * a
        + (t3 - 2.0 * t2 + t) * h * da
        + (-2.0 * t3 + 3.0 * t2) * b
        + (t3 - t2) * h * db
}

/// A displacement, its rate and acceleration (x, x', x'') between two taps: x and x' by cubic
/// Hermite (x from x', x' from x''), x'' linear.
#[inline]
fn between(a: [f64; 3], b: [f64; 3], h: f64, theta: f64) -> [f64; 3] {
    [
        hermite(a[0], a[1], b[0], b[1], h, theta),
        hermite(a[1], a[2], b[1], b[2], h, theta),
        a[2] + theta * (b[2] - a[2]),
    ]
}

impl Simulation {
    /// Whether the run-in can step the lead alone ([`self`](self) module): more than one
    /// vehicle, no MPC, no `train` preview.
    fn run_in_by_lead(model: &Model) -> bool {
        model.count > 1
            && model.mpc.is_none()
            && model.params.control.preview != PreviewSource::Train
    }

    /// Run the run-in of `steps` steps and put the state of t = 0 in force: the window then
    /// runs exactly as a passage started in this state. The run-in's extremes are kept apart
    /// ([`Simulation::run_in`]); a failure in the run-in ends the passage there (its time
    /// negative), with the run-in's extremes as the passage's. With a hand-over
    /// ([`Simulation::set_hand_over`]) the run-in stops that many steps before t = 0, the
    /// train's state in force there; the caller's steps run the rest.
    pub(super) fn run_in_to_window(&mut self, steps: usize) {
        let stop = self.hand_over.min(steps);
        if self.lead_run_in && Simulation::run_in_by_lead(&self.model) {
            self.run_in_by_lead_vehicle(steps, stop);
        } else {
            self.run_in_whole_train(steps, stop);
        }
    }

    /// Every vehicle from rest, stepped by the one stepper (no vehicle is on the span, so no
    /// mode is stepped; the vehicles waiting before the fade-in are left out), to `stop`
    /// steps before t = 0.
    fn run_in_whole_train(&mut self, steps: usize, stop: usize) {
        for _ in 0..steps - stop {
            if !self.step().is_running() {
                break;
            }
        }
        if stop > 0 && self.status == Status::Ok {
            self.in_hand_over = true;
            return;
        }
        self.end_run_in();
    }

    /// The end of the run-in at t = 0 (or at its failure): its record, then the window's
    /// start.
    pub(super) fn end_run_in(&mut self) {
        self.in_hand_over = false;
        let m = self.observer.maxima;
        self.run_in = Some(self.run_in_record(&m, self.state.steps, self.model.count));
        if self.status != Status::Ok {
            return;
        }
        self.clock = 0;
        self.state.steps = 0;
        self.state.time = 0.0;
        // The forces on the guideway at t = 0 (the run-in computes none).
        self.update_contacts_committed();
        self.observer.reset_window();
        self.observe_start();
    }

    /// The run-in record from the observers' extremes `m` over `steps` steps of `vehicles`
    /// vehicles.
    fn run_in_record(&self, m: &super::Maxima, steps: usize, vehicles: usize) -> RunIn {
        let has_gap = self.model.vehicle.model == VehicleModel::Maglev;
        RunIn {
            distance: -self.model.params.run_in_start(),
            steps: self.model.run_in_steps,
            a_v_max: m.a_v_max,
            gap_min: has_gap.then_some(m.gap_min).filter(|x| x.is_finite()),
            gap_max: has_gap.then_some(m.gap_max).filter(|x| x.is_finite()),
            failure: self.failure.clone(),
            guard_interventions: self
                .model
                .guard
                .map(|_| m.guarded_fraction(steps, vehicles)),
        }
    }

    /// The lead vehicle alone, then every vehicle's state from the lead's (module doc), at
    /// `stop` steps before t = 0.
    fn run_in_by_lead_vehicle(&mut self, steps: usize, stop: usize) {
        let model = Arc::clone(&self.model);
        let n = model.count;
        let lead_model = self.lead_model();
        // The steps whose lead states the vehicles need, ascending and each once (vehicles
        // less than a step apart share them).
        let mut taps: Vec<i64> = Vec::with_capacity(2 * n);
        let end = -(stop as i64);
        for k in 1..n {
            let (i0, theta) = shift(&model, k);
            let i0 = i0 + end;
            taps.push(i0);
            if theta > 0.0 {
                taps.push(i0 + 1);
            }
        }
        taps.sort_unstable();
        taps.dedup();
        let history = self.observer.history.is_some();
        let lead = Simulation::build(lead_model, history, taps, stop);
        debug_assert_eq!(lead.model.run_in_steps, steps);
        let m = lead.observer.maxima;
        self.status = lead.status;
        self.failure = lead.failure.clone();
        self.run_in = Some(self.run_in_record(&m, lead.state.steps, 1));
        if let (Some(h), Some(lead_history)) = (&mut self.observer.history, &lead.observer.history)
        {
            fill_history(h, lead_history, &model);
        }
        if self.status != Status::Ok {
            self.observer.maxima = m;
            self.observer.a_v_max[0] = m.a_v_max;
            return;
        }
        // Vehicle 0: the lead's state at t = 0; vehicle k: the lead's at -k d / v.
        let dt = model.newmark.dt;
        let find = |index: i64| -> Tap {
            lead.taps_taken
                .iter()
                .find(|t| t.index == index)
                .copied()
                .unwrap_or_default()
        };
        let final_tap = lead.tap(0);
        for k in 0..n {
            let tap = if k == 0 {
                final_tap
            } else {
                let (i0, theta) = shift(&model, k);
                let a = find(i0 + end);
                if theta == 0.0 {
                    a
                } else {
                    let b = find(i0 + end + 1);
                    interpolate(&a, &b, dt, theta)
                }
            };
            let s = &mut self.state;
            s.vehicles[k] = tap.dofs;
            s.rail[k] = tap.rail;
            s.increments.vehicles[k] = tap.increments;
            s.saturation[k] = tap.saturation;
            s.guard_flux[k] = tap.guard_flux;
        }
        if stop > 0 {
            // Paused in the run-in: the train's clock as a whole train's run-in leaves it.
            self.clock = -(steps as i64);
            self.state.steps = steps - stop;
            self.state.time = -(stop as f64) * dt;
            self.in_hand_over = true;
        } else {
            self.clock = 0;
            self.state.steps = 0;
            self.state.time = 0.0;
        }
        self.update_contacts_committed();
        self.refresh_vehicle_accelerations();
        self.settle_rail_filter_acceleration();
        // The map preview's memory at t = 0; the states already carry the feed-forward.
        self.start_preview_memory();
        self.apply_amplifier_limit();
        for k in 0..n {
            self.work.volts[k] = self.voltage(k);
        }
        if stop > 0 {
            // The run-in's extremes so far are the lead's, whose run-in holds every vehicle's;
            // its counts of vehicle-steps stand for the train's.
            self.run_in = None;
            self.observer.maxima = m;
            self.observer.maxima.guarded_steps = m.guarded_steps * n;
            self.observer.maxima.saturated_steps = m.saturated_steps * n;
        } else {
            self.observer.reset_window();
            self.observe_start();
        }
        // The history's row of t = 0 (or of the hand-over) from the state itself.
        if let Some(h) = &mut self.observer.history {
            let width = h.width();
            h.data.truncate(h.data.len().saturating_sub(width));
            self.record_row();
        }
    }

    /// The model of the lead vehicle's run-in: this model with one vehicle, whose run-in
    /// covers R + (N - 1) d (so that its fade-in starts where this model's does), on the same
    /// profile.
    fn lead_model(&self) -> Arc<Model> {
        let mut m = (*self.model).clone();
        let p = &mut m.params;
        p.train.run_in += (p.train.count as f64 - 1.0) * p.train.spacing;
        p.train.fade_in = self.model.params.fade_length();
        p.train.count = 1;
        m.count = 1;
        // The design in force (the configured one unless a deferred run-in's caller chose).
        m.controller = self.controller;
        m.run_in_steps = p.run_in_steps();
        m.steps = 0;
        Arc::new(m)
    }

    /// The lead vehicle's state at the committed step.
    fn tap(&self, k: usize) -> Tap {
        let s = &self.state;
        Tap {
            index: self.index(),
            dofs: s.vehicles[k],
            rail: s.rail[k],
            increments: s.increments.vehicles[k],
            saturation: s.saturation[k],
            guard_flux: s.guard_flux[k],
        }
    }

    /// The run-in of a simulation built with taps: step to t = 0 (to its hand-over's steps
    /// before it), keeping the lead's state at each tapped step (none kept when it fails).
    pub(super) fn run_in_tapped(&mut self, steps: usize) {
        let taps = std::mem::take(&mut self.taps);
        let mut next = 0;
        let keep = |sim: &mut Simulation, next: &mut usize| {
            while *next < taps.len() && taps[*next] == sim.index() {
                let t = sim.tap(0);
                sim.taps_taken.push(t);
                *next += 1;
            }
        };
        keep(self, &mut next);
        for _ in 0..steps - self.hand_over.min(steps) {
            // The last step (to t = 0) completes the lead's model: it is kept all the same.
            let outcome = self.step();
            keep(self, &mut next);
            if !outcome.is_running() {
                break;
            }
        }
        self.taps = taps;
    }
}

/// The state theta of the way from tap `a` to tap `b` (a step dt apart).
fn interpolate(a: &Tap, b: &Tap, dt: f64, theta: f64) -> Tap {
    let mut dofs = Dofs::default();
    for i in 0..3 {
        let x = between(
            [a.dofs.u[i], a.dofs.ud[i], a.dofs.udd[i]],
            [b.dofs.u[i], b.dofs.ud[i], b.dofs.udd[i]],
            dt,
            theta,
        );
        (dofs.u[i], dofs.ud[i], dofs.udd[i]) = (x[0], x[1], x[2]);
    }
    let lerp = |x: f64, y: f64| x + theta * (y - x);
    Tap {
        index: a.index,
        dofs,
        rail: between(a.rail, b.rail, dt, theta),
        increments: std::array::from_fn(|j| {
            std::array::from_fn(|i| lerp(a.increments[j][i], b.increments[j][i]))
        }),
        saturation: if theta < 0.5 {
            a.saturation
        } else {
            b.saturation
        },
        guard_flux: lerp(a.guard_flux, b.guard_flux),
    }
}

/// The run-in rows of the train's history from the lead's: vehicle k's columns at time t are
/// the lead's at t - k d / v (linear between the lead's rows), its rest state before it
/// started (gap h0, no acceleration, no flux error); u_mid and a_mid are zero (the span is at
/// rest) and the roughness index is the lead's; the guard's count sums the lead's flag at each
/// vehicle's nearest row.
fn fill_history(h: &mut History, lead: &History, model: &Model) {
    let rows = lead.rows();
    let (lw, w) = (lead.width(), h.width());
    let h0 = model.vehicle.h0;
    let dt = model.newmark.dt;
    h.data.clear();
    h.data.reserve(rows * w);
    let lead_row = |r: usize| &lead.data[r * lw..(r + 1) * lw];
    for r in 0..rows {
        let row = lead_row(r);
        h.data.extend_from_slice(&[row[0], 0.0, 0.0, row[3]]);
        let mut held = 0.0;
        for k in 0..model.count {
            let back = k as f64 * model.spacing / (model.speed * dt);
            let pos = r as f64 - back;
            if pos < 0.0 {
                h.data.extend_from_slice(&[h0, 0.0, 0.0]);
                continue;
            }
            let i = (pos.floor() as usize).min(rows - 1);
            let theta = pos - i as f64;
            let (a, b) = (lead_row(i), lead_row((i + 1).min(rows - 1)));
            for j in 0..3 {
                let (x, y) = (a[History::GLOBAL + j], b[History::GLOBAL + j]);
                h.data.push(x + theta * (y - x));
            }
            if h.guard_column {
                held += if theta < 0.5 { a[lw - 1] } else { b[lw - 1] };
            }
        }
        if h.guard_column {
            h.data.push(held);
        }
    }
    h.window_start = rows.saturating_sub(1);
}

#[cfg(test)]
mod tests {
    use crate::params::{ControlLaw, IrregularityKind, Params, PreviewSource};
    use crate::simulation::Simulation;
    use crate::Summary;

    fn rough(speed: f64, law: ControlLaw, preview: PreviewSource, seed: u64) -> Params {
        let mut p = Params::resonance();
        p.irregularity.kind = IrregularityKind::Psd;
        p.irregularity.seed = seed;
        p.train.speed_kmh = speed;
        p.control.law = law;
        p.control.preview = preview;
        p
    }

    fn both(p: &Params) -> (Summary, Summary) {
        let mut sim = Simulation::from_params(p).unwrap();
        let lead = sim.run_to_end();
        sim.restart_with_whole_train_run_in();
        (lead, sim.run_to_end())
    }

    /// The run-in by the lead vehicle gives the train's state of the run-in of every vehicle:
    /// the window's a_v,max, gap extremes and per-vehicle maxima agree with the whole train's
    /// run-in at a speed whose shift k d / v is a whole number of steps (360 km/h: 1e-6, the
    /// rounding of another time grid; measured 3e-9) and at speeds where it is not, within
    /// 1e-5 under `ems` and `lqr` (the interpolation within a step, O(dt^4); measured 4e-8
    /// and 1e-6) and 5e-3 under `lqr` with map preview (measured 1.4e-3 at 350 km/h and
    /// 3.0e-3 at 360 km/h: the design holds its amplifier at the 440 V limit a quarter of
    /// the time, and each entry and release falls on a step, not on the shifted time; and the
    /// feed-forward sums the map's rail accelerations at each vehicle's own step times, where
    /// the 1 m wavelengths, 10 samples a period at 350 km/h, alias differently). The run-in's extremes are the lead's, whose run-in holds every other
    /// vehicle's: within 1e-3 of the train's, the peaks of vehicle k sampled at another
    /// phase of the step (measured 2e-5, 2e-3 with map preview at 350 km/h).
    /// Vehicles closer than one step (0.05 m at 360 km/h, 0.5 step) share the lead's kept
    /// states: the run-in still gives each its own, as the whole train's does (1e-6).
    #[test]
    fn vehicles_closer_than_a_step_share_the_kept_states() {
        let mut p = rough(360.0, ControlLaw::Ems, PreviewSource::None, 3);
        (p.train.count, p.train.spacing) = (4, 0.05);
        let (a, b) = both(&p);
        for (x, y) in a.a_v_max_per_vehicle.iter().zip(&b.a_v_max_per_vehicle) {
            assert!((x - y).abs() <= 1e-6 * y, "{x} vs {y}");
        }
        assert!(a.a_v_max_per_vehicle.iter().all(|x| *x > 0.0));
    }

    /// A handed-over run-in that the caller steps through without changing anything is the
    /// run-in: bit for bit when the whole train runs in (one vehicle; MPC), within the time
    /// shift's interpolation when the lead runs in alone (`ems` at 350 km/h, where the shift is
    /// not a whole number of steps: 1e-5 as in `lead_run_in_equals_the_whole_train_run_in`,
    /// whose interpolation error this is). The start stops H before t = 0 (rounded to steps),
    /// the run-in record covers both parts, and a hand-over longer than the run-in hands over
    /// the whole run-in.
    #[test]
    fn a_hand_over_stepped_through_is_the_run_in() {
        for (count, speed, tol) in [(1, 360.0, 0.0), (4, 350.0, 1e-5)] {
            let mut p = rough(speed, ControlLaw::Ems, PreviewSource::None, 3);
            p.train.count = count;
            let whole = Simulation::from_params(&p).unwrap().run_to_end();
            let mut sim = Simulation::from_params(&p).unwrap();
            assert_eq!(sim.set_hand_over(0.5004), 500);
            assert!(!sim.in_hand_over(), "takes effect at the next start");
            sim.reset(speed, 3, 1.0).unwrap();
            assert!(sim.in_hand_over());
            assert!((sim.time() + 0.5).abs() < 1e-12, "{}", sim.time());
            assert!(sim.run_in().is_none());
            assert_eq!(sim.steps_to_end(), 500 + sim.model().steps);
            let handed = sim.run_to_end();
            assert!(!sim.in_hand_over());
            if tol == 0.0 {
                assert_eq!(whole, handed);
            } else {
                let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
                assert!(
                    rel(handed.a_v_max, whole.a_v_max) < tol,
                    "{handed:?} {whole:?}"
                );
                assert!(rel(handed.gap_min.unwrap(), whole.gap_min.unwrap()) < tol);
                let (a, b) = (handed.run_in.unwrap(), whole.run_in.unwrap());
                assert_eq!((a.steps, a.distance), (b.steps, b.distance));
                assert!(rel(a.a_v_max, b.a_v_max) < 1e-3, "{a:?} {b:?}");
                assert!(rel(a.gap_min.unwrap(), b.gap_min.unwrap()) < 1e-3);
            }
        }
        let p = rough(360.0, ControlLaw::Ems, PreviewSource::None, 3);
        let mut sim = Simulation::from_params(&p).unwrap();
        let steps = sim.model().run_in_steps;
        assert_eq!(sim.set_hand_over(1e3), steps);
        sim.reset(360.0, 3, 1.0).unwrap();
        assert_eq!(sim.steps_to_end(), steps + sim.model().steps);
        let a = sim.run_to_end();
        let b = Simulation::from_params(&p).unwrap().run_to_end();
        assert_eq!(a.status, b.status);
        assert!(
            (a.a_v_max - b.a_v_max).abs() < 1e-5 * b.a_v_max,
            "{a:?} {b:?}"
        );
    }

    #[test]
    fn lead_run_in_equals_the_whole_train_run_in() {
        for (speed, law, preview, tol) in [
            (360.0, ControlLaw::Ems, PreviewSource::None, 1e-6),
            (350.0, ControlLaw::Ems, PreviewSource::None, 1e-5),
            (555.0, ControlLaw::Lqr, PreviewSource::None, 1e-5),
            (360.0, ControlLaw::Lqr, PreviewSource::Map, 5e-3),
            (350.0, ControlLaw::Lqr, PreviewSource::Map, 5e-3),
        ] {
            let (a, b) = both(&rough(speed, law, preview, 3));
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1e-12);
            let worst = a
                .a_v_max_per_vehicle
                .iter()
                .zip(&b.a_v_max_per_vehicle)
                .map(|(x, y)| rel(*x, *y))
                .fold(0.0f64, f64::max);
            let gap = rel(a.gap_min.unwrap(), b.gap_min.unwrap())
                .max(rel(a.gap_max.unwrap(), b.gap_max.unwrap()));
            let (ra, rb) = (a.run_in.clone().unwrap(), b.run_in.clone().unwrap());
            eprintln!(
                "{speed} km/h {law:?} {preview:?}: a_v,max {} vs {} (worst vehicle {worst:.1e}), gaps {gap:.1e}, run-in a_v,max {} vs {}",
                a.a_v_max, b.a_v_max, ra.a_v_max, rb.a_v_max
            );
            assert!(rel(a.a_v_max, b.a_v_max) < tol && worst < tol && gap < tol);
            assert!(rel(ra.a_v_max, rb.a_v_max) < 5e-3, "{ra:?} {rb:?}");
            assert_eq!(a.steps, b.steps);
        }
    }
}
