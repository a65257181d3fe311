//! The axes of a panel: the padded value range, the tick values of a logarithmic axis and
//! the tick labels.

/// A padded range of `values`; a degenerate or empty one is widened.
pub(super) fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return if log { (0.1, 1.0) } else { (0.0, 1.0) };
    }
    if log {
        let (lo, hi) = if hi / lo < 1.0 + 1e-9 {
            (lo / 2.0, hi * 2.0)
        } else {
            let f = (hi / lo).powf(0.05);
            (lo / f, hi * f)
        };
        (lo, hi)
    } else if hi - lo <= 1e-12 * hi.abs().max(1.0) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    } else {
        let d = 0.05 * (hi - lo);
        (lo - d, hi + d)
    }
}

/// A tick label of an axis spanning `span`: a value within 1e-9 of the span from zero is
/// rounding noise of the tick arithmetic and reads `0` (not `-2.8e-17`).
pub(super) fn tick_on(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        return "0".into();
    }
    tick(&v)
}

/// A tick label with about three significant digits and no trailing zeros.
pub(super) fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 || !a.is_finite() {
        return if a == 0.0 { "0".into() } else { v.to_string() };
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    let decimals = (2 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Labelled and light tick values of a log axis over `lo..hi`: `1, 2, 5 x 10^k` (every
/// integer mantissa when that gives fewer than four), and every integer mantissa as light lines.
pub(super) fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let in_range = |v: &f64| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9);
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let with = |mantissas: &[f64]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| mantissas.iter().map(move |m| m * 10f64.powi(k)))
            .filter(in_range)
            .collect()
    };
    let all = with(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    let mut bold = with(&[1.0, 2.0, 5.0]);
    if bold.len() < 4 {
        bold = all.clone();
    }
    if (k1 - k0) > 6 {
        bold = with(&[1.0]);
    }
    (bold, all)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(&0.30000000000000004), "0.3");
        assert_eq!(tick(&100.0), "100");
        assert_eq!(tick(&0.05), "0.05");
        assert_eq!(tick(&2.5), "2.5");
        assert_eq!(tick(&-0.125), "-0.125");
        assert_eq!(tick(&0.0), "0");
        assert_eq!(tick(&2e-5), "2.0e-5");
    }

    #[test]
    fn rounding_noise_at_zero_reads_zero() {
        assert_eq!(tick_on(-2.8e-17, 0.16), "0");
        assert_eq!(tick_on(6.9e-18, 0.16), "0");
        assert_eq!(tick_on(0.02, 0.16), "0.02");
        assert_eq!(tick_on(2e-5, 1e-4), "2.0e-5");
    }

    #[test]
    fn log_ticks_are_round() {
        let (bold, light) = log_ticks(0.015, 0.35);
        let want = [0.02, 0.05, 0.1, 0.2];
        assert_eq!(bold.len(), want.len());
        assert!(bold.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12));
        assert_eq!(light.len(), 8 + 3);
        let (bold, _) = log_ticks(0.11, 0.35);
        assert_eq!(bold.len(), 2);
    }

    #[test]
    fn axis_ranges_are_padded_and_never_degenerate() {
        let (a, b) = axis_range([1.0, 1.0].into_iter(), false);
        assert!(a < 1.0 && b > 1.0);
        let (a, b) = axis_range([0.0, 10.0].into_iter(), false);
        assert!((a + 0.5).abs() < 1e-12 && (b - 10.5).abs() < 1e-12);
        let (a, b) = axis_range([0.01, 1.0].into_iter(), true);
        assert!(a > 0.0 && a < 0.01 && b > 1.0);
        assert_eq!(axis_range(std::iter::empty(), false), (0.0, 1.0));
    }
}
