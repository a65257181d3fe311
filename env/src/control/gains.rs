//! The gain vector of each law: the tunable constants a gain schedule, a learned model or an
//! RL policy may set, each with its configuration key, unit, bounds and scale, declared once.
//!
//! - `ems`: the integral gain Ki (Kp follows by the paper's rule Kp = 2 zeta sqrt(Gamma0 Ki),
//!   Eq. 10), the rail filter's cut-off wavelength lambda_c (`docs/model.md` 5.4) and the
//!   car-body feedback beta (5.3);
//! - `lqr`: the car-body acceleration weight q_a, the gap weight q_h (5.9) and lambda_c;
//! - `paper`, `gap-feedback`: (Ki, zeta), Kp by the same rule (the paper's PI box).
//!
//! A vector is a point of the box [low, high]^n; [`GainComponent::from_unit`] maps [-1, 1]
//! onto a component (log-uniformly for the weights and Ki), and [`settings`] writes a point as
//! the `section.key=value` overrides that configure it (`trainer simulate --set`, Python
//! `config`), so every row built from a gain vector re-simulates from its text. The paper's own
//! (Kp, Ki) pipeline stays as the paper's rows (`docs/model.md` 5.10).

use crate::params::{ConfigError, ControlLaw, Params};

/// How a component's range is traversed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainScale {
    /// Uniformly in the value.
    Linear,
    /// Uniformly in the logarithm of the value (low > 0).
    Log,
}

/// One component of a law's gain vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainComponent {
    /// Configuration key, `section.key` (`control.ki`).
    pub key: &'static str,
    /// Short name in tables and figures (`ki`).
    pub name: &'static str,
    /// Unit of the value.
    pub unit: &'static str,
    /// Lower bound of the box.
    pub low: f64,
    /// Upper bound of the box.
    pub high: f64,
    /// How [-1, 1] maps onto [low, high].
    pub scale: GainScale,
}

impl GainComponent {
    /// The value at unit coordinate `u` in [-1, 1] (clipped): low at -1, high at +1, linear or
    /// log-uniform in between.
    pub fn from_unit(&self, u: f64) -> f64 {
        let u = if u.is_finite() {
            u.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let s = 0.5 * (u + 1.0);
        if s == 0.0 || s == 1.0 {
            return if s == 0.0 { self.low } else { self.high };
        }
        match self.scale {
            GainScale::Linear => self.low + s * (self.high - self.low),
            GainScale::Log => (self.low.ln() + s * (self.high.ln() - self.low.ln())).exp(),
        }
    }

    /// The unit coordinate in [-1, 1] of `value` (clipped to the box): the inverse of
    /// [`GainComponent::from_unit`].
    pub fn to_unit(&self, value: f64) -> f64 {
        let x = value.clamp(self.low, self.high);
        let s = match self.scale {
            GainScale::Linear => (x - self.low) / (self.high - self.low),
            GainScale::Log => (x.ln() - self.low.ln()) / (self.high.ln() - self.low.ln()),
        };
        2.0 * s - 1.0
    }

    /// The component's value in `params`.
    pub fn get(&self, params: &Params) -> f64 {
        let c = &params.control;
        match self.key {
            "control.ki" => c.ki,
            "control.track_wavelength" => c.track_wavelength,
            "control.body_feedback" => c.body_feedback,
            "control.lqr_body_weight" => c.lqr_body_weight,
            "control.lqr_gap_weight" => c.lqr_gap_weight,
            _ => f64::NAN,
        }
    }

    /// Whether `value` lies in the box (finite, low <= value <= high).
    pub fn contains(&self, value: f64) -> bool {
        value.is_finite() && value >= self.low && value <= self.high
    }
}

const KI: GainComponent = GainComponent {
    key: "control.ki",
    name: "ki",
    unit: "V m/A/s",
    low: 0.25,
    high: 10.0,
    scale: GainScale::Log,
};

const ZETA: GainComponent = GainComponent {
    key: "control.zeta",
    name: "zeta",
    unit: "-",
    low: 0.2,
    high: 1.0,
    scale: GainScale::Linear,
};

const TRACK_WAVELENGTH: GainComponent = GainComponent {
    key: "control.track_wavelength",
    name: "track_wavelength",
    unit: "m",
    low: 10.0,
    high: 100.0,
    scale: GainScale::Log,
};

const BODY_FEEDBACK: GainComponent = GainComponent {
    key: "control.body_feedback",
    name: "body_feedback",
    unit: "s",
    low: 0.0,
    high: 0.1,
    scale: GainScale::Linear,
};

const LQR_BODY_WEIGHT: GainComponent = GainComponent {
    key: "control.lqr_body_weight",
    name: "q_a",
    unit: "(1 m/s^2 / R0 i0)^2",
    low: 1e5,
    high: 1e10,
    scale: GainScale::Log,
};

const LQR_GAP_WEIGHT: GainComponent = GainComponent {
    key: "control.lqr_gap_weight",
    name: "q_h",
    unit: "(1 / R0 i0)^2",
    low: 1e4,
    high: 1e8,
    scale: GainScale::Log,
};

/// The `ems` gain vector (Ki, lambda_c, beta); Kp by the paper's rule from zeta.
pub const EMS_GAINS: [GainComponent; 3] = [KI, TRACK_WAVELENGTH, BODY_FEEDBACK];
/// The `lqr` gain vector (q_a, q_h, lambda_c).
pub const LQR_GAINS: [GainComponent; 3] = [LQR_BODY_WEIGHT, LQR_GAP_WEIGHT, TRACK_WAVELENGTH];

/// The (Ki, zeta) box of the paper's PI laws (`paper`, `gap-feedback`): Ki log-uniform in
/// [0.25, 10] V m/A/s, the damping ratio zeta of Eq. 10 linear in [0.2, 1], Kp by the rule
/// Kp = 2 zeta sqrt(Gamma0 Ki). The `gains` action of those laws and the trainer's constant box.
pub const PI_GAINS: [GainComponent; 2] = [KI, ZETA];

/// The gain vector of `law`.
pub fn gain_vector(law: ControlLaw) -> &'static [GainComponent] {
    match law {
        ControlLaw::Ems => &EMS_GAINS,
        ControlLaw::Lqr => &LQR_GAINS,
        ControlLaw::Paper | ControlLaw::GapFeedback => &PI_GAINS,
    }
}

/// The overrides that configure `law` with the gain vector `values`: `control.law=<law>`,
/// then `key=value` per component (values in Rust's shortest round-trip form, so the text
/// gives the same bits back), space-separated. Kp stays as the base sets it (for the presets:
/// the paper's rule from zeta). An error names the component outside its box.
pub fn settings(law: ControlLaw, values: &[f64]) -> Result<String, ConfigError> {
    let vector = gain_vector(law);
    if values.len() != vector.len() {
        return Err(ConfigError::new(
            "gains",
            format!("{} values", values.len()),
            format!("{} values for the {} law", vector.len(), law.name()),
        ));
    }
    let mut out = format!("control.law={}", law.name());
    for (c, &x) in vector.iter().zip(values) {
        if !c.contains(x) {
            return Err(ConfigError::new(
                c.key,
                x,
                format!("a number in [{}, {}] {}", c.low, c.high, c.unit),
            ));
        }
        out.push_str(&format!(" {}={x}", c.key));
    }
    Ok(out)
}

/// `base` configured by the space-separated `section.key=value` overrides of `settings` (the
/// `settings` column of the benchmark's rows), validated.
pub fn apply_settings(base: &Params, settings: &str) -> Result<Params, ConfigError> {
    let sets: Vec<String> = settings.split_whitespace().map(String::from).collect();
    base.with_overrides(&sets)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_coordinates_map_onto_the_box_and_back() {
        for law in [ControlLaw::Ems, ControlLaw::Lqr, ControlLaw::Paper] {
            for c in gain_vector(law) {
                assert_eq!(c.from_unit(-1.0), c.low);
                assert_eq!(c.from_unit(1.0), c.high);
                assert_eq!(c.from_unit(-7.0), c.low, "clipped");
                assert_eq!(c.from_unit(f64::NAN), c.from_unit(0.0));
                for u in [-0.9, -0.3, 0.0, 0.4, 0.95] {
                    assert!((c.to_unit(c.from_unit(u)) - u).abs() < 1e-12, "{}", c.key);
                }
            }
        }
        // Log scale: the middle is the geometric mean.
        assert!((LQR_BODY_WEIGHT.from_unit(0.0) - 1e5f64.sqrt() * 1e5).abs() < 1e-3);
        assert!((BODY_FEEDBACK.from_unit(0.0) - 0.05).abs() < 1e-15);
    }

    #[test]
    fn settings_configure_the_vector_bit_for_bit() {
        let base = Params::resonance();
        let values = [1e8 * 1.234_567_89, 3.3e6, 41.7];
        let text = settings(ControlLaw::Lqr, &values).unwrap();
        assert!(text.starts_with("control.law=lqr control.lqr_body_weight="));
        let p = apply_settings(&base, &text).unwrap();
        assert_eq!(p.control.law, ControlLaw::Lqr);
        for (c, &x) in LQR_GAINS.iter().zip(&values) {
            assert_eq!(c.get(&p).to_bits(), x.to_bits(), "{}", c.key);
        }
        let ems = settings(ControlLaw::Ems, &[2.28, 40.0, 0.05]).unwrap();
        let p = apply_settings(&base, &ems).unwrap();
        assert_eq!(
            (
                p.control.ki,
                p.control.track_wavelength,
                p.control.body_feedback
            ),
            (2.28, 40.0, 0.05)
        );
        assert_eq!(p.kp(), base.kp(), "Kp by the rule, as the base's");
    }

    #[test]
    fn out_of_box_vectors_name_the_component() {
        let e = settings(ControlLaw::Ems, &[20.0, 40.0, 0.05]).unwrap_err();
        assert_eq!(e.field, "control.ki");
        assert!(e.allowed.contains("[0.25, 10]"), "{}", e.allowed);
        let e = settings(ControlLaw::Lqr, &[1e8]).unwrap_err();
        assert_eq!(e.field, "gains");
        let pi = settings(ControlLaw::Paper, &[2.5, 0.6]).unwrap();
        assert_eq!(pi, "control.law=paper control.ki=2.5 control.zeta=0.6");
        let p = apply_settings(&Params::resonance(), &pi).unwrap();
        assert_eq!((p.control.ki, p.control.zeta), (2.5, 0.6));
    }
}
