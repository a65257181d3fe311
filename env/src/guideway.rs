//! The guideway: a simply supported Bernoulli-Euler beam by modal superposition (Eq. 1, 3, 13-15).
//!
//! u_d(x, t) = sum_n q_n(t) sin(n pi x / L)  (Eq. 13), and each generalised coordinate obeys
//! m q_n'' + c q_n' + k_n q_n = p_n, k_n = EI (n pi / L)^4, p_n = (2/L) sum_k F_k sin(n pi x_k / L)
//! (Eq. 14-15, divided through by the modal mass factor L/2).

use crate::params::GuidewayParams;
use std::f64::consts::PI;

/// Modal properties of the guideway, precomputed once per run.
#[derive(Debug, Clone)]
pub struct Guideway {
    /// Span L (m).
    pub length: f64,
    /// Mass per unit length m (kg/m).
    pub mass: f64,
    /// Damping per unit length c (N s/m^2).
    pub damping: f64,
    /// Modal stiffness k_n = EI (n pi/L)^4 (N/m^2), n = 1..modes (Eq. 14).
    pub stiffness: Vec<f64>,
    /// Wavenumbers n pi / L (1/m).
    pub wavenumber: Vec<f64>,
    /// sin(n pi / 2): mode shapes at mid-span.
    pub mid_shape: Vec<f64>,
}

impl Guideway {
    /// Precompute the modal constants of `p`.
    pub fn new(p: &GuidewayParams) -> Guideway {
        let wavenumber: Vec<f64> = (1..=p.modes).map(|n| n as f64 * PI / p.length).collect();
        Guideway {
            length: p.length,
            mass: p.mass,
            damping: p.damping,
            stiffness: wavenumber.iter().map(|k| p.ei * k.powi(4)).collect(),
            mid_shape: (1..=p.modes).map(|n| (n as f64 * PI / 2.0).sin()).collect(),
            wavenumber,
        }
    }

    /// Number of modes.
    pub fn modes(&self) -> usize {
        self.stiffness.len()
    }

    /// Natural circular frequency of mode n (1-based) omega_n = sqrt(k_n / m) (rad/s).
    pub fn omega(&self, n: usize) -> f64 {
        (self.stiffness[n - 1] / self.mass).sqrt()
    }

    /// Fundamental frequency f1 = omega_1 / (2 pi) (Hz), Table 1.
    pub fn fundamental_hz(&self) -> f64 {
        self.omega(1) / (2.0 * PI)
    }

    /// Fill `shape[n] = sin((n+1) pi x/L)` and `slope[n] = d/dx` of it (1/m) for all modes,
    /// by the Chebyshev recurrence from one sin/cos pair (no trig per mode).
    pub fn shapes_at(&self, x: f64, shape: &mut [f64], slope: &mut [f64]) {
        let theta = PI * x / self.length;
        let (s1, c1) = theta.sin_cos();
        let (mut s_prev, mut c_prev) = (0.0, 1.0);
        let (mut s, mut c) = (s1, c1);
        for n in 0..shape.len() {
            shape[n] = s;
            slope[n] = self.wavenumber[n] * c;
            let s_next = 2.0 * c1 * s - s_prev;
            let c_next = 2.0 * c1 * c - c_prev;
            s_prev = s;
            c_prev = c;
            s = s_next;
            c = c_next;
        }
    }

    /// Mid-span value of a modal field: sum_n a_n sin(n pi/2).
    pub fn mid_span(&self, modal: &[f64]) -> f64 {
        modal.iter().zip(&self.mid_shape).map(|(a, s)| a * s).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;

    #[test]
    fn table1_frequency_and_resonant_speed() {
        let p = Params::resonance();
        let g = Guideway::new(&p.guideway);
        let f1 = g.fundamental_hz();
        assert!((f1 - 4.0).abs() < 0.01, "f1 = {f1}");
        let v_res_kmh = f1 * p.train.spacing * 3.6;
        assert!((v_res_kmh - 360.0).abs() < 1.0, "v_res = {v_res_kmh}");
    }

    #[test]
    fn recurrence_matches_direct_trig() {
        let g = Guideway::new(&Params::resonance().guideway);
        let (mut s, mut d) = (vec![0.0; 16], vec![0.0; 16]);
        for &x in &[0.0, 3.7, 15.0, 29.99, 30.0] {
            g.shapes_at(x, &mut s, &mut d);
            for n in 0..16 {
                let k = (n + 1) as f64 * PI / 30.0;
                assert!((s[n] - (k * x).sin()).abs() < 1e-12);
                assert!((d[n] - k * (k * x).cos()).abs() < 1e-11);
            }
        }
    }
}
