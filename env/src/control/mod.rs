//! The control laws, one file each, and what they share: the outer gains, the [`Controller`]
//! in force, the dispatch of the vehicle's matrices by law, and the linearised stability report.
//!
//! Every law is written in the paper's differentiated (velocity) form, Eq. 10: the coil
//! equation Gamma0 d(i/h)/dt + R0 i = V (Eq. 7) is differentiated once, so the control voltage
//! V never appears as a state and a change of gains between steps cannot make it jump
//! (bumpless transfer). With h = h0 + y1 - u_d(x_k) + r(x_k), dh = h - h0:
//! - [`paper`] (Eq. 9): V = Kp e + Ki int e dt, giving
//!   Gamma0 e'' + Kp e' + Ki e = R0 gamma0 h' - R0 (h e' + h' e);
//! - [`gap_feedback`]: V = Kp e + Ki int e dt + kg dh + kd h';
//! - [`ems`] (the default): V = Kp e + Ki int e dt + kg dh_f + kd dh_f' + kv y1' + ka y1'' +
//!   kI int (dh_f + beta y2') dt, with y1', y1'' the magnet's absolute velocity and
//!   acceleration (an accelerometer), y2' the car body's absolute velocity, dh_f = y1 - rho_f
//!   the gap to the low-passed rail position (`docs/model.md` 5.4), and the outer gains placed
//!   from (Kp, Ki) by [`ems::ems_gains`] (`docs/model.md` 5.3);
//! - [`lqr`]: full-state LQR feedback designed on the linearised vehicle (`docs/model.md` 5.9),
//!   with the optimal feed-forward of the rail ahead when `control.preview` is on ([`preview`],
//!   `docs/model.md` 5.13).
//!
//! [`equations`] writes the vehicle's matrices and pseudo-forces with a law's terms;
//! [`stability`] analyses the linearised closed loop. A new law is one new file here plus one
//! arm in each `match` of this file (and its [`ControlLaw`] variant).
//!
//! The coil amplifier clips V to [-V_max, V_max] ([`Controller::v_max`]); the stepper handles
//! the clipping (`docs/model.md` 5.6).

use crate::params::{ConfigError, ControlLaw, Params, VehicleModel};
use crate::vehicle::{Mat3, Vehicle};
use serde::Serialize;

pub mod ems;
pub mod equations;
pub mod gains;
pub mod gap_feedback;
pub mod guard;
pub mod lqr;
pub mod mpc;
pub mod paper;
pub mod preview;
pub mod stability;

use ems::EmsRule;
use equations::velocity_form;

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
        // Per law: the outer gains it starts with, its `ems` rule, whether it acts on the
        // filtered rail.
        let (outer, rule, filtered_rail) = match c.law {
            ControlLaw::Paper => (paper::outer_gains(), None, false),
            ControlLaw::GapFeedback => (gap_feedback::outer_gains(p), None, false),
            ControlLaw::Ems => (OuterGains::default(), Some(EmsRule::of(p)), true),
            ControlLaw::Lqr => (lqr::outer_gains(p), None, true),
        };
        let mut controller = Controller {
            law: c.law,
            kp: p.kp(),
            ki: c.ki,
            outer,
            v_max: c.v_max,
            rule,
            bandwidth: 0.0,
            track_wavelength: if filtered_rail {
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
            (self.outer, self.bandwidth) = ems::ems_gains(vehicle, &rule, kp, ki);
        }
    }
}

/// The linear mass, damping and stiffness matrices [m_v], [c_v], [k_v] (Eq. 12a-d) of `vehicle`
/// with the terms of `control`'s law ([`equations::velocity_form`]; `lqr` adds its own rows,
/// [`lqr::matrices`]).
pub fn matrices(vehicle: &Vehicle, control: &Controller) -> (Mat3, Mat3, Mat3) {
    match control.law {
        ControlLaw::Paper | ControlLaw::GapFeedback | ControlLaw::Ems => {
            velocity_form(vehicle, control.kp, control.ki, &control.outer)
        }
        ControlLaw::Lqr => lqr::matrices(vehicle, &control.outer),
    }
}

/// The matrices of the coil at its voltage limit: V' = 0, no control terms
/// (`docs/model.md` 5.6).
pub fn saturated_matrices(vehicle: &Vehicle) -> (Mat3, Mat3, Mat3) {
    velocity_form(vehicle, 0.0, 0.0, &OuterGains::default())
}

/// Whether the law configured by `p` (validated) can be built: the `lqr` design of a `maglev`
/// vehicle must have a stabilising Riccati solution ([`lqr::design`]); the other laws have
/// nothing to solve. The model ([`crate::simulation::Model`]) checks it after
/// [`Params::validate`].
pub fn check(p: &Params) -> Result<(), ConfigError> {
    if p.control.law == ControlLaw::Lqr && p.vehicle.model == VehicleModel::Maglev {
        lqr::design(p)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulation::Model;

    /// A field-valid `lqr` configuration whose design has no solution (R0 = 0: the input
    /// weight 1 / (R0 i0)^2 is not finite) is refused by [`check`] and so by the model, with the
    /// error naming the weights; the other laws have nothing to check.
    #[test]
    fn unsolvable_lqr_design_is_refused_by_the_model() {
        let mut p = Params::resonance();
        p.vehicle.r0 = 0.0;
        p.control.law = ControlLaw::Lqr;
        p.validate().unwrap();
        let e = check(&p).unwrap_err();
        assert_eq!(e.field, "control.lqr_body_weight");
        assert_eq!(Model::new(&p).unwrap_err(), e);
        p.control.law = ControlLaw::Ems;
        check(&p).unwrap();
    }
}
