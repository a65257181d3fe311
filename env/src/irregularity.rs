//! Guideway irregularity r(x) from the power spectral density of Eq. 26.
//!
//! S(Omega) = Av Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2))  (m^2 / (rad/m)).
//!
//! Convention: S is **one-sided** in the spatial circular frequency Omega (rad/m), so that the
//! variance of r over the generated band is sigma^2 = int_{Omega_min}^{Omega_max} S(Omega) dOmega.
//! The spectral representation is
//! r(x) = sum_j sqrt(2 S(Omega_j) dOmega) cos(Omega_j x + theta_j),
//! Omega_j = Omega_min + (j + 1/2) dOmega, theta_j uniform in [0, 2 pi) from a seeded ChaCha8
//! generator. The profile and its first two derivatives are tabulated once on a uniform grid
//! (16 points per shortest wavelength) and interpolated linearly during the run.

use crate::benchmark::AV_SCALE_LEVELS;
use crate::params::{GuidewayParams, IrregularityParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use std::f64::consts::PI;

/// The smallest 2^a 3^b 5^c >= n (a length rustfft transforms fast).
// `usize::is_multiple_of` needs Rust 1.87; the project supports 1.80.
#[allow(clippy::manual_is_multiple_of)]
fn fft_size(n: usize) -> usize {
    let smooth = |mut k: usize| {
        for f in [2, 3, 5] {
            while k % f == 0 {
                k /= f;
            }
        }
        k == 1
    };
    (n.max(1)..).find(|&k| smooth(k)).unwrap_or(n)
}

/// Eq. 26: one-sided PSD S(Omega) (m^2 per rad/m).
pub fn psd(p: &IrregularityParams, omega: f64) -> f64 {
    p.effective_av() * p.omega_c.powi(2)
        / ((omega * omega + p.omega_r.powi(2)) * (omega * omega + p.omega_c.powi(2)))
}

/// The closed-form integral of S over [a, b]: the exact variance of the band (m^2).
pub fn band_variance(p: &IrregularityParams, a: f64, b: f64) -> f64 {
    // Partial fractions: 1/((w^2+r^2)(w^2+c^2)) = (1/(c^2-r^2)) (1/(w^2+r^2) - 1/(w^2+c^2)).
    let (r, c) = (p.omega_r, p.omega_c);
    let f = |w: f64| ((w / r).atan() / r - (w / c).atan() / c) / (c * c - r * r);
    p.effective_av() * c * c * (f(b) - f(a))
}

/// The C2 ramp w(s) = 10 s^3 - 15 s^4 + 6 s^5 on [0, 1] and its first two derivatives in s
/// (w' and w'' zero at both ends).
#[inline]
fn smoothstep(s: f64) -> [f64; 3] {
    [
        s * s * s * (10.0 + s * (-15.0 + 6.0 * s)),
        30.0 * s * s * (1.0 - s) * (1.0 - s),
        60.0 * s * (1.0 - s) * (1.0 - 2.0 * s),
    ]
}

/// The sample [r, r', r''] times the envelope [w, w', w''] in x, by the product rule:
/// [w r, w' r + w r', w'' r + 2 w' r' + w r''].
#[inline]
fn modulate([r, r1, r2]: [f64; 3], [w, w1, w2]: [f64; 3]) -> [f64; 3] {
    [w * r, w1 * r + w * r1, w2 * r + 2.0 * w1 * r1 + w * r2]
}

/// The length R (m) over which the track quality blends from span to span at a pier
/// ([`Profile::grade_spans`]): 5 m, or a fifth of a span shorter than 25 m.
pub fn quality_ramp(span: f64) -> f64 {
    QUALITY_RAMP.min(0.2 * span)
}

/// The quality ramp of spans of 25 m and longer (m): [`quality_ramp`].
const QUALITY_RAMP: f64 = 5.0;

/// The seed stream of the Markov draw of the track quality: `irregularity.seed` xor this
/// (independent of the phases and of the settlement draw).
const QUALITY_STREAM: u64 = 0x9a11_7e00_0000_0002;

/// The track-quality factor on `av_scale` of each of the N_s spans (`docs/model.md` 6.1):
/// `irregularity.span_scale` when it lists them, else the seeded Markov draw of
/// `irregularity.quality_change` over the graded levels [`AV_SCALE_LEVELS`], else empty
/// (every span `av_scale`).
pub fn span_quality(g: &GuidewayParams, r: &IrregularityParams) -> Vec<f64> {
    if !r.span_scale.is_empty() {
        return r.span_scale.clone();
    }
    if r.quality_change == 0.0 {
        return Vec::new();
    }
    let levels = AV_SCALE_LEVELS.len();
    let mut rng = ChaCha8Rng::seed_from_u64(r.seed ^ QUALITY_STREAM);
    let mut level = rng.random_range(0..levels);
    (0..g.spans)
        .map(|j| {
            if j > 0 && rng.random::<f64>() < r.quality_change {
                // One of the other levels, each as likely.
                level = (level + 1 + rng.random_range(0..levels - 1)) % levels;
            }
            AV_SCALE_LEVELS[level]
        })
        .collect()
}

/// A tabulated irregularity profile r(x), r'(x), r''(x) over [x0, x0 + n dx].
#[derive(Debug, Clone)]
pub struct Profile {
    x0: f64,
    inv_dx: f64,
    /// Interleaved samples [r, r', r''] per grid point (m, -, 1/m).
    samples: Vec<[f64; 3]>,
}

impl Profile {
    /// A smooth guideway: r = 0 everywhere.
    pub fn smooth() -> Profile {
        Profile {
            x0: 0.0,
            inv_dx: 1.0,
            samples: Vec::new(),
        }
    }

    /// Draw the realisation of `p` over [x_from, x_to] (m).
    ///
    /// The midpoints Omega_j = Omega_c0 + j dOmega, Omega_c0 = Omega_min + dOmega / 2, make the
    /// sum a carrier times a Fourier series: on the grid x_i = x_from + i dx with
    /// dx = 2 pi / (N dOmega),
    /// r(x_i) = Re[exp(i Omega_c0 i dx) sum_j C_j exp(2 pi i j i / N)],
    /// C_j = A_j exp(i (Omega_j x_from + theta_j)), so one inverse FFT of length N gives r at
    /// every grid point (and two more give r', r'' with C_j i Omega_j and -C_j Omega_j^2). N is
    /// the smallest 2^a 3^b 5^c with at least 16 points per shortest wavelength; the series is
    /// N-periodic in i, so a stretch longer than one period 2 pi / dOmega wraps around.
    #[allow(clippy::manual_is_multiple_of)] // Rust 1.80 (see `fft_size`)
    pub fn generate(p: &IrregularityParams, x_from: f64, x_to: f64) -> Profile {
        let m = p.components;
        let d_omega = (p.omega_max - p.omega_min) / m as f64;
        let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
        let n_fft = fft_size((16.0 * p.omega_max / d_omega).ceil() as usize).max(m);
        let dx = 2.0 * PI / (d_omega * n_fft as f64);
        let n = ((x_to - x_from) / dx).ceil() as usize + 2;
        let zero = Complex::new(0.0, 0.0);
        let mut series = [vec![zero; n_fft], vec![zero; n_fft], vec![zero; n_fft]];
        for j in 0..m {
            let omega = p.omega_min + (j as f64 + 0.5) * d_omega;
            let amp = (2.0 * psd(p, omega) * d_omega).sqrt();
            let theta: f64 = rng.random::<f64>() * 2.0 * PI;
            let c = Complex::from_polar(amp, omega * x_from + theta);
            series[0][j] = c;
            series[1][j] = c * Complex::new(0.0, omega);
            series[2][j] = c * -(omega * omega);
        }
        let fft = FftPlanner::new().plan_fft_inverse(n_fft);
        let mut scratch = vec![zero; fft.get_inplace_scratch_len()];
        for s in &mut series {
            fft.process_with_scratch(s, &mut scratch);
        }
        // The carrier exp(i Omega_c0 x) is rotated along the grid, re-anchored every 64 points
        // (the rotation's round-off stays at a few ulps).
        let carrier_rate = p.omega_min + 0.5 * d_omega;
        let rotation = Complex::from_polar(1.0, carrier_rate * dx);
        let mut carrier = Complex::new(1.0, 0.0);
        let samples = (0..n)
            .map(|i| {
                if i % 64 == 0 {
                    carrier = Complex::from_polar(1.0, carrier_rate * (i as f64 * dx));
                }
                let k = i % n_fft;
                let sample = std::array::from_fn(|d| (carrier * series[d][k]).re);
                carrier *= rotation;
                sample
            })
            .collect();
        Profile {
            x0: x_from,
            inv_dx: 1.0 / dx,
            samples,
        }
    }

    /// Fade the profile in over the approach (`docs/model.md` 4, "Start"): r becomes w r
    /// with w = 0 up to `start` (m), rising to 1 over `length` (m) by the C2 ramp
    /// w(s) = 10 s^3 - 15 s^4 + 6 s^5, s = (x - start) / length (w' and w'' zero at both
    /// ends), and r', r'' follow by the product rule: (w r)' = w' r + w r',
    /// (w r)'' = w'' r + 2 w' r' + w r''. Samples at or before `start` become exact zeros (of
    /// positive sign), those at or past `start + length` are unchanged. Applied to the
    /// samples once: the run reads the faded table as it reads any other.
    pub fn fade_in(&mut self, start: f64, length: f64) {
        let dx = 1.0 / self.inv_dx;
        for (i, sample) in self.samples.iter_mut().enumerate() {
            let x = self.x0 + i as f64 * dx;
            if x <= start {
                *sample = [0.0; 3];
                continue;
            }
            if x >= start + length {
                break;
            }
            let [w, w1, w2] = smoothstep((x - start) / length);
            *sample = modulate(*sample, [w, w1 / length, w2 / (length * length)]);
        }
    }

    /// Grade the track span by span (`docs/model.md` 6.1): on a line of spans of `length`
    /// (m), span j's PSD is `factors[j]` times the drawn one, so r becomes a(x) r with
    /// a = sqrt(factors[j]) on span j (span 0's before the line, the last span's after it),
    /// blended across every pier x_p by the C2 ramp of [`Profile::fade_in`] over
    /// [x_p - R/2, x_p + R/2], R = [`quality_ramp`]`(length)`; r', r'' by the product rule.
    pub fn grade_spans(&mut self, factors: &[f64], length: f64) {
        if factors.is_empty() || self.samples.is_empty() {
            return;
        }
        let amplitude: Vec<f64> = factors.iter().map(|f| f.sqrt()).collect();
        let last = amplitude.len() - 1;
        let ramp = quality_ramp(length);
        let dx = 1.0 / self.inv_dx;
        for (i, sample) in self.samples.iter_mut().enumerate() {
            let x = self.x0 + i as f64 * dx;
            let pier = (x / length).round();
            let envelope =
                if pier >= 1.0 && pier <= last as f64 && (x - pier * length).abs() < 0.5 * ramp {
                    let p = pier as usize;
                    let (a, b) = (amplitude[p - 1], amplitude[p]);
                    let [w, w1, w2] = smoothstep((x - pier * length) / ramp + 0.5);
                    let d = b - a;
                    [a + d * w, d * w1 / ramp, d * w2 / (ramp * ramp)]
                } else {
                    let j = (x / length).floor().clamp(0.0, last as f64) as usize;
                    [amplitude[j], 0.0, 0.0]
                };
            *sample = modulate(*sample, envelope);
        }
    }

    /// The grid spacing of a profile drawn for `p` (m), and hence where its samples lie:
    /// x_from + i dx.
    pub fn grid_spacing(p: &IrregularityParams) -> f64 {
        let d_omega = (p.omega_max - p.omega_min) / p.components as f64;
        let n_fft = fft_size((16.0 * p.omega_max / d_omega).ceil() as usize).max(p.components);
        2.0 * PI / (d_omega * n_fft as f64)
    }

    /// Whether the profile is identically zero.
    pub fn is_smooth(&self) -> bool {
        self.samples.is_empty()
    }

    /// Whether x (m) lies within the tabulated range (a smooth profile covers everything).
    #[inline]
    pub fn covers(&self, x: f64) -> bool {
        self.samples.is_empty()
            || (x >= self.x0 && (x - self.x0) * self.inv_dx <= (self.samples.len() - 1) as f64)
    }

    /// [r, dr/dx, d2r/dx2] at x (m, -, 1/m); held constant beyond the tabulated range.
    #[inline]
    pub fn at(&self, x: f64) -> [f64; 3] {
        if self.samples.is_empty() {
            return [0.0; 3];
        }
        let last = self.samples.len() - 1;
        let u = ((x - self.x0) * self.inv_dx).clamp(0.0, last as f64);
        let i = (u as usize).min(last.saturating_sub(1));
        let w = u - i as f64;
        let (a, b) = (&self.samples[i], &self.samples[(i + 1).min(last)]);
        [
            a[0] + w * (b[0] - a[0]),
            a[1] + w * (b[1] - a[1]),
            a[2] + w * (b[2] - a[2]),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{IrregularityKind, Params};

    fn params(seed: u64) -> IrregularityParams {
        let mut p = Params::resonance().irregularity;
        p.kind = IrregularityKind::Psd;
        p.seed = seed;
        p
    }

    /// `av_scale` multiplies the PSD, so the same seed's profile scales by sqrt(av_scale)
    /// (the phases do not depend on it; 1e-12 relative: the rounding of the square root), and
    /// 0 gives an exactly flat rail.
    #[test]
    fn av_scale_scales_the_amplitudes_by_its_square_root() {
        let full = params(5);
        let mut graded = params(5);
        graded.av_scale = 0.09;
        let mut flat = params(5);
        flat.av_scale = 0.0;
        let (a, b, c) = (
            Profile::generate(&full, -10.0, 100.0),
            Profile::generate(&graded, -10.0, 100.0),
            Profile::generate(&flat, -10.0, 100.0),
        );
        let peak = (0..1000)
            .map(|i| a.at(0.1 * i as f64)[0].abs())
            .fold(0.0, f64::max);
        assert!(peak > 1e-4, "the full profile is rough: {peak}");
        for i in 0..1000 {
            let x = 0.1 * i as f64;
            for j in 0..3 {
                let (ra, rb) = (a.at(x)[j], b.at(x)[j]);
                assert!((rb - 0.3 * ra).abs() <= 1e-12 * ra.abs().max(1e-300) + 1e-18);
                assert_eq!(c.at(x)[j], 0.0);
            }
        }
        let (vb, va) = (
            band_variance(&graded, 0.1, 1.0),
            band_variance(&full, 0.1, 1.0),
        );
        assert!((vb / va - 0.09).abs() < 1e-14);
    }

    /// Over one period 2 pi / dOmega the harmonics are orthogonal, so the sample variance of any
    /// realisation equals sum_j S(Omega_j) dOmega; the midpoint rule puts that within 0.5 % of
    /// the closed-form integral of S for 512 components over [2 pi/100, 2 pi] rad/m.
    #[test]
    fn sample_variance_matches_psd_integral() {
        let p = params(7);
        let d_omega = (p.omega_max - p.omega_min) / p.components as f64;
        let period = 2.0 * PI / d_omega;
        let prof = Profile::generate(&p, 0.0, period);
        let n = 200_000;
        let (mut sum, mut sum2) = (0.0, 0.0);
        for i in 0..n {
            let r = prof.at(period * i as f64 / n as f64)[0];
            sum += r;
            sum2 += r * r;
        }
        let var = sum2 / n as f64 - (sum / n as f64).powi(2);
        let exact = band_variance(&p, p.omega_min, p.omega_max);
        assert!(
            (var / exact - 1.0).abs() < 0.01,
            "sample {var:e} vs integral {exact:e}"
        );
        // And the closed form agrees with a numerical quadrature of Eq. 26.
        let m = 200_000;
        let h = (p.omega_max - p.omega_min) / m as f64;
        let quad: f64 = (0..m)
            .map(|j| psd(&p, p.omega_min + (j as f64 + 0.5) * h) * h)
            .sum();
        assert!((quad / exact - 1.0).abs() < 1e-6);
    }

    /// At grid nodes the central difference of the interpolated profile over one grid spacing
    /// has a truncation error of (Omega dx)^2 / 6 <= 2.6 % for the shortest wavelength
    /// (16 points per wavelength); the tabulated derivatives must agree within that.
    #[test]
    fn derivatives_are_consistent() {
        let p = params(3);
        let prof = Profile::generate(&p, -10.0, 40.0);
        let dx = 1.0 / prof.inv_dx;
        let (mut err1, mut err2, mut ref1, mut ref2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for i in 1..(prof.samples.len() - 1) {
            let x = prof.x0 + i as f64 * dx;
            let [_, d, dd] = prof.at(x);
            let fd = (prof.at(x + dx)[0] - prof.at(x - dx)[0]) / (2.0 * dx);
            let fdd = (prof.at(x + dx)[1] - prof.at(x - dx)[1]) / (2.0 * dx);
            err1 = err1.max((fd - d).abs());
            err2 = err2.max((fdd - dd).abs());
            ref1 = ref1.max(d.abs());
            ref2 = ref2.max(dd.abs());
        }
        assert!(err1 < 0.026 * ref1, "r': {err1:e} vs {ref1:e}");
        assert!(err2 < 0.026 * ref2, "r'': {err2:e} vs {ref2:e}");
    }

    /// The FFT table equals the spectral sum of Eq. 26's realisation evaluated term by term
    /// (r, r', r'' with the same amplitudes and phases), at grid nodes across the stretch and
    /// past one period (the wrap-around), to 1e-12 of the amplitude scale.
    #[test]
    fn table_equals_the_direct_spectral_sum() {
        let p = params(11);
        let d_omega = (p.omega_max - p.omega_min) / p.components as f64;
        let period = 2.0 * PI / d_omega;
        let prof = Profile::generate(&p, -37.5, 1.3 * period);
        let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
        let terms: Vec<(f64, f64, f64)> = (0..p.components)
            .map(|j| {
                let omega = p.omega_min + (j as f64 + 0.5) * d_omega;
                let amp = (2.0 * psd(&p, omega) * d_omega).sqrt();
                (omega, amp, rng.random::<f64>() * 2.0 * PI)
            })
            .collect();
        let dx = 1.0 / prof.inv_dx;
        let scale = band_variance(&p, p.omega_min, p.omega_max).sqrt();
        let step = prof.samples.len() / 97;
        for i in (0..prof.samples.len()).step_by(step) {
            let x = prof.x0 + i as f64 * dx;
            let mut direct = [0.0; 3];
            for &(w, a, th) in &terms {
                let (s, c) = (w * x + th).sin_cos();
                direct[0] += a * c;
                direct[1] -= a * w * s;
                direct[2] -= a * w * w * c;
            }
            let w = p.omega_max;
            for d in 0..3 {
                let tol = 1e-12 * scale * w.powi(d as i32) * 1e3;
                let got = prof.samples[i][d];
                assert!(
                    (got - direct[d]).abs() < tol,
                    "x = {x}, derivative {d}: {got:e} vs {:e}",
                    direct[d]
                );
            }
        }
        assert!(prof.samples.len() as f64 * dx > 1.3 * period);
        assert!(
            dx <= 2.0 * PI / p.omega_max / 16.0,
            "16 points per shortest wavelength"
        );
    }

    #[test]
    fn fft_sizes_are_smooth_and_minimal() {
        assert_eq!(fft_size(8275), 8640);
        assert_eq!(fft_size(1), 1);
        assert_eq!(fft_size(7), 8);
        assert_eq!(fft_size(1024), 1024);
    }

    #[test]
    fn seeds_are_deterministic_and_distinct() {
        let a = Profile::generate(&params(1), 0.0, 50.0);
        let b = Profile::generate(&params(1), 0.0, 50.0);
        let c = Profile::generate(&params(2), 0.0, 50.0);
        assert_eq!(a.at(12.34)[0].to_bits(), b.at(12.34)[0].to_bits());
        assert_ne!(a.at(12.34)[0], c.at(12.34)[0]);
    }
}
