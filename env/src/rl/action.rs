//! The action: Box(-1, 1), each component clipped to [-1, 1].
//!
//! `gains` under `ems` or `lqr`: the law's gain vector ([`crate::control::gains`]), component
//! j = [`GainComponent::from_unit`] of a_j (log-uniform for Ki and the LQR weights), for the
//! whole train. Under `ems`, (Ki, lambda_c, beta) with Kp by the paper's rule
//! Kp = 2 zeta sqrt(Gamma0 Ki) (Eq. 10) at the configured zeta; under `lqr`, (q_a, q_h,
//! lambda_c), the weights snapped to [`LQR_STEPS_PER_DECADE`] points per decade so that each
//! design is solved once per environment ([`LqrDesigns`]) and a constant action is exactly the
//! `settings` text of its values. Under `paper` and `gap-feedback`, their gain vector
//! [`PI_GAINS`]: (a0, a1) -> (Ki, zeta) with Ki = 0.25 * 40^((a0 + 1) / 2) and
//! zeta = 0.2 + 0.8 (a1 + 1) / 2.
//! `voltage`: a_k -> a_k * voltage_limit (V), one correction per vehicle.

use crate::control::gains::{gain_vector, GainComponent, PI_GAINS};
use crate::control::{Controller, OuterGains};
use crate::params::{kp_from_zeta, ControlLaw, Params};
use crate::vehicle::Vehicle;
use std::sync::{Arc, OnceLock};

/// (Ki, zeta) of a `gains` action of the PI laws (each component clipped to [-1, 1]) on
/// their box [`PI_GAINS`]. The ends are exp(ln low) and exp(ln high), not the bounds
/// themselves as [`GainComponent::from_unit`] gives them: kept so, every (Ki, zeta) row of the
/// benchmark re-simulates bit for bit.
pub fn gains_from_action(a0: f64, a1: f64) -> (f64, f64) {
    let [ki_box, zeta_box] = PI_GAINS;
    let s0 = 0.5 * (a0.clamp(-1.0, 1.0) + 1.0);
    let s1 = 0.5 * (a1.clamp(-1.0, 1.0) + 1.0);
    let ki = (ki_box.low.ln() + s0 * (ki_box.high.ln() - ki_box.low.ln())).exp();
    let zeta = zeta_box.low + s1 * (zeta_box.high - zeta_box.low);
    (ki, zeta)
}

/// The voltage correction (V) of a `voltage` action component, bounded by `limit` (V).
pub fn voltage_from_action(a: f64, limit: f64) -> f64 {
    a.clamp(-1.0, 1.0) * limit
}

/// Points per decade of the LQR weights a `gains` action reaches: 8 (a factor 1.33 apart).
pub const LQR_STEPS_PER_DECADE: f64 = 8.0;

/// A log-uniform component's value snapped to [`LQR_STEPS_PER_DECADE`] points per decade
/// from its low end (the ends exactly), with the point's index.
fn snap_log(c: &GainComponent, value: f64) -> (usize, f64) {
    let decades = (c.high / c.low).log10();
    let points = (decades * LQR_STEPS_PER_DECADE).round() as usize;
    let i = ((value / c.low).log10() * LQR_STEPS_PER_DECADE)
        .round()
        .clamp(0.0, points as f64) as usize;
    let x = match i {
        0 => c.low,
        i if i == points => c.high,
        i => c.low * 10f64.powf(i as f64 / LQR_STEPS_PER_DECADE),
    };
    (i, x)
}

/// The `lqr` designs of the weight grid of a `gains` action, each solved on first use
/// ([`crate::control::lqr::design`] of the base configuration with those weights) and kept:
/// the same outer gains as a configuration with `control.lqr_body_weight` and
/// `control.lqr_gap_weight` set to the grid values.
#[derive(Debug)]
pub struct LqrDesigns {
    base: Params,
    body_points: usize,
    cells: Vec<OnceLock<Option<OuterGains>>>,
}

impl LqrDesigns {
    fn new(base: &Params) -> LqrDesigns {
        let points = |c: &GainComponent| snap_log(c, c.high).0 + 1;
        let [body, gap, _] = crate::control::gains::LQR_GAINS;
        let (nb, ng) = (points(&body), points(&gap));
        LqrDesigns {
            base: base.clone(),
            body_points: nb,
            cells: (0..nb * ng).map(|_| OnceLock::new()).collect(),
        }
    }

    /// The outer gains of the design at grid point (i, j) with weights (q_a, q_h); `None` when
    /// its Riccati equation has no stabilising solution.
    fn get(&self, i: usize, j: usize, q_a: f64, q_h: f64) -> Option<OuterGains> {
        *self.cells[j * self.body_points + i].get_or_init(|| {
            let mut p = self.base.clone();
            p.control.lqr_body_weight = q_a;
            p.control.lqr_gap_weight = q_h;
            crate::control::lqr::design(&p)
                .ok()
                .map(|d| d.outer_gains())
        })
    }
}

/// What a `gains` action sets, for the law in force.
#[derive(Debug, Clone)]
pub struct GainAction {
    law: ControlLaw,
    vehicle: Vehicle,
    /// The configured damping ratio zeta (Kp by the paper's rule) or, with `control.kp`
    /// configured, that fixed Kp.
    zeta: f64,
    fixed_kp: Option<f64>,
    gamma0_inductance: f64,
    lqr: Option<Arc<LqrDesigns>>,
}

impl GainAction {
    /// The action of `base`'s law.
    pub fn new(base: &Params) -> GainAction {
        let law = base.control.law;
        GainAction {
            law,
            vehicle: Vehicle::new(base),
            zeta: base.control.zeta,
            fixed_kp: base.control.kp,
            gamma0_inductance: base.gamma0_inductance(),
            lqr: (law == ControlLaw::Lqr).then(|| Arc::new(LqrDesigns::new(base))),
        }
    }

    /// The components of the action: the law's gain vector ((Ki, zeta) for the PI laws).
    pub fn components(&self) -> &'static [GainComponent] {
        gain_vector(self.law)
    }

    /// Number of action components: the gain vector's length.
    pub fn len(&self) -> usize {
        self.components().len()
    }

    /// Never true.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The gain values of `action` (each component clipped to [-1, 1]) written into `values`
    /// (length [`GainAction::len`]): the gain vector in its units (the LQR weights snapped), or
    /// (Ki, zeta).
    pub fn values(&self, action: &[f32], values: &mut [f64]) {
        let vector = self.components();
        if matches!(self.law, ControlLaw::Paper | ControlLaw::GapFeedback) {
            (values[0], values[1]) = gains_from_action(action[0] as f64, action[1] as f64);
            return;
        }
        for ((v, c), a) in values.iter_mut().zip(vector).zip(action) {
            *v = c.from_unit(*a as f64);
        }
        if self.lqr.is_some() {
            for (v, c) in values.iter_mut().zip(vector).take(2) {
                *v = snap_log(c, *v).1;
            }
        }
    }

    /// The controller `current` with the gain `values` (from [`GainAction::values`]) in force;
    /// `None` when they cannot be (an `lqr` design without a stabilising solution).
    pub fn controller(&self, current: &Controller, values: &[f64]) -> Option<Controller> {
        let mut c = *current;
        match self.law {
            ControlLaw::Ems => {
                let (ki, track_wavelength, beta) = (values[0], values[1], values[2]);
                let kp = self
                    .fixed_kp
                    .unwrap_or_else(|| kp_from_zeta(self.zeta, self.gamma0_inductance, ki));
                if let Some(rule) = c.rule.as_mut() {
                    rule.body_feedback = beta;
                }
                c.track_wavelength = track_wavelength;
                c.set_pi(&self.vehicle, kp, ki);
            }
            ControlLaw::Lqr => {
                let lqr = self.lqr.as_ref()?;
                let [body, gap, _] = crate::control::gains::LQR_GAINS;
                let (i, q_a) = snap_log(&body, values[0]);
                let (j, q_h) = snap_log(&gap, values[1]);
                c.outer = lqr.get(i, j, q_a, q_h)?;
                c.track_wavelength = values[2];
            }
            ControlLaw::Paper | ControlLaw::GapFeedback => {
                let (ki, zeta) = (values[0], values[1]);
                let kp = kp_from_zeta(zeta, self.gamma0_inductance, ki);
                c.set_pi(&self.vehicle, kp, ki);
            }
        }
        Some(c)
    }

    /// Kp of the gain `values` (the paper's rule), for the statistics.
    pub fn kp(&self, values: &[f64]) -> Option<f64> {
        match self.law {
            ControlLaw::Ems => Some(
                self.fixed_kp
                    .unwrap_or_else(|| kp_from_zeta(self.zeta, self.gamma0_inductance, values[0])),
            ),
            ControlLaw::Paper | ControlLaw::GapFeedback => {
                Some(kp_from_zeta(values[1], self.gamma0_inductance, values[0]))
            }
            ControlLaw::Lqr => None,
        }
    }
}

/// An action that cannot be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActionError {
    /// The action has the wrong number of components.
    #[error("the action has {got} components, expected {expected}")]
    Length {
        /// Components given.
        got: usize,
        /// act_dim.
        expected: usize,
    },
    /// A component is NaN or infinite.
    #[error(
        "action[{index}] = {value} is not finite: actions must be finite numbers, \
         no NaN or infinity"
    )]
    NotFinite {
        /// Index of the component.
        index: usize,
        /// Its value.
        value: f32,
    },
}

/// Whether `action` has `act_dim` finite components.
pub fn check_action(action: &[f32], act_dim: usize) -> Result<(), ActionError> {
    if action.len() != act_dim {
        return Err(ActionError::Length {
            got: action.len(),
            expected: act_dim,
        });
    }
    match action.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(ActionError::NotFinite {
            index,
            value: action[index],
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_mapping_covers_the_documented_ranges() {
        let [k, z] = PI_GAINS;
        let (ki_range, zeta_range) = ((k.low, k.high), (z.low, z.high));
        assert_eq!((ki_range, zeta_range), ((0.25, 10.0), (0.2, 1.0)));
        let (ki, zeta) = gains_from_action(-1.0, -1.0);
        assert!((ki - ki_range.0).abs() < 1e-12 && (zeta - zeta_range.0).abs() < 1e-12);
        let (ki, zeta) = gains_from_action(1.0, 1.0);
        assert!((ki - ki_range.1).abs() < 1e-9 && (zeta - zeta_range.1).abs() < 1e-12);
        assert_eq!(gains_from_action(3.0, -9.0), gains_from_action(1.0, -1.0));
        let (ki, zeta) = gains_from_action(0.0, 0.0);
        assert!((ki - 2.5f64.sqrt()).abs() < 1e-12 && (zeta - 0.6).abs() < 1e-12);
    }

    /// The `lqr` weights snap to 8 points per decade with the ends exact, and every design of
    /// the grid has a stabilising solution (no action of the box is refused).
    #[test]
    fn lqr_grid_snaps_and_every_design_solves() {
        let [body, gap, _] = crate::control::gains::LQR_GAINS;
        assert_eq!(snap_log(&body, body.low), (0, body.low));
        assert_eq!(snap_log(&body, body.high), (40, body.high));
        assert_eq!(snap_log(&gap, 1e6), (16, 1e6));
        let (i, x) = snap_log(&body, 3e7);
        assert_eq!(i, 20);
        assert!((x / 10f64.powf(7.5) - 1.0).abs() < 1e-12);
        let mut p = Params::resonance();
        p.control.law = ControlLaw::Lqr;
        let action = GainAction::new(&p);
        assert_eq!(action.len(), 3);
        let designs = action.lqr.as_ref().unwrap();
        assert_eq!(designs.cells.len(), 41 * 33);
        let c = Controller::new(&p);
        for i in 0..=40 {
            for j in 0..=32 {
                let q_a = body.low * 10f64.powf(i as f64 / 8.0);
                let q_h = gap.low * 10f64.powf(j as f64 / 8.0);
                assert!(designs.get(i, j, q_a, q_h).is_some(), "q_a {q_a} q_h {q_h}");
            }
        }
        let mut values = [0.0; 3];
        action.values(&[1.0, -1.0, 0.0], &mut values);
        assert_eq!(values[..2], [body.high, gap.low]);
        let changed = action.controller(&c, &values).unwrap();
        assert_ne!(changed.outer, c.outer);
        assert_eq!(changed.track_wavelength, values[2]);
    }

    #[test]
    fn bad_actions_are_named() {
        assert!(check_action(&[0.0, 1.0], 2).is_ok());
        assert_eq!(
            check_action(&[0.0], 2),
            Err(ActionError::Length {
                got: 1,
                expected: 2
            })
        );
        let e = check_action(&[0.0, f32::NAN], 2).unwrap_err();
        assert!(e.to_string().contains("action[1] = NaN is not finite"));
        assert_eq!(voltage_from_action(-3.0, 5.0), -5.0);
    }
}
