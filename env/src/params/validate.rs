//! Validation: [`Params::validate`] and the range rules it applies to each field. Whether the
//! configured law can be built (the `lqr` design's Riccati solve) is the control's check,
//! [`crate::control::check`], which the model applies after this one.

use super::{ConfigError, ControlLaw, GuardMode, Params, PreviewSource, Support, VehicleModel};

/// The most spans of a continuous beam (`guideway.support = continuous`): its modes are
/// global, so its cost grows with the line (`docs/model.md` 2.2).
pub const MAX_CONTINUOUS_SPANS: usize = 10;

/// The most modes of a continuous beam, `guideway.modes` x `guideway.spans` (its Ritz basis is
/// twice that, an eigenproblem solved once per configuration).
pub const MAX_CONTINUOUS_MODES: usize = 200;

impl Params {
    /// Check every field; the first violation is returned with its field, value and range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let g = &self.guideway;
        positive("guideway.length", g.length)?;
        positive("guideway.ei", g.ei)?;
        positive("guideway.mass", g.mass)?;
        non_negative("guideway.damping", g.damping)?;
        int_range("guideway.modes", g.modes, 1, 200)?;
        int_range("guideway.spans", g.spans, 1, 10_000)?;
        let piers = format!("one value per pier, guideway.spans - 1 = {}", g.spans - 1);
        listed(
            "guideway.settlement",
            &g.settlement,
            g.spans - 1,
            &piers,
            -0.1,
            0.1,
        )?;
        range("guideway.settlement_sd", g.settlement_sd, 0.0, 0.01)?;
        one_or_other(
            "guideway.settlement_sd",
            g.settlement_sd,
            !g.settlement.is_empty(),
            "guideway.settlement lists the piers",
        )?;
        match g.support {
            Support::Elastic => {
                range("guideway.bearing_stiffness", g.bearing_stiffness, 1e6, 1e13)?
            }
            _ if g.bearing_stiffness != 0.0 => {
                return Err(ConfigError::new(
                    "guideway.bearing_stiffness",
                    g.bearing_stiffness,
                    "0 unless guideway.support = elastic",
                ))
            }
            Support::Continuous => {
                // The continuous beam's modes are global (docs/model.md 2.2): its cost grows
                // with the line, so it is for short continuous units.
                int_range("guideway.spans", g.spans, 1, MAX_CONTINUOUS_SPANS)?;
                int_range("guideway.modes", g.modes, 1, MAX_CONTINUOUS_MODES / g.spans)?;
                if !g.settlement.is_empty() || g.settlement_sd != 0.0 {
                    return Err(ConfigError::new(
                        "guideway.support",
                        "continuous",
                        "simple or elastic with guideway.settlement (settlement of a \
                         continuous beam is not modelled)",
                    ));
                }
            }
            Support::Simple => {}
        }
        let v = &self.vehicle;
        positive("vehicle.m1", v.m1)?;
        positive("vehicle.m2", v.m2)?;
        non_negative("vehicle.cv", v.cv)?;
        positive("vehicle.kv", v.kv)?;
        range("vehicle.h0", v.h0, 1e-4, 1.0)?;
        positive("vehicle.i0", v.i0)?;
        non_negative("vehicle.r0", v.r0)?;
        if let Some(p0) = v.p0 {
            positive("vehicle.p0", p0)?;
        }
        let t = &self.train;
        int_range("train.count", t.count, 1, 1000)?;
        positive("train.spacing", t.spacing)?;
        range("train.speed_kmh", t.speed_kmh, 1.0, 2000.0)?;
        range("train.run_in", t.run_in, 0.0, 100_000.0)?;
        range("train.fade_in", t.fade_in, 0.0, 100_000.0)?;
        let c = &self.control;
        range("control.ki", c.ki, 1e-6, 1e6)?;
        if let Some(kp) = c.kp {
            range("control.kp", kp, 0.0, 1e6)?;
        }
        range("control.zeta", c.zeta, 0.0, 100.0)?;
        range("control.kg", c.kg, 0.0, 1e9)?;
        range("control.kd", c.kd, 0.0, 1e9)?;
        range("control.omega_0", c.omega_0, 1e-3, 1e4)?;
        range("control.bandwidth_exponent", c.bandwidth_exponent, 0.0, 1.0)?;
        range("control.rate_blend", c.rate_blend, 0.0, 1.0)?;
        range("control.body_feedback", c.body_feedback, 0.0, 10.0)?;
        range("control.v_max", c.v_max, 1e-3, 1e12)?;
        range("control.track_wavelength", c.track_wavelength, 0.0, 1e4)?;
        range("control.lqr_body_weight", c.lqr_body_weight, 0.0, 1e12)?;
        range("control.lqr_gap_weight", c.lqr_gap_weight, 1e-6, 1e12)?;
        range(
            "control.lqr_integral_weight",
            c.lqr_integral_weight,
            1e-6,
            1e12,
        )?;
        range("control.preview_horizon", c.preview_horizon, 0.0, 10.0)?;
        range("control.mpc_horizon", c.mpc_horizon, 0.0, 2.0)?;
        range("control.mpc_period", c.mpc_period, 1e-6, 0.1)?;
        if c.mpc_horizon > 0.0 {
            let lqr = c.law == ControlLaw::Lqr && self.vehicle.model == VehicleModel::Maglev;
            if !lqr || c.track_wavelength != 0.0 || c.preview == PreviewSource::Train {
                return Err(ConfigError::new(
                    "control.mpc_horizon",
                    c.mpc_horizon,
                    "0 unless control.law = lqr on a maglev vehicle with control.track_wavelength \
                     = 0 (the MPC's state is the true gap) and control.preview = none or map \
                     (docs/model.md 5.14)",
                ));
            }
            if c.mpc_horizon / c.mpc_period > 200.5 {
                return Err(ConfigError::new(
                    "control.mpc_horizon",
                    c.mpc_horizon,
                    format!("at most 200 control periods of {} s", c.mpc_period),
                ));
            }
        }
        // The guard acts from (0.7 - m) h0 of deviation on: m in (0, 0.7).
        range("control.guard_margin", c.guard_margin, 1e-3, 0.69)?;
        range("control.guard_horizon", c.guard_horizon, 0.0, 1.0)?;
        range(
            "control.roughness_window",
            c.roughness_window,
            0.0,
            100_000.0,
        )?;
        if c.guard != GuardMode::None && self.vehicle.model != VehicleModel::Maglev {
            return Err(ConfigError::new(
                "control.guard",
                c.guard.name(),
                "none unless vehicle.model = maglev (the guard keeps a magnet's gap in its band, \
                 docs/model.md 5.16)",
            ));
        }
        if c.preview != PreviewSource::None
            && (c.law != ControlLaw::Lqr || self.vehicle.model != VehicleModel::Maglev)
        {
            return Err(ConfigError::new(
                "control.preview",
                c.preview.name(),
                "none unless control.law = lqr on a maglev vehicle (the preview feed-forward \
                 is the lqr design's, docs/model.md 5.13)",
            ));
        }
        let r = &self.irregularity;
        non_negative("irregularity.av", r.av)?;
        range("irregularity.av_scale", r.av_scale, 0.0, 1e3)?;
        let spans = format!("one value per span, guideway.spans = {}", g.spans);
        listed(
            "irregularity.span_scale",
            &r.span_scale,
            g.spans,
            &spans,
            0.0,
            1e3,
        )?;
        range("irregularity.quality_change", r.quality_change, 0.0, 1.0)?;
        one_or_other(
            "irregularity.quality_change",
            r.quality_change,
            !r.span_scale.is_empty(),
            "irregularity.span_scale lists the spans",
        )?;
        positive("irregularity.omega_r", r.omega_r)?;
        positive("irregularity.omega_c", r.omega_c)?;
        positive("irregularity.omega_min", r.omega_min)?;
        if !(r.omega_max.is_finite() && r.omega_max > r.omega_min && r.omega_max <= 1e3) {
            return Err(ConfigError::new(
                "irregularity.omega_max",
                r.omega_max,
                format!("a finite number in ({}, 1000] rad/m", r.omega_min),
            ));
        }
        int_range("irregularity.components", r.components, 1, 65536)?;
        let s = &self.solver;
        range("solver.dt", s.dt, 1e-7, 0.1)?;
        range("solver.beta", s.beta, 1e-3, 0.5)?;
        range("solver.gamma", s.gamma, 0.5, 1.0)?;
        range("solver.tolerance", s.tolerance, 1e-14, 1e3)?;
        int_range("solver.max_iterations", s.max_iterations, 1, 1000)?;
        if let Some(t_end) = s.t_end {
            range("solver.t_end", t_end, 1e-9, 1e6)?;
        }
        let steps = self.t_end() / s.dt;
        if steps > 1e8 {
            return Err(ConfigError::new(
                "solver.dt",
                s.dt,
                format!(
                    "at most 100000000 steps over t_end = {} s (dt >= {})",
                    self.t_end(),
                    self.t_end() / 1e8
                ),
            ));
        }
        Ok(())
    }
}

fn positive(field: &str, x: f64) -> Result<(), ConfigError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, x, "a finite number > 0"))
    }
}

fn non_negative(field: &str, x: f64) -> Result<(), ConfigError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, x, "a finite number >= 0"))
    }
}

/// A list key (`guideway.settlement`, `irregularity.span_scale`): empty, or `len` values
/// (`per` says what each is for), each in [lo, hi] (named `field[i]`).
fn listed(
    field: &str,
    values: &[f64],
    len: usize,
    per: &str,
    lo: f64,
    hi: f64,
) -> Result<(), ConfigError> {
    if !values.is_empty() && values.len() != len {
        return Err(ConfigError::new(
            field,
            format!("{} values", values.len()),
            format!("{per} (or none)"),
        ));
    }
    for (i, &x) in values.iter().enumerate() {
        range(&format!("{field}[{i}]"), x, lo, hi)?;
    }
    Ok(())
}

/// A seeded draw `field` = `x` beside its list (`listed`: whether the list is given, `what` it
/// lists): one or the other, so `x` must be 0 when the list is given.
fn one_or_other(field: &str, x: f64, listed: bool, what: &str) -> Result<(), ConfigError> {
    if listed && x != 0.0 {
        return Err(ConfigError::new(
            field,
            x,
            format!("0 when {what} (one or the other)"),
        ));
    }
    Ok(())
}

fn range(field: &str, x: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if x.is_finite() && x >= lo && x <= hi {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            x,
            // Plain notation (`[1, 2000]`, `[0.0000001, 0.1]`), never `[1e0, 2e3]`.
            format!("a finite number in [{lo}, {hi}]"),
        ))
    }
}

fn int_range(field: &str, x: usize, lo: usize, hi: usize) -> Result<(), ConfigError> {
    if (lo..=hi).contains(&x) {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            x,
            format!("an integer in [{lo}, {hi}]"),
        ))
    }
}

/// `x` finite and in [lo, hi], else an error naming `field` (the rule of [`Params::validate`]).
pub(crate) fn finite_in(field: &str, x: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    range(field, x, lo, hi)
}

#[cfg(test)]
mod tests {
    use super::super::PRESETS;
    use super::*;

    #[test]
    fn ranges_print_in_plain_notation() {
        let e = range("train.speed_kmh", 1e6, 1.0, 2000.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid configuration: train.speed_kmh = 1000000: a finite number in [1, 2000]"
        );
        let e = range("solver.dt", 5.0, 1e-7, 0.1).unwrap_err();
        assert!(e.allowed.ends_with("[0.0000001, 0.1]"), "{e}");
    }

    /// The guard's keys: a margin out of (0, 0.7) h0 or a horizon out of [0, 1] s is refused
    /// naming the key, and the guard needs a gap (a maglev vehicle); from TOML text and
    /// `--set` alike, with the mode's kebab-case names.
    #[test]
    fn guard_keys_are_checked() {
        let bad = |sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            Params::load("resonance", None, &sets).unwrap_err()
        };
        assert_eq!(
            bad(&["control.guard_margin=0.7"]).field,
            "control.guard_margin"
        );
        assert_eq!(
            bad(&["control.guard_horizon=-1"]).field,
            "control.guard_horizon"
        );
        let e = bad(&["control.guard=band", "vehicle.model=sprung-mass"]);
        assert_eq!(e.field, "control.guard");
        assert!(e.to_string().contains("maglev"), "{e}");
        assert!(!bad(&["control.guard=fence"]).to_string().is_empty());
        let ok = ["control.guard=band".to_string()];
        let p = Params::load("resonance", None, &ok).unwrap();
        assert_eq!(p.control.guard, GuardMode::Band);
    }

    #[test]
    fn presets_validate() {
        for name in PRESETS {
            Params::preset(name).unwrap().validate().unwrap();
        }
    }
}
