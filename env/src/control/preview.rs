//! Preview for the `lqr` law (`control.preview`, `docs/model.md` 5.13): the optimal
//! feed-forward of the rail ahead, from the vehicle ahead (`train`) or a surveyed map (`map`).
//!
//! **The law.** For the design model x' = A x + B dV + E w of `docs/model.md` 5.9 (w = rho',
//! the rail rate under the magnet) and its cost J = int (x^T Q x + R dV^2) dt, the control that
//! minimises J when w is known ahead is (the costate lambda = P x + xi of the Hamiltonian, with
//! xi' = -A_cl^T xi - P E w and xi -> 0 ahead of what is known)
//!
//! ```text
//!   dV(t) = -K x(t) + int_0^T_p g(s) w(t + s) ds,   g(s) = -R^-1 B^T exp(A_cl^T s) P E
//! ```
//!
//! with K = R^-1 B^T P the `lqr` gain, A_cl = A - B K, and P the stabilising Riccati solution:
//! the feedback is unchanged and the preview adds a feed-forward voltage V_ff (V), a weighted
//! sum of the rail rate over the horizon T_p. g decays with the closed loop's roots, so a
//! horizon a few of its time constants long is as good as an infinite one.
//!
//! **Discretisation.** The integral is the trapezoid rule on the stepper's points: V_ff(t_n) =
//! sum_i c_i w_i, c_i = g(s_i) dt (halved at both ends of the grid), and its rate
//! V_ff' = sum_i c_i w_i' enters the e-row of the velocity form (`docs/model.md` 5.5) as the
//! law's other terms do. `map`: s_j = j dt, j = 0..J, J = floor(T_p / dt), the samples
//! w = -v r'(x), w' = -v^2 r''(x) of the profile (zero past its end). `train`: vehicle k at
//! t_(n+1) uses what vehicle k - 1 sensed at its committed steps m <= n, rho = y1 - dh (the
//! rail under it, the span's deflection included) at x_(k-1)(t_m) = x_k(t_(n+1)) + v s with
//! s = d / v - (n + 1 - m) dt: the lags i = n - m with 0 <= s_i <= T_p; the lead vehicle has no
//! preview. Before t = 0 the vehicle ahead rode the rigid approach, so its record there is the
//! profile.

use super::lqr::{DesignModel, Weights};
use crate::params::{ConfigError, Params, PreviewSource};
use crate::vehicle::Vehicle;
use nalgebra::{DMatrix, DVector};

/// The preview feed-forward of a configuration: the weights over its grid.
#[derive(Debug, Clone, PartialEq)]
pub struct PreviewPlan {
    /// Where the rail ahead comes from (`train` or `map`).
    pub source: PreviewSource,
    /// The quadrature weights c_i (V per m/s of rail rate): `map`, c_j at s_j = j dt for
    /// j = 0..J; `train`, c_i at lag i (s_i = d / v - (i + 1) dt), zero for the lags outside
    /// the horizon.
    pub weights: Vec<f64>,
    /// The horizon covered (s): T_p, or for `train` the part of it the spacing allows.
    pub horizon: f64,
}

impl PreviewPlan {
    /// The plan configured by `p` (validated), `None` without preview; an error naming the
    /// weights when the `lqr` design has no solution.
    pub fn of(p: &Params) -> Result<Option<PreviewPlan>, ConfigError> {
        let c = &p.control;
        // With MPC on, the rail ahead is the MPC's (`docs/model.md` 5.14): no feed-forward.
        if c.preview == PreviewSource::None || c.mpc_horizon > 0.0 {
            return Ok(None);
        }
        let kernel = Kernel::of(p)?;
        let dt = p.solver.dt;
        let horizon = c.preview_horizon;
        let plan = match c.preview {
            PreviewSource::Map => {
                let j = (horizon / dt + 1e-9).floor() as usize;
                let s: Vec<f64> = (0..=j).map(|i| i as f64 * dt).collect();
                PreviewPlan {
                    source: c.preview,
                    weights: trapezoid(&kernel.at(&s), dt),
                    horizon: j as f64 * dt,
                }
            }
            PreviewSource::Train => {
                // s_i = d / v - (i + 1) dt for the lags i = 0..=last (s_last >= 0), those with
                // s_i <= T_p used.
                let lead = p.train.spacing / p.speed();
                let last = ((lead / dt - 1.0) + 1e-9).floor().max(0.0) as usize;
                let s: Vec<f64> = (0..=last).map(|i| lead - (i + 1) as f64 * dt).collect();
                let used: Vec<usize> = (0..=last)
                    .filter(|&i| s[i] >= 0.0 && s[i] <= horizon + 1e-12)
                    .collect();
                let mut weights = vec![0.0; last + 1];
                if let (Some(&first), Some(&end)) = (used.first(), used.last()) {
                    // The used lags run from the farthest point (first) back to the nearest.
                    let gains = kernel.at(&s[first..=end]);
                    weights[first..=end].copy_from_slice(&trapezoid(&gains, dt));
                }
                let horizon = used.first().map_or(0.0, |&i| s[i]);
                PreviewPlan {
                    source: c.preview,
                    weights,
                    horizon,
                }
            }
            PreviewSource::None => unreachable!("returned above"),
        };
        Ok(Some(plan))
    }

    /// The samples each vehicle keeps: J + 1 (`map`) or the lags 0..=last (`train`).
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Whether the grid is empty (never: the plan has at least one point).
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }
}

/// Trapezoid weights of samples `g` spaced `dt`: g dt, halved at both ends (a single point
/// gets nothing: an interval of zero length).
fn trapezoid(g: &[f64], dt: f64) -> Vec<f64> {
    let n = g.len();
    g.iter()
        .enumerate()
        .map(|(i, x)| {
            if n < 2 {
                0.0
            } else if i == 0 || i == n - 1 {
                0.5 * x * dt
            } else {
                x * dt
            }
        })
        .collect()
}

/// The preview kernel g(s) = -R^-1 B^T exp(A_cl^T s) P E of an `lqr` design (V per m/s of
/// rail rate, per s of horizon).
#[derive(Debug, Clone)]
pub struct Kernel {
    /// A_cl^T (1/s).
    acl_t: DMatrix<f64>,
    /// P E (physical units).
    pe: DVector<f64>,
    /// -R^-1 B^T (the row that maps the costate to the voltage).
    out: DVector<f64>,
}

impl Kernel {
    /// The kernel of the `lqr` design configured in `p`.
    pub fn of(p: &Params) -> Result<Kernel, ConfigError> {
        let model = DesignModel::new(&Vehicle::new(p), &Weights::of(p));
        Kernel::new(&model).ok_or_else(|| {
            ConfigError::new(
                "control.lqr_body_weight",
                p.control.lqr_body_weight,
                "weights for which the lqr Riccati equation has a stabilising solution",
            )
        })
    }

    /// The kernel of the design model `m`; `None` when its Riccati equation has no solution.
    pub fn new(m: &DesignModel) -> Option<Kernel> {
        let (k, sol) = m.solve().ok()?;
        let p = m.physical_riccati(&sol);
        let pe = (&p * &m.rail).column(0).into_owned();
        let out = (-(m.b.transpose() / m.r[(0, 0)])).row(0).transpose();
        Some(Kernel {
            acl_t: m.closed_loop(&k).transpose(),
            pe,
            out,
        })
    }

    /// g at the equally spaced points `s` (s), increasing or decreasing: one matrix
    /// exponential for the nearest point and one for the spacing, then forward in s only
    /// (exp(A_cl^T ds) contracts; stepping backward would amplify round-off by
    /// exp(|Re lambda| T_p)).
    pub fn at(&self, s: &[f64]) -> Vec<f64> {
        let decreasing = s.len() > 1 && s[1] < s[0];
        let ordered: Vec<f64> = if decreasing {
            s.iter().rev().copied().collect()
        } else {
            s.to_vec()
        };
        let Some(&s0) = ordered.first() else {
            return Vec::new();
        };
        let mut y = (&self.acl_t * s0).exp() * &self.pe;
        let step = (ordered.len() > 1).then(|| (&self.acl_t * (ordered[1] - s0)).exp());
        let mut g = Vec::with_capacity(s.len());
        for i in 0..ordered.len() {
            if let (true, Some(step)) = (i > 0, &step) {
                y = step * &y;
            }
            g.push(self.out.dot(&y));
        }
        if decreasing {
            g.reverse();
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::lqr::tests::lqr;
    use crate::control::lqr::STATES;
    use crate::params::ControlLaw;

    /// The closed loop of the design model driven by the rail rate `w` (m/s, a function of t)
    /// with dV = -K x + alpha u_ff(t), integrated by RK4 at h = 0.5 ms over (0, 8 s) (an
    /// integrator independent of the stepper's Newmark rule); returns the cost
    /// J = int (x^T Q x + R dV^2) dt (Simpson on each step). u_ff(t) = sum_j c_j w(t + j dt)
    /// with the plan's map weights, tabulated at the RK4 stages once for all alphas.
    fn costs(
        m: &DesignModel,
        plan: &[f64],
        dt: f64,
        alphas: &[f64],
        w: &dyn Fn(f64) -> f64,
    ) -> Vec<f64> {
        let (k, _) = m.solve().unwrap();
        let acl = m.closed_loop(&k);
        let h = 5e-4;
        let n = (8.0 / h) as usize;
        let half = |i: usize| i as f64 * h / 2.0;
        let w_at: Vec<f64> = (0..=2 * n).map(|i| w(half(i))).collect();
        let ff: Vec<f64> = (0..=2 * n)
            .map(|i| {
                plan.iter()
                    .enumerate()
                    .map(|(j, c)| c * w(half(i) + j as f64 * dt))
                    .sum()
            })
            .collect();
        alphas
            .iter()
            .map(|&alpha| {
                // Stage index i: t = i h / 2.
                let f = |i: usize, x: &DVector<f64>| -> DVector<f64> {
                    &acl * x + m.b.column(0) * (alpha * ff[i]) + m.rail.column(0) * w_at[i]
                };
                let running = |i: usize, x: &DVector<f64>| -> f64 {
                    let u = -(&k * x)[(0, 0)] + alpha * ff[i];
                    (x.transpose() * &m.q * x)[(0, 0)] + m.r[(0, 0)] * u * u
                };
                let mut x = DVector::zeros(STATES);
                let mut j = 0.0;
                for s in 0..n {
                    let i = 2 * s;
                    let k1 = f(i, &x);
                    let k2 = f(i + 1, &(&x + &k1 * (h / 2.0)));
                    let k3 = f(i + 1, &(&x + &k2 * (h / 2.0)));
                    let k4 = f(i + 2, &(&x + &k3 * h));
                    let x_next = &x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
                    let mid = (&x + &x_next) * 0.5;
                    j += h / 6.0
                        * (running(i, &x) + 4.0 * running(i + 1, &mid) + running(i + 2, &x_next));
                    x = x_next;
                }
                j
            })
            .collect()
    }

    /// The feed-forward is the optimal one: on the design model driven by a rail-rate pulse,
    /// the cost J(alpha) of dV = -K x + alpha V_ff is a parabola in alpha (the system is
    /// linear), and its minimum, found from three runs, lies at alpha = 1 within 0.1 % (the
    /// trapezoid rule at dt and the RK4 integration; measured 1e-5..2e-5). The horizon is
    /// 2.5 s: the soft designs' kernels keep 10 % of their weight beyond 1 s (the car body's
    /// slow roots, near -1 rad/s), and a truncated kernel is optimal only for a rail known no
    /// further (alpha* = 0.95 at T_p = 0.5 s for q_a = 1e9). J(1) is
    /// below J(0), the feedback alone, by a margin: the preview is worth having. An error of
    /// sign, of the factor R^-1 B^T or of the transpose in exp(A_cl^T s) moves alpha* far from
    /// 1 or below 0. For two designs, a soft (q_a = 1e9) and the default (q_a = 1e5).
    #[test]
    fn the_feed_forward_minimises_the_lqr_cost() {
        for body in [1e5, 1e9] {
            let mut p = lqr(body);
            p.control.preview = PreviewSource::Map;
            p.control.preview_horizon = 2.5;
            let plan = PreviewPlan::of(&p).unwrap().unwrap();
            let m = DesignModel::new(&Vehicle::new(&p), &Weights::of(&p));
            // A rail-rate pulse: a smooth dip of the rail 2 mm deep over 0.2 s, at 0.5 s.
            let w = |t: f64| -> f64 {
                let tau = (t - 0.5) / 0.05;
                -0.002 * tau / 0.05 * (-0.5 * tau * tau).exp()
            };
            let dt = p.solver.dt;
            let j = costs(&m, &plan.weights, dt, &[0.0, 1.0, 2.0], &w);
            // J(a) = c0 + c1 a + c2 a^2 through the three points.
            let c2 = (j[2] - 2.0 * j[1] + j[0]) / 2.0;
            let c1 = j[1] - j[0] - c2;
            let alpha = -c1 / (2.0 * c2);
            eprintln!(
                "q_a = {body:e}: J(0) = {:.4e}, J(1) = {:.4e}, alpha* = {alpha:.5}",
                j[0], j[1]
            );
            assert!((alpha - 1.0).abs() < 1e-3, "q_a = {body}: alpha* = {alpha}");
            assert!(j[1] < 0.9 * j[0], "q_a = {body}: {j:?}");
        }
    }

    /// The `train` grid: the lags whose point s_i = d / v - (i + 1) dt lies in [0, T_p] carry
    /// the kernel's trapezoid weights, the others zero; the horizon is the farthest point used,
    /// and a horizon beyond the spacing uses every lag. The `map` grid: T_p / dt + 1 points.
    #[test]
    fn preview_grids() {
        let mut p = lqr(1e7);
        p.control.preview = PreviewSource::Train;
        p.control.preview_horizon = 0.1;
        let dt = p.solver.dt;
        let lead = p.train.spacing / p.speed();
        let plan = PreviewPlan::of(&p).unwrap().unwrap();
        let last = plan.len() - 1;
        assert!(lead - (last + 1) as f64 * dt >= -1e-12);
        assert!(lead - (last + 2) as f64 * dt < 0.0);
        let used: Vec<usize> = (0..plan.len())
            .filter(|&i| plan.weights[i] != 0.0)
            .collect();
        let s = |i: usize| lead - (i + 1) as f64 * dt;
        assert!(
            s(used[0]) <= 0.1 + 1e-12 && s(used[0] - 1) > 0.1,
            "{used:?}"
        );
        assert_eq!(*used.last().unwrap(), last);
        assert!((plan.horizon - s(used[0])).abs() < 1e-12);
        p.control.preview_horizon = 10.0;
        let all = PreviewPlan::of(&p).unwrap().unwrap();
        assert!(all.weights.iter().all(|c| *c != 0.0));
        p.control.preview = PreviewSource::Map;
        p.control.preview_horizon = 0.25;
        let map = PreviewPlan::of(&p).unwrap().unwrap();
        assert_eq!(map.len(), (0.25 / dt).round() as usize + 1);
        p.control.preview = PreviewSource::None;
        assert!(PreviewPlan::of(&p).unwrap().is_none());
    }

    /// Preview is for the `lqr` law only: on another law it is refused with the field named.
    #[test]
    fn preview_needs_the_lqr_law() {
        let mut p = Params::resonance();
        p.control.preview = PreviewSource::Train;
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, "control.preview");
        p.control.law = ControlLaw::Lqr;
        p.validate().unwrap();
        p.control.preview_horizon = -1.0;
        assert_eq!(p.validate().unwrap_err().field, "control.preview_horizon");
    }
}
