//! The action: Box(-1, 1), each component clipped to [-1, 1].
//!
//! `gains`: (a0, a1) -> (Ki, zeta) with Ki = 0.25 * 40^((a0 + 1) / 2) on a log scale and
//! zeta = 0.2 + 0.8 (a1 + 1) / 2, Kp = 2 zeta sqrt(Gamma0 Ki) (Eq. 10), for the whole train.
//! `voltage`: a_k -> a_k * voltage_limit (V), one correction per vehicle.

/// Ki range of the `gains` action (V m/A/s), mapped on a log scale.
pub const KI_RANGE: (f64, f64) = (0.25, 10.0);
/// zeta range of the `gains` action, mapped linearly.
pub const ZETA_RANGE: (f64, f64) = (0.2, 1.0);

/// (Ki, zeta) of a `gains` action (each component clipped to [-1, 1]).
pub fn gains_from_action(a0: f64, a1: f64) -> (f64, f64) {
    let s0 = 0.5 * (a0.clamp(-1.0, 1.0) + 1.0);
    let s1 = 0.5 * (a1.clamp(-1.0, 1.0) + 1.0);
    let ki = (KI_RANGE.0.ln() + s0 * (KI_RANGE.1.ln() - KI_RANGE.0.ln())).exp();
    let zeta = ZETA_RANGE.0 + s1 * (ZETA_RANGE.1 - ZETA_RANGE.0);
    (ki, zeta)
}

/// The voltage correction (V) of a `voltage` action component, bounded by `limit` (V).
pub fn voltage_from_action(a: f64, limit: f64) -> f64 {
    a.clamp(-1.0, 1.0) * limit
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
        let (ki, zeta) = gains_from_action(-1.0, -1.0);
        assert!((ki - KI_RANGE.0).abs() < 1e-12 && (zeta - ZETA_RANGE.0).abs() < 1e-12);
        let (ki, zeta) = gains_from_action(1.0, 1.0);
        assert!((ki - KI_RANGE.1).abs() < 1e-9 && (zeta - ZETA_RANGE.1).abs() < 1e-12);
        assert_eq!(gains_from_action(3.0, -9.0), gains_from_action(1.0, -1.0));
        let (ki, zeta) = gains_from_action(0.0, 0.0);
        assert!((ki - 2.5f64.sqrt()).abs() < 1e-12 && (zeta - 0.6).abs() < 1e-12);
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
