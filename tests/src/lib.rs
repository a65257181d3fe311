//! Validation tests live in `tests/`; what several of them compare against lives here.

use std::f64::consts::PI;

/// Fryba's closed form for a constant force P crossing an undamped simple beam:
/// u(L/2, t) = v0 sum_n sin(n pi/2) / (n^2 (n^2 - alpha^2)) [sin(n w t) - (alpha/n) sin(n^2 w1 t)],
/// v0 = 2 P L^3 / (pi^4 EI), w = pi v / L, alpha = w / w1 (and its limit at n = alpha).
pub fn fryba_mid_span(p0: f64, l: f64, ei: f64, w1: f64, alpha: f64, t: f64, terms: usize) -> f64 {
    let v0 = 2.0 * p0 * l.powi(3) / (PI.powi(4) * ei);
    let w = alpha * w1;
    (1..=terms)
        .map(|n| {
            let nf = n as f64;
            let s = (nf * PI / 2.0).sin();
            let denom = nf * nf - alpha * alpha;
            let term = if denom.abs() < 1e-9 {
                // n = alpha (only n = 1 here): the resonant limit.
                ((nf * w * t).sin() - nf * w * t * (nf * w * t).cos()) / (2.0 * nf * nf)
            } else {
                ((nf * w * t).sin() - alpha / nf * (nf * nf * w1 * t).sin()) / (nf * nf * denom)
            };
            s * term
        })
        .sum::<f64>()
        * v0
}
