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
//!
//! The files: this one the options, the results and the entry points [`bound`] and
//! [`bound_on_rail`]; `rail.rs` the rail a simulated passage senses ([`sense_rail`]);
//! `program.rs` the program (its rows, scaling and the Clarabel solve); `tests.rs` the tests.

use crate::params::{ConfigError, Params};
use program::Program;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

mod program;
mod rail;
#[cfg(test)]
mod tests;

pub use rail::{sense_rail, SensedRail};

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
    /// Half-width of the gap band as a fraction of h0 (default [`crate::GAP_BAND`]'s, 0.7).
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
            band: crate::GAP_BAND.half_width(),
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
