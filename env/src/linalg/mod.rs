//! Dense linear algebra the control design needs, in plain `nalgebra`: the continuous algebraic
//! Riccati equation (CARE) A^T P + P A - P B R^-1 B^T P + Q = 0 by the matrix sign function of
//! the Hamiltonian refined by Newton-Kleinman steps, the Lyapunov equation
//! A^T X + X A + Q = 0 by its Kronecker form, and the spectral abscissa of a matrix.
//!
//! Pure numerics: nothing here knows the model. The `lqr` design
//! ([`crate::control::lqr`]) calls [`care`] in scaled coordinates.
//!
//! **Sign function.** The Hamiltonian H = [[A, -G], [-Q, -A^T]] (G = B R^-1 B^T) is driven to
//! sign(H) by the Newton iteration Z <- (c Z + (c Z)^-1) / 2 with determinant scaling; the
//! stable invariant subspace is the null space of sign(H) + I, from which P follows by least
//! squares. Failure is a [`CareError`], never a panic or a NaN.
//!
//! The sparse side, in `sparse` (crate-internal): the compressed-column matrices of the
//! Clarabel programs (the clairvoyant bound's and the MPC's).

use nalgebra::{DMatrix, DVector};

pub(crate) mod sparse;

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
