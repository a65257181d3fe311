//! The environment in the shape of Gymnasium's functional environment: an immutable [`Env`]
//! (what the options define) and a mutable [`Episode`] (the state), with `initial`,
//! `transition`, `observation`, `reward` and `terminal`, and `step` composing them.

use super::action::{check_action, voltage_from_action, ActionError, GainAction};
use super::draws::{serialize_draws, DrawSpec, EpisodeDraw, EpisodeStart, DRAWS};
use super::draws::{AV_SCALE, A_RST, SPEED_KMH};
use super::observation::{write_observation, ObservationScales, ObservationSpec};
use super::options::{ActionMode, EnvOptions};
use super::reward::{control_effort, Measured, RewardTerms, RewardWeights};
use super::stats::{status_code, Stat, STATS};
use crate::metrics::Status;
use crate::params::{ConfigError, ControlLaw, IrregularityKind, Params, VehicleModel};
use crate::simulation::{Model, Simulation};
use serde::Serialize;
use std::sync::Arc;

/// An error of the environment: bad options or episode start, or a bad action.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// Invalid configuration (field, value, allowed).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// An action that cannot be applied.
    #[error(transparent)]
    Action(#[from] ActionError),
}

/// What an environment is, derived once from its options (serialisable, for the bindings).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvSpec {
    /// Number of vehicles N.
    pub count: usize,
    /// Observation names and bounds (6 + 7 N channels).
    pub observation: ObservationSpec,
    /// Number of action components: the law's gain vector (3 for `ems` and `lqr`, 2 for
    /// (Ki, zeta) under `paper` and `gap-feedback`) for `gains`, N for `voltage`.
    pub act_dim: usize,
    /// What each action component sets (`gains`: the gain vector, `ki`, `zeta` for the laws
    /// without one; `voltage`: `voltage_k`).
    pub action: Vec<ActionComponent>,
    /// What the action sets.
    pub action_mode: ActionMode,
    /// The episode draws, as [`DRAWS`]: each one's range and levels (serialised as `draws`
    /// and, per draw, `<stem>_range` and `<stem>_levels`: `speed_range`, `a_rst_range`,
    /// `av_scale_levels`, ...).
    #[serde(flatten, serialize_with = "serialize_draws")]
    pub draws: Vec<DrawSpec>,
    /// Whether each episode gets a fresh PSD irregularity realisation (seed at reset): the
    /// option `irregularity = psd`. Otherwise the episodes run on the configuration's
    /// irregularity (`irregularity.kind`, `irregularity.seed` of the configuration), whatever
    /// seed the start gives.
    pub psd: bool,
    /// Newmark steps per environment step.
    pub substeps: usize,
    /// Environment steps of the hand-over before t = 0 (the option `hand_over`, in control
    /// periods; fewer at a speed whose run-in is shorter; none without a run-in). With a
    /// run-in the episode's first step plays it, from rest under the first action's design,
    /// to the hand-over.
    pub hand_over_steps: usize,
    /// Newmark time step dt (s).
    pub dt: f64,
    /// Control law in force.
    pub law: ControlLaw,
    /// Length of the guideway N_s L (m): the span L, or the line of `guideway.spans` spans.
    pub span_length: f64,
    /// Number of spans N_s of the guideway (`guideway.spans`; 1: the paper's span).
    pub spans: usize,
    /// Nominal gap h0 (m).
    pub h0: f64,
    /// Reference deflection u_ref = p0 L^3 / (48 EI) (m).
    pub u_ref: f64,
    /// Nominal coil voltage R0 i0 (V).
    pub nominal_voltage: f64,
    /// The gap band as a fraction of h0 (the option `gap_limit`).
    pub gap_limit: f64,
    /// Bound of the voltage correction (V).
    pub voltage_limit: f64,
    /// Longest episode in environment steps over the speed range (at its low end).
    pub max_episode_steps: usize,
}

/// One action component: what it sets, in which unit, over which range, on which scale.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActionComponent {
    /// Name (`ki`, `track_wavelength`, `q_a`, `voltage_1`, ...).
    pub name: String,
    /// Configuration key it sets (`control.ki`; empty for `zeta` and the voltages).
    pub key: String,
    /// Unit of the value.
    pub unit: String,
    /// Value at a = -1.
    pub low: f64,
    /// Value at a = +1.
    pub high: f64,
    /// `log` or `linear`.
    pub scale: &'static str,
}

impl ActionComponent {
    fn new(name: &str, key: &str, unit: &str, range: (f64, f64), scale: &'static str) -> Self {
        ActionComponent {
            name: name.to_string(),
            key: key.to_string(),
            unit: unit.to_string(),
            low: range.0,
            high: range.1,
            scale,
        }
    }
}

/// What one transition did: the input of [`Env::reward`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Peak |car-body acceleration| A_t over vehicles and the completed Newmark steps (m/s^2).
    pub peak_acceleration: f64,
    /// Whether the period ran in the hand-over, before the window (t <= 0 at its end).
    pub hand_over: bool,
    /// Rise of the running peak P_t - P_{t-1} over the episode (m/s^2).
    pub peak_rise: f64,
    /// G_t: largest |h - h0| / h0 over vehicles and the completed steps (0 without a gap).
    pub gap_excursion: f64,
}

/// The outcome of one [`Env::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// reward_t.
    pub reward: f64,
    /// Its terms.
    pub terms: RewardTerms,
    /// Whether the episode is over (passage complete, levitation lost or not converged).
    pub terminated: bool,
}

/// The environment: options, the base configuration and what follows from them. Immutable;
/// one `Env` serves any number of [`Episode`]s.
#[derive(Debug, Clone)]
pub struct Env {
    options: EnvOptions,
    params: Params,
    spec: EnvSpec,
    weights: RewardWeights,
    scales: ObservationScales,
    gains: GainAction,
    model: Arc<Model>,
}

/// The state of one episode: the simulation and its bookkeeping.
#[derive(Debug, Clone)]
pub struct Episode {
    sim: Simulation,
    ki: f64,
    kp: f64,
    zeta: f64,
    volts: Vec<f64>,
    /// The gain values of the last `gains` action (NaN before the first).
    gain_values: [f64; 3],
    terms: RewardTerms,
    steps: usize,
    a_rst: f64,
    av_scale: f64,
    /// P_t: the running peak of A_t (m/s^2).
    running_peak: f64,
    /// Whether the gap has left the band (1 -/+ gap_limit) h0.
    left_band: bool,
}

impl Episode {
    /// The simulation of the episode.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The configuration of the episode (its speed and irregularity seed).
    pub fn params(&self) -> &Params {
        &self.sim.model().params
    }

    /// Environment steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The prescribed car-body acceleration a_rst of the episode (m/s^2).
    pub fn a_rst(&self) -> f64 {
        self.a_rst
    }

    /// The track quality av_scale of the episode.
    pub fn av_scale(&self) -> f64 {
        self.av_scale
    }

    /// Whether the gap has left the band (1 -/+ gap_limit) h0 (the episode failed).
    pub fn left_gap_band(&self) -> bool {
        self.left_band
    }

    /// Coil voltages V_k (V).
    pub fn voltages(&self) -> Vec<f64> {
        (0..self.sim.model().count)
            .map(|k| self.sim.voltage(k))
            .collect()
    }

    fn reset_gains(&mut self) {
        let c = self.sim.controller();
        (self.ki, self.kp) = (c.ki, c.kp);
        self.zeta = self.sim.model().params.zeta_from_gains(c.kp, c.ki);
        self.gain_values = [f64::NAN; 3];
    }

    /// The largest |h - h0| / h0 so far over vehicles and steps (0 without a gap).
    fn gap_excursion(&self) -> f64 {
        let m = self.sim.maxima();
        let h0 = self.sim.model().vehicle.h0;
        if self.sim.model().vehicle.model != VehicleModel::Maglev || !m.gap_min.is_finite() {
            return 0.0;
        }
        ((m.gap_max - h0).abs().max((h0 - m.gap_min).abs())) / h0
    }
}

impl EnvSpec {
    /// The range and levels of `draw`.
    pub fn draw(&self, draw: &EpisodeDraw) -> &DrawSpec {
        &self.draws[draw.index]
    }
}

impl Env {
    /// Validate `options` and derive the environment.
    pub fn new(options: EnvOptions) -> Result<Env, ConfigError> {
        let mut params = options.params()?;
        let draws = options.draws(&params)?;
        params.train.speed_kmh = draws[SPEED_KMH.index].range.0;
        params.validate()?;
        let substeps = options.substeps(params.solver.dt)?;
        let hand_over_steps = options.hand_over_steps()?;
        options.validate_reward()?;
        params.irregularity.av_scale = draws[AV_SCALE.index].range.0;
        params.validate()?;
        let count = params.train.count;
        let gains = GainAction::new(&params);
        let action: Vec<ActionComponent> = match options.action_mode {
            ActionMode::Gains => gains
                .components()
                .iter()
                .map(|c| {
                    let scale = match c.scale {
                        crate::control::gains::GainScale::Log => "log",
                        crate::control::gains::GainScale::Linear => "linear",
                    };
                    ActionComponent::new(c.name, c.key, c.unit, (c.low, c.high), scale)
                })
                .collect(),
            ActionMode::Voltage => (1..=count)
                .map(|k| {
                    let v = options.voltage_limit;
                    ActionComponent::new(&format!("voltage_{k}"), "", "V", (-v, v), "linear")
                })
                .collect(),
        };
        let spec = EnvSpec {
            count,
            observation: ObservationSpec::new(count),
            act_dim: action.len(),
            action,
            action_mode: options.action_mode,
            draws,
            psd: options.irregularity == Some(IrregularityKind::Psd),
            substeps,
            hand_over_steps,
            dt: params.solver.dt,
            law: params.control.law,
            span_length: params.line_length(),
            spans: params.guideway.spans,
            h0: params.vehicle.h0,
            u_ref: params.reference_deflection(),
            nominal_voltage: params.nominal_voltage(),
            gap_limit: options.gap_limit,
            voltage_limit: options.voltage_limit,
            max_episode_steps: params.steps().div_ceil(substeps)
                + if params.has_run_in() {
                    1 + hand_over_steps
                } else {
                    0
                },
        };
        let scales = ObservationScales {
            u_ref: spec.u_ref,
            maglev: params.vehicle.model == VehicleModel::Maglev,
        };
        Ok(Env {
            gains,
            weights: RewardWeights::new(&options),
            model: Arc::new(Model::new(&params)?),
            options,
            params,
            spec,
            scales,
        })
    }

    /// The options, as validated.
    pub fn options(&self) -> &EnvOptions {
        &self.options
    }

    /// The base configuration (speed at the low end of the range).
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// What the environment is.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// An episode at the base configuration, at rest at t = 0 (start it with [`Env::reset`]).
    pub fn initial(&self) -> Episode {
        let mut sim = Simulation::new(Arc::clone(&self.model));
        sim.set_hand_over(self.hand_over_time());
        sim.defer_run_in(true);
        let mut ep = Episode {
            sim,
            ki: 0.0,
            kp: 0.0,
            zeta: 0.0,
            volts: vec![0.0; self.spec.count],
            gain_values: [f64::NAN; 3],
            terms: RewardTerms::default(),
            steps: 0,
            a_rst: self.spec.draw(&A_RST).range.0,
            av_scale: self.params.irregularity.av_scale,
            running_peak: 0.0,
            left_band: false,
        };
        ep.reset_gains();
        ep
    }

    /// The hand-over's time (s): whole control periods.
    fn hand_over_time(&self) -> f64 {
        (self.spec.hand_over_steps * self.spec.substeps) as f64 * self.spec.dt
    }

    /// Start a new episode in `ep` (its buffers and, at an unchanged speed and guideway, its
    /// model are reused). Without [`EnvSpec::psd`] the seed of `start` is not used: the
    /// episode runs on the configuration's irregularity.
    pub fn reset(&self, ep: &mut Episode, start: EpisodeStart) -> Result<(), ConfigError> {
        for (draw, (&value, spec)) in DRAWS.iter().zip(start.draws.iter().zip(&self.spec.draws)) {
            draw.check(value, spec.range)?;
        }
        let seed = if self.spec.psd {
            start.seed
        } else {
            self.params.irregularity.seed
        };
        let (speed_kmh, av_scale) = (start.value(&SPEED_KMH), start.value(&AV_SCALE));
        ep.sim.reset(speed_kmh, seed, av_scale)?;
        ep.a_rst = start.value(&A_RST);
        ep.av_scale = ep.sim.model().params.irregularity.av_scale;
        ep.running_peak = 0.0;
        ep.left_band = false;
        ep.reset_gains();
        ep.volts.iter_mut().for_each(|v| *v = 0.0);
        ep.terms = RewardTerms::default();
        ep.steps = 0;
        Ok(())
    }

    fn apply_action(&self, ep: &mut Episode, action: &[f32]) -> Result<(), ConfigError> {
        match self.spec.action_mode {
            ActionMode::Gains => {
                let n = self.gains.len();
                let mut values = [0.0; 3];
                self.gains.values(action, &mut values[..n]);
                // Only a real change touches the simulation (bit-identical constant-gain runs).
                if values[..n] != ep.gain_values[..n] {
                    // An lqr weight pair without a stabilising design keeps the gains in force.
                    if let Some(c) = self.gains.controller(&ep.sim.controller(), &values[..n]) {
                        ep.sim.set_controller(c)?;
                        ep.gain_values = values;
                        let c = ep.sim.controller();
                        (ep.ki, ep.kp) = (c.ki, c.kp);
                        if self.gains.components().is_empty() {
                            ep.zeta = values[1];
                        }
                    }
                }
            }
            ActionMode::Voltage => {
                let mut changed = false;
                for (v, a) in ep.volts.iter_mut().zip(action) {
                    let new = voltage_from_action(*a as f64, self.spec.voltage_limit);
                    if new != *v {
                        *v = new;
                        changed = true;
                    }
                }
                if changed {
                    ep.sim.set_voltage_correction(&ep.volts)?;
                }
            }
        }
        Ok(())
    }

    /// Apply `action` (checked) and advance one control period, or until the run ends.
    pub fn transition(&self, ep: &mut Episode, action: &[f32]) -> Result<Transition, Error> {
        check_action(action, self.spec.act_dim)?;
        self.apply_action(ep, action)?;
        if ep.sim.run_in_pending() {
            // The first step: the run-in under the design of the first action, from rest.
            ep.sim.play_run_in();
            ep.steps += 1;
            let m = ep.sim.maxima();
            let (lo, hi) = match ep.sim.run_in() {
                Some(r) => (r.gap_min, r.gap_max),
                None => (Some(m.gap_min), Some(m.gap_max)),
            };
            let h0 = self.spec.h0;
            let gap = match (lo, hi) {
                (Some(lo), Some(hi)) if self.scales.maglev && lo.is_finite() && hi.is_finite() => {
                    ((hi - h0).abs().max((h0 - lo).abs())) / h0
                }
                _ => 0.0,
            };
            if gap >= self.spec.gap_limit && self.spec.gap_limit < 1.0 {
                ep.left_band = true;
            }
            return Ok(Transition {
                peak_acceleration: 0.0,
                hand_over: true,
                peak_rise: 0.0,
                gap_excursion: gap,
            });
        }
        let mut peak = 0.0f64;
        let mut gap = 0.0f64;
        let h0 = self.spec.h0;
        let hand_over = ep.sim.in_hand_over();
        for _ in 0..self.spec.substeps {
            if ep.sim.is_done() {
                break;
            }
            if ep.sim.step().status() == Status::Ok {
                // The largest |y2''| and |h - h0| over the vehicles at the new state, from the
                // stepper's observer (the same values as a pass over the vehicles here).
                let now = ep.sim.maxima();
                peak = peak.max(now.a_v_now);
                if self.scales.maglev {
                    gap = gap.max(now.gap_deviation_now / h0);
                }
                if gap >= self.spec.gap_limit && self.spec.gap_limit < 1.0 {
                    ep.left_band = true;
                    break;
                }
            }
        }
        ep.steps += 1;
        if hand_over {
            // The window's peaks start at t = 0.
            return Ok(Transition {
                peak_acceleration: peak,
                hand_over,
                peak_rise: 0.0,
                gap_excursion: gap,
            });
        }
        let rise = (peak - ep.running_peak).max(0.0);
        ep.running_peak = ep.running_peak.max(peak);
        Ok(Transition {
            peak_acceleration: peak,
            hand_over,
            peak_rise: rise,
            gap_excursion: gap,
        })
    }

    /// The reward terms of `transition`, which left the episode in `ep`.
    pub fn reward(&self, ep: &Episode, transition: &Transition) -> RewardTerms {
        let w = &self.weights;
        if ep.sim.status() == Status::Ok && !ep.left_band {
            let effort = if self.scales.maglev {
                control_effort(
                    (0..self.spec.count).map(|k| ep.sim.voltage(k)),
                    self.spec.nominal_voltage,
                )
            } else {
                0.0
            };
            let m = if transition.hand_over {
                // In the hand-over only the gap counts.
                Measured {
                    peak: 0.0,
                    rise: 0.0,
                    gap_excursion: transition.gap_excursion,
                    effort: 0.0,
                }
            } else {
                Measured {
                    peak: transition.peak_acceleration,
                    rise: transition.peak_rise,
                    gap_excursion: transition.gap_excursion,
                    effort,
                }
            };
            RewardTerms::measured(w, &m, ep.a_rst)
        } else {
            let remaining = ep.sim.steps_to_end();
            RewardTerms::failing(w, remaining.div_ceil(self.spec.substeps))
        }
    }

    /// Whether the episode is over: passage complete, levitation lost, the gap band left or
    /// not converged.
    pub fn terminal(&self, ep: &Episode) -> bool {
        ep.sim.is_done() || ep.left_band
    }

    /// Write the observation (length 6 + 7 N) into `out`.
    pub fn observation(&self, ep: &Episode, out: &mut [f32]) {
        write_observation(&ep.sim, &self.scales, ep.a_rst, out);
    }

    /// One step: transition, reward, termination. Stepping a finished episode does nothing
    /// (reward 0, terminated). An episode whose passage failed in the run-in (before any
    /// action: `train.run_in`) takes its first step as a failure (the failure penalty,
    /// terminated), so that no failure goes unpenalised.
    pub fn step(&self, ep: &mut Episode, action: &[f32]) -> Result<Step, Error> {
        let failed_in_run_in = ep.steps == 0 && ep.sim.status() != Status::Ok;
        if self.terminal(ep) && !failed_in_run_in {
            check_action(action, self.spec.act_dim)?;
            return Ok(Step {
                reward: 0.0,
                terms: RewardTerms::default(),
                terminated: true,
            });
        }
        let transition = self.transition(ep, action)?;
        let terms = self.reward(ep, &transition);
        ep.terms = terms;
        Ok(Step {
            reward: terms.reward(),
            terms,
            terminated: self.terminal(ep),
        })
    }

    /// Write the statistics (length [`STATS`], in [`Stat::ALL`] order) into `out`.
    pub fn stats(&self, ep: &Episode, out: &mut [f64]) {
        let s = ep.sim.maxima();
        let t = &ep.terms;
        let c = ep.sim.controller();
        let lqr_weight = |j: usize| {
            if c.law != ControlLaw::Lqr {
                0.0
            } else if ep.gain_values[j].is_nan() {
                let control = &ep.sim.model().params.control;
                [control.lqr_body_weight, control.lqr_gap_weight][j]
            } else {
                ep.gain_values[j]
            }
        };
        for (o, stat) in out[..STATS].iter_mut().zip(Stat::ALL) {
            *o = match stat {
                Stat::AVMax => s.a_v_max,
                Stat::AGMax => s.a_g_max,
                Stat::Ki => ep.ki,
                Stat::Kp => ep.kp,
                Stat::Zeta => ep.zeta,
                Stat::Time => ep.sim.time(),
                Stat::Status => status_code(ep.sim.status()) as f64,
                Stat::SpeedKmh => ep.sim.model().params.train.speed_kmh,
                Stat::ARst => ep.a_rst,
                Stat::Steps => ep.steps as f64,
                Stat::RewardCost => t.cost,
                Stat::CostAcceleration => t.acceleration,
                Stat::CostExceedance => t.exceedance,
                Stat::CostEffort => t.effort,
                Stat::Failure => t.failure,
                Stat::CostPeak => t.peak,
                Stat::CostGap => t.gap,
                Stat::AvScale => ep.av_scale,
                Stat::RoughnessIndex => ep.sim.roughness_index(),
                Stat::GapExcursion => ep.gap_excursion(),
                Stat::LeftGapBand => f64::from(u8::from(ep.left_band)),
                Stat::TrackWavelength => c.track_wavelength,
                Stat::BodyFeedback => c.rule.map_or(0.0, |r| r.body_feedback),
                Stat::LqrBodyWeight => lqr_weight(0),
                Stat::LqrGapWeight => lqr_weight(1),
                Stat::SafetyCost => t.safety,
                Stat::GuardInterventions => ep.sim.model().guard.map_or(0.0, |_| {
                    s.guarded_fraction(ep.sim.steps_taken(), ep.sim.model().count)
                }),
            };
        }
    }

    /// What a side view of `ep` needs, sampled at `points` (>= 2) positions along the span.
    pub fn side_view(&self, ep: &Episode, points: usize) -> SideView {
        let sim = &ep.sim;
        let m = ep.sim.model();
        let points = points.max(2);
        let x: Vec<f64> = (0..points)
            .map(|j| m.guideway.line_length() * j as f64 / (points - 1) as f64)
            .collect();
        let t = sim.time();
        SideView {
            deflection: x.iter().map(|&x| sim.deflection_at(x)).collect(),
            x,
            position: (0..m.count).map(|k| m.position(k, t)).collect(),
            gap: (0..m.count)
                .map(|k| {
                    if self.scales.maglev {
                        sim.gap(k)
                    } else {
                        m.vehicle.h0
                    }
                })
                .collect(),
            on_span: (0..m.count).map(|k| sim.on_span(k)).collect(),
        }
    }
}

/// A side view of the guideway and the train at the current time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SideView {
    /// Sample positions x along the span (m).
    pub x: Vec<f64>,
    /// Deflection u_d(x) there (m, positive downward).
    pub deflection: Vec<f64>,
    /// Position of each vehicle (m).
    pub position: Vec<f64>,
    /// Gap of each vehicle (m); h0 for models without a gap.
    pub gap: Vec<f64>,
    /// Whether each vehicle is on the span.
    pub on_span: Vec<bool>,
}
