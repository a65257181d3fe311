//! The linearised stability report: the vehicle on a rigid, smooth guideway with the law in
//! force, its state matrix (Eq. 11-12 without the pseudo-forces), roots and verdict.

use super::{matrices, Controller, OuterGains};
use crate::params::{ControlLaw, Params, VehicleModel};
use crate::vehicle::Vehicle;
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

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
    let (m, c, k) = matrices(&vehicle, controller);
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
pub(crate) mod tests {
    use super::*;

    /// The report of the `resonance` vehicle under `law` with Ki = `ki` and Kp = `kp` (derived
    /// from zeta when `None`).
    pub(crate) fn report(law: ControlLaw, ki: f64, kp: Option<f64>) -> StabilityReport {
        let mut p = Params::resonance();
        p.control.law = law;
        p.control.ki = ki;
        p.control.kp = kp;
        stability(&p, &Controller::new(&p))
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
