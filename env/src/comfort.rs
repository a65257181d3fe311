//! Ride comfort as railway engineers measure it, from a car-body acceleration history.
//!
//! - **Sperling ride index Wz** (vertical), spectral form: for each harmonic of amplitude b
//!   (cm/s^2) at frequency f (Hz), Wz_i = 0.896 (b^3 F(f) / f)^(1/10) with the vertical
//!   weighting F(f) = 0.325 f^2 (0.5 <= f < 5.9 Hz), 400 / f^2 (5.9 <= f < 20 Hz), 1 (20 Hz and
//!   above), and Wz = (sum_i Wz_i^10)^(1/10) over 0.5-30 Hz. Harmonics are the bins of one DFT
//!   of the whole record (amplitude 2 |X_i| / N).
//! - **ISO 2631-1 weighted RMS a_w** with the vertical weighting W_k: the product of the
//!   band-limiting high pass (0.4 Hz) and low pass (100 Hz), both second-order Butterworth,
//!   the acceleration-velocity transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and the upward step
//!   (f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91), applied to the DFT of the record; the
//!   RMS follows by Parseval's theorem.
//!
//! Both come from the same amplitude spectrum of a record: [`Analyser`] computes it once per
//! record, with one FFT plan per record length (kept by its planner) and reused buffers, and
//! derives both indices from it; [`sperling_wz`] and [`iso2631_awk_rms`] are the same on one
//! plain slice. [`Comfort::of_records`] and [`Comfort::of_columns`] apply one analyser to every
//! vehicle of a train (a recorded run's [`crate::metrics::History::comfort`]). `docs/model.md`
//! 10 gives the tests.

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The spectra of acceleration records and the two comfort indices of each: an FFT planner
/// (which builds one plan, twiddles included, per record length and hands it out again for the
/// next record of that length), the transform's buffers, and |W_k| at the bins of the last
/// record length and sampling step, all reused from record to record. Not shared between
/// threads; each thread or caller keeps its own.
pub struct Analyser {
    planner: FftPlanner<f64>,
    /// The record, mean removed, then its DFT (length N).
    buf: Vec<Complex<f64>>,
    /// The FFT's scratch space.
    scratch: Vec<Complex<f64>>,
    /// |X_i| of the last record, bins 0..=N/2.
    amplitudes: Vec<f64>,
    /// |W_k(i df)| at bins 0..=N/2 for `weights_for` = (N, dt in bits).
    weights: Vec<f64>,
    weights_for: Option<(usize, u64)>,
}

impl Default for Analyser {
    fn default() -> Analyser {
        Analyser::new()
    }
}

impl Analyser {
    /// An analyser without plans yet (the first record of each length builds one).
    pub fn new() -> Analyser {
        Analyser {
            planner: FftPlanner::new(),
            buf: Vec::new(),
            scratch: Vec::new(),
            amplitudes: Vec::new(),
            weights: Vec::new(),
            weights_for: None,
        }
    }

    /// Amplitude spectrum |X_i| of the DFT of the record in `buf` (mean removed here, at
    /// least 2 samples), bins 0..=N/2, into `amplitudes`.
    fn spectrum(&mut self) {
        let n = self.buf.len();
        let mean = self.buf.iter().map(|z| z.re).sum::<f64>() / n as f64;
        self.buf.iter_mut().for_each(|z| z.re -= mean);
        let fft = self.planner.plan_fft_forward(n);
        let zero = Complex::new(0.0, 0.0);
        self.scratch.resize(fft.get_inplace_scratch_len(), zero);
        fft.process_with_scratch(&mut self.buf, &mut self.scratch);
        self.amplitudes.clear();
        self.amplitudes
            .extend(self.buf[..=n / 2].iter().map(|z| z.norm()));
    }

    /// |W_k| at the bins of a record of `n` samples taken every `dt` (s), computed once per
    /// (n, dt), into `weights`.
    fn weights(&mut self, n: usize, dt: f64) {
        if self.weights_for != Some((n, dt.to_bits())) {
            let df = 1.0 / (n as f64 * dt);
            self.weights.clear();
            self.weights
                .extend((0..=n / 2).map(|i| iso2631_wk(i as f64 * df)));
            self.weights_for = Some((n, dt.to_bits()));
        }
    }

    /// Sperling Wz and ISO 2631-1 a_w (m/s^2) of the vertical acceleration record `acc`
    /// (m/s^2) sampled every `dt` (s), from one spectrum.
    pub fn indices(&mut self, acc: &[f64], dt: f64) -> (f64, f64) {
        self.indices_of(acc.iter().copied(), dt)
    }

    /// [`Analyser::indices`] of a record given sample by sample (m/s^2, every `dt` s), such
    /// as one column of a row-major history, read once.
    pub fn indices_of(&mut self, acc: impl IntoIterator<Item = f64>, dt: f64) -> (f64, f64) {
        self.buf.clear();
        self.buf
            .extend(acc.into_iter().map(|x| Complex::new(x, 0.0)));
        let n = self.buf.len();
        if n < 2 {
            // No bins: both sums are empty.
            return (
                sperling_of_spectrum(&[], n, dt),
                awk_rms_of_spectrum(&[], &[], n),
            );
        }
        self.weights(n, dt);
        self.spectrum();
        let wz = sperling_of_spectrum(&self.amplitudes, n, dt);
        let aw = awk_rms_of_spectrum(&self.amplitudes, &self.weights, n);
        (wz, aw)
    }
}

/// Sperling Wz from the amplitude spectrum `spec` (|X_i|, bins 0..=N/2) of a record of `n`
/// samples taken every `dt` (s).
fn sperling_of_spectrum(spec: &[f64], n: usize, dt: f64) -> f64 {
    let df = 1.0 / (n as f64 * dt);
    let mut sum = 0.0;
    for (i, x) in spec.iter().enumerate().skip(1) {
        let f = i as f64 * df;
        if !(0.5..=30.0).contains(&f) {
            continue;
        }
        let b_cm = 100.0 * 2.0 * x / n as f64;
        sum += b_cm.powi(3) * sperling_weight(f) / f;
    }
    0.896 * sum.powf(0.1)
}

/// ISO 2631-1 a_w (m/s^2) from the amplitude spectrum `spec` (|X_i|, bins 0..=N/2) of a record
/// of `n` samples and |W_k| at the same bins, `weights`.
fn awk_rms_of_spectrum(spec: &[f64], weights: &[f64], n: usize) -> f64 {
    let mut sum = 0.0;
    for (i, (x, w)) in spec.iter().zip(weights).enumerate().skip(1) {
        // One-sided: every bin but the Nyquist one (for even N) stands for two.
        let two_sided = if 2 * i == n { 1.0 } else { 2.0 };
        sum += two_sided * (w * x).powi(2);
    }
    (sum / (n as f64 * n as f64)).sqrt()
}

/// Sperling's vertical frequency weighting F(f) (dimensionless).
pub fn sperling_weight(f: f64) -> f64 {
    if f < 5.9 {
        0.325 * f * f
    } else if f < 20.0 {
        400.0 / (f * f)
    } else {
        1.0
    }
}

/// Sperling ride index Wz of a vertical acceleration record `acc` (m/s^2) sampled every `dt` (s).
pub fn sperling_wz(acc: &[f64], dt: f64) -> f64 {
    Analyser::new().indices(acc, dt).0
}

/// |W_k(f)|, the ISO 2631-1 vertical weighting (band limiting included), at f (Hz).
pub fn iso2631_wk(f: f64) -> f64 {
    if f <= 0.0 {
        return 0.0;
    }
    let s = Complex::new(0.0, 2.0 * PI * f);
    let w = |hz: f64| 2.0 * PI * hz;
    let (w1, w2, w3, w4, w5, w6) = (w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35));
    let (q1, q2, q4, q5, q6) = (0.5f64.sqrt(), 0.5f64.sqrt(), 0.63, 0.91, 0.91);
    let high = s * s / (s * s + s * w1 / q1 + w1 * w1);
    let low = w2 * w2 / (s * s + s * w2 / q2 + w2 * w2);
    let transition = (1.0 + s / w3) / (1.0 + s / (q4 * w4) + s * s / (w4 * w4));
    // The upward step: (w5 / w6)^2 = 0.50 below f5, 1 above f6.
    let step = (s * s + s * w5 / q5 + w5 * w5) / (s * s + s * w6 / q6 + w6 * w6);
    (high * low * transition * step).norm()
}

/// ISO 2631-1 frequency-weighted RMS acceleration a_w (m/s^2, weighting W_k) of the record
/// `acc` (m/s^2) sampled every `dt` (s).
pub fn iso2631_awk_rms(acc: &[f64], dt: f64) -> f64 {
    Analyser::new().indices(acc, dt).1
}

/// Ride comfort of a run: the worst vehicle, and the first and last vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Comfort {
    /// Sperling Wz of the worst vehicle.
    pub sperling_wz: f64,
    /// Sperling Wz of the first vehicle.
    pub sperling_wz_first: f64,
    /// Sperling Wz of the last vehicle.
    pub sperling_wz_last: f64,
    /// ISO 2631-1 W_k-weighted RMS acceleration of the worst vehicle (m/s^2).
    pub iso2631_awk_rms: f64,
    /// The same for the first vehicle (m/s^2).
    pub iso2631_awk_rms_first: f64,
    /// The same for the last vehicle (m/s^2).
    pub iso2631_awk_rms_last: f64,
}

impl Comfort {
    /// Comfort of a train from its car-body acceleration records `accelerations` (m/s^2, one
    /// record per vehicle, first vehicle first) sampled every `dt` (s); `None` without vehicles
    /// or with fewer than 16 samples.
    pub fn of_records(accelerations: &[Vec<f64>], dt: f64) -> Option<Comfort> {
        let len = accelerations.first().map_or(0, Vec::len);
        Comfort::of_columns(accelerations.len(), len, dt, |k| {
            accelerations[k].iter().copied()
        })
    }

    /// [`Comfort::of_records`] of `vehicles` records of `len` samples each (m/s^2, every `dt`
    /// s), record k (0 = first vehicle) given sample by sample by `record(k)`: the columns of a
    /// history read in place. One [`Analyser`] serves every vehicle.
    pub fn of_columns<I: IntoIterator<Item = f64>>(
        vehicles: usize,
        len: usize,
        dt: f64,
        mut record: impl FnMut(usize) -> I,
    ) -> Option<Comfort> {
        let n = vehicles;
        if n == 0 || len < 16 {
            return None;
        }
        let mut analyser = Analyser::new();
        let mut wz = Vec::with_capacity(n);
        let mut aw = Vec::with_capacity(n);
        for k in 0..n {
            let (w, a) = analyser.indices_of(record(k), dt);
            wz.push(w);
            aw.push(a);
        }
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        Some(Comfort {
            sperling_wz: max(&wz),
            sperling_wz_first: wz[0],
            sperling_wz_last: wz[n - 1],
            iso2631_awk_rms: max(&aw),
            iso2631_awk_rms_first: aw[0],
            iso2631_awk_rms_last: aw[n - 1],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(amplitude: f64, f: f64, dt: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| amplitude * (2.0 * PI * f * i as f64 * dt).sin())
            .collect()
    }

    /// A pure 2 Hz sine of 0.1 m/s^2 (10 cm/s^2) on a bin: Wz = 0.896 (10^3 0.325 2^2 / 2)^0.1
    /// = 1.7132, worked by hand from Sperling's formula.
    #[test]
    fn sperling_of_a_pure_tone_matches_the_formula() {
        let acc = sine(0.1, 2.0, 1e-3, 10_000);
        let wz = sperling_wz(&acc, 1e-3);
        let by_hand = 0.896 * (1000.0f64 * 0.325 * 4.0 / 2.0).powf(0.1);
        assert!((wz - by_hand).abs() < 1e-6, "{wz} vs {by_hand}");
        assert!((by_hand - 1.7132).abs() < 1e-3);
        // Above 20 Hz the weighting is 1: 25 Hz, 1 m/s^2.
        let wz = sperling_wz(&sine(1.0, 25.0, 1e-3, 10_000), 1e-3);
        assert!((wz - 0.896 * (1e6f64 / 25.0).powf(0.1)).abs() < 1e-6);
    }

    /// |W_k| against ISO 2631-1:1997 Table 3 (factors x 1000 at the one-third-octave centres:
    /// 1 Hz 482, 2 Hz 531, 4 Hz 967, 8 Hz 1036, 16 Hz 768, 31.5 Hz 405); the table is the
    /// rounded analytic weighting, so 1 % holds.
    #[test]
    fn wk_matches_the_standard_table() {
        for (f, table) in [
            (1.0, 0.482),
            (2.0, 0.531),
            (4.0, 0.967),
            (8.0, 1.036),
            (16.0, 0.768),
            (31.5, 0.405),
        ] {
            let w = iso2631_wk(f);
            assert!((w / table - 1.0).abs() < 0.01, "{f} Hz: {w} vs {table}");
        }
    }

    /// A pure tone of amplitude A at 4 Hz: a_w = |W_k(4)| A / sqrt(2) (Parseval).
    #[test]
    fn weighted_rms_of_a_pure_tone() {
        let acc = sine(0.5, 4.0, 1e-3, 8_000);
        let aw = iso2631_awk_rms(&acc, 1e-3);
        let expected = iso2631_wk(4.0) * 0.5 / 2f64.sqrt();
        assert!((aw / expected - 1.0).abs() < 1e-9, "{aw} vs {expected}");
    }

    /// One analyser reused across records of two lengths and two sampling steps gives, bit for
    /// bit, what a fresh one gives each record (its plans and W_k table follow the record).
    #[test]
    fn a_reused_analyser_matches_fresh_ones() {
        let a = sine(0.3, 3.0, 1e-3, 5_000);
        let b: Vec<f64> = sine(0.2, 7.5, 1e-3, 4_097)
            .iter()
            .zip(sine(0.05, 21.0, 1e-3, 4_097))
            .map(|(x, y)| x + y)
            .collect();
        let mut reused = Analyser::new();
        for (acc, dt) in [(&a, 1e-3), (&b, 1e-3), (&a, 1e-3), (&b, 2e-3), (&a, 1e-3)] {
            let (wz, aw) = reused.indices(acc, dt);
            assert_eq!(wz.to_bits(), sperling_wz(acc, dt).to_bits());
            assert_eq!(aw.to_bits(), iso2631_awk_rms(acc, dt).to_bits());
        }
    }
}
