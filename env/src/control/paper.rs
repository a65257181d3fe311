//! The `paper` law, Eq. 9-12 exactly: PI on the flux error e = gamma0 - i/h, V = Kp e +
//! Ki int e dt, which in the velocity form (Eq. 10) reads
//! Gamma0 e'' + Kp e' + Ki e = R0 gamma0 h' - R0 (h e' + h' e). No outer gains: its rows are
//! the common velocity form with kg = kd = ... = 0 ([`super::equations::velocity_form`]).
//!
//! Without gap feedback the flux-only loop has no gap stiffness at zero frequency (a structural
//! zero root) and a real positive root: the law is open-loop unstable (`docs/model.md` 5.1,
//! the test below).

use super::OuterGains;

/// The outer gains of the `paper` law: none.
pub fn outer_gains() -> OuterGains {
    OuterGains::default()
}

#[cfg(test)]
mod tests {
    use crate::control::stability::tests::report;
    use crate::params::ControlLaw;

    /// The finding in the issue: the paper's law has a real positive root of about 5.0 1/s for
    /// Table 2 (Kp = 0.24, Ki = 2.28), 8.1 at Ki = 0.25 and 1.5 at Ki = 10 (zeta = 0.4).
    #[test]
    fn paper_law_is_unstable() {
        for (ki, kp, expected) in [
            (2.28, Some(0.24), 5.0),
            (0.25, None, 8.1),
            (10.0, None, 1.5),
        ] {
            let r = report(ControlLaw::Paper, ki, kp);
            assert!(!r.stable);
            let top = r.roots[0];
            assert!(top.im.abs() < 1e-9, "real root expected, got {top:?}");
            assert!(
                (top.re - expected).abs() < 0.1,
                "Ki = {ki}: {} vs {expected}",
                top.re
            );
        }
    }
}
