//! The embedded presets: `resonance` (Tables 1-2, Section 5.2, the default), `tr06`
//! (Section 5.1) and `biggs` (the sprung-mass benchmark), with the defaults they share.

use super::{
    ConfigError, ControlLaw, ControlParams, GuardMode, GuidewayParams, IrregularityKind,
    IrregularityParams, Params, PreviewSource, SolverParams, Support, TrainParams, VehicleModel,
    VehicleParams, DEFAULT_GUARD_HORIZON, DEFAULT_GUARD_MARGIN, DEFAULT_MPC_PERIOD,
    DEFAULT_PREVIEW_HORIZON, FADE_IN, RUN_IN,
};

/// The names of the embedded presets.
pub const PRESETS: &[&str] = &["resonance", "tr06", "biggs"];

/// Av of Eq. 26 as the paper prints it (m rad): the presets' roughness coefficient.
pub const PAPER_AV: f64 = 1.5e-7;

fn default_irregularity() -> IrregularityParams {
    IrregularityParams {
        kind: IrregularityKind::None,
        av: PAPER_AV,
        av_scale: 1.0,
        span_scale: Vec::new(),
        quality_change: 0.0,
        omega_r: 2.06e-6,
        omega_c: 0.825,
        omega_min: 2.0 * std::f64::consts::PI / 100.0,
        omega_max: 2.0 * std::f64::consts::PI / 1.0,
        components: 512,
        seed: 0,
    }
}

fn default_solver() -> SolverParams {
    SolverParams {
        dt: 1e-3,
        beta: 0.25,
        gamma: 0.5,
        tolerance: 1e-3,
        max_iterations: 20,
        t_end: None,
    }
}

/// Default coil amplifier limit V_max (V): the 440 V DC link of an EMS levitation chopper (the
/// Transrapid's on-board network voltage), i.e. 22 times the nominal R0 i0 = 20 V of Table 2
/// (`docs/model.md` 5.6).
pub const DEFAULT_V_MAX: f64 = 440.0;

/// Default `lqr` car-body acceleration weight q_a (`docs/model.md` 5.9).
pub const DEFAULT_LQR_BODY_WEIGHT: f64 = 1.0e5;
/// Default `lqr` gap weight q_h (`docs/model.md` 5.9).
pub const DEFAULT_LQR_GAP_WEIGHT: f64 = 1.0e6;
/// Default `lqr` gap-integral weight q_I (`docs/model.md` 5.9).
pub const DEFAULT_LQR_INTEGRAL_WEIGHT: f64 = 1.0e8;

/// Gap-feedback gains by the documented rule kg = 5 R0 gamma0, kd = (1.5 s) R0 gamma0
/// (`docs/model.md`): for Tables 1-2 this gives kg = 1.0e4 V/m and kd = 3.0e3 V s/m.
pub fn gap_feedback_rule(r0: f64, i0: f64, h0: f64) -> (f64, f64) {
    let r0_gamma0 = r0 * i0 / h0;
    (5.0 * r0_gamma0, 1.5 * r0_gamma0)
}

impl Params {
    /// The embedded preset `name`: `resonance` (Tables 1-2, Section 5.2, the default),
    /// `tr06` (Section 5.1) or `biggs` (the sprung-mass benchmark).
    pub fn preset(name: &str) -> Result<Params, ConfigError> {
        match name {
            "resonance" => Ok(Self::resonance()),
            "tr06" => Ok(Self::tr06()),
            "biggs" => Ok(Self::biggs()),
            other => Err(ConfigError::new(
                "preset",
                other,
                format!("one of {}", PRESETS.join(", ")),
            )),
        }
    }

    /// Section 5.2: Tables 1 and 2, 12 vehicles at the resonant speed 360 km/h, Kp = 0.24,
    /// Ki = 2.28 (Kp from zeta = 0.4), `ems` law (omega_0 = 1000 rad/s, n = 0.5: a levitation
    /// bandwidth of 86.4 rad/s at these gains).
    pub fn resonance() -> Params {
        let (kg, kd) = gap_feedback_rule(0.8, 25.0, 0.01);
        Params {
            guideway: GuidewayParams {
                length: 30.0,
                ei: 7.9e10,
                mass: 1.5e4,
                damping: 3.77e4,
                modes: 16,
                spans: 1,
                settlement: Vec::new(),
                settlement_sd: 0.0,
                support: Support::Simple,
                bearing_stiffness: 0.0,
            },
            vehicle: VehicleParams {
                model: VehicleModel::Maglev,
                m1: 3.0e3,
                m2: 1.0e4,
                cv: 1.5e4,
                kv: 3.0e5,
                h0: 0.01,
                i0: 25.0,
                r0: 0.8,
                p0: Some(1.28e5),
            },
            train: TrainParams {
                count: 12,
                spacing: 25.0,
                speed_kmh: 360.0,
                run_in: RUN_IN,
                fade_in: FADE_IN,
            },
            control: ControlParams {
                law: ControlLaw::Ems,
                ki: 2.28,
                kp: None,
                zeta: 0.4,
                kg,
                kd,
                omega_0: 1000.0,
                bandwidth_exponent: 0.5,
                rate_blend: 0.5,
                // 0.4 cv / kv: kv beta adds 40 % to the suspension damping (`docs/model.md` 5.3).
                body_feedback: 0.02,
                // 20 m, kept on re-examination (`docs/model.md` 5.4): 40 m lowers a_v,max at
                // Ki 2.28 on every graded case, but takes the softest loop (Ki 0.25) out of the
                // gap band at 600 km/h on the printed Av (`irregular_guideway_full_grid`).
                track_wavelength: 20.0,
                v_max: DEFAULT_V_MAX,
                lqr_body_weight: DEFAULT_LQR_BODY_WEIGHT,
                lqr_gap_weight: DEFAULT_LQR_GAP_WEIGHT,
                lqr_integral_weight: DEFAULT_LQR_INTEGRAL_WEIGHT,
                preview: PreviewSource::None,
                preview_horizon: DEFAULT_PREVIEW_HORIZON,
                mpc_horizon: 0.0,
                mpc_period: DEFAULT_MPC_PERIOD,
                guard: GuardMode::None,
                guard_margin: DEFAULT_GUARD_MARGIN,
                guard_horizon: DEFAULT_GUARD_HORIZON,
                roughness_window: 0.0,
            },
            irregularity: default_irregularity(),
            solver: default_solver(),
        }
    }

    /// Section 5.1: the TR06 vehicle as eight two-dof sets at d = 3 m on the 24.854 m concrete
    /// span at 400 km/h with (Ki, Kp) = (6.0, 0.01). The paper gives no guideway damping: we use
    /// 1 % of critical in mode 1 (EN 1991-2 for prestressed spans over 20 m): c = 2 (0.01) m w1.
    /// What it does not set is `resonance`'s.
    pub fn tr06() -> Params {
        let base = Self::resonance();
        let (length, ei, mass): (f64, f64, f64) = (24.854, 24.56e9, 3760.0);
        let omega1 = (std::f64::consts::PI / length).powi(2) * (ei / mass).sqrt();
        let damping = 2.0 * 0.01 * mass * omega1;
        let (kg, kd) = gap_feedback_rule(1.10, 37.0, 0.008);
        Params {
            guideway: GuidewayParams {
                length,
                ei,
                mass,
                damping,
                ..base.guideway
            },
            vehicle: VehicleParams {
                m1: 4000.0,
                m2: 3700.0,
                cv: 10.6e3,
                kv: 85e3,
                h0: 0.008,
                i0: 37.0,
                r0: 1.10,
                p0: None,
                ..base.vehicle
            },
            train: TrainParams {
                count: 8,
                spacing: 3.0,
                speed_kmh: 400.0,
                ..base.train
            },
            // body_feedback as resonance's, 0.02 s: kv beta adds 16 % to the suspension
            // damping (`docs/model.md` 5.3).
            control: ControlParams {
                ki: 6.0,
                kp: Some(0.01),
                kg,
                kd,
                // omega_L = 41.8..66.3 rad/s over Ki = 0.25..10 (`docs/model.md` 5.7).
                omega_0: 80.0,
                bandwidth_exponent: 0.25,
                // The 8 mm gap cannot absorb the wavelengths a rail filter leaves: off.
                track_wavelength: 0.0,
                ..base.control
            },
            ..base
        }
    }

    /// The classic sprung-mass benchmark (Biggs; Yang, Yau and Wu 2004): L = 25 m,
    /// EI = 2.87e9 x 2.90 N m^2, m = 2303 kg/m, one 5750 kg mass on kv = 1595 kN/m at 100 km/h,
    /// no damping anywhere. What it does not set is `resonance`'s.
    pub fn biggs() -> Params {
        let base = Self::resonance();
        Params {
            guideway: GuidewayParams {
                length: 25.0,
                ei: 2.87e9 * 2.90,
                mass: 2303.0,
                damping: 0.0,
                ..base.guideway
            },
            vehicle: VehicleParams {
                model: VehicleModel::SprungMass,
                m1: 1.0,
                m2: 5750.0,
                cv: 0.0,
                kv: 1595e3,
                p0: None,
                ..base.vehicle
            },
            train: TrainParams {
                count: 1,
                speed_kmh: 100.0,
                ..base.train
            },
            ..base
        }
    }
}
