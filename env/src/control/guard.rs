//! The gap guard's design (`control.guard = band`, `docs/model.md` 5.16): a supervisory layer
//! between any law (or RL action) and the coil amplifier that pushes a magnet's gap back from
//! the edges of the gap band [`GAP_BAND`] when the law would take it out. Its runtime (the
//! per-vehicle reference in the stepper) is `simulation/guard.rs`.
//!
//! - **Prediction.** From the sensed gap deviation dh = h - h0 and its rate dh' (what every EMS
//!   magnet measures), the deviation T_g ahead on a straight line, dh_p = dh + T_g dh'
//!   (`control.guard_horizon` = T_g).
//! - **What it commands: flux, not voltage.** Every law of the project closes an inner loop on
//!   the flux error e = gamma0 - i/h (Eq. 9: Kp e' + Ki e in V'; `lqr`'s ke e), and that loop
//!   rejects a voltage added beside it (measured: under the comfort `lqr` design a correction
//!   of the whole amplifier range moved the gap by under 1e-3 h0). The guard therefore shifts
//!   the loop's reference: the law regulates e - e_g in place of e. Zero while |dh_p| <
//!   (0.7 - m) h0 (m = `control.guard_margin`); beyond, e_g = -gamma0 (dh_p -+ (0.7 - m) h0) /
//!   (m h0), within [-2 gamma0, gamma0]: at the band's edge the flux reference is twice the
//!   static flux (four times the static force) for a gap too large, zero (no force) for a gap
//!   too small. In the law's velocity form a change de_g of the reference is a voltage step
//!   -G_c de_g (G_c the law's gain on e') and a rate -G_k e_g (G_k its gain on e, Ki for the PI
//!   laws, 0 for `lqr`).
//! - **What it leaves alone.** e_g is a function of the sensed gap (no state of its own, so no
//!   windup); the amplifier limit acts after it, so the voltage stays within +-V_max wherever
//!   it acts. A passage whose predicted gap never leaves the inner band is bit for bit the
//!   passage without the guard.

use crate::outcome::GAP_BAND;
use crate::params::{GuardMode, Params, VehicleModel};

/// The gap guard of one configuration (thresholds in m of gap deviation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardDesign {
    /// Horizon T_g of the prediction dh + T_g dh' (s), `control.guard_horizon`.
    pub horizon: f64,
    /// The predicted gap deviation (m) beyond which the guard acts: (0.7 - m) h0.
    pub engage: f64,
    /// Its gain gamma0 / (m h0) (A/m^2): the flux reference per metre of predicted excess.
    pub gain: f64,
    /// The range of e_g (A/m): [-2 gamma0, gamma0].
    pub range: (f64, f64),
}

impl GuardDesign {
    /// The guard configured by `p` (validated), `None` for `control.guard = none` or a vehicle
    /// without a gap.
    pub fn of(p: &Params) -> Option<GuardDesign> {
        if p.control.guard == GuardMode::None || p.vehicle.model != VehicleModel::Maglev {
            return None;
        }
        let h0 = p.vehicle.h0;
        let m = p.control.guard_margin;
        let gamma0 = p.vehicle.i0 / h0;
        Some(GuardDesign {
            horizon: p.control.guard_horizon,
            engage: (GAP_BAND.half_width() - m) * h0,
            gain: gamma0 / (m * h0),
            range: (-2.0 * gamma0, gamma0),
        })
    }

    /// The flux reference e_g (A/m) for a gap deviation `dh` = h - h0 (m) with rate `dh_rate`
    /// (m/s): 0 inside the inner band, else -gamma0 times the predicted excess over m h0
    /// (negative, more flux, when the gap is too large), within [-2 gamma0, gamma0]; 0 for a
    /// non-finite gap (the run fails on it).
    #[inline]
    pub fn flux(&self, dh: f64, dh_rate: f64) -> f64 {
        let predicted = dh + self.horizon * dh_rate;
        let excess = if predicted > self.engage {
            predicted - self.engage
        } else if predicted < -self.engage {
            predicted + self.engage
        } else {
            return 0.0;
        };
        // A larger gap asks for more flux: a negative flux error.
        (-self.gain * excess).clamp(self.range.0, self.range.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default margin: nothing inside a predicted deviation of (0.7 - m) h0, the flux
    /// reference -gamma0 / +gamma0 at the band's edges (the sign that pulls the gap back), the
    /// range's ends beyond; none without the guard.
    #[test]
    fn reference_is_zero_inside_and_doubles_or_zeroes_the_flux_at_the_edge() {
        let mut p = Params::resonance();
        assert!(GuardDesign::of(&p).is_none());
        p.control.guard = GuardMode::Band;
        let g = GuardDesign::of(&p).unwrap();
        let (h0, gamma0) = (p.vehicle.h0, p.vehicle.i0 / p.vehicle.h0);
        let m = p.control.guard_margin;
        let inner = (0.7 - m) * h0;
        assert!((g.engage - inner).abs() < 1e-15);
        assert_eq!(g.flux(0.99 * inner, 0.0), 0.0);
        assert_eq!(g.flux(-0.99 * inner, 0.0), 0.0);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
        assert!(close(g.flux(0.7 * h0, 0.0), -gamma0));
        assert!(close(g.flux(-0.7 * h0, 0.0), gamma0));
        // The prediction counts: inside but moving out by m h0 within the horizon.
        let rate = m * h0 / g.horizon;
        assert!(g.flux(0.99 * inner, rate) < 0.0 && g.flux(0.99 * inner, -rate) == 0.0);
        assert_eq!(g.flux(10.0 * h0, 0.0), -2.0 * gamma0);
        assert_eq!(g.flux(-10.0 * h0, 0.0), gamma0);
        assert_eq!(g.flux(f64::NAN, 0.0), 0.0);
    }
}
