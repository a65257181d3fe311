//! The vehicle's equations of motion under a law, in the velocity form (Eq. 10-12,
//! `docs/model.md` 4-5): the linear matrices [m_v], [c_v], [k_v] with the law's terms in the
//! e-row, and the pseudo-forces {f_vk} of Eq. 12e with the law's rail terms. Every law writes
//! its rows through [`velocity_form`] (the `lqr` law adds its own, [`super::lqr::matrices`]);
//! the passive models (`sprung-mass`, `moving-force`) have no law terms.

use super::OuterGains;
use crate::guideway::Contact;
use crate::params::VehicleModel;
use crate::vehicle::{identity, Mat3, Vehicle};

/// The linear mass, damping and stiffness matrices [m_v], [c_v], [k_v] (Eq. 12a-d) of `v` with
/// the PI gains (kp, ki) and the outer gains `g`, the linear part R0 h0 of the pseudo-force
/// R0 h e' moved to the left (`docs/model.md`, "Vehicle equations as implemented"). The e-row is the
/// differentiated coil equation with the law's rate V' = Kp e' + Ki e + kg y1' + kd y1'' +
/// kv y1'' + ka a1' + kb y2' + kI y1 and the rail terms (in the pseudo-force), where the
/// magnet row differentiated once gives m1 a1' = -cv (y1'' - y2'') - kv (y1' - y2') +
/// (2 p0 / gamma0) (1 - e / gamma0) e' (`docs/model.md` 4-5).
pub fn velocity_form(v: &Vehicle, kp: f64, ki: f64, g: &OuterGains) -> (Mat3, Mat3, Mat3) {
    match v.model {
        VehicleModel::Maglev => {
            let acc = g.ka / v.m1;
            let force_per_flux = 2.0 * v.p0 / v.gamma0;
            let m = [
                [v.m1, 0.0, 0.0],
                [0.0, v.m2, 0.0],
                [g.kd + g.kv - acc * v.cv, acc * v.cv, v.inductance],
            ];
            let c = [
                [v.cv, -v.cv, 0.0],
                [-v.cv, v.cv, 0.0],
                [
                    g.kg - v.r0 * v.gamma0 - acc * v.kv,
                    g.kb + acc * v.kv,
                    kp + v.r0 * v.h0 + acc * force_per_flux,
                ],
            ];
            let k = [
                [v.kv, -v.kv, -force_per_flux],
                [-v.kv, v.kv, 0.0],
                [g.ki_gap, 0.0, ki],
            ];
            (m, c, k)
        }
        VehicleModel::SprungMass => (
            [[1.0, 0.0, 0.0], [0.0, v.m2, 0.0], [0.0, 0.0, 1.0]],
            [[0.0; 3], [0.0, v.cv, 0.0], [0.0; 3]],
            [[1.0, 0.0, 0.0], [0.0, v.kv, 0.0], [0.0, 0.0, 1.0]],
        ),
        VehicleModel::MovingForce => (identity(), [[0.0; 3]; 3], identity()),
    }
}

/// The pseudo-forces {f_vk} of Eq. 12e (as implemented, `docs/model.md` 4-5): the nonlinear
/// and rail-driven right-hand side of vehicle k's equations at displacement `u` and velocity
/// `ud` over the rail `c`. `g` are the outer gains in force (all zero for a coil at its
/// voltage limit, whose e-row is the open coil); `filtered` is the rail filter's state
/// (rho_f, rho_f', rho_f'') when the law acts on the filtered rail (`docs/model.md` 5.4),
/// `None` for the measured gap and for an open coil. `feedforward_rate` is the rate V_ff' (V/s)
/// of a feed-forward voltage added to the law's (the `lqr` preview, `docs/model.md` 5.13; zero
/// otherwise and for an open coil): the e-row carries the law's V' on its left, so V_ff' enters
/// the pseudo-force as -V_ff'.
#[inline]
pub fn pseudo_force(
    v: &Vehicle,
    (u, ud): (&[f64; 3], &[f64; 3]),
    c: &Contact,
    g: &OuterGains,
    filtered: Option<&[f64; 3]>,
    feedforward_rate: f64,
) -> [f64; 3] {
    match v.model {
        VehicleModel::Maglev => {
            let (y1, e) = (u[0], u[2]);
            let (y1d, ed) = (ud[0], ud[2]);
            let gap_dev = y1 - c.u + c.r;
            let gap_rate = y1d - c.u_rate + c.r_rate;
            let f1 = -v.p0 * (e * v.inv_gamma0).powi(2);
            let coil = -v.r0 * (gap_dev * ed + gap_rate * e);
            let mut f3 = match filtered {
                // The law on the filtered rail rho_f: its terms kg rho_f' + kd rho_f''
                // + kI rho_f; the coil's own back-emf sees the true gap.
                Some(r) => {
                    v.r0 * v.gamma0 * (c.r_rate - c.u_rate)
                        + g.kg * r[1]
                        + g.kd * r[2]
                        + g.ki_gap * r[0]
                        + coil
                }
                None => {
                    (v.r0 * v.gamma0 - g.kg) * (c.r_rate - c.u_rate)
                        - g.kd * (c.r_acc - c.u_acc)
                        - g.ki_gap * (c.r - c.u)
                        + coil
                }
            };
            if g.ka != 0.0 {
                f3 += g.ka * v.flux_acceleration * e * ed;
            }
            if feedforward_rate != 0.0 {
                f3 -= feedforward_rate;
            }
            [f1, 0.0, f3]
        }
        VehicleModel::SprungMass => {
            let (w, w_rate) = (c.u - c.r, c.u_rate - c.r_rate);
            [0.0, v.kv * w + v.cv * w_rate, 0.0]
        }
        VehicleModel::MovingForce => [0.0; 3],
    }
}
