//! Control laws, the `ems` gain rule and the linearised stability report.
//!
//! Every law is written in the paper's differentiated (velocity) form, Eq. 10: the coil
//! equation Gamma0 d(i/h)/dt + R0 i = V (Eq. 7) is differentiated once, so the control voltage
//! V never appears as a state and a change of gains between steps cannot make it jump
//! (bumpless transfer). With h = h0 + y1 - u_d(x_k) + r(x_k), dh = h - h0:
//! - `paper` (Eq. 9): V = Kp e + Ki int e dt, giving
//!   Gamma0 e'' + Kp e' + Ki e = R0 gamma0 h' - R0 (h e' + h' e);
//! - `gap-feedback`: V = Kp e + Ki int e dt + kg dh + kd h';
//! - `ems` (the default): V = Kp e + Ki int e dt + kg dh_f + kd dh_f' + kv y1' + ka y1'' +
//!   kI int (dh_f + beta y2') dt, with y1', y1'' the magnet's absolute velocity and
//!   acceleration (an accelerometer), y2' the car body's absolute velocity, dh_f = y1 - rho_f
//!   the gap to the low-passed rail position (`docs/model.md` 5.4), and the outer gains placed
//!   from (Kp, Ki) by [`ems_gains`] (`docs/model.md` 5.3).
//!
//! The coil amplifier clips V to [-V_max, V_max] ([`Controller::v_max`]); the stepper handles
//! the clipping (`docs/model.md` 5.6).

use crate::params::{ControlLaw, Params, VehicleModel};
use crate::vehicle::Vehicle;
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

/// The feedback gains that act beside the paper's PI (all zero for the `paper` law).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct OuterGains {
    /// Gap gain kg (V/m) on dh = h - h0.
    pub kg: f64,
    /// Gap-rate gain kd (V s/m) on the measured gap rate h'.
    pub kd: f64,
    /// Magnet absolute-velocity gain kv (V s/m) on y1' (integrated accelerometer).
    pub kv: f64,
    /// Magnet absolute-acceleration gain ka (V s^2/m) on y1'' (accelerometer).
    pub ka: f64,
    /// Car-body gain kb = kI beta (V/m) on the car body's displacement y2: the gap integrator
    /// integrates dh + beta y2' (`control.body_feedback` = beta).
    pub kb: f64,
    /// Gap integral gain kI (V/(m s)) on int dh dt.
    pub ki_gap: f64,
    /// Suspension-stroke gain ks (V/m) on y2 - y1 (`lqr` only).
    pub ks: f64,
    /// Car-body absolute-velocity gain kw (V s/m) on y2' (`lqr` only).
    pub kw: f64,
    /// Flux-error gain ke (V m/A) on e, in place of Kp (`lqr` only; no integral of e).
    pub ke: f64,
}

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

/// The gains of the on-board controller in force (identical for every vehicle of the train).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Controller {
    /// Control law.
    pub law: ControlLaw,
    /// Proportional gain Kp (V m/A), Eq. 9.
    pub kp: f64,
    /// Integral gain Ki (V m/A/s), Eq. 9.
    pub ki: f64,
    /// The outer gains in force (derived from (Kp, Ki) for `ems`).
    pub outer: OuterGains,
    /// Coil amplifier limit V_max (V).
    pub v_max: f64,
    /// The `ems` rule, when that law is in force.
    pub rule: Option<EmsRule>,
    /// The levitation bandwidth omega_L (rad/s) the `ems` rule placed, else 0.
    pub bandwidth: f64,
    /// Cut-off wavelength lambda_c (m) of the `ems` rail filter; 0 when the law uses the
    /// measured gap directly (`paper`, `gap-feedback`, or `ems` with the filter off).
    pub track_wavelength: f64,
}

impl Controller {
    /// The controller configured by `p`.
    pub fn new(p: &Params) -> Controller {
        let c = &p.control;
        let rule = (c.law == ControlLaw::Ems).then_some(EmsRule {
            omega_0: c.omega_0,
            bandwidth_exponent: c.bandwidth_exponent,
            rate_blend: c.rate_blend,
            body_feedback: c.body_feedback,
        });
        let mut controller = Controller {
            law: c.law,
            kp: p.kp(),
            ki: c.ki,
            outer: match c.law {
                ControlLaw::Paper | ControlLaw::Ems => OuterGains::default(),
                // A validated configuration has a solvable design (`Params::validate`); an
                // unvalidated unsolvable one gets no feedback at all (the open coil), never NaN.
                ControlLaw::Lqr => crate::lqr::design(p)
                    .map(|d| d.outer_gains())
                    .unwrap_or_default(),
                ControlLaw::GapFeedback => OuterGains {
                    kg: c.kg,
                    kd: c.kd,
                    ..OuterGains::default()
                },
            },
            v_max: c.v_max,
            rule,
            bandwidth: 0.0,
            track_wavelength: if matches!(c.law, ControlLaw::Ems | ControlLaw::Lqr) {
                c.track_wavelength
            } else {
                0.0
            },
        };
        controller.set_pi(&Vehicle::new(p), controller.kp, controller.ki);
        controller
    }

    /// The rail filter's natural frequency omega_f = 2 pi v / lambda_c (rad/s) at `speed`
    /// (m/s), or `None` when the law uses the measured gap directly.
    pub fn rail_filter_frequency(&self, speed: f64) -> Option<f64> {
        (self.track_wavelength > 0.0)
            .then(|| 2.0 * std::f64::consts::PI * speed / self.track_wavelength)
    }

    /// Set Kp, Ki and re-derive the `ems` outer gains from them (the other laws keep theirs;
    /// `lqr` records Kp, Ki but does not use them: its gains come from its weights).
    pub fn set_pi(&mut self, vehicle: &Vehicle, kp: f64, ki: f64) {
        self.kp = kp;
        self.ki = ki;
        if let Some(rule) = self.rule {
            (self.outer, self.bandwidth) = ems_gains(vehicle, &rule, kp, ki);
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

/// One root of the linearised vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Root {
    /// Real part (1/s): growth rate when positive.
    pub re: f64,
    /// Imaginary part (rad/s).
    pub im: f64,
    /// Damping ratio -re / |lambda| (1 for a stable real root; 0 for the zero root).
    pub damping: f64,
    /// Damped frequency |im| / (2 pi) (Hz).
    pub frequency_hz: f64,
}

impl Root {
    fn new(z: Complex<f64>) -> Root {
        let norm = z.re.hypot(z.im);
        Root {
            re: z.re,
            im: z.im,
            damping: if norm > 0.0 { -z.re / norm } else { 0.0 },
            frequency_hz: z.im.abs() / (2.0 * std::f64::consts::PI),
        }
    }

    /// Whether this is an oscillatory root (a complex pair member).
    pub fn is_oscillatory(&self) -> bool {
        self.im.abs() > 1e-9
    }
}

/// Oscillatory roots above this frequency (Hz) are levitation (magnet) modes; below it, the
/// car-body mode on the suspension.
pub const LEVITATION_MODE_HZ: f64 = 2.0;

/// The linearised vehicle on a rigid, smooth guideway: states (y1, y2, e, y1', y2', e').
#[derive(Debug, Clone, Serialize)]
pub struct StabilityReport {
    /// Control law analysed.
    pub law: ControlLaw,
    /// Kp used (V m/A).
    pub kp: f64,
    /// Ki used (V m/A/s).
    pub ki: f64,
    /// The outer gains used.
    pub outer: OuterGains,
    /// The `ems` levitation bandwidth omega_L (rad/s), 0 for the other laws.
    pub bandwidth: f64,
    /// All six roots, largest real part first.
    pub roots: Vec<Root>,
    /// Largest real part among the roots other than a structural zero root (1/s).
    pub max_real_part: f64,
    /// Smallest damping ratio among the roots other than a structural zero root.
    pub min_damping: f64,
    /// Smallest damping ratio of the levitation modes (oscillatory, above 2 Hz); 1 if none.
    pub levitation_damping: f64,
    /// Smallest damping ratio of the car-body modes (oscillatory, up to 2 Hz); 1 if none.
    pub body_damping: f64,
    /// The car body's damping ratio on its passive suspension alone, cv / (2 sqrt(kv m2)).
    pub passive_body_damping: f64,
    /// Whether the law has the structural zero root (no gap stiffness at zero frequency:
    /// `paper` and `gap-feedback`); it is excluded from the verdict.
    pub structural_zero_root: bool,
    /// Whether every root (but a structural zero root) has a negative real part.
    pub stable: bool,
}

/// Roots with |lambda| below this (1/s) are the structural zero root of the laws without gap
/// integral action: the flux-only PI has no gap stiffness at zero frequency (`docs/model.md`).
pub const ZERO_ROOT: f64 = 1e-6;

/// The state matrix of the linearised `maglev` vehicle with `controller` (Eq. 11-12 without the
/// pseudo-forces, on a rigid guideway), states (y1, y2, e, y1', y2', e').
pub fn state_matrix(params: &Params, controller: &Controller) -> DMatrix<f64> {
    let mut vehicle = Vehicle::new(params);
    vehicle.model = VehicleModel::Maglev;
    let (m, c, k) = vehicle.matrices(controller);
    let to = |a: &[[f64; 3]; 3]| DMatrix::from_fn(3, 3, |i, j| a[i][j]);
    // The mass matrix is block triangular with m1, m2 and Gamma0 > 0 on the diagonal.
    let minv = to(&m).try_inverse().unwrap_or_else(|| DMatrix::zeros(3, 3));
    let (mk, mc) = (&minv * to(&k), &minv * to(&c));
    let mut a = DMatrix::<f64>::zeros(6, 6);
    for i in 0..3 {
        a[(i, i + 3)] = 1.0;
        for j in 0..3 {
            a[(i + 3, j)] = -mk[(i, j)];
            a[(i + 3, j + 3)] = -mc[(i, j)];
        }
    }
    a
}

/// Roots of the linearised `maglev` vehicle with `controller` and the verdict. Other vehicle
/// models are passive and not analysed.
pub fn stability(params: &Params, controller: &Controller) -> StabilityReport {
    let a = state_matrix(params, controller);
    let mut roots: Vec<Root> = a
        .complex_eigenvalues()
        .iter()
        .map(|z| Root::new(*z))
        .collect();
    roots.sort_by(|x, y| y.re.total_cmp(&x.re).then(x.im.total_cmp(&y.im)));
    let structural_zero_root = controller.outer.ki_gap == 0.0;
    let counted: Vec<&Root> = roots
        .iter()
        .filter(|z| !(structural_zero_root && z.re.hypot(z.im) < ZERO_ROOT))
        .collect();
    let max_real_part = counted
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max);
    let min_damping = counted.iter().map(|z| z.damping).fold(1.0, f64::min);
    let osc = |lev: bool| {
        counted
            .iter()
            .filter(|z| z.is_oscillatory() && (z.frequency_hz > LEVITATION_MODE_HZ) == lev)
            .map(|z| z.damping)
            .fold(1.0, f64::min)
    };
    let v = &params.vehicle;
    StabilityReport {
        law: controller.law,
        kp: controller.kp,
        ki: controller.ki,
        outer: controller.outer,
        bandwidth: controller.bandwidth,
        levitation_damping: osc(true),
        body_damping: osc(false),
        passive_body_damping: v.cv / (2.0 * (v.kv * v.m2).sqrt()),
        roots,
        max_real_part,
        min_damping,
        structural_zero_root,
        stable: max_real_part < 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::kp_from_zeta;

    fn report(law: ControlLaw, ki: f64, kp: Option<f64>) -> StabilityReport {
        let mut p = Params::resonance();
        p.control.law = law;
        p.control.ki = ki;
        p.control.kp = kp;
        stability(&p, &Controller::new(&p))
    }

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

    #[test]
    fn tr06_defaults_are_stable() {
        for (ki, kp) in [(6.0, 0.01), (6.0, 0.03), (7.0, 0.01)] {
            let mut p = Params::tr06();
            p.control.ki = ki;
            p.control.kp = Some(kp);
            for law in [ControlLaw::GapFeedback, ControlLaw::Ems] {
                p.control.law = law;
                assert!(stability(&p, &Controller::new(&p)).stable, "{law:?}");
            }
            p.control.law = ControlLaw::Paper;
            assert!(!stability(&p, &Controller::new(&p)).stable);
        }
    }
}
