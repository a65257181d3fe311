//! The environment logic shared by the single and the vector environment: configuration,
//! action mapping, observation, reward and episode bookkeeping. Pure Rust (no Python types), so
//! one code path serves `MaglevEnv` and `MaglevVectorEnv` and their rollouts are bit-identical.

use maglev_env::params::kp_from_zeta;
use maglev_env::{ConfigError, IrregularityKind, Model, Params, Simulation, Status, VehicleModel};
use std::sync::Arc;

/// Ki range of the `gains` action (V m/A/s), mapped on a log scale.
pub const KI_RANGE: (f64, f64) = (0.25, 10.0);
/// zeta range of the `gains` action, mapped linearly.
pub const ZETA_RANGE: (f64, f64) = (0.2, 1.0);
/// Speed scale of the observation (km/h).
pub const SPEED_SCALE_KMH: f64 = 600.0;
/// Scale of the mid-span guideway acceleration in the observation (m/s^2).
pub const A_G_SCALE: f64 = 1.0;

/// Observation bounds, one (low, high) per channel kind.
pub const SPEED_BOUNDS: (f32, f32) = (0.0, 4.0);
pub const POSITION_BOUNDS: (f32, f32) = (0.0, 1.0);
pub const DEFLECTION_BOUNDS: (f32, f32) = (-20.0, 20.0);
pub const GUIDEWAY_ACC_BOUNDS: (f32, f32) = (-20.0, 20.0);
pub const GAP_BOUNDS: (f32, f32) = (-1.0, 1.0);
pub const BODY_ACC_BOUNDS: (f32, f32) = (-20.0, 20.0);
pub const FLUX_BOUNDS: (f32, f32) = (-2.0, 2.0);
pub const ON_SPAN_BOUNDS: (f32, f32) = (0.0, 1.0);

/// Per-environment statistics written after each reset and step (f64 each).
pub const STAT_A_V_MAX: usize = 0;
pub const STAT_A_G_MAX: usize = 1;
pub const STAT_KI: usize = 2;
pub const STAT_KP: usize = 3;
pub const STAT_ZETA: usize = 4;
pub const STAT_TIME: usize = 5;
pub const STAT_STATUS: usize = 6;
pub const STAT_SPEED: usize = 7;
pub const STAT_STEPS: usize = 8;
pub const STAT_COST: usize = 9;
pub const STATS: usize = 10;

/// What the action sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionMode {
    /// (Ki, zeta) for the whole train, Kp = 2 zeta sqrt(Gamma0 Ki).
    Gains,
    /// One voltage correction per vehicle (V), added to the PI output.
    Voltage,
}

impl ActionMode {
    pub fn parse(s: &str) -> Result<ActionMode, ConfigError> {
        match s {
            "gains" => Ok(ActionMode::Gains),
            "voltage" => Ok(ActionMode::Voltage),
            other => Err(ConfigError::new(
                "action_mode",
                other,
                "one of gains, voltage",
            )),
        }
    }
}

/// Reward weights (see the environment docstring for the formula).
#[derive(Debug, Clone, Copy)]
pub struct Weights {
    pub acc: f64,
    pub exceed: f64,
    pub effort: f64,
    pub cost_cap: f64,
    pub loss_penalty: f64,
}

/// Everything constant over the life of an environment.
#[derive(Debug, Clone)]
pub struct EnvConfig {
    /// Validated configuration (preset + overrides); its speed is the lower end of the range.
    pub base: Params,
    /// Speed range (km/h), sampled per episode by the caller; equal ends = fixed speed.
    pub speed_range: (f64, f64),
    /// Fresh PSD irregularity realisation per episode (seed given at reset).
    pub psd: bool,
    /// Newmark steps per environment step.
    pub substeps: usize,
    pub mode: ActionMode,
    /// Bound of the voltage correction (V).
    pub voltage_limit: f64,
    /// Prescribed car-body acceleration a_rst (m/s^2).
    pub a_rst: f64,
    pub weights: Weights,
    /// Number of vehicles N.
    pub count: usize,
    /// Reference mid-span deflection p0 L^3 / (48 EI) (m).
    pub u_ref: f64,
    /// Nominal coil voltage R0 i0 (V).
    pub v0: f64,
    /// Whether the vehicle model has a gap and a coil.
    pub maglev: bool,
}

fn finite_in(field: &str, x: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if x.is_finite() && x >= lo && x <= hi {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            x,
            format!("a finite number in [{lo}, {hi}]"),
        ))
    }
}

impl EnvConfig {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        base: Params,
        speed_range: Option<(f64, f64)>,
        psd: bool,
        control_period: f64,
        mode: ActionMode,
        voltage_limit: f64,
        a_rst: f64,
        weights: Weights,
    ) -> Result<EnvConfig, ConfigError> {
        let mut base = base;
        if psd {
            base.irregularity.kind = IrregularityKind::Psd;
        }
        let psd = base.irregularity.kind == IrregularityKind::Psd;
        let speed_range = speed_range.unwrap_or((base.train.speed_kmh, base.train.speed_kmh));
        for (name, v) in [
            ("speed_kmh (low)", speed_range.0),
            ("speed_kmh (high)", speed_range.1),
        ] {
            let mut p = base.clone();
            p.train.speed_kmh = v;
            p.validate().map_err(|e| {
                ConfigError::new(name, v, format!("a valid train.speed_kmh ({})", e.allowed))
            })?;
        }
        if speed_range.1 < speed_range.0 {
            return Err(ConfigError::new(
                "speed_kmh",
                format!("({}, {})", speed_range.0, speed_range.1),
                "a (low, high) range with low <= high",
            ));
        }
        base.train.speed_kmh = speed_range.0;
        base.validate()?;
        let dt = base.solver.dt;
        finite_in("control_period", control_period, dt * 0.5, 10.0)?;
        let substeps = (control_period / dt).round().max(1.0) as usize;
        if ((substeps as f64) * dt - control_period).abs() > 1e-6 * control_period.max(dt) {
            return Err(ConfigError::new(
                "control_period",
                control_period,
                format!("a whole multiple of solver.dt = {dt} s"),
            ));
        }
        finite_in("voltage_limit", voltage_limit, 0.0, 1e6)?;
        finite_in("a_rst", a_rst, 1e-6, 1e3)?;
        finite_in("w_acc", weights.acc, 0.0, 1e9)?;
        finite_in("w_exceed", weights.exceed, 0.0, 1e9)?;
        finite_in("w_effort", weights.effort, 0.0, 1e9)?;
        finite_in("cost_cap", weights.cost_cap, 0.0, 1e9)?;
        finite_in("loss_penalty", weights.loss_penalty, 0.0, 1e12)?;
        let g = &base.guideway;
        let u_ref = base.p0() * g.length.powi(3) / (48.0 * g.ei);
        let maglev = base.vehicle.model == VehicleModel::Maglev;
        let v0 = base.vehicle.r0 * base.vehicle.i0;
        Ok(EnvConfig {
            count: base.train.count,
            base,
            speed_range,
            psd,
            substeps,
            mode,
            voltage_limit,
            a_rst,
            weights,
            u_ref,
            v0,
            maglev,
        })
    }

    pub fn obs_dim(&self) -> usize {
        4 + 4 * self.count
    }

    pub fn act_dim(&self) -> usize {
        match self.mode {
            ActionMode::Gains => 2,
            ActionMode::Voltage => self.count,
        }
    }

    /// Observation bounds (low, high).
    pub fn bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let mut lo = vec![
            SPEED_BOUNDS.0,
            POSITION_BOUNDS.0,
            DEFLECTION_BOUNDS.0,
            GUIDEWAY_ACC_BOUNDS.0,
        ];
        let mut hi = vec![
            SPEED_BOUNDS.1,
            POSITION_BOUNDS.1,
            DEFLECTION_BOUNDS.1,
            GUIDEWAY_ACC_BOUNDS.1,
        ];
        for _ in 0..self.count {
            for b in [GAP_BOUNDS, BODY_ACC_BOUNDS, FLUX_BOUNDS, ON_SPAN_BOUNDS] {
                lo.push(b.0);
                hi.push(b.1);
            }
        }
        (lo, hi)
    }

    /// Names of the observation channels.
    pub fn obs_names(&self) -> Vec<String> {
        let mut n = vec![
            "speed".to_string(),
            "position".to_string(),
            "mid_span_deflection".to_string(),
            "mid_span_acceleration".to_string(),
        ];
        for k in 1..=self.count {
            n.push(format!("gap_deviation_{k}"));
            n.push(format!("car_body_acceleration_{k}"));
            n.push(format!("flux_error_{k}"));
            n.push(format!("on_span_{k}"));
        }
        n
    }
}

/// (Ki, zeta) of a `gains` action (each component clipped to [-1, 1]).
pub fn gains_from_action(a0: f64, a1: f64) -> (f64, f64) {
    let s0 = 0.5 * (a0.clamp(-1.0, 1.0) + 1.0);
    let s1 = 0.5 * (a1.clamp(-1.0, 1.0) + 1.0);
    let ki = (KI_RANGE.0.ln() + s0 * (KI_RANGE.1.ln() - KI_RANGE.0.ln())).exp();
    let zeta = ZETA_RANGE.0 + s1 * (ZETA_RANGE.1 - ZETA_RANGE.0);
    (ki, zeta)
}

#[inline]
fn clip(x: f64, b: (f32, f32)) -> f32 {
    let x = x as f32;
    if x.is_nan() {
        0.0
    } else {
        x.clamp(b.0, b.1)
    }
}

/// Result of one environment step.
#[derive(Debug, Clone, Copy)]
pub struct StepOut {
    pub reward: f64,
    pub terminated: bool,
}

/// One environment: the simulation of the current episode and its bookkeeping.
#[derive(Debug, Clone)]
pub struct EnvCore {
    cfg: Arc<EnvConfig>,
    params: Params,
    model: Arc<Model>,
    sim: Simulation,
    ki: f64,
    kp: f64,
    zeta: f64,
    volts: Vec<f64>,
    a_v_max: f64,
    a_g_max: f64,
    last_cost: f64,
    env_steps: usize,
}

impl EnvCore {
    pub fn new(cfg: Arc<EnvConfig>) -> Result<EnvCore, ConfigError> {
        let params = cfg.base.clone();
        let model = Arc::new(Model::new(&params)?);
        let sim = Simulation::new(Arc::clone(&model));
        let mut env = EnvCore {
            volts: vec![0.0; cfg.count],
            cfg,
            params,
            model,
            sim,
            ki: 0.0,
            kp: 0.0,
            zeta: 0.0,
            a_v_max: 0.0,
            a_g_max: 0.0,
            last_cost: 0.0,
            env_steps: 0,
        };
        env.reset_gains();
        Ok(env)
    }

    fn reset_gains(&mut self) {
        let c = self.sim.controller();
        self.ki = c.ki;
        self.kp = c.kp;
        let g0 = self.params.gamma0_inductance();
        self.zeta = c.kp / (2.0 * (g0 * c.ki).sqrt());
    }

    /// Start a new episode at `speed_kmh` (inside the configured range) with the PSD
    /// realisation `seed` (ignored without irregularity).
    pub fn reset(&mut self, speed_kmh: f64, seed: u64) -> Result<(), ConfigError> {
        let (lo, hi) = self.cfg.speed_range;
        if !(speed_kmh.is_finite() && speed_kmh > 0.0) {
            return Err(ConfigError::new(
                "speed_kmh",
                speed_kmh,
                format!("a finite speed, configured range [{lo}, {hi}] km/h"),
            ));
        }
        let rebuild = self.cfg.psd || speed_kmh != self.params.train.speed_kmh;
        if rebuild {
            let mut p = self.params.clone();
            p.train.speed_kmh = speed_kmh;
            if self.cfg.psd {
                p.irregularity.seed = seed;
            }
            self.model = Arc::new(Model::new(&p)?);
            self.params = p;
        }
        self.sim = Simulation::new(Arc::clone(&self.model));
        self.reset_gains();
        self.volts.iter_mut().for_each(|v| *v = 0.0);
        self.a_v_max = 0.0;
        self.a_g_max = 0.0;
        self.last_cost = 0.0;
        self.env_steps = 0;
        Ok(())
    }

    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Whether an action is usable: all components finite.
    pub fn check_action(action: &[f32]) -> Result<(), String> {
        match action.iter().position(|x| !x.is_finite()) {
            None => Ok(()),
            Some(i) => Err(format!(
                "action[{i}] = {} is not finite: actions must be finite numbers",
                action[i]
            )),
        }
    }

    fn apply_action(&mut self, action: &[f32]) -> Result<(), ConfigError> {
        match self.cfg.mode {
            ActionMode::Gains => {
                let (ki, zeta) = gains_from_action(action[0] as f64, action[1] as f64);
                let kp = kp_from_zeta(zeta, self.params.gamma0_inductance(), ki);
                self.zeta = zeta;
                // Only a real change touches the simulation (bit-identical constant-gain runs).
                if ki != self.ki || kp != self.kp {
                    self.sim.set_gains(kp, ki)?;
                    self.ki = ki;
                    self.kp = kp;
                }
            }
            ActionMode::Voltage => {
                let vmax = self.cfg.voltage_limit;
                let mut changed = false;
                for (v, a) in self.volts.iter_mut().zip(action) {
                    let new = (*a as f64).clamp(-1.0, 1.0) * vmax;
                    if new != *v {
                        *v = new;
                        changed = true;
                    }
                }
                if changed {
                    self.sim.set_voltage_correction(&self.volts)?;
                }
            }
        }
        Ok(())
    }

    /// One environment step: apply `action` (length `act_dim`, finite; checked by the caller),
    /// advance one control period, return reward and termination.
    pub fn step(&mut self, action: &[f32]) -> Result<StepOut, ConfigError> {
        if self.sim.is_done() {
            return Ok(StepOut {
                reward: 0.0,
                terminated: true,
            });
        }
        self.apply_action(action)?;
        let n = self.cfg.count;
        let mut peak = 0.0f64;
        for _ in 0..self.cfg.substeps {
            if self.sim.is_done() {
                break;
            }
            let status = self.sim.step();
            if status == Status::Ok {
                for k in 0..n {
                    let a = self.sim.car_body_acceleration(k).abs();
                    if a > peak {
                        peak = a;
                    }
                }
                let ag = self.sim.mid_span_acceleration().abs();
                if ag > self.a_g_max {
                    self.a_g_max = ag;
                }
            }
        }
        if peak > self.a_v_max {
            self.a_v_max = peak;
        }
        self.env_steps += 1;
        let status = self.sim.status();
        let terminated = self.sim.is_done();
        if terminated {
            // Exact maxima of the core (once per episode).
            let s = self.sim.summary();
            self.a_v_max = s.a_v_max;
            self.a_g_max = s.a_g_max;
        }
        let w = &self.cfg.weights;
        let reward = if status == Status::Ok {
            let ratio = peak / self.cfg.a_rst;
            let effort = self.effort();
            let cost =
                w.acc * ratio * ratio + w.exceed * (ratio - 1.0).max(0.0) + w.effort * effort;
            let cost = if cost.is_finite() {
                cost.min(w.cost_cap)
            } else {
                w.cost_cap
            };
            self.last_cost = cost;
            -cost
        } else {
            let remaining = self.model.steps.saturating_sub(self.sim.steps_taken());
            let remaining = remaining.div_ceil(self.cfg.substeps) as f64;
            self.last_cost = w.cost_cap;
            -(w.loss_penalty + w.cost_cap * remaining)
        };
        Ok(StepOut { reward, terminated })
    }

    /// Mean over vehicles of ((V_k - R0 i0) / (R0 i0))^2.
    fn effort(&self) -> f64 {
        if !self.cfg.maglev || self.cfg.v0 <= 0.0 {
            return 0.0;
        }
        let n = self.cfg.count;
        let mut s = 0.0;
        for k in 0..n {
            let d = (self.sim.voltage(k) - self.cfg.v0) / self.cfg.v0;
            s += d * d;
        }
        s / n as f64
    }

    /// Write the observation (length `obs_dim`) into `out`.
    pub fn write_obs(&self, out: &mut [f32]) {
        let sim = &self.sim;
        let m = &self.model;
        out[0] = clip(self.params.train.speed_kmh / SPEED_SCALE_KMH, SPEED_BOUNDS);
        let travel = m.speed * self.params.t_end();
        out[1] = clip(sim.lead_position() / travel, POSITION_BOUNDS);
        out[2] = clip(
            sim.mid_span_deflection() / self.cfg.u_ref,
            DEFLECTION_BOUNDS,
        );
        out[3] = clip(sim.mid_span_acceleration() / A_G_SCALE, GUIDEWAY_ACC_BOUNDS);
        let h0 = m.vehicle.h0;
        let gamma0 = m.vehicle.gamma0;
        for k in 0..self.cfg.count {
            let o = &mut out[4 + 4 * k..8 + 4 * k];
            if self.cfg.maglev {
                o[0] = clip((sim.gap(k) - h0) / h0, GAP_BOUNDS);
                o[2] = clip(sim.flux_error(k) / gamma0, FLUX_BOUNDS);
            } else {
                o[0] = 0.0;
                o[2] = 0.0;
            }
            o[1] = clip(
                sim.car_body_acceleration(k) / self.cfg.a_rst,
                BODY_ACC_BOUNDS,
            );
            o[3] = if sim.on_span(k) { 1.0 } else { 0.0 };
        }
    }

    /// Write the statistics (length `STATS`) into `out`.
    pub fn write_stats(&self, out: &mut [f64]) {
        out[STAT_A_V_MAX] = self.a_v_max;
        out[STAT_A_G_MAX] = self.a_g_max;
        out[STAT_KI] = self.ki;
        out[STAT_KP] = self.kp;
        out[STAT_ZETA] = self.zeta;
        out[STAT_TIME] = self.sim.time();
        out[STAT_STATUS] = match self.sim.status() {
            Status::Ok => 0.0,
            Status::LevitationLost => 1.0,
            Status::NotConverged => 2.0,
        };
        out[STAT_SPEED] = self.params.train.speed_kmh;
        out[STAT_STEPS] = self.env_steps as f64;
        out[STAT_COST] = self.last_cost;
    }

    /// Coil voltages V_k (V).
    pub fn voltages(&self) -> Vec<f64> {
        (0..self.cfg.count).map(|k| self.sim.voltage(k)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_mapping_covers_the_documented_ranges() {
        let (ki, zeta) = gains_from_action(-1.0, -1.0);
        assert!((ki - KI_RANGE.0).abs() < 1e-12 && (zeta - ZETA_RANGE.0).abs() < 1e-12);
        let (ki, zeta) = gains_from_action(1.0, 1.0);
        assert!((ki - KI_RANGE.1).abs() < 1e-9 && (zeta - ZETA_RANGE.1).abs() < 1e-12);
        assert_eq!(gains_from_action(3.0, -9.0), gains_from_action(1.0, -1.0));
    }

    #[test]
    fn observation_stays_in_bounds_and_episode_ends() {
        let w = Weights {
            acc: 1.0,
            exceed: 1.0,
            effort: 0.1,
            cost_cap: 10.0,
            loss_penalty: 100.0,
        };
        let mut p = Params::preset("resonance").unwrap();
        p.control.law = maglev_env::ControlLaw::Paper;
        let cfg = EnvConfig::new(p, None, false, 0.01, ActionMode::Gains, 5.0, 0.1, w).unwrap();
        let (lo, hi) = cfg.bounds();
        let cfg = Arc::new(cfg);
        let mut env = EnvCore::new(Arc::clone(&cfg)).unwrap();
        env.reset(360.0, 0).unwrap();
        let mut obs = vec![0.0f32; cfg.obs_dim()];
        let mut steps = 0;
        loop {
            let out = env.step(&[0.0, 0.0]).unwrap();
            env.write_obs(&mut obs);
            for (j, x) in obs.iter().enumerate() {
                assert!(x.is_finite() && *x >= lo[j] && *x <= hi[j]);
            }
            steps += 1;
            if out.terminated {
                assert!(out.reward <= -100.0);
                break;
            }
        }
        assert!(steps < 330);
        assert_ne!(env.simulation().status(), Status::Ok);
    }
}
