//! The rail each vehicle senses in a simulated passage of the configuration (`docs/model.md`
//! 5.10-5.11): [`SensedRail`], sampled at every committed step, and [`sense_rail`], which runs
//! the passage to record it.

use super::{BoundError, MAX_SAMPLES};
use crate::params::{ConfigError, Params, VehicleModel};
use crate::simulation::Simulation;
use crate::{Status, Summary};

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
