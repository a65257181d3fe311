//! The `lqr` reference law: full-state LQR feedback on the linearised vehicle (`docs/model.md`
//! 5.9): the design model, the weights, the design (a Riccati solve by [`crate::linalg::care`])
//! and the law's rows in the vehicle's matrices.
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
//! **Solve.** The Riccati equation is solved in scaled coordinates (each state by its natural
//! size: h0, h0 / T, ...) by [`crate::linalg::care`] (sign function, Newton-Kleinman
//! refinement, residual check). Failure is a [`ConfigError`] naming the weights, never a panic
//! or a NaN.

use super::equations::velocity_form;
use super::OuterGains;
use crate::linalg::{care, lyapunov, max_real_part, CareError, CareSolution};
use crate::params::{ConfigError, Params, VehicleModel};
use crate::vehicle::{Mat3, Vehicle};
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

    /// The Riccati solution P in physical units, P = D^-1 P_s D^-1, from the scaled solution
    /// of [`DesignModel::solve`] (x = D x_s): the cost-to-go x^T P x of the law.
    pub fn physical_riccati(&self, sol: &CareSolution) -> DMatrix<f64> {
        let d_inv = DMatrix::from_diagonal(&DVector::from_iterator(
            STATES,
            self.scale.iter().map(|s| 1.0 / s),
        ));
        &d_inv * &sol.p * &d_inv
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

/// The outer gains of the `lqr` law configured in `p`: those of its [`design`]. A validated
/// configuration has a solvable design ([`super::check`]); an unvalidated unsolvable one gets
/// no feedback at all (the open coil), never NaN.
pub fn outer_gains(p: &Params) -> OuterGains {
    design(p).map(|d| d.outer_gains()).unwrap_or_default()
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

/// The vehicle's matrices under the `lqr` law V = kI int dh_f dt + kg dh_f + ks (y2 - y1) +
/// kv y1' + kw y2' + ke e (`docs/model.md` 5.9), outer gains `g`: its rate V' adds kv y1'' +
/// kw y2'' to the e-row of [m_v], kg y1' + ks (y2' - y1') + ke e' to [c_v] and kI y1 to [k_v]
/// (the rail's part of dh_f is in the pseudo-force, as for `ems`). Kp and Ki are not used.
pub fn matrices(vehicle: &Vehicle, g: &OuterGains) -> (Mat3, Mat3, Mat3) {
    let law = OuterGains {
        kd: 0.0,
        ka: 0.0,
        kb: 0.0,
        ..*g
    };
    let (mut m, mut c, k) = velocity_form(vehicle, g.ke, 0.0, &law);
    if vehicle.model == VehicleModel::Maglev {
        m[2][1] += g.kw;
        c[2][0] -= g.ks;
        c[2][1] += g.ks;
    }
    (m, c, k)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::control::stability::stability;
    use crate::control::{self, Controller};
    use crate::linalg::care_residual;
    use crate::params::ControlLaw;

    /// `resonance` under `lqr` with the car-body weight `body` (the other tests' design too).
    pub(crate) fn lqr(body: f64) -> Params {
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
        let (outer, matrices) = (c.outer, control::matrices(&vehicle, &c));
        c.set_pi(&vehicle, 3.0, 9.0);
        assert_eq!((c.kp, c.ki), (3.0, 9.0));
        assert_eq!(c.outer, outer);
        assert_eq!(control::matrices(&vehicle, &c), matrices);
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
