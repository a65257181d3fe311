//! The program of one vehicle (`docs/model.md` 5.11): its scaled coefficients from the design
//! model ([`Program`]), its rows in Clarabel's form (the Newmark equalities, the gap band, the
//! amplifier limit and the objective), and the solve with its read-back of the optimum.

use super::{BoundError, BoundOptions, BoundStart, Objective, Optimum};
use crate::control::lqr::{state, DesignModel, Weights};
use crate::linalg::sparse::Triplets;
use crate::params::{ConfigError, Params};
use crate::vehicle::Vehicle;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
};
use std::time::Instant;

/// Variables of step n: Y1, Y2, V1, V2 (y1/h0, y2/h0, y1'/h0, y2'/h0; time in s), then with the
/// amplifier limit E (e/e_u at t_n), without it S (the force of the interval (t_n, t_n+1):
/// E_n + E_n+1, the only combination of the step forces that the average-acceleration rule
/// sees; free, so the step forces need not be variables).
pub(super) const PER_STEP: usize = 5;
const Y1: usize = 0;
const Y2: usize = 1;
const V1: usize = 2;
const V2: usize = 3;
const E: usize = 4;
pub(super) const S: usize = 4;

/// The coefficients of one vehicle's program (scaled), shared by its vehicles.
#[derive(Debug, Clone)]
pub(super) struct Program {
    pub(super) h0: f64,
    dt: f64,
    /// The state part of a1 (h0/s^2) = sum of these times (Y1, Y2, V1, V2); the force adds E.
    pub(super) a1: [f64; 4],
    /// a2 (h0/s^2) = sum of these times (Y1, Y2, V1, V2).
    pub(super) a2: [f64; 4],
    /// dV / (R0 i0) = cy (Y1 - P) + ce E + cw E' (the flux rate in e_u/s).
    cy: f64,
    ce: f64,
    cw: f64,
    /// The flux unit e_u (A/m).
    e_unit: f64,
    /// V_max / (R0 i0).
    v_max: f64,
    /// R0 i0 (V), the voltage unit.
    nominal: f64,
    band: f64,
    amplifier: bool,
    /// Whether the state at t = 0 is free ([`BoundStart::Free`]).
    free_start: bool,
}

impl Program {
    pub(super) fn new(p: &Params, opt: &BoundOptions) -> Program {
        use state::*;
        let vehicle = Vehicle::new(p);
        let w = Weights {
            body: 0.0,
            gap: 1.0,
            integral: 1.0,
        };
        let m = DesignModel::new(&vehicle, &w);
        let a = &m.a;
        // e_u: the flux error whose force accelerates the magnet by h0 / s^2.
        let e_unit = vehicle.h0 / a[(MAGNET_VELOCITY, FLUX)];
        let row = |r: usize| {
            // s = y2 - y1: the stroke coefficient goes to Y2 with +, to Y1 with -.
            let ks = a[(r, STROKE)];
            [-ks, ks, a[(r, MAGNET_VELOCITY)], a[(r, BODY_VELOCITY)]]
        };
        // Coil row: e' = A[e,dh] dh + A[e,e] e + B[e] dV, so dV = (e' - A[e,dh] dh - A[e,e] e) / B[e].
        let nominal = vehicle.r0 * vehicle.i0;
        let be = m.b[(FLUX, 0)];
        Program {
            h0: vehicle.h0,
            dt: opt.stride as f64 * p.solver.dt,
            a1: row(MAGNET_VELOCITY),
            a2: row(BODY_VELOCITY),
            cy: -a[(FLUX, GAP)] * vehicle.h0 / (be * nominal),
            ce: -a[(FLUX, FLUX)] * e_unit / (be * nominal),
            cw: e_unit / (be * nominal),
            e_unit,
            v_max: p.control.v_max / nominal,
            nominal,
            band: opt.band,
            amplifier: opt.amplifier,
            free_start: opt.start == BoundStart::Free,
        }
    }

    /// Solve the program of vehicle `k` (0-based) on the rail `rho` (m, one sample per control
    /// period) from `init` = (y1, y2, y1', y2', e). `None` when it is infeasible.
    pub(super) fn solve(
        &self,
        k: usize,
        rho: &[f64],
        init: &[f64; 5],
        objective: Objective,
    ) -> Result<Option<Optimum>, BoundError> {
        let start = Instant::now();
        let qp = self.assemble(rho, init, objective)?;
        let solver_error = |status: String| BoundError::Solver {
            vehicle: k + 1,
            status,
        };
        let settings = DefaultSettingsBuilder::default()
            .verbose(std::env::var_os("BOUND_VERBOSE").is_some())
            .max_iter(200)
            .build()
            .map_err(|e| solver_error(e.to_string()))?;
        let cones = [
            ZeroConeT(qp.equalities),
            NonnegativeConeT(qp.b.len() - qp.equalities),
        ];
        let mut solver = DefaultSolver::new(&qp.p, &qp.q, &qp.a, &qp.b, &cones, settings)
            .map_err(|e| solver_error(format!("{e:?}")))?;
        solver.solve();
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Ok(None)
            }
            s => return Err(solver_error(format!("{s:?}"))),
        }
        let x = &sol.x;
        let n_steps = rho.len() - 1;
        let (mut peak_a, mut sum_sq, mut v_used, mut excursion) = (0.0f64, 0.0, 0.0f64, 0.0f64);
        for n in 0..=n_steps {
            if self.amplifier && n < n_steps {
                let (c, r) = self.mean_voltage(n, rho);
                let volts = 1.0 + r + c.iter().map(|&(i, c)| c * x[i]).sum::<f64>();
                v_used = v_used.max(volts.abs());
            }
            if n == 0 && !self.free_start {
                continue;
            }
            let dh = x[n * PER_STEP + Y1] - rho[n] / self.h0;
            excursion = excursion.max(dh.abs());
            let acc: f64 = (0..4)
                .map(|j| self.a2[j] * x[n * PER_STEP + j])
                .sum::<f64>()
                * self.h0;
            peak_a = peak_a.max(acc.abs());
            sum_sq += acc * acc;
        }
        Ok(Some(Optimum {
            a_v_max: peak_a,
            a_v_rms: (sum_sq / n_steps as f64).sqrt(),
            v_max_used: if self.amplifier {
                v_used * self.nominal
            } else {
                f64::NAN
            },
            gap_excursion: excursion,
            iterations: sol.iterations,
            solve_seconds: start.elapsed().as_secs_f64(),
            status: format!("{:?}", sol.status),
        }))
    }

    /// The interval-mean voltage (V - R0 i0) / (R0 i0) over (t_n, t_n+1) as coefficients of
    /// the variables, with its rail part (the constant): the mean of the step points' dV, since
    /// the trapezoid rule on e makes the mean of e' over the interval (e_n+1 - e_n) / dt.
    fn mean_voltage(&self, n: usize, rho: &[f64]) -> ([(usize, f64); 4], f64) {
        let ix = |n: usize, j: usize| n * PER_STEP + j;
        let c = 0.5 * self.cy;
        let cw = self.cw / self.dt;
        (
            [
                (ix(n, Y1), c),
                (ix(n + 1, Y1), c),
                (ix(n, E), 0.5 * self.ce - cw),
                (ix(n + 1, E), 0.5 * self.ce + cw),
            ],
            -c * (rho[n] + rho[n + 1]) / self.h0,
        )
    }

    /// The program in Clarabel's form: min 1/2 x' P x + q' x s.t. A x + s = b, s in
    /// {0}^equalities x R+^rest.
    pub(super) fn assemble(
        &self,
        rho: &[f64],
        init: &[f64; 5],
        objective: Objective,
    ) -> Result<Qp, BoundError> {
        let n_steps = rho.len().saturating_sub(1);
        if n_steps == 0 || rho.iter().chain(init).any(|x| !x.is_finite()) {
            return Err(ConfigError::new(
                "rail",
                format!("{} samples", rho.len()),
                "at least two finite samples",
            )
            .into());
        }
        let peak = objective == Objective::Peak;
        let ix = |n: usize, j: usize| n * PER_STEP + j;
        let t_var = PER_STEP * (n_steps + 1);
        let n_var = t_var + usize::from(peak);
        let mut rows = Triplets::default();
        let mut b = Vec::new();
        // Equalities (the zero cone): the initial state (unless free), then the
        // average-acceleration rule.
        if !self.free_start {
            for (j, x) in init[..4].iter().enumerate() {
                rows.row(&[(ix(0, j), 1.0)]);
                b.push(x / self.h0);
            }
        }
        if self.amplifier {
            if !self.free_start {
                rows.row(&[(ix(0, E), 1.0)]);
                b.push(init[4] / self.e_unit);
            }
        } else {
            // The last interval's force does not exist.
            rows.row(&[(ix(n_steps, S), 1.0)]);
            b.push(0.0);
        }
        let dt = self.dt;
        let state_part = |n: usize, c: &[f64; 4]| -> [(usize, f64); 4] {
            std::array::from_fn(|j| (ix(n, j), c[j]))
        };
        for n in 0..n_steps {
            for (u, v, c, force) in [(Y1, V1, &self.a1, true), (Y2, V2, &self.a2, false)] {
                // a_n + a_n+1 (h0/s^2): the state parts and, for the magnet, the force.
                let mut sum: Vec<(usize, f64)> = state_part(n, c).to_vec();
                sum.extend(state_part(n + 1, c));
                if force {
                    if self.amplifier {
                        sum.extend([(ix(n, E), 1.0), (ix(n + 1, E), 1.0)]);
                    } else {
                        sum.push((ix(n, S), 1.0));
                    }
                }
                // (u_n+1 - u_n) / dt = v_n + dt/4 (a_n + a_n+1).
                let mut r = vec![
                    (ix(n + 1, u), 1.0 / dt),
                    (ix(n, u), -1.0 / dt),
                    (ix(n, v), -1.0),
                ];
                r.extend(sum.iter().map(|&(i, c)| (i, -0.25 * dt * c)));
                rows.row(&r);
                b.push(0.0);
                // (v_n+1 - v_n) / dt = (a_n + a_n+1) / 2.
                let mut r = vec![(ix(n + 1, v), 1.0 / dt), (ix(n, v), -1.0 / dt)];
                r.extend(sum.iter().map(|&(i, c)| (i, -0.5 * c)));
                rows.row(&r);
                b.push(0.0);
            }
        }
        let equalities = b.len();
        // Inequalities A x <= b (the nonnegative cone); from t = 0 when the start is free.
        let first = usize::from(!self.free_start);
        for n in first..=n_steps {
            let p = rho[n] / self.h0;
            rows.row(&[(ix(n, Y1), 1.0)]);
            b.push(p + self.band);
            rows.row(&[(ix(n, Y1), -1.0)]);
            b.push(self.band - p);
        }
        if self.amplifier {
            // -v_max <= 1 + (mean dV over the interval) <= v_max.
            for n in 0..n_steps {
                let (row, r) = self.mean_voltage(n, rho);
                rows.row(&row);
                b.push(self.v_max - 1.0 - r);
                rows.row(&row.map(|(i, c)| (i, -c)));
                b.push(self.v_max + 1.0 + r);
            }
        }
        let mut q = vec![0.0; n_var];
        let mut pm = Triplets::default();
        if peak {
            for n in first..=n_steps {
                // a2 - t <= 0 and -a2 - t <= 0.
                let a2 = state_part(n, &self.a2);
                let mut r = a2.to_vec();
                r.push((t_var, -1.0));
                rows.row(&r);
                b.push(0.0);
                let mut r: Vec<_> = a2.iter().map(|&(i, c)| (i, -c)).collect();
                r.push((t_var, -1.0));
                rows.row(&r);
                b.push(0.0);
            }
            q[t_var] = 1.0;
        } else {
            // 1/2 x' P x = (1/N) sum_n a2_n^2: P = (2/N) sum_n c c' (upper triangle).
            let w = 2.0 / n_steps as f64;
            for n in first..=n_steps {
                let c = state_part(n, &self.a2);
                for (i, &(ci, cc)) in c.iter().enumerate() {
                    for &(cj, dc) in &c[i..] {
                        pm.push(ci.min(cj), ci.max(cj), w * cc * dc);
                    }
                }
            }
        }
        let m_rows = b.len();
        Ok(Qp {
            a: rows.csc(m_rows, n_var),
            p: pm.csc(n_var, n_var),
            q,
            b,
            equalities,
        })
    }
}

/// One assembled program.
pub(super) struct Qp {
    p: CscMatrix<f64>,
    q: Vec<f64>,
    pub(super) a: CscMatrix<f64>,
    pub(super) b: Vec<f64>,
    pub(super) equalities: usize,
}
