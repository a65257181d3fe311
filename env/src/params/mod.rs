//! Configuration: plain serde structs in SI units and what is derived from them; the embedded
//! presets (`presets.rs`), the key names (`keys.rs`), layered loading (preset, then TOML file,
//! then `section.key=value` overrides, `load.rs`) and validation (`validate.rs`).
//!
//! Every field is named after the paper's symbol (Yau, "Vibration control of maglev vehicles
//! traveling over a flexible guideway"); the equations are cited in each doc comment.
//! Validation happens once, here: a [`Params`] that passed [`Params::validate`] builds a model
//! without panics.

use serde::{Deserialize, Serialize};
use std::fmt;

mod keys;
mod load;
mod overrides;
mod presets;
mod validate;

pub use keys::{field_names, SECTION_KEYS};
pub use overrides::{configure, Override, Overrides};
pub use presets::{
    gap_feedback_rule, DEFAULT_LQR_BODY_WEIGHT, DEFAULT_LQR_GAP_WEIGHT,
    DEFAULT_LQR_INTEGRAL_WEIGHT, DEFAULT_V_MAX, PAPER_AV, PRESETS,
};
pub(crate) use validate::finite_in;

/// Gravitational acceleration g (m/s^2), used for p0 = (m1 + m2) g (Eq. 2 and 6).
pub const GRAVITY: f64 = 9.81;

/// A configuration error: the offending field, the value given, and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid configuration: {field} = {value}: {allowed}")]
pub struct ConfigError {
    /// Dotted field name, e.g. `guideway.length`.
    pub field: String,
    /// The value as given (or a description of it).
    pub value: String,
    /// What would have been accepted.
    pub allowed: String,
}

impl ConfigError {
    /// Build an error for `field` with the given value and the allowed range.
    pub fn new(
        field: impl Into<String>,
        value: impl fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        ConfigError {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// The simply supported Bernoulli-Euler guideway (Eq. 1, 3, 13-15).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuidewayParams {
    /// Span L (m).
    pub length: f64,
    /// Flexural rigidity EI (N m^2).
    pub ei: f64,
    /// Mass per unit length m (kg/m).
    pub mass: f64,
    /// Viscous damping per unit length c (N s/m^2), Eq. 1.
    pub damping: f64,
    /// Number of sine modes in the modal superposition, Eq. 13 (per span).
    pub modes: usize,
    /// Number of simply supported spans in series N_s, each of span L with its own `modes`
    /// modes (`docs/model.md` 2.1, "A line of spans"); 1 is the paper's single span.
    #[serde(default = "one_span", skip_serializing_if = "is_one")]
    pub spans: usize,
    /// Settlement of the N_s - 1 piers between the spans (m, positive downward), support 1 to
    /// N_s - 1 in order; the abutments at x = 0 and x = N_s L do not settle. The rail sits on
    /// the chord between the settled supports (the static part, `docs/model.md` 2.1). Empty:
    /// no settlement, or the seeded draw of `settlement_sd`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub settlement: Vec<f64>,
    /// Standard deviation (m) of a seeded draw of the pier settlements, independent normal
    /// values from `irregularity.seed` (used when `settlement` is empty; 0 for none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub settlement_sd: f64,
    /// How the spans rest on their supports (`docs/model.md` 2.2): `simple` (rigid simple
    /// supports, the paper's), `continuous` (one beam continuous over every pier, rigid
    /// supports) or `elastic` (each girder simply supported on its own two bearings of
    /// stiffness `bearing_stiffness`).
    #[serde(default, skip_serializing_if = "Support::is_simple")]
    pub support: Support,
    /// Vertical stiffness k_b of one bearing (N/m), each girder end on its own (`support =
    /// elastic`; 0 otherwise).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub bearing_stiffness: f64,
}

/// How the spans rest on their supports (`guideway.support`, `docs/model.md` 2.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Support {
    /// Every span simply supported on rigid supports (the paper's; spans decoupled).
    #[default]
    Simple,
    /// One Bernoulli-Euler beam continuous over every pier, on rigid supports.
    Continuous,
    /// Every span simply supported on two elastic bearings of its own (k_b each).
    Elastic,
}

impl Support {
    /// The configuration name.
    pub fn name(self) -> &'static str {
        match self {
            Support::Simple => "simple",
            Support::Continuous => "continuous",
            Support::Elastic => "elastic",
        }
    }

    /// Whether this is the paper's simple support (the default).
    pub fn is_simple(&self) -> bool {
        *self == Support::Simple
    }
}

fn one_span() -> usize {
    1
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// Which vehicle model rides the guideway.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VehicleModel {
    /// The paper's two-dof maglev oscillator with the control-error dof (Eq. 4-12).
    Maglev,
    /// A single sprung mass m2 on (kv, cv) whose lower end follows the guideway surface.
    SprungMass,
    /// A constant force p0 with no dynamics.
    MovingForce,
}

impl VehicleModel {
    /// The configuration name of the model.
    pub fn name(self) -> &'static str {
        match self {
            VehicleModel::Maglev => "maglev",
            VehicleModel::SprungMass => "sprung-mass",
            VehicleModel::MovingForce => "moving-force",
        }
    }
}

/// One vehicle of the train (Table 2; Eq. 4-8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Vehicle model.
    pub model: VehicleModel,
    /// Magnet (wheel-set) mass m1 (kg).
    pub m1: f64,
    /// Car-body mass m2 (kg).
    pub m2: f64,
    /// Primary suspension damping cv (N s/m).
    pub cv: f64,
    /// Primary suspension stiffness kv (N/m).
    pub kv: f64,
    /// Nominal levitation gap h0 (m).
    pub h0: f64,
    /// Nominal coil current i0 (A).
    pub i0: f64,
    /// Coil resistance R0 (ohm), Eq. 7.
    pub r0: f64,
    /// Static load p0 (N); `(m1 + m2) g` when absent (`m2 g` for the sprung mass), Eq. 6.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p0: Option<f64>,
}

/// The train: N identical vehicles at equal spacing d and constant speed v (Eq. 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainParams {
    /// Number of vehicles N.
    pub count: usize,
    /// Vehicle spacing d (m).
    pub spacing: f64,
    /// Speed v (km/h).
    pub speed_kmh: f64,
    /// Run-in R (m): on an irregular guideway the train starts at rest on the rigid approach
    /// and runs in before the window: every vehicle has run at least R metres of the approach
    /// rail when the lead vehicle reaches the span at t = 0 (`docs/model.md` 4, "Start"). 0
    /// keeps the paper's start, each vehicle launched riding the profile at t = 0. No effect on
    /// a smooth guideway, whose approach is the rest state.
    #[serde(default = "default_run_in")]
    pub run_in: f64,
    /// Fade-in length F (m): the approach's irregularity rises from zero, where the lead
    /// vehicle starts, to the full profile over min(F, R) (a C2 ramp).
    #[serde(default = "default_fade_in")]
    pub fade_in: f64,
}

/// The default run-in R (m): [`TrainParams::run_in`].
pub const RUN_IN: f64 = 600.0;
/// The default fade-in F (m): [`TrainParams::fade_in`].
pub const FADE_IN: f64 = 300.0;

fn default_run_in() -> f64 {
    RUN_IN
}

fn default_fade_in() -> f64 {
    FADE_IN
}

/// Which control law sets the coil voltage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlLaw {
    /// Eq. 9-12 exactly: PI on the flux error e = gamma0 - i/h. Open-loop unstable.
    Paper,
    /// The same PI plus gap feedback kg (h - h0) + kd dh/dt in the voltage.
    GapFeedback,
    /// The default: the paper's PI on the flux error as the inner loop, plus what EMS
    /// levitation controllers add (gap, gap rate, magnet absolute velocity and acceleration
    /// from an accelerometer, car-body absolute velocity, and integral action on the gap), with
    /// the outer gains placed from (Kp, Ki) by the rule of `docs/model.md` 5.3.
    Ems,
    /// A model-based reference: LQR full-state feedback on the linearised vehicle over a
    /// rigid guideway with integral action on the gap (`docs/model.md` 5.9), on the same
    /// signals as `ems` (gap to the filtered rail, absolute velocities, suspension stroke, flux
    /// error). Its gains come from the `lqr_*` weights; Kp and Ki are not used.
    Lqr,
}

impl ControlLaw {
    /// The configuration name of the law.
    pub fn name(self) -> &'static str {
        match self {
            ControlLaw::Paper => "paper",
            ControlLaw::GapFeedback => "gap-feedback",
            ControlLaw::Ems => "ems",
            ControlLaw::Lqr => "lqr",
        }
    }
}

/// The on-board controller (Eq. 9-10 and the gap-feedback extension, `docs/model.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlParams {
    /// Control law.
    pub law: ControlLaw,
    /// Integral gain Ki (V m/A/s), Eq. 9.
    pub ki: f64,
    /// Proportional gain Kp (V m/A); `2 zeta sqrt(Gamma0 Ki)` when absent (Eq. 10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<f64>,
    /// Equivalent damping ratio zeta of the flux-error equation (Eq. 10).
    pub zeta: f64,
    /// Gap-feedback gain kg (V/m); ignored by the `paper` law.
    pub kg: f64,
    /// Gap-rate feedback gain kd (V s/m); used by `gap-feedback` only (`ems` derives its own).
    pub kd: f64,
    /// Reference frequency omega_0 (rad/s) of the `ems` rule: the levitation bandwidth is
    /// omega_L = omega_0^(1 - n) omega_e^n, omega_e = sqrt(Ki / Gamma0) (`docs/model.md` 5.3).
    pub omega_0: f64,
    /// Bandwidth exponent n of the `ems` rule, in [0, 1] (dimensionless): omega_L grows as
    /// Ki^(n/2), so n sets the lever of Ki on the levitation loop; 0.5 (omega_L =
    /// sqrt(omega_0 omega_e)) for `resonance`, 0.25 for `tr06`, whose 8 mm gap and 440 V
    /// amplifier leave a narrower window of bandwidths (`docs/model.md` 5.3, 5.7).
    pub bandwidth_exponent: f64,
    /// Share of the `ems` levitation damping taken from the magnet's absolute velocity
    /// (integrated accelerometer) instead of the measured gap rate, in [0, 1].
    pub rate_blend: f64,
    /// `ems` car-body feedback beta (s): the gap integrator integrates dh + beta y2', so the gap
    /// set-point follows -beta times the car-body velocity and kv beta adds to the suspension
    /// damping cv (beta = cv / kv doubles it); 0 switches it off.
    pub body_feedback: f64,
    /// Cut-off wavelength lambda_c (m) of the `ems` rail filter: the law acts on the gap to a
    /// rail position low-passed at omega_f = 2 pi v / lambda_c (second order, damping 1/sqrt 2),
    /// so the magnet follows the long wavelengths and the gap absorbs the short ones
    /// (`docs/model.md` 5.4); 0 switches the filter off.
    pub track_wavelength: f64,
    /// Coil amplifier voltage limit V_max (V): the commanded voltage is clipped to
    /// [-V_max, V_max], with anti-windup of every integrator (`docs/model.md` 5.6).
    pub v_max: f64,
    /// `lqr` weight q_a on the car-body acceleration: the cost term q_a (a2 / (1 m/s^2))^2
    /// beside (dV / (R0 i0))^2, so in (1 m/s^2 / R0 i0)^2 (`docs/model.md` 5.9); 0 leaves the
    /// car body out of the cost. The frontier sweep of the benchmark moves this one.
    pub lqr_body_weight: f64,
    /// `lqr` weight q_h on the gap deviation: the cost term q_h (dh / h0)^2.
    pub lqr_gap_weight: f64,
    /// `lqr` weight q_I on the gap integral: the cost term q_I (int dh dt / (h0 * 1 s))^2.
    pub lqr_integral_weight: f64,
    /// Preview of the rail ahead for the `lqr` law (`docs/model.md` 5.13): `none`, `train`
    /// (each vehicle uses the rail the vehicle ahead of it sensed; the lead vehicle has none)
    /// or `map` (the surveyed irregularity r(x) ahead, without the span's deflection).
    #[serde(default)]
    pub preview: PreviewSource,
    /// Preview horizon T_p (s): the optimal preview feed-forward integrates the rail rate over
    /// (t, t + T_p); `train` is limited to the spacing, d / v (`docs/model.md` 5.13).
    #[serde(default = "default_preview_horizon")]
    pub preview_horizon: f64,
    /// Horizon of the model-predictive control on top of the `lqr` law (s; 0, the default,
    /// switches it off): the gap band a softened state constraint, the amplifier an input
    /// constraint, the map's rail ahead with `control.preview = map` (`docs/model.md` 5.14).
    #[serde(default)]
    pub mpc_horizon: f64,
    /// Control period of the MPC (s): a correction held over each period, rounded to whole
    /// solver steps.
    #[serde(default = "default_mpc_period")]
    pub mpc_period: f64,
    /// The gap guard under the law (`docs/model.md` 5.16): `none`, or `band`, which shifts a
    /// coil's flux reference while its gap predicted `guard_horizon` ahead from its rate is
    /// within `guard_margin` h0 of the edges of the gap band (0.3, 1.7) h0, in proportion to
    /// the predicted excess (twice or no static flux at the band's edges).
    #[serde(default)]
    pub guard: GuardMode,
    /// Margin m of the gap guard (fraction of h0): it acts on a coil whose predicted gap comes
    /// within m h0 of the band's edges (`docs/model.md` 5.16).
    #[serde(default = "default_guard_margin")]
    pub guard_margin: f64,
    /// Horizon T_g of the gap guard's prediction h + T_g h' (s).
    #[serde(default = "default_guard_horizon")]
    pub guard_horizon: f64,
    /// Window W of the roughness index the train measures as it goes (m, `docs/model.md`
    /// 5.10): the RMS over the states of the last W metres run, in the history, the RL
    /// observation and `info`; 0 (the default): over the whole passage so far.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub roughness_window: f64,
}

/// The gap guard (`control.guard`, `docs/model.md` 5.16).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GuardMode {
    /// No guard: the law alone.
    #[default]
    None,
    /// The gap band's guard: a flux reference near the band's edges.
    Band,
}

impl GuardMode {
    /// The configuration name.
    pub fn name(self) -> &'static str {
        match self {
            GuardMode::None => "none",
            GuardMode::Band => "band",
        }
    }
}

/// The default margin of the gap guard (fraction of h0): it acts from 0.1 h0 inside the band's
/// edges, at predicted gaps below 0.4 or above 1.6 h0 (chosen on the tuning seeds,
/// `docs/model.md` 5.16).
pub const DEFAULT_GUARD_MARGIN: f64 = 0.1;

/// The default horizon of the gap guard's prediction (s): 5 ms (`docs/model.md` 5.16).
pub const DEFAULT_GUARD_HORIZON: f64 = 0.005;

fn default_guard_margin() -> f64 {
    DEFAULT_GUARD_MARGIN
}

fn default_guard_horizon() -> f64 {
    DEFAULT_GUARD_HORIZON
}

/// The default MPC control period (s).
pub const DEFAULT_MPC_PERIOD: f64 = 0.01;

fn default_mpc_period() -> f64 {
    DEFAULT_MPC_PERIOD
}

/// What the `lqr` law knows of the rail ahead (`control.preview`, `docs/model.md` 5.13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PreviewSource {
    /// No preview: the feedback law alone.
    #[default]
    None,
    /// The rail position rho = y1 - dh the vehicle ahead sensed, recorded along x.
    Train,
    /// The surveyed irregularity profile r(x) (the rail irregularity, not the span's
    /// deflection).
    Map,
}

impl PreviewSource {
    /// The configuration name.
    pub fn name(self) -> &'static str {
        match self {
            PreviewSource::None => "none",
            PreviewSource::Train => "train",
            PreviewSource::Map => "map",
        }
    }
}

/// The default preview horizon T_p (s): 0.5 s covers the decay of the preview kernel of the
/// `lqr` designs in use (`docs/model.md` 5.13).
pub const DEFAULT_PREVIEW_HORIZON: f64 = 0.5;

fn default_preview_horizon() -> f64 {
    DEFAULT_PREVIEW_HORIZON
}

/// Kind of guideway irregularity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IrregularityKind {
    /// Smooth guideway, r(x) = 0.
    None,
    /// A seeded realisation of the PSD of Eq. 26.
    Psd,
}

/// Guideway irregularity r(x) from the PSD of Eq. 26, one-sided in Omega (rad/m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IrregularityParams {
    /// `none` or `psd`.
    pub kind: IrregularityKind,
    /// Roughness coefficient Av (m rad), Eq. 26.
    pub av: f64,
    /// Track-quality factor on Av (dimensionless, default 1): the generated PSD is
    /// `av_scale * av` in Eq. 26, so the profile's amplitudes scale by sqrt(av_scale) and 0
    /// gives a smooth rail. The benchmark's `graded` condition grades the track with the
    /// levels [`crate::benchmark::AV_SCALE_LEVELS`] (`docs/model.md` 5.10).
    #[serde(default = "one")]
    pub av_scale: f64,
    /// Track quality along a line (`docs/model.md` 6.1): a factor on `av_scale` per span,
    /// N_s values (dimensionless, each in [0, 1000]), so that span j's PSD is
    /// `span_scale[j] * av_scale * av`, blended from span to span over a ramp at the piers.
    /// Empty: every span `av_scale` (or the Markov draw of `quality_change`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub span_scale: Vec<f64>,
    /// A seeded Markov draw of the track quality along a line (`docs/model.md` 6.1): span 0
    /// takes one of the graded levels [`crate::benchmark::AV_SCALE_LEVELS`] at random, and at
    /// every pier the level changes, with this probability (in [0, 1]), to one of the others,
    /// each as likely; the draw is the factor on `av_scale` of each span. 0: no draw.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub quality_change: f64,
    /// Omega_r (rad/m), Eq. 26 (printed 2.06e-6; the German spectrum uses 0.0206).
    pub omega_r: f64,
    /// Omega_c (rad/m), Eq. 26.
    pub omega_c: f64,
    /// Lower end of the generated band (rad/m): the longest wavelength is 2 pi / omega_min.
    pub omega_min: f64,
    /// Upper end of the generated band (rad/m): the shortest wavelength is 2 pi / omega_max.
    pub omega_max: f64,
    /// Number of harmonic components of the spectral representation.
    pub components: usize,
    /// Seed of the ChaCha8 generator for the random phases.
    pub seed: u64,
}

/// 1, the serde default of a factor.
fn one() -> f64 {
    1.0
}

impl IrregularityParams {
    /// The roughness coefficient in effect, `av_scale * av` (m rad), Eq. 26.
    pub fn effective_av(&self) -> f64 {
        self.av_scale * self.av
    }
}

/// Newmark-beta integration with the incremental-iterative scheme (Eq. 16-22).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverParams {
    /// Time step dt (s).
    pub dt: f64,
    /// Newmark beta (1/4: average acceleration).
    pub beta: f64,
    /// Newmark gamma (1/2).
    pub gamma: f64,
    /// Tolerance of the equilibrium check, Eq. 22, on the acceleration-equivalent unbalance
    /// norm (m/s^2); see `docs/model.md`.
    pub tolerance: f64,
    /// Maximum number of iterations per step; exceeding it ends the run `not_converged`.
    pub max_iterations: usize,
    /// End time (s); `(L + N d) / v` when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_end: Option<f64>,
}

/// The complete, validated-at-build configuration of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// `[guideway]`
    pub guideway: GuidewayParams,
    /// `[vehicle]`
    pub vehicle: VehicleParams,
    /// `[train]`
    pub train: TrainParams,
    /// `[control]`
    pub control: ControlParams,
    /// `[irregularity]`
    pub irregularity: IrregularityParams,
    /// `[solver]`
    pub solver: SolverParams,
}

impl Params {
    /// Speed v (m/s).
    pub fn speed(&self) -> f64 {
        self.train.speed_kmh / 3.6
    }

    /// Static load p0 (N), Eq. 6: the configured value, else (m1 + m2) g (m2 g for the sprung mass).
    pub fn p0(&self) -> f64 {
        self.vehicle.p0.unwrap_or(match self.vehicle.model {
            VehicleModel::SprungMass => self.vehicle.m2 * GRAVITY,
            _ => (self.vehicle.m1 + self.vehicle.m2) * GRAVITY,
        })
    }

    /// Coil inductance factor Gamma0 = 2 K0 = 2 p0 (h0/i0)^2 (Eq. 6-7) (H m).
    pub fn gamma0_inductance(&self) -> f64 {
        2.0 * self.p0() * (self.vehicle.h0 / self.vehicle.i0).powi(2)
    }

    /// Proportional gain Kp: the configured one, else 2 zeta sqrt(Gamma0 Ki) (Eq. 10).
    pub fn kp(&self) -> f64 {
        self.control.kp.unwrap_or_else(|| {
            kp_from_zeta(self.control.zeta, self.gamma0_inductance(), self.control.ki)
        })
    }

    /// Length of the line N_s L (m): the spans in series, the paper's single span L.
    pub fn line_length(&self) -> f64 {
        self.guideway.spans as f64 * self.guideway.length
    }

    /// End time (s): the configured one, else (N_s L + N d)/v, the lead vehicle entering the
    /// line at t = 0 and the last one a spacing beyond its end.
    pub fn t_end(&self) -> f64 {
        self.solver.t_end.unwrap_or(
            (self.line_length() + self.train.count as f64 * self.train.spacing) / self.speed(),
        )
    }

    /// Number of Newmark steps of the run: ceil(t_end / dt).
    pub fn steps(&self) -> usize {
        (self.t_end() / self.solver.dt - 1e-9).ceil().max(1.0) as usize
    }

    /// Whether the passage runs in before the window: a run-in R > 0 on an irregular
    /// guideway (a smooth approach is the rest state).
    pub fn has_run_in(&self) -> bool {
        self.train.run_in > 0.0 && self.irregularity.kind == IrregularityKind::Psd
    }

    /// Newmark steps of the run-in before t = 0 (0 without one): the lead vehicle starts at
    /// rest where the approach's irregularity begins, R + (N - 1) d before the span (so that
    /// the last vehicle too has run R metres when the lead reaches the span), and with a law
    /// that reads the rail ahead that much earlier again ([`Params::lookahead`]); rounded up
    /// to whole steps.
    pub fn run_in_steps(&self) -> usize {
        if !self.has_run_in() {
            return 0;
        }
        let distance = self.train.run_in
            + (self.train.count as f64 - 1.0) * self.train.spacing
            + self.speed() * self.lookahead();
        (distance / (self.speed() * self.solver.dt) - 1e-9)
            .ceil()
            .max(1.0) as usize
    }

    /// How far ahead of a vehicle its law reads the surveyed rail (s): the `map` preview's
    /// horizon, and the MPC's on top; 0 otherwise. A run-in starts that much earlier, so that
    /// at its start every vehicle's input, the rail ahead included, is zero.
    pub fn lookahead(&self) -> f64 {
        let c = &self.control;
        match c.preview {
            PreviewSource::Map => {
                let mpc = if c.mpc_horizon > 0.0 {
                    c.mpc_horizon + c.mpc_period
                } else {
                    0.0
                };
                c.preview_horizon + mpc
            }
            PreviewSource::None | PreviewSource::Train => 0.0,
        }
    }

    /// The fade-in actually used (m): min(F, R).
    pub fn fade_length(&self) -> f64 {
        self.train.fade_in.min(self.train.run_in)
    }

    /// Where the lead vehicle starts its run-in (m, negative; 0 without a run-in), within one
    /// step before the start of the approach's faded-in irregularity.
    pub fn run_in_start(&self) -> f64 {
        -(self.run_in_steps() as f64) * self.solver.dt * self.speed()
    }
}

/// Kp = 2 zeta sqrt(Gamma0 Ki), the proportional-damping rule below Eq. 10.
pub fn kp_from_zeta(zeta: f64, gamma0_inductance: f64, ki: f64) -> f64 {
    2.0 * zeta * (gamma0_inductance * ki).sqrt()
}

/// Scales of the environment (`rl` uses them).
impl Params {
    /// Reference mid-span deflection u_ref = p0 L^3 / (48 EI) (m): the static deflection of
    /// the span under the load p0 at mid-span.
    pub fn reference_deflection(&self) -> f64 {
        self.p0() * self.guideway.length.powi(3) / (48.0 * self.guideway.ei)
    }

    /// Nominal coil voltage R0 i0 (V), Eq. 7 at the nominal gap and current.
    pub fn nominal_voltage(&self) -> f64 {
        self.vehicle.r0 * self.vehicle.i0
    }

    /// Damping ratio zeta = Kp / (2 sqrt(Gamma0 Ki)) of the gains (`kp` V m/A, `ki` V m/A/s):
    /// the inverse of the rule below Eq. 10 ([`kp_from_zeta`]).
    pub fn zeta_from_gains(&self, kp: f64, ki: f64) -> f64 {
        kp / (2.0 * (self.gamma0_inductance() * ki).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_values_are_derived() {
        let p = Params::resonance();
        assert!((p.gamma0_inductance() - 0.041).abs() < 1e-3);
        assert!((p.kp() - 0.24).abs() < 0.01);
        assert!((p.t_end() - (30.0 + 12.0 * 25.0) / 100.0).abs() < 1e-12);
        assert_eq!((p.control.kg, p.control.kd), (1.0e4, 3.0e3));
    }
}
