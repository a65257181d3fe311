//! Newmark-beta integration constants (Eq. 16-18) for the incremental-iterative scheme.

use crate::params::SolverParams;

/// The integration constants a0..a7 of Eq. 18 for a time step dt and (beta, gamma).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Newmark {
    /// Time step dt (s).
    pub dt: f64,
    /// a0 = 1 / (beta dt^2) (1/s^2).
    pub a0: f64,
    /// a1 = gamma / (beta dt) (1/s).
    pub a1: f64,
    /// a2 = 1 / (beta dt) (1/s).
    pub a2: f64,
    /// a3 = 1 / (2 beta) - 1.
    pub a3: f64,
    /// a4 = gamma / beta - 1.
    pub a4: f64,
    /// a5 = dt/2 (gamma/beta - 2) (s).
    pub a5: f64,
    /// a6 = (1 - gamma) dt (s).
    pub a6: f64,
    /// a7 = gamma dt (s).
    pub a7: f64,
}

impl Newmark {
    /// Constants for the configured solver.
    pub fn new(p: &SolverParams) -> Newmark {
        let (dt, b, g) = (p.dt, p.beta, p.gamma);
        Newmark {
            dt,
            a0: 1.0 / (b * dt * dt),
            a1: g / (b * dt),
            a2: 1.0 / (b * dt),
            a3: 1.0 / (2.0 * b) - 1.0,
            a4: g / b - 1.0,
            a5: dt / 2.0 * (g / b - 2.0),
            a6: (1.0 - g) * dt,
            a7: g * dt,
        }
    }

    /// The predictor of Eq. 16-17 with a zero increment: from (u, v, a) at t, the trial
    /// (u, v, a) at t + dt. Returns (u_trial, v_trial, a_trial).
    #[inline]
    pub fn predict(&self, u: f64, v: f64, a: f64) -> (f64, f64, f64) {
        let a_new = -self.a2 * v - self.a3 * a;
        (u, v + self.a6 * a + self.a7 * a_new, a_new)
    }

    /// The predictor with a displacement increment `d` guessed: the zero-increment trial
    /// corrected by d as the iteration would (u += d, v += a1 d, a += a0 d, Eq. 19-20).
    #[inline]
    pub fn predict_with(&self, u: f64, v: f64, a: f64, d: f64) -> (f64, f64, f64) {
        let (u1, v1, a1) = self.predict(u, v, a);
        (u1 + d, v1 + self.a1 * d, a1 + self.a0 * d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;

    /// With a zero increment the predicted velocity equals -a4 v - a5 a, the i = 1 branch of
    /// Eq. 21: the residual formulation reproduces the paper's effective internal force.
    #[test]
    fn predictor_matches_eq21_first_iteration() {
        let nm = Newmark::new(&Params::resonance().solver);
        let (v, a) = (0.3, -1.7);
        let (_, vp, ap) = nm.predict(0.0, v, a);
        assert!((vp - (-nm.a4 * v - nm.a5 * a)).abs() < 1e-12);
        assert!((ap - (-nm.a2 * v - nm.a3 * a)).abs() < 1e-9);
    }
}
