//! The `lqr` reference law: full-state LQR feedback on the linearised vehicle (`docs/model.md`
//! 5.9), with the continuous algebraic Riccati equation (CARE) and the Lyapunov equation it
//! needs, solved in plain `nalgebra`.
//!
//! **Design model.** One vehicle on a rigid, smooth guideway, linearised about static
//! equilibrium, states x = (z, dh, s, v1, v2, e): z = int dh dt the gap integral (integral
//! action: the steady gap returns to h0), dh = h - h0 the gap deviation, s = y2 - y1 the
//! suspension stroke, v1 = y1' and v2 = y2' the absolute velocities of magnet and car body,
//! e = gamma0 - i/h the flux error; input the coil voltage deviation dV = V - R0 i0:
//!
//! ```text
//!   z'  = dh
//!   dh' = v1 - w                                   (w = rail rate rho', the disturbance)
//!   s'  = v2 - v1
//!   m1 v1' = kv s + cv (v2 - v1) + (2 p0 / gamma0) e
//!   m2 v2' = -kv s - cv (v2 - v1)                  (= m2 a2)
//!   Gamma0 e' = R0 gamma0 dh - R0 h0 e - dV        (Eq. 8 linearised)
//! ```
//!
//! **Cost.** J = int [ q_a a2^2 / (1 m/s^2)^2 + q_h (dh / h0)^2 + q_I (z / (h0 1 s))^2 +
//! (dV / (R0 i0))^2 ] dt, with a2 = C_a x the car-body acceleration (so Q = q_a C_a^T C_a + ...,
//! the cross terms included). The law is dV = -K x, K = R^-1 B^T P, with P the stabilising
//! solution of A^T P + P A - P B R^-1 B^T P + Q = 0.
//!
//! **Solver.** The Riccati equation is solved in scaled coordinates (each state by its natural
//! size: h0, h0 / T, ...), by the matrix sign function of the Hamiltonian (Newton iteration
//! with determinant scaling; the stable invariant subspace is the null space of sign(H) + I),
//! then refined by Newton-Kleinman steps (one Lyapunov solve each); the relative residual is
//! checked. Failure is a [`ConfigError`] naming the weights, never a panic or a NaN.

use crate::control::OuterGains;
use crate::params::{ConfigError, Params};
use crate::vehicle::Vehicle;
use nalgebra::{DMatrix, DVector};

/// Number of states of the design model.
pub const STATES: usize = 6;

/// Index of each state in the design model's state vector.
pub mod state {
    /// z = int dh dt (m s).
    pub const INTEGRAL: usize = 0;
    /// dh = h - h0 (m).
    pub const GAP: usize = 1;
    /// s = y2 - y1 (m).
    pub const STROKE: usize = 2;
    /// v1 = y1' (m/s).
    pub const MAGNET_VELOCITY: usize = 3;
    /// v2 = y2' (m/s).
    pub const BODY_VELOCITY: usize = 4;
    /// e = gamma0 - i/h (A/m).
    pub const FLUX: usize = 5;
}

/// The relative Riccati residual a design must reach (in the scaled coordinates).
pub const RESIDUAL_TOLERANCE: f64 = 1e-9;

/// Why the Riccati equation could not be solved.
#[derive(Debug, Clone, PartialEq)]
pub enum CareError {
    /// The matrices do not have compatible sizes or are not finite.
    Shape,
    /// The sign iteration did not converge or hit a singular matrix (the Hamiltonian has
    /// eigenvalues on or near the imaginary axis: (A, B) not stabilisable or (A, Q) not
    /// detectable).
    NoStableSubspace,
    /// The solution's relative residual (given) is above the tolerance, or the closed loop is
    /// not stable.
    Inaccurate(f64),
}

impl std::fmt::Display for CareError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CareError::Shape => write!(f, "matrices of wrong size or not finite"),
            CareError::NoStableSubspace => write!(f, "no stable invariant subspace"),
            CareError::Inaccurate(r) => write!(f, "relative residual {r:.3e}"),
        }
    }
}

/// The stabilising solution P of the CARE and its checks.
#[derive(Debug, Clone)]
pub struct CareSolution {
    /// P (symmetric, positive semi-definite).
    pub p: DMatrix<f64>,
    /// The gain K = R^-1 B^T P (inputs x states).
    pub k: DMatrix<f64>,
    /// Relative residual ||A^T P + P A - P B R^-1 B^T P + Q||_F / (||A^T P||_F + ||P A||_F +
    /// ||P B R^-1 B^T P||_F + ||Q||_F).
    pub residual: f64,
    /// Largest real part of the eigenvalues of A - B K (1/s).
    pub max_real_part: f64,
}

/// The relative residual of P in the CARE A^T P + P A - P G P + Q = 0 (G = B R^-1 B^T).
pub fn care_residual(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let (atp, pa, pgp) = (a.transpose() * p, p * a, p * g * p);
    let res = &atp + &pa - &pgp + q;
    let scale = atp.norm() + pa.norm() + pgp.norm() + q.norm();
    if scale > 0.0 {
        res.norm() / scale
    } else {
        res.norm()
    }
}

/// The solution X of the Lyapunov equation A^T X + X A + Q = 0 (A stable, Q symmetric), by
/// the Kronecker form (I (x) A^T + A^T (x) I) vec X = -vec Q and an LU solve; `None` when that
/// system is singular (A has eigenvalues lambda_i + lambda_j = 0) or the result is not finite.
/// For the controllability form A X + X A^T + Q = 0 pass A^T.
pub fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    if a.ncols() != n || q.shape() != (n, n) {
        return None;
    }
    let mut m = DMatrix::<f64>::zeros(n * n, n * n);
    // vec is column major: X[(i, j)] at i + n j. (A^T X)[(i, j)] = sum_k A[(k, i)] X[(k, j)],
    // (X A)[(i, j)] = sum_k X[(i, k)] A[(k, j)].
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            for k in 0..n {
                m[(row, k + n * j)] += a[(k, i)];
                m[(row, i + n * k)] += a[(k, j)];
            }
        }
    }
    let rhs = DVector::from_iterator(n * n, q.iter().map(|x| -x));
    let v = m.lu().solve(&rhs)?;
    let x = DMatrix::from_column_slice(n, n, v.as_slice());
    let x = (&x + x.transpose()) * 0.5;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The stabilising solution of A^T P + P A - P B R^-1 B^T P + Q = 0 (A n x n, B n x m, Q n x n
/// symmetric, R m x m symmetric positive definite), by the sign function of the Hamiltonian
/// [[A, -G], [-Q, -A^T]] (G = B R^-1 B^T) and two Newton-Kleinman refinements. Checks: the
/// relative residual at most `tolerance` and A - B K stable.
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    tolerance: f64,
) -> Result<CareSolution, CareError> {
    let n = a.nrows();
    let m = b.ncols();
    let finite = |x: &DMatrix<f64>| x.iter().all(|v| v.is_finite());
    if a.ncols() != n
        || b.nrows() != n
        || q.shape() != (n, n)
        || r.shape() != (m, m)
        || !(finite(a) && finite(b) && finite(q) && finite(r))
    {
        return Err(CareError::Shape);
    }
    let r_inv = r.clone().try_inverse().ok_or(CareError::Shape)?;
    let g = b * &r_inv * b.transpose();
    // Hamiltonian and its sign by the scaled Newton iteration Z <- (c Z + (c Z)^-1) / 2,
    // c = |det Z|^(-1/(2n)).
    let mut z = DMatrix::<f64>::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let mut converged = false;
    for iteration in 0..100 {
        let lu = z.clone().lu();
        let det = lu.determinant();
        let inv = lu.try_inverse().ok_or(CareError::NoStableSubspace)?;
        let c = if iteration < 20 && det.is_finite() && det != 0.0 {
            det.abs().powf(-1.0 / (2 * n) as f64)
        } else {
            1.0
        };
        let next = (&z * c + inv / c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if !finite(&z) {
            return Err(CareError::NoStableSubspace);
        }
        if change < 1e-13 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(CareError::NoStableSubspace);
    }
    // (sign(H) + I) [I; P] = 0: [W12; W22 + I] P = -[W11 + I; W21], least squares.
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(z.view((n, n), (n, n)) + DMatrix::<f64>::identity(n, n)));
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(z.view((0, 0), (n, n)) + DMatrix::<f64>::identity(n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-z.view((n, 0), (n, n))));
    let p = lhs
        .svd(true, true)
        .solve(&rhs, 1e-14)
        .map_err(|_| CareError::NoStableSubspace)?;
    let mut p = (&p + p.transpose()) * 0.5;
    // Newton-Kleinman: with K = R^-1 B^T P stabilising, (A - B K)^T X + X (A - B K) + Q +
    // K^T R K = 0 gives the next P (quadratic convergence from a good start).
    for _ in 0..3 {
        let k = &r_inv * b.transpose() * &p;
        let ak = a - b * &k;
        if max_real_part(&ak) >= 0.0 {
            break;
        }
        let rhs = q + k.transpose() * r * &k;
        match lyapunov(&ak, &rhs) {
            Some(next) => {
                if care_residual(a, &g, q, &next) <= care_residual(a, &g, q, &p) {
                    p = next;
                } else {
                    break;
                }
            }
            None => break,
        }
    }
    let k = &r_inv * b.transpose() * &p;
    let residual = care_residual(a, &g, q, &p);
    let max_re = max_real_part(&(a - b * &k));
    if !(residual <= tolerance && max_re < 0.0 && finite(&p)) {
        return Err(CareError::Inaccurate(residual));
    }
    Ok(CareSolution {
        p,
        k,
        residual,
        max_real_part: max_re,
    })
}

/// The largest real part of the eigenvalues of a square matrix (+inf when they cannot be
/// computed).
pub fn max_real_part(a: &DMatrix<f64>) -> f64 {
    if !a.iter().all(|v| v.is_finite()) {
        return f64::INFINITY;
    }
    a.complex_eigenvalues()
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The `lqr` weights (`docs/model.md` 5.9): the cost J = int [q_a a2^2 / (1 m/s^2)^2 +
/// q_h (dh / h0)^2 + q_I (z / (h0 1 s))^2 + (dV / (R0 i0))^2] dt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// q_a, on the car-body acceleration (`control.lqr_body_weight`).
    pub body: f64,
    /// q_h, on the gap deviation (`control.lqr_gap_weight`).
    pub gap: f64,
    /// q_I, on the gap integral (`control.lqr_integral_weight`).
    pub integral: f64,
}

impl Weights {
    /// The weights configured in `p`.
    pub fn of(p: &Params) -> Weights {
        Weights {
            body: p.control.lqr_body_weight,
            gap: p.control.lqr_gap_weight,
            integral: p.control.lqr_integral_weight,
        }
    }
}

/// The design model (`docs/model.md` 5.9) in physical units: x' = A x + B dV + E w, a2 = C_a x.
#[derive(Debug, Clone)]
pub struct DesignModel {
    /// State matrix A (6 x 6).
    pub a: DMatrix<f64>,
    /// Input matrix B (6 x 1), input dV (V).
    pub b: DMatrix<f64>,
    /// Disturbance matrix E (6 x 1), input w = the rail rate rho' (m/s).
    pub rail: DMatrix<f64>,
    /// The car-body acceleration row C_a (1 x 6): a2 = C_a x (m/s^2).
    pub body_acceleration: DMatrix<f64>,
    /// State weight Q (6 x 6).
    pub q: DMatrix<f64>,
    /// Input weight R (1 x 1), 1 / (R0 i0)^2.
    pub r: DMatrix<f64>,
    /// The state scales (the diagonal of D, x = D x_s) used for the solve.
    pub scale: [f64; STATES],
}

impl DesignModel {
    /// The design model of `vehicle` (a `maglev` vehicle with m1, m2, Gamma0 > 0) with `w`.
    pub fn new(vehicle: &Vehicle, w: &Weights) -> DesignModel {
        use state::*;
        let v = vehicle;
        let force_per_flux = 2.0 * v.p0 / v.gamma0;
        let mut a = DMatrix::<f64>::zeros(STATES, STATES);
        a[(INTEGRAL, GAP)] = 1.0;
        a[(GAP, MAGNET_VELOCITY)] = 1.0;
        a[(STROKE, BODY_VELOCITY)] = 1.0;
        a[(STROKE, MAGNET_VELOCITY)] = -1.0;
        a[(MAGNET_VELOCITY, STROKE)] = v.kv / v.m1;
        a[(MAGNET_VELOCITY, BODY_VELOCITY)] = v.cv / v.m1;
        a[(MAGNET_VELOCITY, MAGNET_VELOCITY)] = -v.cv / v.m1;
        a[(MAGNET_VELOCITY, FLUX)] = force_per_flux / v.m1;
        a[(BODY_VELOCITY, STROKE)] = -v.kv / v.m2;
        a[(BODY_VELOCITY, BODY_VELOCITY)] = -v.cv / v.m2;
        a[(BODY_VELOCITY, MAGNET_VELOCITY)] = v.cv / v.m2;
        a[(FLUX, GAP)] = v.r0 * v.gamma0 / v.inductance;
        a[(FLUX, FLUX)] = -v.r0 * v.h0 / v.inductance;
        let mut b = DMatrix::<f64>::zeros(STATES, 1);
        b[(FLUX, 0)] = -1.0 / v.inductance;
        let mut rail = DMatrix::<f64>::zeros(STATES, 1);
        rail[(GAP, 0)] = -1.0;
        let body_acceleration = a.rows(BODY_VELOCITY, 1).into_owned();
        let mut q = body_acceleration.transpose() * &body_acceleration * w.body;
        q[(GAP, GAP)] += w.gap / (v.h0 * v.h0);
        q[(INTEGRAL, INTEGRAL)] += w.integral / (v.h0 * v.h0);
        let nominal = (v.r0 * v.i0).max(f64::MIN_POSITIVE);
        let r = DMatrix::from_element(1, 1, 1.0 / (nominal * nominal));
        // Natural sizes: the levitation time T = sqrt(m1 h0 / p0), lengths h0, velocities
        // h0 / T, the flux error that accelerates the magnet by h0 / T^2.
        let t = (v.m1 * v.h0 / v.p0).sqrt();
        let e_ref = v.h0 / (t * t) * v.m1 / force_per_flux;
        let scale = [v.h0 * t, v.h0, v.h0, v.h0 / t, v.h0 / t, e_ref];
        DesignModel {
            a,
            b,
            rail,
            body_acceleration,
            q,
            r,
            scale,
        }
    }

    /// Solve the CARE (in the scaled coordinates x = D x_s, dV = R0 i0 u_s) and return the gain
    /// K (1 x 6, physical units: dV = -K x) with the scaled solution.
    pub fn solve(&self) -> Result<(DMatrix<f64>, CareSolution), CareError> {
        let d = DMatrix::from_diagonal(&DVector::from_row_slice(&self.scale));
        let d_inv = DMatrix::from_diagonal(&DVector::from_iterator(
            STATES,
            self.scale.iter().map(|s| 1.0 / s),
        ));
        let u_scale = 1.0 / self.r[(0, 0)].sqrt();
        let a_s = &d_inv * &self.a * &d;
        let b_s = &d_inv * &self.b * u_scale;
        let q_s = &d * &self.q * &d;
        let r_s = &self.r * (u_scale * u_scale);
        let sol = care(&a_s, &b_s, &q_s, &r_s, RESIDUAL_TOLERANCE)?;
        // u_s = -K_s x_s, dV = u_scale u_s, x_s = D^-1 x: K = u_scale K_s D^-1.
        let k = &sol.k * &d_inv * u_scale;
        Ok((k, sol))
    }

    /// The closed-loop state matrix A - B K.
    pub fn closed_loop(&self, k: &DMatrix<f64>) -> DMatrix<f64> {
        &self.a - &self.b * k
    }

    /// The H2 norm from the rail rate w (white, unit intensity) to the car-body acceleration
    /// a2 under dV = -K x, from the controllability Gramian X: A_cl X + X A_cl^T + E E^T = 0,
    /// ||G||_2^2 = C_a X C_a^T. `None` if the closed loop is not stable.
    pub fn rail_to_body_h2(&self, k: &DMatrix<f64>) -> Option<f64> {
        let acl = self.closed_loop(k);
        if max_real_part(&acl) >= 0.0 {
            return None;
        }
        let x = lyapunov(&acl.transpose(), &(&self.rail * self.rail.transpose()))?;
        let v = (&self.body_acceleration * x * self.body_acceleration.transpose())[(0, 0)];
        (v >= 0.0).then(|| v.sqrt())
    }
}

/// The `lqr` design of a configuration: the gain K on x = (z, dh, s, v1, v2, e) (V per unit
/// state: dV = -K x) and the Riccati solution's checks.
#[derive(Debug, Clone)]
pub struct Design {
    /// The gain K (V/(m s), V/m, V/m, V s/m, V s/m, V m/A).
    pub k: [f64; STATES],
    /// The relative residual of the (scaled) Riccati equation.
    pub residual: f64,
    /// Largest real part of the design model's closed-loop roots (1/s).
    pub max_real_part: f64,
}

impl Design {
    /// The law's gains as the stepper's outer gains (`docs/model.md` 5.9): dV = -K x becomes
    /// V = kI int dh_f dt + kg dh_f + ks (y2 - y1) + kv y1' + kw y2' + ke e.
    pub fn outer_gains(&self) -> OuterGains {
        use state::*;
        OuterGains {
            ki_gap: -self.k[INTEGRAL],
            kg: -self.k[GAP],
            ks: -self.k[STROKE],
            kv: -self.k[MAGNET_VELOCITY],
            kw: -self.k[BODY_VELOCITY],
            ke: -self.k[FLUX],
            ..OuterGains::default()
        }
    }
}

/// The `lqr` design of `p` (its vehicle and `control.lqr_*` weights); an error naming the
/// weights when the Riccati equation cannot be solved to [`RESIDUAL_TOLERANCE`].
pub fn design(p: &Params) -> Result<Design, ConfigError> {
    let w = Weights::of(p);
    let model = DesignModel::new(&Vehicle::new(p), &w);
    let fail = |why: String| {
        ConfigError::new(
            "control.lqr_body_weight",
            format!(
                "{} (with lqr_gap_weight = {}, lqr_integral_weight = {}: {why})",
                w.body, w.gap, w.integral
            ),
            "weights for which the lqr Riccati equation has a stabilising solution",
        )
    };
    let (k, sol) = model.solve().map_err(|e| fail(e.to_string()))?;
    let k: [f64; STATES] = std::array::from_fn(|j| k[(0, j)]);
    if !k.iter().all(|x| x.is_finite()) {
        return Err(fail("gain not finite".to_string()));
    }
    Ok(Design {
        k,
        residual: sol.residual,
        max_real_part: sol.max_real_part,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(rows, cols, v)
    }

    /// Scalar x' = a x + b u, cost q x^2 + r u^2: P = r (a + sqrt(a^2 + b^2 q / r)) / b^2, for
    /// a stable, an unstable and a marginal a. Tolerance 1e-12 relative: the sign iteration
    /// and the refinement are accurate to round-off on a 1 x 1 problem.
    #[test]
    fn care_scalar_closed_form() {
        for (a, b, q, r) in [
            (-1.0, 1.0, 1.0, 1.0),
            (3.0, 0.5, 2.0, 0.1),
            (0.0, 2.0, 5.0, 3.0),
        ] {
            let s = care(
                &m(1, 1, &[a]),
                &m(1, 1, &[b]),
                &m(1, 1, &[q]),
                &m(1, 1, &[r]),
                1e-12,
            )
            .unwrap();
            let exact = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
            assert!(
                (s.p[(0, 0)] / exact - 1.0).abs() < 1e-12,
                "a = {a}: {} vs {exact}",
                s.p[(0, 0)]
            );
            assert!(s.max_real_part < 0.0);
        }
    }

    /// The double integrator x'' = u with Q = diag(q1, q2), R = r, whose CARE solves by hand
    /// entry by entry: p12 = sqrt(q1 r), p22 = sqrt(r (q2 + 2 p12)), p11 = p12 p22 / r (Q = I,
    /// R = 1 gives [[sqrt 3, 1], [1, sqrt 3]]). Tolerance 1e-12 relative (round-off).
    #[test]
    fn care_double_integrator_closed_form() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        for (q1, q2, r) in [(1.0, 1.0, 1.0), (100.0, 0.0, 0.01), (4.0, 9.0, 2.0)] {
            let s = care(&a, &b, &m(2, 2, &[q1, 0.0, 0.0, q2]), &m(1, 1, &[r]), 1e-12).unwrap();
            let p12 = (q1 * r).sqrt();
            let p22 = (r * (q2 + 2.0 * p12)).sqrt();
            let p11 = p12 * p22 / r;
            let exact = m(2, 2, &[p11, p12, p12, p22]);
            let err = (&s.p - &exact).norm() / exact.norm();
            assert!(err < 1e-12, "{q1}, {q2}, {r}: {} vs {exact}", s.p);
        }
    }

    /// An uncontrollable unstable mode has no stabilising solution: an error, not a NaN.
    #[test]
    fn care_fails_cleanly() {
        let a = m(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        assert!(care(&a, &b, &q, &m(1, 1, &[1.0]), 1e-9).is_err());
        assert!(care(&a, &b, &q, &m(1, 1, &[f64::NAN]), 1e-9).is_err());
    }

    /// The Lyapunov solver against a hand case: A = -I, Q = 2I gives X = I; and its residual on
    /// a non-symmetric stable A.
    #[test]
    fn lyapunov_solves() {
        let x = lyapunov(
            &(-DMatrix::<f64>::identity(3, 3)),
            &(DMatrix::identity(3, 3) * 2.0),
        )
        .unwrap();
        assert!((&x - DMatrix::<f64>::identity(3, 3)).norm() < 1e-14);
        let a = m(3, 3, &[-1.0, 2.0, 0.0, -3.0, -0.5, 1.0, 0.0, 0.2, -4.0]);
        let q = m(3, 3, &[2.0, 0.3, 0.0, 0.3, 1.0, 0.1, 0.0, 0.1, 0.5]);
        let x = lyapunov(&a, &q).unwrap();
        let res = a.transpose() * &x + &x * &a + &q;
        assert!(res.norm() < 1e-13 * q.norm(), "{res}");
    }
}

#[cfg(test)]
mod design_tests {
    use super::*;
    use crate::control::{stability, Controller};
    use crate::params::ControlLaw;

    fn lqr(body: f64) -> Params {
        let mut p = Params::resonance();
        p.control.law = ControlLaw::Lqr;
        p.control.lqr_body_weight = body;
        p
    }

    /// The sweep of the car-body weight (the benchmark's frontier), the default included.
    const SWEEP: [f64; 9] = [0.0, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10];

    /// The Riccati residual on the real design model, relative, below 1e-9 over the sweep, in
    /// the scaled coordinates the solver works in (measured 1e-16 to 2e-16: round-off) and in
    /// physical units, where the entries of P span many decades (measured up to 6e-15).
    #[test]
    fn riccati_residual_on_the_design_model() {
        for body in SWEEP {
            let p = lqr(body);
            let d = design(&p).unwrap();
            assert!(
                d.residual < RESIDUAL_TOLERANCE,
                "q_a = {body}: {}",
                d.residual
            );
            let m = DesignModel::new(&Vehicle::new(&p), &Weights::of(&p));
            let (k, sol) = m.solve().unwrap();
            // Back to physical units: P = D^-1 P_s D^-1.
            let d_inv = DMatrix::from_diagonal(&DVector::from_iterator(
                STATES,
                m.scale.iter().map(|s| 1.0 / s),
            ));
            let p_phys = &d_inv * &sol.p * &d_inv;
            let g = &m.b * m.r.clone().try_inverse().unwrap() * m.b.transpose();
            let r = care_residual(&m.a, &g, &m.q, &p_phys);
            assert!(r < 1e-9, "q_a = {body}: physical residual {r}");
            // K = R^-1 B^T P in physical units, as returned.
            let k2 = m.r.clone().try_inverse().unwrap() * m.b.transpose() * &p_phys;
            assert!((&k - &k2).norm() <= 1e-9 * k.norm(), "{k} vs {k2}");
            eprintln!(
                "q_a = {body:e}: residual {:.1e} (scaled), {r:.1e} (physical)",
                d.residual
            );
        }
    }

    /// The closed loop of the design model, A - B K, and the stability report of the full
    /// linearised vehicle (the stepper's e-row matrices, `control::stability`) have the same
    /// six roots (two independent constructions of one linear system: the design model in
    /// first-order form, and the law mapped onto the velocity form of section 4), all in the
    /// left half plane, none at zero, the levitation modes damped at least 0.2. Roots are
    /// compared within 1e-6 of their modulus (eigenvalues of two differently conditioned
    /// matrices; measured about 1e-10).
    #[test]
    fn closed_loop_is_stable_and_matches_the_stepper_matrices() {
        for body in SWEEP {
            let p = lqr(body);
            let c = Controller::new(&p);
            let r = stability(&p, &c);
            assert!(
                !r.structural_zero_root && r.stable,
                "q_a = {body}: {:?}",
                r.roots
            );
            assert!(r.roots.iter().all(|z| z.re.hypot(z.im) > 1e-3), "zero root");
            assert!(
                r.levitation_damping >= 0.2,
                "q_a = {body}: {}",
                r.levitation_damping
            );
            let m = DesignModel::new(&Vehicle::new(&p), &Weights::of(&p));
            let k = DMatrix::from_row_slice(1, STATES, &design(&p).unwrap().k);
            let mut mine: Vec<_> = m
                .closed_loop(&k)
                .complex_eigenvalues()
                .iter()
                .copied()
                .collect();
            assert!(mine.iter().all(|z| z.re < 0.0));
            for z in &r.roots {
                let (j, dist) = mine
                    .iter()
                    .enumerate()
                    .map(|(j, w)| (j, (w.re - z.re).hypot(w.im - z.im)))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                assert!(
                    dist <= 1e-6 * z.re.hypot(z.im),
                    "q_a = {body}: stepper root {z:?}, design roots {mine:?}"
                );
                mine.remove(j);
            }
        }
    }

    /// The frontier: a larger car-body weight gives a smaller H2 norm from the rail rate (white
    /// noise) to the car-body acceleration of the design model, strictly at every step of the
    /// sweep, computed from the controllability Gramian (a Lyapunov equation, independent of the
    /// Riccati solver). LQR theory makes it non-increasing (the optimal state feedback is
    /// optimal for any disturbance input), so a failure means a wrong Q (e.g. the cross terms
    /// of C_a^T C_a lost), gain or solver. Also: the Gramian's Lyapunov residual, and the sweep
    /// more than halves the norm.
    #[test]
    fn body_weight_lowers_the_rail_to_body_response() {
        let mut previous = f64::INFINITY;
        let mut first = None;
        for body in SWEEP {
            let p = lqr(body);
            let m = DesignModel::new(&Vehicle::new(&p), &Weights::of(&p));
            let k = DMatrix::from_row_slice(1, STATES, &design(&p).unwrap().k);
            let h2 = m.rail_to_body_h2(&k).unwrap();
            let acl = m.closed_loop(&k);
            let ee = &m.rail * m.rail.transpose();
            let x = lyapunov(&acl.transpose(), &ee).unwrap();
            let res = &acl * &x + &x * acl.transpose() + &ee;
            assert!(
                res.norm() < 1e-9 * (&acl * &x).norm(),
                "Gramian residual {}",
                res.norm()
            );
            eprintln!("q_a = {body:e}: H2 rail rate -> a2 {h2:.4}");
            assert!(h2 < previous, "q_a = {body}: {h2} >= {previous}");
            previous = h2;
            first.get_or_insert(h2);
        }
        assert!(previous < 0.5 * first.unwrap(), "{previous} vs {first:?}");
    }

    /// `set_pi` leaves the LQR gains alone; Kp and Ki do not enter the law's matrices.
    #[test]
    fn pi_gains_do_not_move_the_lqr_law() {
        let p = lqr(1e5);
        let vehicle = Vehicle::new(&p);
        let mut c = Controller::new(&p);
        let (outer, matrices) = (c.outer, vehicle.matrices(&c));
        c.set_pi(&vehicle, 3.0, 9.0);
        assert_eq!((c.kp, c.ki), (3.0, 9.0));
        assert_eq!(c.outer, outer);
        assert_eq!(vehicle.matrices(&c), matrices);
        assert_eq!(outer.kd, 0.0);
        assert_eq!(outer.ka, 0.0);
        assert!(outer.ki_gap > 0.0 && outer.kg > 0.0, "{outer:?}");
    }

    /// Each new field is validated with its name, value and range; the weights that leave the
    /// integrator out (no stabilising solution with integral action) are refused at the
    /// boundary.
    #[test]
    fn weights_are_validated() {
        for (field, bad) in [
            ("control.lqr_body_weight", -1.0),
            ("control.lqr_body_weight", f64::NAN),
            ("control.lqr_gap_weight", 0.0),
            ("control.lqr_integral_weight", 0.0),
            ("control.lqr_integral_weight", 1e13),
        ] {
            let mut p = lqr(1e5);
            match field {
                "control.lqr_body_weight" => p.control.lqr_body_weight = bad,
                "control.lqr_gap_weight" => p.control.lqr_gap_weight = bad,
                _ => p.control.lqr_integral_weight = bad,
            }
            let e = p.validate().unwrap_err();
            assert_eq!(e.field, field, "{e}");
            assert!(e.to_string().contains("a finite number in ["), "{e}");
        }
        let e = Params::load("resonance", None, &["control.lqr_weight=1".into()]).unwrap_err();
        assert!(e.to_string().contains("lqr_weight"), "{e}");
        let p = Params::load(
            "resonance",
            None,
            &[
                "control.law=lqr".into(),
                "control.lqr_body_weight=1e6".into(),
            ],
        )
        .unwrap();
        assert_eq!(
            (p.control.law, p.control.lqr_body_weight),
            (ControlLaw::Lqr, 1e6)
        );
    }
}
