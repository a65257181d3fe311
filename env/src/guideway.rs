//! The guideway: simply supported Bernoulli-Euler spans by modal superposition (Eq. 1, 3, 13-15).
//!
//! u_d(x, t) = sum_n q_n(t) sin(n pi x / L)  (Eq. 13), and each generalised coordinate obeys
//! m q_n'' + c q_n' + k_n q_n = p_n, k_n = EI (n pi / L)^4, p_n = (2/L) sum_k F_k sin(n pi x_k / L)
//! (Eq. 14-15, divided through by the modal mass factor L/2).
//!
//! A line of N_s spans in series (`guideway.spans`, `docs/model.md` 2.1) repeats this per span:
//! span j covers [j L, (j + 1) L], has its own modes q_(j, n) (the modal vectors are flat, span
//! after span), and is loaded by the vehicles on it only; simple supports decouple the spans.
//! The piers between them may settle (`guideway.settlement`): the rail then sits on the chord
//! between the settled supports, s(x), a static part added to every span's dynamic deflection.

use crate::params::GuidewayParams;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Modal properties of the guideway, precomputed once per run.
#[derive(Debug, Clone)]
pub struct Guideway {
    /// Span L (m).
    pub length: f64,
    /// Number of spans in series N_s (1: the paper's single span).
    pub spans: usize,
    /// Mass per unit length m (kg/m).
    pub mass: f64,
    /// Damping per unit length c (N s/m^2).
    pub damping: f64,
    /// Modal stiffness k_n = EI (n pi/L)^4 (N/m^2), n = 1..modes (Eq. 14), the same on every
    /// span.
    pub stiffness: Vec<f64>,
    /// Wavenumbers n pi / L (1/m).
    pub wavenumber: Vec<f64>,
    /// sin(n pi / 2): the mode shapes at mid-span.
    pub mid_shape: Vec<f64>,
    /// sin(n pi / 2) for the modes up to [`Guideway::mid_span_cutoff`], 0 above it: the
    /// weights of the reported mid-span acceleration ([`Guideway::mid_span_acceleration`]).
    pub mid_shape_resolved: Vec<f64>,
    /// Settlement of every support s_i (m, positive downward), i = 0..=N_s, the abutments'
    /// s_0 = s_(N_s) = 0; empty without settlement.
    pub settlement: Vec<f64>,
}

/// The frequency up to which the mid-span response is summed:
/// max(30 Hz, 1.5 f1, f3), the Eurocode rule for bridge-deck accelerations (EN 1990 Annex A2,
/// A2.4.4.2.1), with f3 = 9 f1 for the simply supported beam. `docs/model.md` 7.1.
pub fn mid_span_cutoff_hz(fundamental_hz: f64) -> f64 {
    30.0f64.max(1.5 * fundamental_hz).max(9.0 * fundamental_hz)
}

/// The seed stream of the settlement draw: `irregularity.seed` xor this, so that the draw and
/// the irregularity's phases are independent.
const SETTLEMENT_STREAM: u64 = 0x5e77_1e00_0000_0001;

/// The pier settlements of `p` (m), N_s - 1 values: the configured list, else `settlement_sd`
/// times independent standard normal draws (Box-Muller on a ChaCha8 stream seeded by `seed`),
/// else none (an empty list).
pub fn pier_settlements(p: &GuidewayParams, seed: u64) -> Vec<f64> {
    if !p.settlement.is_empty() {
        return p.settlement.clone();
    }
    if p.settlement_sd == 0.0 || p.spans < 2 {
        return Vec::new();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ SETTLEMENT_STREAM);
    (1..p.spans)
        .map(|_| {
            // 1 - u in (0, 1]: the logarithm is finite.
            let (u1, u2): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random::<f64>());
            p.settlement_sd * (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
        })
        .collect()
}

impl Guideway {
    /// Precompute the modal constants of `p`, without settlement.
    pub fn new(p: &GuidewayParams) -> Guideway {
        Guideway::settled(p, &[])
    }

    /// Precompute the modal constants of `p` on piers settled by `piers` (m, N_s - 1 values,
    /// [`pier_settlements`]; empty for none).
    pub fn settled(p: &GuidewayParams, piers: &[f64]) -> Guideway {
        let wavenumber: Vec<f64> = (1..=p.modes).map(|n| n as f64 * PI / p.length).collect();
        let stiffness: Vec<f64> = wavenumber.iter().map(|k| p.ei * k.powi(4)).collect();
        let hz = |k: f64| (k / p.mass).sqrt() / (2.0 * PI);
        // Relative slack so that the third mode itself (f3 = 9 f1 exactly) is kept.
        let cutoff = mid_span_cutoff_hz(hz(p.ei * (PI / p.length).powi(4))) * (1.0 + 1e-9);
        let mid_shape: Vec<f64> = (1..=p.modes).map(|n| (n as f64 * PI / 2.0).sin()).collect();
        let mid_shape_resolved = mid_shape
            .iter()
            .zip(&stiffness)
            .map(|(&s, &k)| if hz(k) <= cutoff { s } else { 0.0 })
            .collect();
        let settlement = if piers.iter().any(|&s| s != 0.0) {
            std::iter::once(0.0)
                .chain(piers.iter().copied())
                .chain(std::iter::once(0.0))
                .collect()
        } else {
            Vec::new()
        };
        Guideway {
            length: p.length,
            spans: p.spans,
            settlement,
            mass: p.mass,
            damping: p.damping,
            stiffness,
            mid_shape,
            mid_shape_resolved,
            wavenumber,
        }
    }

    /// Number of modes of one span.
    pub fn modes(&self) -> usize {
        self.stiffness.len()
    }

    /// Number of modal coordinates of the line, N_s times [`Guideway::modes`].
    pub fn dofs(&self) -> usize {
        self.spans * self.stiffness.len()
    }

    /// Length of the line N_s L (m).
    pub fn line_length(&self) -> f64 {
        self.spans as f64 * self.length
    }

    /// The span under the point x (m) and x's position on it (m), `None` off the line. A point
    /// on a pier (x = j L, 0 < j < N_s) is on span j at 0, where every mode shape of both
    /// spans vanishes; x = N_s L is on the last span at L.
    #[inline]
    pub fn span_at(&self, x: f64) -> Option<(usize, f64)> {
        if !(0.0..=self.line_length()).contains(&x) {
            return None;
        }
        if self.spans == 1 {
            return Some((0, x));
        }
        let j = ((x / self.length) as usize).min(self.spans - 1);
        Some((j, x - j as f64 * self.length))
    }

    /// The modal coordinates of span j within a line's flat modal vector.
    #[inline]
    pub fn span_range(&self, j: usize) -> std::ops::Range<usize> {
        let m = self.stiffness.len();
        j * m..(j + 1) * m
    }

    /// The modal coordinates of the spans `spans` (a contiguous range of span indices).
    #[inline]
    pub fn modes_of(&self, spans: std::ops::Range<usize>) -> std::ops::Range<usize> {
        let m = self.stiffness.len();
        spans.start * m..spans.end * m
    }

    /// The static rail settlement s(x) (m, positive downward) and its slope s'(x) at x (m):
    /// the chord between the settled supports on the line, 0 off it and without settlement
    /// (`docs/model.md` 2.1). At a pier the slope is that of the span to its right.
    pub fn settlement_at(&self, x: f64) -> [f64; 2] {
        match self.span_at(x) {
            Some((j, local)) => self.settlement_on(j, local),
            None => [0.0, 0.0],
        }
    }

    /// [`Guideway::settlement_at`] at the point `local` (m) of span j, as
    /// [`Guideway::span_at`] gives them.
    #[inline]
    pub fn settlement_on(&self, j: usize, local: f64) -> [f64; 2] {
        if self.settlement.is_empty() {
            return [0.0, 0.0];
        }
        let (a, b) = (self.settlement[j], self.settlement[j + 1]);
        let slope = (b - a) / self.length;
        [a + slope * local, slope]
    }

    /// Whether any support settles.
    pub fn is_settled(&self) -> bool {
        !self.settlement.is_empty()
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

    /// The frequency up to which [`Guideway::mid_span_acceleration`] sums the modes (Hz).
    pub fn mid_span_cutoff(&self) -> f64 {
        mid_span_cutoff_hz(self.fundamental_hz())
    }

    /// The reported mid-span acceleration a_g (m/s^2): sum_n q_n'' sin(n pi/2) over the modes up
    /// to [`Guideway::mid_span_cutoff`] (all modes still act on the vehicles). Above the cutoff
    /// the point-load acceleration series is neither converged in the number of modes nor
    /// resolved by dt = 1 ms (`docs/model.md` 7.1).
    pub fn mid_span_acceleration(&self, qdd: &[f64]) -> f64 {
        qdd.iter()
            .zip(&self.mid_shape_resolved)
            .map(|(a, s)| a * s)
            .sum()
    }

    /// Mid-span value of a modal field over every mode: sum_n a_n sin(n pi/2) (the deflection
    /// u_d(L/2) from q; its series converges like 1/n^4).
    pub fn mid_span(&self, modal: &[f64]) -> f64 {
        modal.iter().zip(&self.mid_shape).map(|(a, s)| a * s).sum()
    }

    /// Deflection u_d(x) = sum_n q_n sin(n pi x / L) (m) at any x of the line (Eq. 13, on the
    /// span under x, from the line's flat modal vector `q`); 0 off the line. The same
    /// Chebyshev recurrence as [`Guideway::shapes_at`], without buffers.
    pub fn deflection_at(&self, q: &[f64], x: f64) -> f64 {
        let Some((j, x)) = self.span_at(x) else {
            return 0.0;
        };
        let q = &q[self.span_range(j)];
        let (s1, c1) = (PI * x / self.length).sin_cos();
        let (mut s_prev, mut s) = (0.0, s1);
        let mut sum = 0.0;
        for qn in q {
            sum += qn * s;
            (s_prev, s) = (s, 2.0 * c1 * s - s_prev);
        }
        sum
    }

    /// The guideway kinematics along a point moving at `speed` v (m/s), from the modal state
    /// (q, q', q'') and the mode shapes `shape` and slopes `slope` at the point
    /// ([`Guideway::shapes_at`]): [u_d, du_d/dt + v du_d/dx, d2u_d/dt2 + 2 v d2u_d/dxdt +
    /// v^2 d2u_d/dx2] (m, m/s, m/s^2), the total derivatives along the vehicle.
    #[inline]
    pub fn kinematics(
        &self,
        (q, qd, qdd): (&[f64], &[f64], &[f64]),
        shape: &[f64],
        slope: &[f64],
        speed: f64,
    ) -> [f64; 3] {
        let (mut uu, mut ut, mut ux, mut utt, mut uxt, mut uxx) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let n = self.wavenumber.len();
        let (q, qd, qdd, phi, dphi) = (&q[..n], &qd[..n], &qdd[..n], &shape[..n], &slope[..n]);
        for i in 0..n {
            let kn = self.wavenumber[i];
            uu += q[i] * phi[i];
            ut += qd[i] * phi[i];
            ux += q[i] * dphi[i];
            utt += qdd[i] * phi[i];
            uxt += qd[i] * dphi[i];
            uxx -= q[i] * kn * kn * phi[i];
        }
        [
            uu,
            ut + speed * ux,
            utt + 2.0 * speed * uxt + speed * speed * uxx,
        ]
    }
}

/// The rail under one vehicle: the guideway kinematics along the moving point and the
/// irregularity r there (all positive downward).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Contact {
    /// u_d(x_k) (m).
    pub u: f64,
    /// Total rate du_d/dt + v du_d/dx (m/s).
    pub u_rate: f64,
    /// Total second derivative along the moving point (m/s^2).
    pub u_acc: f64,
    /// r(x_k) (m), Eq. 26.
    pub r: f64,
    /// v r'(x_k) (m/s).
    pub r_rate: f64,
    /// v^2 r''(x_k) (m/s^2).
    pub r_acc: f64,
}

impl Contact {
    /// The rail position under the vehicle rho = u_d - r (m, positive down) and its rate (m/s).
    #[inline]
    pub fn rail(&self) -> (f64, f64) {
        (self.u - self.r, self.u_rate - self.r_rate)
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
    fn deflection_matches_direct_sum() {
        let g = Guideway::new(&Params::resonance().guideway);
        let q: Vec<f64> = (0..16).map(|n| 1e-3 / (1.0 + n as f64).powi(2)).collect();
        for &x in &[0.0, 3.7, 15.0, 29.99, 30.0] {
            let direct: f64 = (0..16)
                .map(|n| q[n] * ((n + 1) as f64 * PI * x / 30.0).sin())
                .sum();
            assert!((g.deflection_at(&q, x) - direct).abs() < 1e-17, "x = {x}");
        }
        assert_eq!(g.deflection_at(&q, -0.1), 0.0);
        assert_eq!(g.deflection_at(&q, 30.1), 0.0);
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

    /// Exact mid-span acceleration at time `t` of `count` constant forces `f` at spacing `d`
    /// and speed `v` crossing the damped beam, summed over the modes `ns` (closed form per
    /// mode: the steady sinusoidal response plus the free vibration started at entry, then free
    /// damped vibration from the state at exit).
    #[allow(clippy::too_many_arguments)]
    fn exact_mid_acc(
        g: &Guideway,
        ns: &[usize],
        f: f64,
        count: usize,
        d: f64,
        v: f64,
        t: f64,
    ) -> f64 {
        let (l, m) = (g.length, g.mass);
        let s = g.damping / (2.0 * m);
        let mut acc = 0.0;
        for &n in ns {
            let w = g.omega(n);
            let big_w = n as f64 * PI * v / l;
            let wd = (w * w - s * s).sqrt();
            let a = 2.0 * f / (m * l);
            let den = (w * w - big_w * big_w).powi(2) + (2.0 * s * big_w).powi(2);
            let (cp, cq) = (
                a * (w * w - big_w * big_w) / den,
                -a * 2.0 * s * big_w / den,
            );
            // Free damped vibration from (q0, qd0) after time tt.
            let free = |q0: f64, qd0: f64, tt: f64| {
                let (c1, c2) = (q0, (qd0 + s * q0) / wd);
                let e = (-s * tt).exp();
                let (sn, cs) = (wd * tt).sin_cos();
                (
                    e * (c1 * cs + c2 * sn),
                    e * ((-s * c1 + wd * c2) * cs + (-s * c2 - wd * c1) * sn),
                )
            };
            let forced = |tt: f64| {
                let (sn, cs) = (big_w * tt).sin_cos();
                let (qp, qpd) = (cp * sn + cq * cs, big_w * (cp * cs - cq * sn));
                let (qh, qhd) = free(-cq, -big_w * cp, tt);
                (qp + qh, qpd + qhd, a * sn)
            };
            let (mut q, mut qd, mut load) = (0.0, 0.0, 0.0);
            let on_span = l / v;
            for k in 0..count {
                let tau = t - k as f64 * d / v;
                if tau < 0.0 {
                    continue;
                }
                let (qk, qdk, pk) = if tau <= on_span {
                    forced(tau)
                } else {
                    let (qe, qde, _) = forced(on_span);
                    let (qf, qdf) = free(qe, qde, tau - on_span);
                    (qf, qdf, 0.0)
                };
                q += qk;
                qd += qdk;
                load += pk;
            }
            acc += (n as f64 * PI / 2.0).sin() * (load - 2.0 * s * qd - w * w * q);
        }
        acc
    }

    /// docs/model.md 7.1: twelve constant forces crossing the resonance span at 360 km/h. The
    /// reported a_g,max (modes up to max(30 Hz, 1.5 f1, f3) = 36.05 Hz: modes 1-3) matches the
    /// exact modal solution of those modes within 1 % with 16 and 64 modes at dt = 1 ms and
    /// with 16 modes at dt = 0.25 ms (measured 0.3 %: the Newmark period error of mode 3,
    /// (w3 dt)^2 / 12 = 0.4 %, is the budget). Summed over every mode it would not be: the
    /// exact 16-mode value is 14 % higher and the 1 ms Newmark one 8.5 % higher again, with
    /// modes 7 and 13 shifted from 196 and 677 Hz to 176 and 360 Hz by the period error.
    #[test]
    fn reported_mid_span_acceleration_is_resolved_and_converged() {
        let mut p = Params::resonance();
        p.vehicle.model = crate::params::VehicleModel::MovingForce;
        let g = Guideway::new(&p.guideway);
        assert!((g.mid_span_cutoff() - 9.0 * g.fundamental_hz()).abs() < 1e-9);
        let kept: Vec<usize> = (1..=16)
            .filter(|&n| g.mid_shape_resolved[n - 1] != 0.0)
            .collect();
        assert_eq!(kept, vec![1, 2, 3]);
        let (f, n, d, v) = (p.p0(), p.train.count, p.train.spacing, p.speed());
        let t_end = (p.guideway.length + n as f64 * d) / v;
        let exact_max = |ns: &[usize], dt: f64| {
            let steps = (t_end / dt).round() as usize;
            (0..=steps)
                .map(|i| exact_mid_acc(&g, ns, f, n, d, v, i as f64 * dt).abs())
                .fold(0.0, f64::max)
        };
        let all: Vec<usize> = (1..=16).collect();
        let (cut, full) = (exact_max(&[1, 2, 3], 1e-4), exact_max(&all, 1e-4));
        assert!(full > 1.1 * cut, "full {full} vs cut {cut}");
        for (modes, dt) in [(16, 1e-3), (64, 1e-3), (16, 2.5e-4)] {
            let mut q = p.clone();
            q.guideway.modes = modes;
            q.solver.dt = dt;
            let s = crate::Simulation::from_params(&q).unwrap().run_to_end();
            let exact = exact_max(&[1, 2, 3], dt);
            assert!(
                (s.a_g_max - exact).abs() < 0.01 * exact,
                "{modes} modes, dt {dt}: a_g,max {} vs exact {exact}",
                s.a_g_max
            );
        }
    }
}
