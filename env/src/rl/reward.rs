//! The reward, term by term.
//!
//! With A_t the peak |car-body acceleration| over all vehicles and all Newmark steps of the
//! control period, r = A_t / a_rst, and E_t = mean_k ((V_k - R0 i0) / (R0 i0))^2:
//!
//! cost_t = w_acc r^2 + w_exceed max(0, r - 1) + w_effort E_t + w_peak (P_t - P_{t-1}) / a_rst
//!          + w_gap max(0, (G_t - gap_margin) / (gap_limit - gap_margin)),
//! reward_t = -min(cost_t, cost_cap),
//!
//! with P_t the running peak max_{s <= t} A_s (so the w_peak terms of a passage sum to
//! w_peak a_v,max / a_rst, the benchmark's objective) and G_t the largest |h - h0| / h0 over
//! the vehicles and the period's steps. On the step that loses levitation, leaves the gap band
//! (1 -/+ gap_limit) h0 or fails to converge the reward is
//! -(loss_penalty + cost_cap * remaining steps), so that failing is worse than any passage.

use super::options::EnvOptions;

/// The weights of the reward (from [`EnvOptions`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardWeights {
    /// w_acc.
    pub acc: f64,
    /// w_exceed.
    pub exceed: f64,
    /// w_effort.
    pub effort: f64,
    /// w_peak.
    pub peak: f64,
    /// w_gap.
    pub gap: f64,
    /// gap_margin (fraction of h0).
    pub gap_margin: f64,
    /// gap_limit (fraction of h0).
    pub gap_limit: f64,
    /// cost_cap.
    pub cost_cap: f64,
    /// loss_penalty.
    pub loss_penalty: f64,
}

impl RewardWeights {
    /// The weights of `options`.
    pub fn new(options: &EnvOptions) -> RewardWeights {
        RewardWeights {
            acc: options.w_acc,
            exceed: options.w_exceed,
            effort: options.w_effort,
            peak: options.w_peak,
            gap: options.w_gap,
            gap_margin: options.gap_margin,
            gap_limit: options.gap_limit,
            cost_cap: options.cost_cap,
            loss_penalty: options.loss_penalty,
        }
    }
}

/// The terms of one step's reward, kept apart so that `info` can carry each.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RewardTerms {
    /// w_acc r^2.
    pub acceleration: f64,
    /// w_exceed max(0, r - 1).
    pub exceedance: f64,
    /// w_effort E_t.
    pub effort: f64,
    /// w_peak (P_t - P_{t-1}) / a_rst.
    pub peak: f64,
    /// w_gap max(0, (G_t - gap_margin) / (gap_limit - gap_margin)).
    pub gap: f64,
    /// cost_t = min(sum of the terms, cost_cap); cost_cap on a failing step.
    pub cost: f64,
    /// loss_penalty + cost_cap * remaining steps on a failing step, else 0.
    pub failure: f64,
    /// Whether the step failed (levitation lost or not converged).
    pub failed: bool,
    /// The constraint cost c_t of the step, apart from the reward (`info["cost"]`,
    /// `docs/model.md` 5.12): the share of the gap margin used beyond gap_margin,
    /// min(1, max(0, (G_t - gap_margin) / (gap_limit - gap_margin))), plus 1 on the step that
    /// left the band or lost levitation; so 0 while every gap stays within gap_margin h0 of h0.
    pub safety: f64,
}

impl RewardTerms {
    /// The terms of a completed step with peak acceleration `peak` = A_t (m/s^2), control
    /// effort `effort` = E_t and the episode's prescribed acceleration `a_rst` (m/s^2).
    pub fn completed(w: &RewardWeights, peak: f64, effort: f64, a_rst: f64) -> RewardTerms {
        RewardTerms::measured(
            w,
            &Measured {
                peak,
                rise: 0.0,
                gap_excursion: 0.0,
                effort,
            },
            a_rst,
        )
    }

    /// The terms of a completed step with the measures `m` and the episode's `a_rst` (m/s^2).
    /// With no rise and no gap excursion past the margin, the cost is bit for bit
    /// [`RewardTerms::completed`]'s.
    pub fn measured(w: &RewardWeights, m: &Measured, a_rst: f64) -> RewardTerms {
        let ratio = m.peak / a_rst;
        let acceleration = w.acc * ratio * ratio;
        let exceedance = w.exceed * (ratio - 1.0).max(0.0);
        let effort = w.effort * m.effort;
        let peak = w.peak * (m.rise / a_rst);
        let used = (m.gap_excursion - w.gap_margin) / (w.gap_limit - w.gap_margin);
        let gap = w.gap * used.max(0.0);
        let safety = if used.is_nan() {
            1.0
        } else {
            used.clamp(0.0, 1.0)
        };
        let cost = acceleration + exceedance + effort + peak + gap;
        RewardTerms {
            acceleration,
            exceedance,
            effort,
            peak,
            gap,
            cost: if cost.is_finite() {
                cost.min(w.cost_cap)
            } else {
                w.cost_cap
            },
            failure: 0.0,
            failed: false,
            safety,
        }
    }

    /// The terms of the step that failed with `remaining` environment steps left.
    pub fn failing(w: &RewardWeights, remaining: usize) -> RewardTerms {
        RewardTerms {
            cost: w.cost_cap,
            failure: w.loss_penalty + w.cost_cap * remaining as f64,
            failed: true,
            safety: 2.0,
            ..RewardTerms::default()
        }
    }

    /// reward_t: -failure on a failing step, else -cost.
    pub fn reward(&self) -> f64 {
        if self.failed {
            -self.failure
        } else {
            -self.cost
        }
    }
}

/// What one completed step measured, the input of [`RewardTerms::measured`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Measured {
    /// A_t: peak |car-body acceleration| over vehicles and the period's steps (m/s^2).
    pub peak: f64,
    /// P_t - P_{t-1} >= 0: the rise of the running peak (m/s^2).
    pub rise: f64,
    /// G_t: the largest |h - h0| / h0 over vehicles and the period's steps.
    pub gap_excursion: f64,
    /// E_t.
    pub effort: f64,
}

/// Control effort E_t = mean_k ((V_k - V0) / V0)^2 of the coil voltages `volts` (V) around
/// the nominal voltage `v0` = R0 i0 (V); 0 for V0 <= 0.
pub fn control_effort(volts: impl ExactSizeIterator<Item = f64>, v0: f64) -> f64 {
    let n = volts.len();
    if v0 <= 0.0 || n == 0 {
        return 0.0;
    }
    let s = volts.fold(0.0, |s, v| {
        let d = (v - v0) / v0;
        s + d * d
    });
    s / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn weights() -> RewardWeights {
        RewardWeights::new(&EnvOptions::default())
    }

    #[test]
    fn terms_add_up_and_cap() {
        let w = weights();
        let t = RewardTerms::completed(&w, 0.2, 0.5, 0.1);
        assert!((t.acceleration - 4.0).abs() < 1e-12);
        assert!((t.exceedance - 1.0).abs() < 1e-12);
        assert!((t.effort - 0.05).abs() < 1e-12);
        assert!((t.reward() + 5.05).abs() < 1e-12);
        let t = RewardTerms::completed(&w, 1.0, 0.0, 0.1);
        assert_eq!(t.cost, w.cost_cap);
        assert_eq!(
            RewardTerms::completed(&w, f64::NAN, 0.0, 0.1).cost,
            w.cost_cap
        );
        let t = RewardTerms::completed(&w, 0.05, 0.0, 0.1);
        assert_eq!(t.exceedance, 0.0);
        // The ratio is to the episode's a_rst: 0.2 against 0.2 m/s^2 is r = 1.
        let t = RewardTerms::completed(&w, 0.2, 0.0, 0.2);
        assert!((t.acceleration - 1.0).abs() < 1e-12 && t.exceedance == 0.0);
    }

    #[test]
    fn peak_and_gap_terms() {
        let mut o = EnvOptions::default();
        (o.w_peak, o.w_gap, o.gap_margin, o.gap_limit) = (2.0, 3.0, 0.5, 0.7);
        let w = RewardWeights::new(&o);
        let m = Measured {
            peak: 0.05,
            rise: 0.02,
            gap_excursion: 0.6,
            effort: 0.0,
        };
        let t = RewardTerms::measured(&w, &m, 0.1);
        assert!((t.peak - 0.4).abs() < 1e-12, "{}", t.peak);
        assert!((t.gap - 1.5).abs() < 1e-12, "{}", t.gap);
        assert!((t.cost - (0.25 + 0.4 + 1.5)).abs() < 1e-12);
        // Below the margin, no gap term; no rise, no peak term: the plain terms bit for bit.
        let quiet = Measured {
            rise: 0.0,
            gap_excursion: 0.4,
            ..m
        };
        let t = RewardTerms::measured(&w, &quiet, 0.1);
        assert_eq!((t.peak, t.gap), (0.0, 0.0));
        assert_eq!(t, RewardTerms::completed(&w, 0.05, 0.0, 0.1));
    }

    #[test]
    fn failing_is_worse_than_any_passage() {
        let w = weights();
        let t = RewardTerms::failing(&w, 30);
        assert_eq!(t.reward(), -(100.0 + 10.0 * 30.0));
        assert_eq!(t.cost, w.cost_cap);
        assert!(t.reward() < -w.cost_cap * 30.0);
    }

    #[test]
    fn effort_is_relative_squared_deviation() {
        assert_eq!(control_effort([20.0, 20.0].into_iter(), 20.0), 0.0);
        assert!((control_effort([22.0, 18.0].into_iter(), 20.0) - 0.01).abs() < 1e-15);
        assert_eq!(control_effort([5.0].into_iter(), 0.0), 0.0);
    }
}
