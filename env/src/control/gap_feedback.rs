//! The `gap-feedback` law: the paper's PI plus gap feedback, V = Kp e + Ki int e dt + kg dh +
//! kd h' on the measured gap, with the gains `control.kg`, `control.kd` as configured (the
//! presets derive them by [`crate::params::gap_feedback_rule`]). Its rows are the common
//! velocity form ([`super::equations::velocity_form`]).

use super::OuterGains;
use crate::params::Params;

/// The outer gains of the `gap-feedback` law configured in `p`: kg and kd.
pub fn outer_gains(p: &Params) -> OuterGains {
    OuterGains {
        kg: p.control.kg,
        kd: p.control.kd,
        ..OuterGains::default()
    }
}

#[cfg(test)]
mod tests {
    use crate::control::stability::tests::report;
    use crate::params::{kp_from_zeta, ControlLaw, Params};

    #[test]
    fn gap_feedback_is_stable_over_the_grid() {
        let p = Params::resonance();
        for j in 1..=40 {
            let ki = 0.25 * j as f64;
            let kp = kp_from_zeta(0.4, p.gamma0_inductance(), ki);
            let r = report(ControlLaw::GapFeedback, ki, Some(kp));
            assert!(r.structural_zero_root);
            assert!(
                r.stable && r.max_real_part < -0.5,
                "Ki = {ki}: {}",
                r.max_real_part
            );
        }
    }
}
