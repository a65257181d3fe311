//! The `ems` law (the default): the paper's PI on the flux error as the inner loop, plus what
//! EMS levitation controllers add, V = Kp e + Ki int e dt + kg dh_f + kd dh_f' + kv y1' +
//! ka y1'' + kI int (dh_f + beta y2') dt, with the outer gains placed from (Kp, Ki) by the rule
//! of `docs/model.md` 5.3 ([`ems_gains`]). Its rows are the common velocity form
//! ([`super::equations::velocity_form`]).

use super::OuterGains;
use crate::params::Params;
use crate::vehicle::Vehicle;
use serde::Serialize;

/// The constants of the `ems` gain rule (`docs/model.md` 5.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EmsRule {
    /// Reference frequency omega_0 (rad/s): omega_L = omega_0^(1 - n) (Ki / Gamma0)^(n / 2).
    pub omega_0: f64,
    /// Bandwidth exponent n in [0, 1] (dimensionless).
    pub bandwidth_exponent: f64,
    /// Share of the damping gain on the magnet's absolute velocity, in [0, 1].
    pub rate_blend: f64,
    /// beta (s): the gap integrator integrates dh + beta y2'.
    pub body_feedback: f64,
}

impl EmsRule {
    /// The rule configured in `p` (`control.omega_0`, `bandwidth_exponent`, `rate_blend`,
    /// `body_feedback`).
    pub fn of(p: &Params) -> EmsRule {
        let c = &p.control;
        EmsRule {
            omega_0: c.omega_0,
            bandwidth_exponent: c.bandwidth_exponent,
            rate_blend: c.rate_blend,
            body_feedback: c.body_feedback,
        }
    }
}

/// The `ems` rule: pole placement on the design model (the magnet m1 on its electromagnet over a
/// rigid smooth guideway, the car body left out), whose closed loop in the velocity form is
/// s^4 + a3 s^3 + a2 s^2 + a1 s + a0 with (c1 = 2 p0 / (gamma0 m1))
///
///   a3 = (R0 h0 + Kp + ka c1) / Gamma0,  a2 = (Ki + (kd + kv) c1) / Gamma0,
///   a1 = (kg - R0 gamma0) c1 / Gamma0,   a0 = kI c1 / Gamma0.
///
/// The target is the critically damped double pair (s + omega_L)^4, omega_L =
/// omega_0^(1 - n) omega_e^n (n = `bandwidth_exponent`; sqrt(omega_0 omega_e) at n = 0.5),
/// omega_e = sqrt(Ki / Gamma0) the natural frequency of the paper's flux loop (Eq. 10). So the
/// PI gains keep their meaning and their lever: Ki sets the levitation bandwidth (omega_L grows
/// as Ki^(n/2)), Kp is compensated in a3. The damping gain
/// is split into gap rate kd = (1 - b) k and magnet velocity kv = b k, and the car body gets
/// kb = beta kI (beta = `body_feedback`, s). Returns the gains and omega_L (rad/s).
pub fn ems_gains(vehicle: &Vehicle, rule: &EmsRule, kp: f64, ki: f64) -> (OuterGains, f64) {
    let v = vehicle;
    let big_gamma = v.inductance;
    let c1 = 2.0 * v.p0 / (v.gamma0 * v.m1);
    let omega_e = (ki / big_gamma).sqrt();
    let n = rule.bandwidth_exponent;
    // At n = 0.5 the square root, bit-identical to the rule before the exponent existed.
    let w = if n == 0.5 {
        (rule.omega_0 * omega_e).sqrt()
    } else {
        rule.omega_0.powf(1.0 - n) * omega_e.powf(n)
    };
    let (a3, a2, a1, a0) = (4.0 * w, 6.0 * w * w, 4.0 * w.powi(3), w.powi(4));
    let k_rate = (a2 * big_gamma - ki) / c1;
    let gains = OuterGains {
        kg: a1 * big_gamma / c1 + v.r0 * v.gamma0,
        kd: (1.0 - rule.rate_blend) * k_rate,
        kv: rule.rate_blend * k_rate,
        ka: (a3 * big_gamma - v.r0 * v.h0 - kp) / c1,
        kb: rule.body_feedback * a0 * big_gamma / c1,
        ki_gap: a0 * big_gamma / c1,
        ..OuterGains::default()
    };
    (gains, w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::stability::stability;
    use crate::control::Controller;

    /// The design model of `p` (car body removed: kv, cv -> 0 and no car-body feedback leave
    /// the magnet alone), its controller, and how many of its six roots lie within 5 % of
    /// -omega_L: the design model's quadruple root, split by round-off into a small cluster
    /// (the decoupled car body's two roots sit at ~0).
    fn design_model_roots_at_bandwidth(mut p: Params) -> (Params, Controller, usize) {
        p.vehicle.kv = 1e-9;
        p.vehicle.cv = 0.0;
        p.control.body_feedback = 0.0;
        let c = Controller::new(&p);
        let near = stability(&p, &c)
            .roots
            .iter()
            .filter(|z| (z.re + c.bandwidth).hypot(z.im) < 0.05 * c.bandwidth)
            .count();
        (p, c, near)
    }

    /// The `ems` rule places the design model's four roots at -omega_L exactly.
    #[test]
    fn ems_rule_places_the_design_model_roots() {
        let (p, c, near) = design_model_roots_at_bandwidth(Params::resonance());
        assert_eq!(near, 4, "resonance: four roots at -{}", c.bandwidth);
        let omega_e = (2.28 / p.gamma0_inductance()).sqrt();
        assert!((c.bandwidth - (p.control.omega_0 * omega_e).sqrt()).abs() < 1e-9);
    }

    /// The exponent n of the rule: omega_L = omega_0^(1 - n) omega_e^n places the roots at
    /// -omega_L for n = 0.25 (the `tr06` rule) as well, the general branch agrees with the
    /// square root at n = 0.5 to round-off, and n sets the lever: omega_L(Ki = 10) /
    /// omega_L(Ki = 0.25) = 40^(n/2).
    #[test]
    fn ems_bandwidth_exponent_sets_the_lever() {
        let (p, c, near) = design_model_roots_at_bandwidth(Params::tr06());
        let omega_e = (p.control.ki / p.gamma0_inductance()).sqrt();
        let expected = p.control.omega_0.powf(0.75) * omega_e.powf(0.25);
        assert!((c.bandwidth - expected).abs() < 1e-9 * expected);
        assert_eq!(near, 4, "tr06: four roots at -{}", c.bandwidth);

        let v = Vehicle::new(&p);
        let rule = |n: f64| EmsRule {
            omega_0: 80.0,
            bandwidth_exponent: n,
            rate_blend: 0.5,
            body_feedback: 0.0,
        };
        let half = ems_gains(&v, &rule(0.5), 0.01, 6.0).1;
        let near_half = ems_gains(&v, &rule(0.5 + 1e-12), 0.01, 6.0).1;
        assert!(
            (half - near_half).abs() < 1e-9 * half,
            "{half} vs {near_half}"
        );
        for n in [0.0, 0.25, 0.5, 1.0] {
            let lever =
                ems_gains(&v, &rule(n), 0.01, 10.0).1 / ems_gains(&v, &rule(n), 0.01, 0.25).1;
            assert!(
                (lever - 40f64.powf(n / 2.0)).abs() < 1e-12,
                "n = {n}: {lever}"
            );
        }
        for bad in [-0.1, 1.5, f64::NAN] {
            let mut q = Params::tr06();
            q.control.bandwidth_exponent = bad;
            assert_eq!(
                q.validate().unwrap_err().field,
                "control.bandwidth_exponent"
            );
        }
    }
}
