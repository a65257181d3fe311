//! The clairvoyant bound (`docs/model.md` 5.11): for each vehicle of a passage, the least peak
//! car-body acceleration max_n |a2(t_n)| (m/s^2) that any control of its coil voltage could
//! reach knowing the whole rail profile in advance, subject to the vehicle's linearised
//! dynamics, the gap band and the amplifier limit. A linear program over the whole passage,
//! solved by Clarabel (interior point, sparse); the RMS version min sum_n a2(t_n)^2 is a QP.
//!
//! **Dynamics.** The design model of `docs/model.md` 5.9 ([`DesignModel`]: states z, dh, s, v1,
//! v2, e; input dV = V - R0 i0; disturbance the rail rate), written with the positions y1, y2
//! (m, positive down) in place of dh and s: dh = y1 - rho (the rail enters as its position
//! rho = u_d(x_k) - r(x_k), not its rate), s = y2 - y1; the gap integral z is a state of the
//! controller only and has no constraint, so it is left out. With F = 2 p0 / gamma0 (N m/A):
//!
//! ```text
//!   m1 y1'' = kv (y2 - y1) + cv (y2' - y1') + F e      (magnet; F e the linearised force)
//!   m2 y2'' = -kv (y2 - y1) - cv (y2' - y1')          (car body: a2 = y2'')
//!   dV      = R0 gamma0 dh - R0 h0 e - Gamma0 e'       (Eq. 8 linearised)
//! ```
//!
//! **Discretisation.** The stepper's own rule: the average-acceleration Newmark rule (beta =
//! 1/4, gamma = 1/2, the solver's dt) on y1 and y2 with the equations of motion at every step
//! point t_n = n dt, the trapezoid rule on e. A simulated passage of the same configuration
//! satisfies the mechanical equations of the program exactly (its committed states obey the
//! same Newmark relations and the car-body equation, which is linear), with the force of each
//! interval read from its magnet accelerations: the program without the amplifier limit is a
//! strict lower bound of every simulated run on the same rail (test
//! `a_simulated_passage_is_feasible_without_the_amplifier_limit`). An optional stride s (a
//! control period s dt) makes the program smaller at the price of that exactness.
//!
//! **Constraints.** Start at the simulated passage's initial state (the equilibrium riding on
//! the rail: y1 = y2 = rho(0), e = 0); |y1 - rho| <= 0.7 h0 at every step (the gap band
//! (0.3, 1.7) h0); |R0 i0 + dV| <= V_max (`control.v_max`, linearised) for the mean of dV
//! over every interval (t_n, t_n+1), the mean of its two points; -t <= a2(t_n) <= t for
//! n = 1..N, minimise t.
//!
//! **The rail.** rho_k(t_n) is the rail position vehicle k senses in a simulated passage of
//! the configuration ([`sense_rail`]): y1 - (h - h0) from its state and gap, rigid track plus
//! irregularity plus the span's deflection under the train in that run. The deflection of
//! another law's run differs slightly (its forces differ); the tests bound that effect.
//!
//! Variables are scaled (lengths in h0, time in s, e in the flux error that accelerates the
//! magnet by h0 / s^2) and Clarabel equilibrates the rest. Bad input returns a
//! [`BoundError`], never a panic.

use crate::control::lqr::{state, DesignModel, Weights};
use crate::params::{ConfigError, Params, VehicleModel};
use crate::simulation::Simulation;
use crate::vehicle::Vehicle;
use crate::{Status, Summary};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// The gap band as a fraction of h0: |h - h0| <= 0.7 h0, i.e. h in (0.3, 1.7) h0 (the
/// feasibility rule of the benchmark and `docs/model.md` 5.7).
pub const GAP_BAND: f64 = 0.7;

/// The largest program accepted: samples per vehicle ((N + 1) steps; at 7 variables a step).
pub const MAX_SAMPLES: usize = 200_000;

/// Why a bound could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoundError {
    /// Bad configuration or options (the CLI's exit 2).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The passage that supplies the rail did not finish `ok`.
    #[error("the passage that supplies the rail (the configuration's own law) ended {status} at t = {time:.3} s: {reason}; the bound needs the whole passage (choose a law or setting that completes it)")]
    Passage {
        /// The status word.
        status: &'static str,
        /// When it failed (s).
        time: f64,
        /// What happened.
        reason: String,
    },
    /// The solver stopped without a solution.
    #[error("vehicle {vehicle}: the solver stopped with status {status}")]
    Solver {
        /// Vehicle index (1-based, as printed).
        vehicle: usize,
        /// Clarabel's status.
        status: String,
    },
}

/// The rail every vehicle sensed in one simulated passage, sampled at every committed step.
#[derive(Debug, Clone, PartialEq)]
pub struct SensedRail {
    /// Time between samples dt (s), the solver's step.
    pub dt: f64,
    /// Per vehicle, rho_k(t_n) = y1 - (h - h0) (m, positive down), n = 0..=N.
    pub rho: Vec<Vec<f64>>,
    /// Per vehicle the initial (y1, y2, y1', y2') (m, m, m/s, m/s) and e (A/m) at t = 0.
    pub initial: Vec<[f64; 5]>,
    /// The passage's summary (its law's a_v,max per vehicle on this rail, gaps, ...).
    pub summary: Summary,
}

/// Run the passage of `p` step by step and record the rail each vehicle senses,
/// rho_k = y1_k - (h_k - h0) (`docs/model.md` 5.10). Needs the `maglev` model and a passage that
/// ends `ok` ([`BoundError::Passage`] otherwise).
pub fn sense_rail(p: &Params) -> Result<SensedRail, BoundError> {
    if p.vehicle.model != VehicleModel::Maglev {
        return Err(ConfigError::new(
            "vehicle.model",
            p.vehicle.model.name(),
            "maglev (the bound is over the coil voltage of a maglev vehicle)",
        )
        .into());
    }
    let mut sim = Simulation::from_params(p)?;
    let n = sim.model().count;
    let steps = sim.model().steps;
    if steps + 1 > MAX_SAMPLES {
        return Err(ConfigError::new(
            "solver.dt",
            format!("{} ({} steps)", p.solver.dt, steps),
            format!(
                "a passage of at most {} steps for the bound",
                MAX_SAMPLES - 1
            ),
        )
        .into());
    }
    let h0 = sim.model().vehicle.h0;
    let mut rho: Vec<Vec<f64>> = (0..n).map(|_| Vec::with_capacity(steps + 1)).collect();
    let record = |sim: &Simulation, rho: &mut Vec<Vec<f64>>| {
        for (k, r) in rho.iter_mut().enumerate() {
            r.push(sim.vehicle_state(k).0[0] - (sim.gap(k) - h0));
        }
    };
    record(&sim, &mut rho);
    let initial = (0..n)
        .map(|k| {
            let (u, ud, _) = sim.vehicle_state(k);
            [u[0], u[1], ud[0], ud[1], u[2]]
        })
        .collect();
    while sim.step().is_running() {
        record(&sim, &mut rho);
    }
    let summary = sim.summary();
    if summary.status != Status::Ok {
        let f = summary.failure.clone();
        return Err(BoundError::Passage {
            status: summary.status.as_str(),
            time: f.as_ref().map_or(sim.time(), |f| f.time),
            reason: f.map_or_else(String::new, |f| f.reason),
        });
    }
    record_last(&sim, &mut rho, h0);
    Ok(SensedRail {
        dt: p.solver.dt,
        rho,
        initial,
        summary,
    })
}

/// The completing step returns `Complete` (not running) after committing its state: record it.
fn record_last(sim: &Simulation, rho: &mut [Vec<f64>], h0: f64) {
    let want = sim.steps_taken() + 1;
    for (k, r) in rho.iter_mut().enumerate() {
        if r.len() < want {
            r.push(sim.vehicle_state(k).0[0] - (sim.gap(k) - h0));
        }
    }
}

/// What the program minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// The peak max_n |a2(t_n)| (an LP).
    Peak,
    /// The sum of squares sum_n a2(t_n)^2, reported as the RMS (a QP).
    Rms,
}

/// Options of the program.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundOptions {
    /// Half-width of the gap band as a fraction of h0 ([`GAP_BAND`] = 0.7).
    pub band: f64,
    /// Impose the amplifier limit |R0 i0 + dV| <= V_max (linearised); off gives the program
    /// of which every simulated run on the same rail is an exactly feasible point.
    pub amplifier: bool,
    /// Control period in solver steps (1: the solver's dt, the exact discretisation).
    pub stride: usize,
    /// Also solve the RMS program.
    pub rms: bool,
    /// The vehicles to bound (0-based); `None` for all.
    pub vehicles: Option<Vec<usize>>,
    /// The state at t = 0: free (the default; the bound then holds for a run from any start,
    /// the run-in included), or the sensed passage's own.
    pub start: BoundStart,
}

/// The state the program starts from at t = 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundStart {
    /// Any state: the program chooses it, within the band, the peak counted from t = 0. A
    /// lower bound of every run whatever came before the window (`docs/model.md` 5.11).
    #[default]
    Free,
    /// The sensed passage's state at t = 0 (y1, y2, y1', y2', e).
    Passage,
}

impl Default for BoundOptions {
    fn default() -> BoundOptions {
        BoundOptions {
            band: GAP_BAND,
            amplifier: true,
            stride: 1,
            rms: false,
            vehicles: None,
            start: BoundStart::Free,
        }
    }
}

/// The optimum of one program for one vehicle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Optimum {
    /// The optimal peak max_n |a2| (m/s^2) of the solution (for the RMS program, its peak).
    pub a_v_max: f64,
    /// The RMS of a2 over t_1..t_N of the solution (m/s^2).
    pub a_v_rms: f64,
    /// Largest |V| = |R0 i0 + dV| of the solution (V, linearised).
    pub v_max_used: f64,
    /// Largest |y1 - rho| / h0 of the solution.
    pub gap_excursion: f64,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time of the solve (setup included) (s).
    pub solve_seconds: f64,
    /// Clarabel's status (`Solved` or `AlmostSolved`).
    pub status: String,
}

/// The bound of one vehicle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VehicleBound {
    /// Vehicle number (1-based, 1 = first into the span).
    pub vehicle: usize,
    /// Least peak car-body acceleration (m/s^2); `None` when no control keeps the gap band
    /// within the amplifier limit (the program is infeasible).
    pub a_v_max_bound: Option<f64>,
    /// Least RMS car-body acceleration (m/s^2), when asked for and feasible.
    pub a_v_rms_bound: Option<f64>,
    /// Whether the amplifier limit is active at the peak optimum (|V| within 0.1 % of V_max):
    /// if not, the optimum is that of the program without it (convexity), which the
    /// linearisation of the coil and force does not touch.
    pub amplifier_active: bool,
    /// The peak program's optimum (`None` if infeasible).
    pub peak: Option<Optimum>,
    /// The RMS program's optimum.
    pub rms: Option<Optimum>,
    /// a_v,max of this vehicle in the passage that supplied the rail (m/s^2).
    pub a_v_max_passage: f64,
}

/// The bound of a passage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bound {
    /// Per vehicle.
    pub vehicles: Vec<VehicleBound>,
    /// The train's bound: the largest vehicle bound (m/s^2); `None` if any is infeasible.
    pub a_v_max_bound: Option<f64>,
    /// The train's RMS bound: the largest vehicle RMS bound (m/s^2), when asked for.
    pub a_v_rms_bound: Option<f64>,
    /// Samples per vehicle (N + 1).
    pub samples: usize,
    /// The control period stride dt (s).
    pub period_s: f64,
    /// Time to simulate the passage that supplied the rail (s).
    pub passage_seconds: f64,
    /// Wall time of all solves (s; the vehicles are solved in parallel).
    pub solve_seconds: f64,
    /// Sum of the per-vehicle solve times (s).
    pub solve_seconds_sum: f64,
}

/// The bound of `p`'s passage: simulate it once for the rail ([`sense_rail`]), then solve the
/// program of every vehicle (in parallel).
pub fn bound(p: &Params, opt: &BoundOptions) -> Result<Bound, BoundError> {
    check_options(p, opt)?;
    let t0 = Instant::now();
    let rail = sense_rail(p)?;
    let passage_seconds = t0.elapsed().as_secs_f64();
    bound_on_rail(p, &rail, opt).map(|mut b| {
        b.passage_seconds = passage_seconds;
        b
    })
}

fn check_options(p: &Params, opt: &BoundOptions) -> Result<(), ConfigError> {
    if !(opt.band.is_finite() && opt.band > 0.0 && opt.band < 1.0) {
        return Err(ConfigError::new(
            "band",
            opt.band,
            "a fraction of h0 in (0, 1)",
        ));
    }
    if p.solver.beta != 0.25 || p.solver.gamma != 0.5 {
        return Err(ConfigError::new(
            "solver.beta",
            format!("{} (solver.gamma = {})", p.solver.beta, p.solver.gamma),
            "0.25 with solver.gamma = 0.5: the bound's discretisation is the stepper's average-acceleration rule",
        ));
    }
    if opt.stride == 0 || opt.stride > 1000 {
        return Err(ConfigError::new(
            "stride",
            opt.stride,
            "1..=1000 solver steps",
        ));
    }
    if let Some(v) = &opt.vehicles {
        if let Some(bad) = v.iter().find(|&&k| k >= p.train.count) {
            return Err(ConfigError::new(
                "vehicle",
                bad + 1,
                format!("1..={}", p.train.count),
            ));
        }
    }
    Ok(())
}

/// The bound of `p`'s vehicles on a rail already sensed (e.g. from another law's passage).
pub fn bound_on_rail(
    p: &Params,
    rail: &SensedRail,
    opt: &BoundOptions,
) -> Result<Bound, BoundError> {
    p.validate()?;
    check_options(p, opt)?;
    if rail.rho.len() != p.train.count || rail.initial.len() != p.train.count {
        return Err(ConfigError::new(
            "rail",
            format!("{} vehicles", rail.rho.len()),
            format!("the {} vehicles of the configuration", p.train.count),
        )
        .into());
    }
    let vehicles: Vec<usize> = opt
        .vehicles
        .clone()
        .unwrap_or_else(|| (0..p.train.count).collect());
    let program = Program::new(p, opt);
    let t0 = Instant::now();
    let results: Vec<Result<VehicleBound, BoundError>> = vehicles
        .par_iter()
        .map(|&k| {
            let rho: Vec<f64> = rail.rho[k].iter().step_by(opt.stride).copied().collect();
            let peak = program.solve(k, &rho, &rail.initial[k], Objective::Peak)?;
            let rms = if opt.rms && peak.is_some() {
                program.solve(k, &rho, &rail.initial[k], Objective::Rms)?
            } else {
                None
            };
            let v_max = p.control.v_max;
            Ok(VehicleBound {
                vehicle: k + 1,
                a_v_max_bound: peak.as_ref().map(|o| o.a_v_max),
                a_v_rms_bound: rms.as_ref().map(|o| o.a_v_rms),
                amplifier_active: opt.amplifier
                    && peak
                        .as_ref()
                        .is_some_and(|o| o.v_max_used >= (1.0 - 1e-3) * v_max),
                peak,
                rms,
                a_v_max_passage: rail
                    .summary
                    .a_v_max_per_vehicle
                    .get(k)
                    .copied()
                    .unwrap_or(0.0),
            })
        })
        .collect();
    let solve_seconds = t0.elapsed().as_secs_f64();
    let vehicles: Vec<VehicleBound> = results.into_iter().collect::<Result<_, _>>()?;
    let max_of = |f: &dyn Fn(&VehicleBound) -> Option<f64>| {
        vehicles
            .iter()
            .map(f)
            .try_fold(0.0f64, |m, x| x.map(|x| m.max(x)))
    };
    let samples = rail.rho.first().map_or(0, |r| r.len().div_ceil(opt.stride));
    Ok(Bound {
        a_v_max_bound: max_of(&|v| v.a_v_max_bound),
        a_v_rms_bound: if opt.rms {
            max_of(&|v| v.a_v_rms_bound)
        } else {
            None
        },
        solve_seconds_sum: vehicles
            .iter()
            .flat_map(|v| [&v.peak, &v.rms])
            .flatten()
            .map(|o| o.solve_seconds)
            .sum(),
        vehicles,
        samples,
        period_s: opt.stride as f64 * p.solver.dt,
        passage_seconds: 0.0,
        solve_seconds,
    })
}

/// Variables of step n: Y1, Y2, V1, V2 (y1/h0, y2/h0, y1'/h0, y2'/h0; time in s), then with the
/// amplifier limit E (e/e_u at t_n), without it S (the force of the interval (t_n, t_n+1):
/// E_n + E_n+1, the only combination of the step forces that the average-acceleration rule
/// sees; free, so the step forces need not be variables).
const PER_STEP: usize = 5;
const Y1: usize = 0;
const Y2: usize = 1;
const V1: usize = 2;
const V2: usize = 3;
const E: usize = 4;
const S: usize = 4;

/// The coefficients of one vehicle's program (scaled), shared by its vehicles.
#[derive(Debug, Clone)]
struct Program {
    h0: f64,
    dt: f64,
    /// The state part of a1 (h0/s^2) = sum of these times (Y1, Y2, V1, V2); the force adds E.
    a1: [f64; 4],
    /// a2 (h0/s^2) = sum of these times (Y1, Y2, V1, V2).
    a2: [f64; 4],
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
    fn new(p: &Params, opt: &BoundOptions) -> Program {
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
    fn solve(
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
    fn assemble(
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
struct Qp {
    p: CscMatrix<f64>,
    q: Vec<f64>,
    a: CscMatrix<f64>,
    b: Vec<f64>,
    equalities: usize,
}

/// A sparse matrix under construction, row by row.
#[derive(Debug, Default)]
struct Triplets {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    next_row: usize,
}

impl Triplets {
    fn row(&mut self, entries: &[(usize, f64)]) {
        for &(j, v) in entries {
            self.rows.push(self.next_row);
            self.cols.push(j);
            self.vals.push(v);
        }
        self.next_row += 1;
    }

    fn push(&mut self, i: usize, j: usize, v: f64) {
        self.rows.push(i);
        self.cols.push(j);
        self.vals.push(v);
    }

    fn csc(self, m: usize, n: usize) -> CscMatrix<f64> {
        CscMatrix::new_from_triplets(m, n, self.rows, self.cols, self.vals)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{ControlLaw, IrregularityKind};

    /// The `resonance` preset on the PSD guideway (Eq. 26 as printed, scaled by `av_scale`).
    fn case(speed: f64, seed: u64, av_scale: f64) -> Params {
        let mut p = Params::resonance();
        p.train.speed_kmh = speed;
        p.irregularity.kind = IrregularityKind::Psd;
        p.irregularity.seed = seed;
        p.irregularity.av_scale = av_scale;
        p
    }

    /// A law setting: its label and how it changes the case.
    type Setting = (&'static str, fn(&mut Params));

    /// The law settings of the key check: `ems` (the preset's, and with the 40 m rail filter),
    /// `lqr` with q_a = 1e6 and 1e9.
    fn settings() -> Vec<Setting> {
        vec![
            ("ems", |_| {}),
            ("ems lambda_c=40", |p| p.control.track_wavelength = 40.0),
            ("lqr q_a=1e6", |p| {
                p.control.law = ControlLaw::Lqr;
                p.control.lqr_body_weight = 1e6;
            }),
            ("lqr q_a=1e9", |p| {
                p.control.law = ControlLaw::Lqr;
                p.control.lqr_body_weight = 1e9;
            }),
        ]
    }

    /// A simulated passage's committed states: per vehicle and step (y1, y2, y1', y2', y1'',
    /// y2'').
    fn trajectory(p: &Params) -> Vec<Vec<[f64; 6]>> {
        let mut sim = Simulation::from_params(p).unwrap();
        let mut out = vec![Vec::new(); p.train.count];
        loop {
            for (k, o) in out.iter_mut().enumerate() {
                let (u, ud, udd) = sim.vehicle_state(k);
                o.push([u[0], u[1], ud[0], ud[1], udd[0], udd[1]]);
            }
            if !sim.step().is_running() {
                break;
            }
        }
        assert!(sim.is_complete(), "{:?}", sim.summary().failure);
        for (k, o) in out.iter_mut().enumerate() {
            let (u, ud, udd) = sim.vehicle_state(k);
            o.push([u[0], u[1], ud[0], ud[1], udd[0], udd[1]]);
        }
        out
    }

    /// y = A x for a CSC matrix.
    fn mat_vec(a: &CscMatrix<f64>, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; a.m];
        for j in 0..a.n {
            for p in a.colptr[j]..a.colptr[j + 1] {
                y[a.rowval[p]] += a.nzval[p] * x[j];
            }
        }
        y
    }

    /// The exactness the tolerance rests on: a simulated passage (the nonlinear stepper, its
    /// own Newmark iteration) is a feasible point of the program without the amplifier limit
    /// on its own rail, with its committed y1, y2 and rates, the interval forces read from its
    /// magnet accelerations, and t its a_v,max: every equality holds to 1e-6 (scaled rows;
    /// measured 7e-9, round-off of 1/dt times h0-sized states) and no inequality is violated
    /// by more than 1e-9. Also the car-body acceleration of the program (the design model's
    /// v2 row) equals the stepper's y2'' to 1e-9 m/s^2.
    #[test]
    fn a_simulated_passage_is_feasible_without_the_amplifier_limit() {
        let p = case(500.0, 1, 1.0);
        let rail = sense_rail(&p).unwrap();
        let traj = trajectory(&p);
        let opt = BoundOptions {
            amplifier: false,
            ..Default::default()
        };
        let prog = Program::new(&p, &opt);
        for k in [0, p.train.count - 1] {
            let t = &traj[k];
            assert_eq!(t.len(), rail.rho[k].len());
            let qp = prog
                .assemble(&rail.rho[k], &rail.initial[k], Objective::Peak)
                .unwrap();
            let h0 = prog.h0;
            let mut x = vec![0.0; qp.a.n];
            let mut peak = 0.0f64;
            for (n, s) in t.iter().enumerate() {
                for j in 0..4 {
                    x[n * PER_STEP + j] = s[j] / h0;
                }
                let a2: f64 = (0..4).map(|j| prog.a2[j] * s[j]).sum();
                assert!((a2 - s[5]).abs() < 1e-9, "step {n}: {a2} vs {}", s[5]);
                if n > 0 {
                    peak = peak.max(s[5].abs());
                }
            }
            let state = |s: &[f64; 6]| (0..4).map(|j| prog.a1[j] * s[j] / h0).sum::<f64>();
            for n in 0..t.len() - 1 {
                x[n * PER_STEP + S] =
                    (t[n][4] + t[n + 1][4]) / h0 - state(&t[n]) - state(&t[n + 1]);
            }
            *x.last_mut().unwrap() = peak / h0;
            let r = mat_vec(&qp.a, &x);
            let eq = (0..qp.equalities)
                .map(|i| (r[i] - qp.b[i]).abs())
                .fold(0.0, f64::max);
            let ineq = (qp.equalities..r.len())
                .map(|i| r[i] - qp.b[i])
                .fold(0.0, f64::max);
            eprintln!(
                "vehicle {}: equality residual {eq:.1e}, inequality {ineq:.1e}",
                k + 1
            );
            assert!(eq < 1e-6 && ineq < 1e-9, "{eq} {ineq}");
        }
    }

    /// (a) On a smooth rigid track (no irregularity, EI x 1e6: the rail under every vehicle
    /// within 1e-6 h0 of zero, measured 9e-8 h0) the bound is 0 within the solver's tolerance (1e-6 m/s^2), the
    /// amplifier far from its limit; on a rail exactly zero the program's optimum is 0 too.
    #[test]
    fn smooth_rigid_track_bound_is_zero() {
        let mut p = Params::resonance();
        p.guideway.ei *= 1e6;
        let rail = sense_rail(&p).unwrap();
        let far = rail
            .rho
            .iter()
            .flatten()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(far < 1e-6 * p.vehicle.h0, "{far}");
        let opt = BoundOptions {
            vehicles: Some(vec![0, p.train.count - 1]),
            rms: true,
            ..Default::default()
        };
        let b = bound_on_rail(&p, &rail, &opt).unwrap();
        for v in &b.vehicles {
            let a = v.a_v_max_bound.unwrap();
            assert!(a < 1e-6, "{a}");
            assert!(v.a_v_rms_bound.unwrap() < 1e-6);
            assert!(!v.amplifier_active);
            assert!(v.peak.as_ref().unwrap().v_max_used < 0.2 * p.control.v_max);
        }
        let prog = Program::new(&p, &BoundOptions::default());
        let o = prog
            .solve(0, &vec![0.0; 500], &[0.0; 5], Objective::Peak)
            .unwrap()
            .unwrap();
        assert!(o.a_v_max < 1e-6, "{o:?}");
    }

    /// Bad options and input are errors, never panics: the band, the stride, a vehicle out of
    /// range, another vehicle model, a passage that fails, a rail of the wrong size.
    #[test]
    fn bad_input_is_an_error() {
        let p = Params::resonance();
        for opt in [
            BoundOptions {
                band: 1.5,
                ..Default::default()
            },
            BoundOptions {
                band: f64::NAN,
                ..Default::default()
            },
            BoundOptions {
                stride: 0,
                ..Default::default()
            },
            BoundOptions {
                vehicles: Some(vec![12]),
                ..Default::default()
            },
        ] {
            assert!(
                matches!(bound(&p, &opt), Err(BoundError::Config(_))),
                "{opt:?}"
            );
        }
        let mut q = Params::resonance();
        q.vehicle.model = VehicleModel::SprungMass;
        assert!(matches!(sense_rail(&q), Err(BoundError::Config(_))));
        let mut q = Params::resonance();
        q.control.v_max = 21.0;
        q.irregularity.kind = IrregularityKind::Psd;
        q.irregularity.seed = 1;
        let e = sense_rail(&q).unwrap_err();
        assert!(matches!(e, BoundError::Passage { .. }), "{e}");
        assert!(e.to_string().contains("levitation_lost"), "{e}");
        let mut rail = sense_rail(&p).unwrap();
        rail.rho.pop();
        assert!(bound_on_rail(&p, &rail, &BoundOptions::default()).is_err());
        let prog = Program::new(&p, &BoundOptions::default());
        assert!(prog.solve(0, &[0.0], &[0.0; 5], Objective::Peak).is_err());
        assert!(prog
            .solve(0, &[0.0, f64::NAN], &[0.0; 5], Objective::Peak)
            .is_err());
    }

    /// The margins of one case: per law setting and vehicle, (a_v,max - bound).
    struct CaseCheck {
        bound: Vec<Option<f64>>,
        relaxed: Vec<f64>,
        delta: f64,
        runs: Vec<(&'static str, Option<Vec<f64>>)>,
    }

    /// The key check on one case: simulate every setting, take the rail from the preset's own
    /// law (`ems`, as `trainer bound` does), and check that no feasible run (status ok, every
    /// gap in (0.3, 1.7) h0) has a vehicle below its bound by more than the tolerance
    /// tol_k = B_k - B'_k + 1e-6 B_k + 1e-9, where B'_k is the relaxed program: no amplifier
    /// limit and the band widened by delta, the largest difference between a run's rail and
    /// the reference rail. Every feasible run is a feasible point of the relaxed program
    /// (test `a_simulated_passage_is_feasible_without_the_amplifier_limit`; the widened band
    /// covers its own rail), so a_v,max >= B'_k up to the solver's 1e-6.
    fn check_case(p: &Params, vehicles: &[usize], settings: &[Setting]) -> CaseCheck {
        let reference = sense_rail(p).unwrap();
        let h0 = p.vehicle.h0;
        let mut runs = Vec::new();
        let mut delta = 0.0f64;
        for (label, set) in settings {
            let mut q = p.clone();
            set(&mut q);
            let feasible = sense_rail(&q).ok().filter(|r| {
                let s = &r.summary;
                s.gap_min.is_some_and(|g| g > 0.3 * h0) && s.gap_max.is_some_and(|g| g < 1.7 * h0)
            });
            if let Some(r) = &feasible {
                for &k in vehicles {
                    for (a, b) in r.rho[k].iter().zip(&reference.rho[k]) {
                        delta = delta.max((a - b).abs());
                    }
                }
            }
            runs.push((*label, feasible.map(|r| r.summary.a_v_max_per_vehicle)));
        }
        let nominal = BoundOptions {
            vehicles: Some(vehicles.to_vec()),
            ..Default::default()
        };
        let b = bound_on_rail(p, &reference, &nominal).unwrap();
        let relaxed = BoundOptions {
            band: GAP_BAND + delta / h0,
            amplifier: false,
            ..nominal
        };
        let r = bound_on_rail(p, &reference, &relaxed).unwrap();
        let check = CaseCheck {
            bound: b.vehicles.iter().map(|v| v.a_v_max_bound).collect(),
            relaxed: r
                .vehicles
                .iter()
                .map(|v| v.a_v_max_bound.unwrap())
                .collect(),
            delta,
            runs,
        };
        eprintln!(
            "case {} km/h seed {} av_scale {}: delta {:.2e} h0, solve {:.1} s (nominal), {:.1} s (relaxed)",
            p.train.speed_kmh,
            p.irregularity.seed,
            p.irregularity.av_scale,
            delta / h0,
            b.solve_seconds,
            r.solve_seconds
        );
        for (i, &k) in vehicles.iter().enumerate() {
            let Some(bk) = check.bound[i] else {
                eprintln!("  vehicle {}: infeasible program", k + 1);
                continue;
            };
            let rk = check.relaxed[i];
            let tol = (bk - rk).max(0.0) + 1e-6 * bk + 1e-9;
            let mut line = format!(
                "  vehicle {:2}: bound {bk:.4} relaxed {rk:.4} (tol {:.1} %)",
                k + 1,
                100.0 * tol / bk
            );
            for (label, a) in &check.runs {
                match a {
                    Some(a) => {
                        line += &format!(" | {label} {:.4} ({:.2}x)", a[k], a[k] / bk);
                        assert!(
                            a[k] >= bk - tol,
                            "{label}, vehicle {}: a_v,max {} below the bound {bk} by more than {tol}",
                            k + 1,
                            a[k]
                        );
                    }
                    None => line += &format!(" | {label} infeasible"),
                }
            }
            eprintln!("{line}");
        }
        check
    }

    /// (b) The key check, fast: 500 km/h, seed 1, the printed Av, `ems` and `lqr` q_a = 1e6,
    /// the first and the last vehicle (see [`check_case`] for the tolerance).
    #[test]
    fn no_simulated_run_beats_the_bound() {
        let s = settings();
        let c = check_case(&case(500.0, 1, 1.0), &[0, 11], &[s[0], s[2]]);
        assert!(c.runs.iter().any(|r| r.1.is_some()));
        assert!(c.bound.iter().all(|b| b.is_some_and(|b| b > 0.0)));
        assert!(c.delta > 0.0);
    }

    /// (b) The key check over the cases of `docs/model.md` 5.11: speeds 200 and 500 km/h,
    /// seeds 1 and 2, av_scale 0.1 and 1, the four settings, every vehicle.
    #[test]
    #[ignore = "slow: 4 passages x 4 settings and 24 programs, about 1-2 minutes on 2 cores"]
    fn no_simulated_run_beats_the_bound_on_every_case() {
        // The lead, a middle and the last vehicle on seed 2 (seed 1 is the fast test's); the
        // whole train on both seeds (192 programs, about 10 minutes on 2 cores) gave the table
        // of docs/model.md 5.11.
        let s = settings();
        let vehicles: Vec<usize> = vec![0, 5, 11];
        for speed in [200.0, 500.0] {
            for seed in std::iter::once(2) {
                for av_scale in [0.1, 1.0] {
                    let c = check_case(&case(speed, seed, av_scale), &vehicles, &s);
                    let train = c.bound.iter().flatten().fold(0.0f64, |m, &b| m.max(b));
                    let best = c
                        .runs
                        .iter()
                        .filter_map(|(l, a)| {
                            a.as_ref()
                                .map(|a| (l, a.iter().fold(0.0f64, |m, &x| m.max(x))))
                        })
                        .min_by(|a, b| a.1.total_cmp(&b.1));
                    eprintln!(
                        "  train: bound {train:.4}, best run {best:?}, relaxed {:.4}",
                        c.relaxed.iter().fold(0.0f64, |m, &x| m.max(x))
                    );
                }
            }
        }
    }
}
