//! Control laws and the linearised stability report.
//!
//! Both laws are written in the paper's differentiated (velocity) form, Eq. 10: the coil
//! equation Gamma0 d(i/h)/dt + R0 i = V (Eq. 7) is differentiated once, so the control voltage
//! V never appears as a state and a change of gains between steps cannot make it jump
//! (bumpless transfer). With h = h0 + y1 - u_d(x_k) + r(x_k):
//! - `paper` (Eq. 9): V = Kp e + Ki int e dt, giving
//!   Gamma0 e'' + Kp e' + Ki e = R0 gamma0 h' - R0 (h e' + h' e);
//! - `gap-feedback`: V = Kp e + Ki int e dt + kg (h - h0) + kd h', giving
//!   Gamma0 e'' + Kp e' + Ki e + kg h' + kd h'' = R0 gamma0 h' - R0 (h e' + h' e).

use crate::params::{ControlLaw, Params, VehicleModel};
use crate::vehicle::Vehicle;
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

/// The gains of the on-board controller in force (identical for every vehicle of the train).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Controller {
    /// Control law.
    pub law: ControlLaw,
    /// Proportional gain Kp (V m/A), Eq. 9.
    pub kp: f64,
    /// Integral gain Ki (V m/A/s), Eq. 9.
    pub ki: f64,
    /// Gap feedback kg (V/m); used by `gap-feedback` only.
    pub kg: f64,
    /// Gap-rate feedback kd (V s/m); used by `gap-feedback` only.
    pub kd: f64,
}

impl Controller {
    /// The controller configured by `p`.
    pub fn new(p: &Params) -> Controller {
        Controller {
            law: p.control.law,
            kp: p.kp(),
            ki: p.control.ki,
            kg: p.control.kg,
            kd: p.control.kd,
        }
    }

    /// (kg, kd) as they enter the equations: zero for the `paper` law.
    pub fn gap_gains(&self) -> (f64, f64) {
        match self.law {
            ControlLaw::Paper => (0.0, 0.0),
            ControlLaw::GapFeedback => (self.kg, self.kd),
        }
    }
}

/// One eigenvalue of the linearised vehicle (1/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Eigenvalue {
    /// Real part (1/s): growth rate when positive.
    pub re: f64,
    /// Imaginary part (rad/s).
    pub im: f64,
}

/// The linearised vehicle on a rigid, smooth guideway: states (y1, y2, e, y1', y2', e').
#[derive(Debug, Clone, Serialize)]
pub struct StabilityReport {
    /// Control law analysed.
    pub law: ControlLaw,
    /// Kp used (V m/A).
    pub kp: f64,
    /// Ki used (V m/A/s).
    pub ki: f64,
    /// kg used (V/m).
    pub kg: f64,
    /// kd used (V s/m).
    pub kd: f64,
    /// All six eigenvalues, largest real part first.
    pub eigenvalues: Vec<Eigenvalue>,
    /// Largest real part among the roots other than the structural zero root (1/s).
    pub max_real_part: f64,
    /// Whether every root but the structural zero one has a negative real part.
    pub stable: bool,
}

/// Roots with |lambda| below this (1/s) are the structural zero root: the flux-only PI has no
/// gap stiffness, so a uniform shift of the vehicle with e = 0 is neutral (`docs/model.md`).
pub const ZERO_ROOT: f64 = 1e-6;

/// Eigenvalues of the linearised `maglev` vehicle with `controller` (Eq. 11-12 without the
/// pseudo-forces, on a rigid guideway). Other vehicle models are passive and not analysed.
pub fn stability(params: &Params, controller: &Controller) -> StabilityReport {
    let mut vehicle = Vehicle::new(params);
    vehicle.model = VehicleModel::Maglev;
    let (m, c, k) = vehicle.matrices(controller);
    let to = |a: &[[f64; 3]; 3]| DMatrix::from_fn(3, 3, |i, j| a[i][j]);
    let minv = to(&m)
        .try_inverse()
        .expect("the maglev mass matrix is triangular with m1, m2, Gamma0 > 0");
    let (mk, mc) = (&minv * to(&k), &minv * to(&c));
    let mut a = DMatrix::<f64>::zeros(6, 6);
    for i in 0..3 {
        a[(i, i + 3)] = 1.0;
        for j in 0..3 {
            a[(i + 3, j)] = -mk[(i, j)];
            a[(i + 3, j + 3)] = -mc[(i, j)];
        }
    }
    let mut eigenvalues: Vec<Eigenvalue> = a
        .complex_eigenvalues()
        .iter()
        .map(|z: &Complex<f64>| Eigenvalue { re: z.re, im: z.im })
        .collect();
    eigenvalues.sort_by(|x, y| y.re.total_cmp(&x.re));
    let max_real_part = eigenvalues
        .iter()
        .filter(|z| z.re.hypot(z.im) > ZERO_ROOT)
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max);
    let (kg, kd) = controller.gap_gains();
    StabilityReport {
        law: controller.law,
        kp: controller.kp,
        ki: controller.ki,
        kg,
        kd,
        eigenvalues,
        max_real_part,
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
            let top = r.eigenvalues[0];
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
            assert!(
                r.stable && r.max_real_part < -0.5,
                "Ki = {ki}: {}",
                r.max_real_part
            );
        }
    }

    #[test]
    fn tr06_defaults_are_stable() {
        for (ki, kp) in [(6.0, 0.01), (6.0, 0.03), (7.0, 0.01)] {
            let mut p = Params::tr06();
            p.control.ki = ki;
            p.control.kp = Some(kp);
            assert!(stability(&p, &Controller::new(&p)).stable);
            p.control.law = ControlLaw::Paper;
            assert!(!stability(&p, &Controller::new(&p)).stable);
        }
    }
}
