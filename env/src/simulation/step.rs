//! The step: [`StepOutcome`], what one step did, and [`Simulation::step`], the
//! incremental-iterative Newmark step t -> t + dt (predictor, partitioned iteration, commit,
//! checks and observers), with the vehicles at rest that it leaves out.

use super::{Increments, Model, Simulation};
use crate::metrics::Status;
use crate::vehicle::Dofs;
use std::sync::Arc;

/// What one [`Simulation::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// Advanced by dt; the passage goes on.
    Advanced,
    /// The passage is complete (t >= t_end) without failure; stepping further does nothing.
    Complete,
    /// Levitation was lost (a gap left (0, 2 h0), or a state became non-finite).
    LevitationLost,
    /// The iteration did not converge within `solver.max_iterations`.
    NotConverged,
}

impl StepOutcome {
    /// The run's status after this outcome.
    pub fn status(self) -> Status {
        match self {
            StepOutcome::Advanced | StepOutcome::Complete => Status::Ok,
            StepOutcome::LevitationLost => Status::LevitationLost,
            StepOutcome::NotConverged => Status::NotConverged,
        }
    }

    /// Whether the run can take another step.
    pub fn is_running(self) -> bool {
        self == StepOutcome::Advanced
    }
}

impl Simulation {
    /// One Newmark step t -> t + dt by the incremental-iterative scheme; does nothing once the
    /// run has failed or is complete. Allocation-free.
    pub fn step(&mut self) -> StepOutcome {
        if self.is_done() {
            return self.outcome();
        }
        // A deferred run-in stepped by the caller is the whole train's run-in.
        self.run_in_pending = false;
        let model = Arc::clone(&self.model);
        self.mpc_update(&model);
        let nm = model.newmark;
        let index = self.index() + 1;
        let t1 = index as f64 * nm.dt;
        // In the run-in (t1 <= 0) no vehicle is on the span and the guideway is at rest: its
        // modes are left out (their corrections would be exact zeros).
        let guideway = self.clock == 0;
        for k in 0..model.count {
            self.work.was_span[k] = self.work.span[k];
            self.work.u_rate_old[k] = self.work.contact[k].u_rate;
        }
        self.locate_vehicles(&model, t1);
        // The spans stepped to t1; a span that drops out keeps its committed state in both
        // buffers (frozen: it no longer acts on anything measured).
        let stepped = if guideway {
            Simulation::stepped_spans(&model, t1)
        } else {
            0..0
        };
        let dropped = self.work.stepped.start..stepped.start.min(self.work.stepped.end);
        if !dropped.is_empty() {
            let range = model.guideway.modes_of(dropped);
            let (m, t) = (&self.state.modal, &mut self.work.modal);
            t.q[range.clone()].copy_from_slice(&m.q[range.clone()]);
            t.qd[range.clone()].copy_from_slice(&m.qd[range.clone()]);
            t.qdd[range.clone()].copy_from_slice(&m.qdd[range]);
        }
        self.work.stepped = stepped.clone();
        let modes = model.guideway.modes_of(stepped.clone());
        self.prepare_preview(&model, index);
        // The vehicles from `active` on stay at rest through this step: their trial state is
        // the rest state (zeros of positive sign, as stepping the rest state leaves them), and
        // nothing below touches them.
        let active = self.resting_from(&model, t1);
        self.work.vehicles[active..].fill(Dofs::default());
        self.work.rail[active..].fill([0.0; 3]);
        // Predictor (Eq. 16-17) with the increment extrapolated from the last two steps
        // (`docs/model.md`, "Predictor"); the iteration then corrects it (Eq. 19-22).
        let (m, t) = (&self.state.modal, &mut self.work.modal);
        let r = modes.clone();
        let committed = m.q[r.clone()]
            .iter()
            .zip(&m.qd[r.clone()])
            .zip(&m.qdd[r.clone()]);
        let trial = t.q[r.clone()]
            .iter_mut()
            .zip(&mut t.qd[r.clone()])
            .zip(&mut t.qdd[r.clone()]);
        if guideway {
            for ((((q, qd), qdd), ((q0, qd0), qdd0)), inc) in
                trial.zip(committed).zip(&self.state.increments.modes[r])
            {
                (*q, *qd, *qdd) = nm.predict_with(*q0, *qd0, *qdd0, Increments::extrapolate(*inc));
            }
        }
        let increments = &self.state.increments.vehicles[..active];
        for ((trial, d), inc) in self.work.vehicles[..active]
            .iter_mut()
            .zip(&self.state.vehicles[..active])
            .zip(increments)
        {
            for i in 0..3 {
                let guess = Increments::extrapolate([inc[0][i], inc[1][i]]);
                (trial.u[i], trial.ud[i], trial.udd[i]) =
                    nm.predict_with(d.u[i], d.ud[i], d.udd[i], guess);
            }
        }
        for (trial, r) in self.work.rail[..active]
            .iter_mut()
            .zip(&self.state.rail[..active])
        {
            let (a, b, c) = nm.predict(r[0], r[1], r[2]);
            *trial = [a, b, c];
        }
        let tol2 = model.params.solver.tolerance.powi(2);
        let mut converged = false;
        let mut norm2 = 0.0;
        for iteration in 0..model.params.solver.max_iterations {
            self.observer.maxima.iterations += 1;
            self.update_contacts(&model, true);
            self.correct_rail_filter(active);
            norm2 = self.correct_vehicles(&model, active, iteration == 0);
            if guideway {
                norm2 += self.correct_guideway(&model);
            }
            if !norm2.is_finite() {
                break;
            }
            if norm2 <= tol2 {
                converged = true;
                break;
            }
        }
        // Commit t + dt, remembering the increments for the next prediction.
        let inc = &mut self.state.increments;
        for ((i, new), old) in inc.vehicles[..active]
            .iter_mut()
            .zip(&self.work.vehicles)
            .zip(&self.state.vehicles)
        {
            i[1] = i[0];
            i[0] = std::array::from_fn(|j| new.u[j] - old.u[j]);
        }
        if guideway {
            for ((i, new), old) in inc.modes[modes.clone()]
                .iter_mut()
                .zip(&self.work.modal.q[modes.clone()])
                .zip(&self.state.modal.q[modes.clone()])
            {
                *i = [new - old, i[0]];
            }
            std::mem::swap(&mut self.state.modal, &mut self.work.modal);
        }
        std::mem::swap(&mut self.state.vehicles, &mut self.work.vehicles);
        std::mem::swap(&mut self.state.rail, &mut self.work.rail);
        self.state.time = t1;
        self.state.steps += 1;
        // In the run-in no vehicle is on the span: no kinematics and no force on it (the
        // contacts under the vehicles were set by `locate_vehicles`).
        if guideway {
            self.update_contacts(&model, false);
        }
        self.record_preview(&model);
        self.apply_support_kinks(&model);
        self.apply_guard(active);
        self.limit_amplifiers(active);
        if !norm2.is_finite() {
            self.fail(
                Status::LevitationLost,
                None,
                "a state became non-finite".to_string(),
            );
        } else if !converged {
            self.fail(
                Status::NotConverged,
                None,
                format!(
                    "unbalance {:.3e} m/s^2 above tolerance {:.3e} after {} iterations",
                    norm2.sqrt(),
                    model.params.solver.tolerance,
                    model.params.solver.max_iterations
                ),
            );
        }
        if self.status == Status::Ok {
            if guideway {
                self.observe(&model);
            } else {
                self.observe_run_in(&model);
            }
        }
        self.record_row();
        // A handed-over run-in ends at t = 0 (or where it fails), as the start's own does.
        if self.in_hand_over && (self.index() == 0 || self.status != Status::Ok) {
            self.end_run_in();
        }
        self.outcome()
    }

    /// The spans stepped in the step to t1 (s), a contiguous range of span indices: span j
    /// from the time the lead vehicle reaches it (x_0 >= j L) until the last vehicle is
    /// max(d, v T_1) beyond its end (one spacing, as the paper's window runs past its one
    /// span, or one fundamental period T_1 if longer: the free vibration's envelope only
    /// decays after that, so its largest values are taken); the last span to the window's
    /// end. The others are at rest (ahead) or ring down unmeasured (behind), acting on no
    /// vehicle: the cost of a step follows the train, not the line (`docs/model.md` 2.1).
    pub(super) fn stepped_spans(model: &Model, t1: f64) -> std::ops::Range<usize> {
        let g = &model.guideway;
        let lead = model.position(0, t1);
        if lead < 0.0 {
            return 0..0;
        }
        let last = g.spans - 1;
        let hi = ((lead / g.length) as usize).min(last);
        if g.units() == 1 {
            // One modal unit (a single span, or the continuous beam): all of it.
            return 0..g.spans;
        }
        let tail = model.position(model.count - 1, t1) - model.ring_down;
        // The first span whose end the tail (less the ring-down) has not passed.
        let lo = if tail <= g.length {
            0
        } else {
            ((tail / g.length).ceil() as usize - 1).min(last)
        };
        lo..(hi + 1).max(lo)
    }

    /// The first of the vehicles that stay at rest through the step to t1 (s), all behind it
    /// too: `model.count` when none does. A vehicle stays at rest when it is still before the
    /// span at t1 on a smooth approach and its committed state is the rest state: zero
    /// displacements, rates and accelerations, predictor memory, rail filter and voltage
    /// correction, amplifier linear. Its inputs (rail, irregularity, preview) are then zero,
    /// so every correction the step would compute for it is zero and its state stays exactly
    /// the rest state (`docs/model.md` 7, "Vehicles at rest"); leaving it out changes no
    /// result (tested bit for bit). Never with preview or MPC, whose inputs look ahead.
    pub(super) fn resting_from(&self, model: &Model, t1: f64) -> usize {
        let n = model.count;
        // The rail is an exact zero before the span on a smooth guideway, and before the
        // fade-in of a run-in's approach.
        let quiet = if model.profile.is_smooth() {
            0.0
        } else if let Some(start) = model.fade_from {
            start
        } else {
            return n;
        };
        if !self.skip_resting || model.preview.is_some() || model.mpc.is_some() {
            return n;
        }
        // Whether every one of `xs` is a zero (of either sign), without a branch per value.
        fn zeros<const N: usize>(xs: &[f64; N]) -> bool {
            xs.iter().fold(0u64, |bits, x| bits | (x.to_bits() << 1)) == 0
        }
        let s = &self.state;
        let mut first = n;
        while first > 0 {
            let k = first - 1;
            if model.position(k, t1) >= quiet || s.saturation[k] != 0 {
                break;
            }
            let d = &s.vehicles[k];
            let [last, before] = &s.increments.vehicles[k];
            let scalars = [s.voltage[k], s.feedforward_rate[k], s.guard_flux[k]];
            let rest = zeros(&d.u)
                && zeros(&d.ud)
                && zeros(&d.udd)
                && zeros(last)
                && zeros(before)
                && zeros(&s.rail[k])
                && zeros(&scalars);
            if !rest {
                break;
            }
            first = k;
        }
        first
    }
}
