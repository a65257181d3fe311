//! The vehicle models and their constants (Eq. 4-8): masses, suspension, magnet and coil, the
//! degrees of freedom, the forces on the guideway, and the 3x3 helpers of the vehicle matrices.
//!
//! Every vehicle carries three degrees of freedom u = (y1, y2, e), displacements positive
//! downward from static equilibrium (Eq. 4) and e = gamma0 - i/h the flux error (Eq. 9).
//! The models that need fewer dofs keep the unused ones on the trivial equation u'' + u = 0
//! from rest, so one solver path serves all three:
//! - `maglev`: all three (Eq. 11-12; the equations with the law in force are
//!   [`crate::control::equations`]);
//! - `sprung-mass`: only y2 (the car body on kv, cv over the guideway surface);
//! - `moving-force`: none (a constant force p0).

use crate::params::{Params, VehicleModel};

/// A 3x3 matrix, row major.
pub type Mat3 = [[f64; 3]; 3];

/// One vehicle's degrees of freedom u = (y1 (m), y2 (m), e (A/m)), positive downward from
/// static equilibrium (Eq. 4, 9), with their first and second time derivatives.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Dofs {
    /// (y1, y2, e) (m, m, A/m).
    pub u: [f64; 3],
    /// (y1', y2', e') (m/s, m/s, A/(m s)).
    pub ud: [f64; 3],
    /// (y1'', y2'', e'') (m/s^2, m/s^2, A/(m s^2)).
    pub udd: [f64; 3],
}

/// Constants of one (identical) vehicle, derived from the configuration.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// Vehicle model.
    pub model: VehicleModel,
    /// Magnet mass m1 (kg).
    pub m1: f64,
    /// Car-body mass m2 (kg).
    pub m2: f64,
    /// Suspension damping cv (N s/m).
    pub cv: f64,
    /// Suspension stiffness kv (N/m).
    pub kv: f64,
    /// Nominal gap h0 (m).
    pub h0: f64,
    /// Nominal current i0 (A).
    pub i0: f64,
    /// Coil resistance R0 (ohm).
    pub r0: f64,
    /// Static load p0 (N), Eq. 6.
    pub p0: f64,
    /// Nominal flux variable gamma0 = i0 / h0 (A/m), Eq. 8.
    pub gamma0: f64,
    /// Coil inductance factor Gamma0 = 2 K0 = 2 p0 (h0/i0)^2 (H m), Eq. 7.
    pub inductance: f64,
    /// 1 / gamma0 (m/A), precomputed: the hot loop multiplies instead of dividing.
    pub inv_gamma0: f64,
    /// 2 p0 / (m1 gamma0^2) (m^2/(A^2 s^2)): the magnet acceleration per unit e e' in the
    /// accelerometer term ka a1' of the `ems` law.
    pub flux_acceleration: f64,
}

impl Vehicle {
    /// Derive the vehicle constants of `p`.
    pub fn new(p: &Params) -> Vehicle {
        let v = &p.vehicle;
        Vehicle {
            model: v.model,
            m1: v.m1,
            m2: v.m2,
            cv: v.cv,
            kv: v.kv,
            h0: v.h0,
            i0: v.i0,
            r0: v.r0,
            p0: p.p0(),
            gamma0: v.i0 / v.h0,
            inductance: p.gamma0_inductance(),
            inv_gamma0: v.h0 / v.i0,
            flux_acceleration: 2.0 * p.p0() / (v.m1 * (v.i0 / v.h0).powi(2)),
        }
    }

    /// Coupling factor K0 = p0 (h0/i0)^2 (N m^2/A^2), Eq. 6.
    pub fn k0(&self) -> f64 {
        self.p0 / self.gamma0.powi(2)
    }

    /// Electromagnetic force G = K0 gamma^2 = p0 (1 - e/gamma0)^2 (N), Eq. 5.
    #[inline]
    pub fn magnet_force(&self, flux_error: f64) -> f64 {
        let ratio = 1.0 - flux_error * self.inv_gamma0;
        self.p0 * ratio * ratio
    }

    /// The force F_k this vehicle exerts on the guideway (N, downward), Eq. 2 and 15: the magnet
    /// force G for `maglev`, p0 + kv (y2 - w) + cv (y2' - w') for `sprung-mass` (w: the surface
    /// displacement under the vehicle, m; w': its rate along the vehicle, m/s), p0 for
    /// `moving-force`. `state` and `rate` are (y1, y2, e) and their rates.
    #[inline]
    pub fn guideway_force(
        &self,
        state: &[f64; 3],
        rate: &[f64; 3],
        surface: f64,
        surface_rate: f64,
    ) -> f64 {
        match self.model {
            VehicleModel::Maglev => self.magnet_force(state[2]),
            VehicleModel::SprungMass => {
                self.p0 + self.kv * (state[1] - surface) + self.cv * (rate[1] - surface_rate)
            }
            VehicleModel::MovingForce => self.p0,
        }
    }
}

/// The 3x3 identity.
pub fn identity() -> Mat3 {
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
}

/// y = A x.
#[inline]
pub fn mul(a: &Mat3, x: &[f64; 3]) -> [f64; 3] {
    [
        a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2],
        a[1][0] * x[0] + a[1][1] * x[1] + a[1][2] * x[2],
        a[2][0] * x[0] + a[2][1] * x[1] + a[2][2] * x[2],
    ]
}

/// Inverse of a 3x3 matrix (nalgebra's closed form for 3x3); `None` when singular or not
/// finite.
pub fn inverse(a: &Mat3) -> Option<Mat3> {
    let m = nalgebra::Matrix3::from_fn(|i, j| a[i][j]);
    let inv = m.try_inverse()?;
    let out: Mat3 = std::array::from_fn(|i| std::array::from_fn(|j| inv[(i, j)]));
    out.iter().flatten().all(|x| x.is_finite()).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_is_inverse() {
        let a = [[4.0, 1.0, 0.5], [0.2, 3.0, -1.0], [2.0, 0.0, 5.0]];
        let b = inverse(&a).unwrap();
        for i in 0..3 {
            let col = [b[0][i], b[1][i], b[2][i]];
            let e = mul(&a, &col);
            for (j, x) in e.iter().enumerate() {
                assert!((x - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        assert!(inverse(&[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]).is_none());
    }

    /// The magnet force against two things it is not defined from: the weight it carries
    /// (Table 1 of the paper: m1 = 3000 kg, m2 = 10000 kg, g = 9.81 m/s^2, written here as
    /// numbers: 127.5 kN, which Table 1 prints as p0 = 1.28e5 N, three significant figures,
    /// hence the 0.5 % tolerance) and the principle of virtual work on the coil that the coil equation uses:
    /// with the inductance L(h) = Gamma0 / h, the co-energy W'(i, h) = L(h) i^2 / 2 gives the
    /// attraction G = dW'/d(-h) at constant current. A factor 2 between Gamma0 and K0, a wrong
    /// sign or a wrong power of the flux ratio in `magnet_force` would fail it.
    #[test]
    fn static_equilibrium_force() {
        let v = Vehicle::new(&Params::resonance());
        let weight = (3000.0 + 10000.0) * 9.81;
        let g0 = v.magnet_force(0.0);
        assert!(
            (g0 - weight).abs() <= 5e-3 * weight,
            "{g0} N against the weight {weight} N"
        );
        let coenergy = |i: f64, h: f64| 0.5 * (v.inductance / h) * i * i;
        for e in [0.0, 0.05 * v.gamma0, -0.2 * v.gamma0, 0.5 * v.gamma0] {
            let i = v.h0 * (v.gamma0 - e);
            // Central difference, step 1e-6 h0: truncation error ~1e-12 relative, rounding
            // ~1e-16 / 1e-6 = 1e-10 relative; tolerance 1e-8 relative.
            let dh = 1e-6 * v.h0;
            let g = (coenergy(i, v.h0 - dh) - coenergy(i, v.h0 + dh)) / (2.0 * dh);
            let f = v.magnet_force(e);
            assert!(
                (g - f).abs() <= 1e-8 * f,
                "e = {e}: virtual work {g} N, force {f} N"
            );
        }
    }
}
