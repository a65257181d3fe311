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

use crate::params::{GuidewayParams, Support};
use nalgebra::DMatrix;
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
    /// span; on other supports k_i = m omega_i^2 of the unit's modes ([`RitzModes`]), in
    /// increasing order.
    pub stiffness: Vec<f64>,
    /// Wavenumbers n pi / L (1/m).
    pub wavenumber: Vec<f64>,
    /// The mode shapes at the mid-span of each span of a unit, span after span: sin(n pi / 2)
    /// for simple supports (one span per unit).
    pub mid_shape: Vec<f64>,
    /// [`Guideway::mid_shape`] for the modes up to [`Guideway::mid_span_cutoff`], 0 above it:
    /// the weights of the reported mid-span acceleration ([`Guideway::mid_span_acceleration`]).
    pub mid_shape_resolved: Vec<f64>,
    /// Settlement of every support s_i (m, positive downward), i = 0..=N_s, the abutments'
    /// s_0 = s_(N_s) = 0; empty without settlement.
    pub settlement: Vec<f64>,
    /// How the spans rest on their supports (`docs/model.md` 2.2).
    pub support: Support,
    /// The frequency up to which the reported mid-span acceleration sums the modes (Hz):
    /// max(30 Hz, 1.5 f1, f3) of the unit ([`mid_span_cutoff_hz`] for simple supports).
    pub cutoff_hz: f64,
    /// Spans per modal unit: 1, or N_s for the continuous beam.
    pub unit_spans: usize,
    /// The unit's modes when they are not the sines ([`RitzModes`]): `continuous` and
    /// `elastic` supports; `None` for simple supports.
    pub ritz: Option<RitzModes>,
}

/// The modes of a modal unit of length L_u as Rayleigh-Ritz eigenvectors:
/// phi_i(x) = sum_b V_(b, i) psi_b(x) over the basis psi_b = sin(b pi x / L_u), b = 1..B, and,
/// on bearings, 1 - x / L_u and x / L_u. Normalised so that (2 / L_u) int phi_i phi_j dx =
/// delta_ij, as the sines are (`docs/model.md` 2.2).
#[derive(Debug, Clone)]
pub struct RitzModes {
    /// Unit length L_u (m).
    pub length: f64,
    /// Wavenumbers b pi / L_u of the sine basis (1/m).
    pub wavenumber: Vec<f64>,
    /// Whether the basis holds the two linear end shapes (a span on bearings).
    pub linear: bool,
    /// V, basis function by basis function (row b holds V_(b, i) over the modes i).
    pub vectors: Vec<f64>,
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
        let hz = |k: f64| (k / p.mass).sqrt() / (2.0 * PI);
        let wavenumber: Vec<f64> = (1..=p.modes).map(|n| n as f64 * PI / p.length).collect();
        let unit_spans = match p.support {
            Support::Continuous => p.spans,
            Support::Simple | Support::Elastic => 1,
        };
        let (stiffness, ritz, cutoff) = match p.support {
            Support::Simple => {
                let stiffness: Vec<f64> = wavenumber.iter().map(|k| p.ei * k.powi(4)).collect();
                // f3 = 9 f1 for the simple span.
                (
                    stiffness,
                    None,
                    mid_span_cutoff_hz(hz(p.ei * (PI / p.length).powi(4))),
                )
            }
            Support::Continuous | Support::Elastic => {
                let (stiffness, ritz) = RitzModes::of(p, unit_spans);
                let f = |n: usize| stiffness.get(n).map_or(0.0, |&k| hz(k));
                let cutoff = 30.0f64.max(1.5 * f(0)).max(f(2));
                (stiffness, Some(ritz), cutoff)
            }
        };
        let cutoff_hz = cutoff;
        // Relative slack so that the third mode itself (f3 = 9 f1 exactly) is kept.
        let cutoff = cutoff * (1.0 + 1e-9);
        let settlement = if piers.iter().any(|&s| s != 0.0) {
            std::iter::once(0.0)
                .chain(piers.iter().copied())
                .chain(std::iter::once(0.0))
                .collect()
        } else {
            Vec::new()
        };
        let mut g = Guideway {
            length: p.length,
            spans: p.spans,
            settlement,
            mass: p.mass,
            damping: p.damping,
            stiffness,
            mid_shape: Vec::new(),
            mid_shape_resolved: Vec::new(),
            wavenumber,
            support: p.support,
            cutoff_hz,
            unit_spans,
            ritz,
        };
        // The mode shapes at the mid-span of every span of a unit.
        let m = g.modes();
        let (mut shape, mut slope, mut curvature) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        for j in 0..unit_spans {
            if g.ritz.is_none() {
                g.mid_shape
                    .extend((1..=m).map(|n| (n as f64 * PI / 2.0).sin()));
            } else {
                g.shapes_on(j, 0.5 * p.length, &mut shape, &mut slope, &mut curvature);
                g.mid_shape.extend_from_slice(&shape);
            }
        }
        g.mid_shape_resolved = g
            .mid_shape
            .iter()
            .enumerate()
            .map(|(i, &s)| {
                if hz(g.stiffness[i % m]) <= cutoff {
                    s
                } else {
                    0.0
                }
            })
            .collect();
        g
    }

    /// Number of modes of one modal unit: of one span, or of the continuous beam.
    pub fn modes(&self) -> usize {
        self.stiffness.len()
    }

    /// Number of modal units: N_s, or 1 for the continuous beam.
    pub fn units(&self) -> usize {
        self.spans / self.unit_spans
    }

    /// Length of a modal unit L_u (m): L, or N_s L for the continuous beam.
    pub fn unit_length(&self) -> f64 {
        self.unit_spans as f64 * self.length
    }

    /// Number of modal coordinates of the line, the units times [`Guideway::modes`].
    pub fn dofs(&self) -> usize {
        self.units() * self.stiffness.len()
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

    /// The modal coordinates that span j moves with within a line's flat modal vector: its
    /// own, or the continuous beam's.
    #[inline]
    pub fn span_range(&self, j: usize) -> std::ops::Range<usize> {
        let (m, u) = (self.stiffness.len(), j / self.unit_spans);
        u * m..(u + 1) * m
    }

    /// The modal coordinates of the spans `spans` (a contiguous range of span indices): those
    /// of the units holding them.
    #[inline]
    pub fn modes_of(&self, spans: std::ops::Range<usize>) -> std::ops::Range<usize> {
        let (m, us) = (self.stiffness.len(), self.unit_spans);
        if spans.is_empty() {
            let start = spans.start / us * m;
            return start..start;
        }
        spans.start / us * m..((spans.end - 1) / us + 1) * m
    }

    /// The mode shapes, slopes (1/m) and curvatures (1/m^2) of span j's unit at the point
    /// `local` (m) of span j ([`Guideway::span_at`]); for simple supports the sines of
    /// [`Guideway::shapes_at`] (the curvature, -(n pi / L)^2 sin, is then left to
    /// [`Guideway::kinematics`] and `curvature` untouched).
    #[inline]
    pub fn shapes_on(
        &self,
        j: usize,
        local: f64,
        shape: &mut [f64],
        slope: &mut [f64],
        curvature: &mut [f64],
    ) {
        match &self.ritz {
            None => self.shapes_at(local, shape, slope),
            Some(r) => {
                let x = (j % self.unit_spans) as f64 * self.length + local;
                r.shapes_at(x, shape, slope, curvature)
            }
        }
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
        self.cutoff_hz
    }

    /// The reported mid-span acceleration a_g (m/s^2) of span j from its unit's q''
    /// ([`Guideway::span_range`]): sum_n q_n'' sin(n pi/2) over the modes up to
    /// [`Guideway::mid_span_cutoff`] (all modes still act on the vehicles). Above the cutoff
    /// the point-load acceleration series is neither converged in the number of modes nor
    /// resolved by dt = 1 ms (`docs/model.md` 7.1).
    pub fn mid_span_acceleration(&self, j: usize, qdd: &[f64]) -> f64 {
        qdd.iter()
            .zip(&self.mid_shape_resolved[self.mid_weights(j)])
            .map(|(a, s)| a * s)
            .sum()
    }

    /// Mid-span value of span j of a modal field of its unit over every mode: sum_n a_n
    /// sin(n pi/2) on simple supports (the deflection u_d(L/2) from q; its series converges
    /// like 1/n^4).
    pub fn mid_span(&self, j: usize, modal: &[f64]) -> f64 {
        modal
            .iter()
            .zip(&self.mid_shape[self.mid_weights(j)])
            .map(|(a, s)| a * s)
            .sum()
    }

    /// The entries of [`Guideway::mid_shape`] of span j.
    #[inline]
    fn mid_weights(&self, j: usize) -> std::ops::Range<usize> {
        let (m, s) = (self.stiffness.len(), j % self.unit_spans);
        s * m..(s + 1) * m
    }

    /// Deflection u_d(x) = sum_n q_n sin(n pi x / L) (m) at any x of the line (Eq. 13, on the
    /// span under x, from the line's flat modal vector `q`); 0 off the line. The same
    /// Chebyshev recurrence as [`Guideway::shapes_at`], without buffers.
    pub fn deflection_at(&self, q: &[f64], x: f64) -> f64 {
        let Some((j, x)) = self.span_at(x) else {
            return 0.0;
        };
        let q = &q[self.span_range(j)];
        if let Some(r) = &self.ritz {
            return r.value(q, (j % self.unit_spans) as f64 * self.length + x);
        }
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
    /// v^2 d2u_d/dx2] (m, m/s, m/s^2), the total derivatives along the vehicle. `curvature`
    /// is read for the Ritz modes only ([`Guideway::shapes_on`]).
    #[inline]
    pub fn kinematics(
        &self,
        (q, qd, qdd): (&[f64], &[f64], &[f64]),
        (shape, slope, curvature): (&[f64], &[f64], &[f64]),
        speed: f64,
    ) -> [f64; 3] {
        let (mut uu, mut ut, mut ux, mut utt, mut uxt, mut uxx) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        if self.ritz.is_some() {
            let n = self.stiffness.len();
            let (q, qd, qdd) = (&q[..n], &qd[..n], &qdd[..n]);
            let (phi, dphi, ddphi) = (&shape[..n], &slope[..n], &curvature[..n]);
            for i in 0..n {
                uu += q[i] * phi[i];
                ut += qd[i] * phi[i];
                ux += q[i] * dphi[i];
                utt += qdd[i] * phi[i];
                uxt += qd[i] * dphi[i];
                uxx += q[i] * ddphi[i];
            }
            return [
                uu,
                ut + speed * ux,
                utt + 2.0 * speed * uxt + speed * speed * uxx,
            ];
        }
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

impl RitzModes {
    /// The modes of one unit of `p` (`unit_spans` spans): for `continuous`, the lowest
    /// N_s x `modes` of a basis of 2 N_s x `modes` sines over N_s L constrained to vanish at
    /// the N_s - 1 piers; for `elastic`, the lowest `modes` of 2 x `modes` sines and the two
    /// linear end shapes over L, each end on a bearing k_b. Returns the modal stiffnesses
    /// k_i = m omega_i^2 (N/m^2, increasing) and the modes (`docs/model.md` 2.2).
    ///
    /// With G = (2 / L_u) int psi psi^T and H = (2 / L_u) (EI int psi'' psi''^T + k_b (psi(0)
    /// psi(0)^T + psi(L_u) psi(L_u)^T)), H v = lambda G v on the constrained subspace: with
    /// G = R R^T, A = R^-1 H R^-T, C' = C R^-T (C: the basis at the piers) and the projector
    /// P = I - C'^T (C' C'^T)^-1 C', the eigenvectors of P A P + sigma (I - P) with sigma
    /// above the spectrum; v = R^-T w.
    pub fn of(p: &GuidewayParams, unit_spans: usize) -> (Vec<f64>, RitzModes) {
        let length = unit_spans as f64 * p.length;
        let linear = p.support == Support::Elastic;
        let (sines, count) = (2 * p.modes * unit_spans, p.modes * unit_spans);
        let wavenumber: Vec<f64> = (1..=sines).map(|b| b as f64 * PI / length).collect();
        let nb = sines + if linear { 2 } else { 0 };
        let mut gram = DMatrix::<f64>::identity(nb, nb);
        let mut h = DMatrix::<f64>::zeros(nb, nb);
        for (b, k) in wavenumber.iter().enumerate() {
            h[(b, b)] = p.ei * k.powi(4);
        }
        if linear {
            let (a, e) = (sines, sines + 1);
            for b in 0..sines {
                // (2 / L) int sin(b pi x / L) (1 - x / L) dx and ... (x / L) dx.
                let n = (b + 1) as f64 * PI;
                let sign = if b % 2 == 0 { 1.0 } else { -1.0 };
                (gram[(b, a)], gram[(b, e)]) = (2.0 / n, 2.0 * sign / n);
                (gram[(a, b)], gram[(e, b)]) = (gram[(b, a)], gram[(b, e)]);
            }
            (gram[(a, a)], gram[(e, e)]) = (2.0 / 3.0, 2.0 / 3.0);
            (gram[(a, e)], gram[(e, a)]) = (1.0 / 3.0, 1.0 / 3.0);
            let bearing = 2.0 / length * p.bearing_stiffness;
            (h[(a, a)], h[(e, e)]) = (bearing, bearing);
        }
        let r = gram
            .cholesky()
            .expect("the Ritz basis is linearly independent")
            .l();
        let x = r.solve_lower_triangular(&h).expect("R is regular");
        let mut a = r
            .solve_lower_triangular(&x.transpose())
            .expect("R is regular");
        let piers = unit_spans - 1;
        if piers > 0 {
            let mut c = DMatrix::<f64>::zeros(piers, nb);
            for i in 0..piers {
                let xp = (i + 1) as f64 * p.length;
                for (b, k) in wavenumber.iter().enumerate() {
                    c[(i, b)] = (k * xp).sin();
                }
            }
            let ct = r
                .solve_lower_triangular(&c.transpose())
                .expect("R is regular");
            let cc = (ct.transpose() * &ct)
                .try_inverse()
                .expect("the piers are distinct");
            let projector = DMatrix::<f64>::identity(nb, nb) - &ct * cc * ct.transpose();
            let sigma = 2.0 * a.row_iter().map(|row| row.abs().sum()).fold(0.0, f64::max);
            a = &projector * a * &projector
                + (DMatrix::<f64>::identity(nb, nb) - &projector) * sigma;
        }
        let a = (&a + a.transpose()) * 0.5;
        let eigen = a.symmetric_eigen();
        let mut order: Vec<usize> = (0..nb).collect();
        order.sort_by(|&i, &j| eigen.eigenvalues[i].total_cmp(&eigen.eigenvalues[j]));
        order.truncate(count);
        let w = DMatrix::from_fn(nb, count, |row, col| eigen.eigenvectors[(row, order[col])]);
        let v = r.tr_solve_lower_triangular(&w).expect("R is regular");
        let stiffness = order.iter().map(|&i| eigen.eigenvalues[i]).collect();
        // Each mode's sign: its largest basis coefficient positive (deterministic and
        // independent of the eigen solver's choice).
        let mut vectors = vec![0.0; nb * count];
        for col in 0..count {
            let big = (0..nb)
                .max_by(|&i, &j| v[(i, col)].abs().total_cmp(&v[(j, col)].abs()))
                .unwrap_or(0);
            let sign = v[(big, col)].signum();
            for row in 0..nb {
                vectors[row * count + col] = sign * v[(row, col)];
            }
        }
        (
            stiffness,
            RitzModes {
                length,
                wavenumber,
                linear,
                vectors,
            },
        )
    }

    /// Number of modes.
    fn modes(&self) -> usize {
        self.vectors.len() / (self.wavenumber.len() + if self.linear { 2 } else { 0 })
    }

    /// The basis functions at x (m): calls `each(b, psi, psi', psi'')` for every b, the sines
    /// by the Chebyshev recurrence from one sin/cos pair.
    #[inline]
    fn basis_at(&self, x: f64, mut each: impl FnMut(usize, f64, f64, f64)) {
        let (s1, c1) = (PI * x / self.length).sin_cos();
        let (mut s_prev, mut c_prev, mut s, mut c) = (0.0, 1.0, s1, c1);
        for (b, &k) in self.wavenumber.iter().enumerate() {
            each(b, s, k * c, -k * k * s);
            (s_prev, s) = (s, 2.0 * c1 * s - s_prev);
            (c_prev, c) = (c, 2.0 * c1 * c - c_prev);
        }
        if self.linear {
            let (b, inv) = (self.wavenumber.len(), 1.0 / self.length);
            each(b, 1.0 - x * inv, -inv, 0.0);
            each(b + 1, x * inv, inv, 0.0);
        }
    }

    /// The mode shapes, slopes (1/m) and curvatures (1/m^2) at x (m) of the unit.
    pub fn shapes_at(&self, x: f64, shape: &mut [f64], slope: &mut [f64], curvature: &mut [f64]) {
        let m = self.modes();
        let (shape, slope, curvature) = (&mut shape[..m], &mut slope[..m], &mut curvature[..m]);
        shape.fill(0.0);
        slope.fill(0.0);
        curvature.fill(0.0);
        self.basis_at(x, |b, psi, dpsi, ddpsi| {
            let row = &self.vectors[b * m..(b + 1) * m];
            for i in 0..m {
                shape[i] += row[i] * psi;
                slope[i] += row[i] * dpsi;
                curvature[i] += row[i] * ddpsi;
            }
        });
    }

    /// sum_i a_i phi_i(x) (x in m) of a modal field `a` of the unit.
    pub fn value(&self, a: &[f64], x: f64) -> f64 {
        let m = self.modes();
        let mut sum = 0.0;
        self.basis_at(x, |b, psi, _, _| {
            let row = &self.vectors[b * m..(b + 1) * m];
            sum += psi * row.iter().zip(a).map(|(v, a)| v * a).sum::<f64>();
        });
        sum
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
