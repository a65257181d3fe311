//! What a passage is judged by, declared once: the gap band of a feasible passage
//! ([`GapBand`], [`GAP_BAND`]), a passage's [`Outcome`] (feasible, meets a_rst, its margins) and
//! the one feasibility-first chooser of constant settings ([`choose_constant`]).
//!
//! Every table of the project (the benchmark, the graded and rough studies, the RL evaluation,
//! the bound) reads feasibility from here, and Python reads the band from `_core` (`GAP_BAND`,
//! `outcome`). `docs/model.md` 5.9 gives the band's reason: 0.3 h0 keeps the magnet 3 mm off a
//! rail of the paper's 10 mm nominal gap, and the band is symmetric so that a stiff law cannot
//! trade one side for the other.

use crate::benchmark::lenient_f64;
use crate::metrics::{Status, Summary};
use serde::{Deserialize, Serialize};

/// A band of gaps, as fractions of the nominal gap h0 (Table 1's h0 = 10 mm): a passage keeps it
/// when every gap of every vehicle stays strictly inside (lower, upper) x h0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GapBand {
    /// The smallest gap allowed (fraction of h0, -).
    pub lower: f64,
    /// The largest gap allowed (fraction of h0, -).
    pub upper: f64,
}

/// The band of a feasible passage, (0.3, 1.7) h0: half-width 0.7 h0, what the bound's
/// `--gap-band` and the RL `gap_limit` call 0.7.
pub const GAP_BAND: GapBand = GapBand {
    lower: 0.3,
    upper: 1.7,
};

impl GapBand {
    /// The symmetric band (1 - b, 1 + b) h0 of half-width `b` (fraction of h0).
    pub fn symmetric(half_width: f64) -> GapBand {
        GapBand {
            lower: 1.0 - half_width,
            upper: 1.0 + half_width,
        }
    }

    /// The half-width (fraction of h0): the largest |h / h0 - 1| the band allows on its
    /// narrower side (0.7 for [`GAP_BAND`], exactly).
    pub const fn half_width(&self) -> f64 {
        let below = 1.0 - self.lower;
        let above = self.upper - 1.0;
        if below < above {
            below
        } else {
            above
        }
    }

    /// Whether gaps from `min_ratio` to `max_ratio` (fractions of h0) lie strictly inside; NaN
    /// (no gap recorded) is outside.
    pub fn contains(&self, min_ratio: f64, max_ratio: f64) -> bool {
        min_ratio > self.lower && max_ratio < self.upper
    }

    /// The smallest distance from the gap extremes to the band's edges (fraction of h0;
    /// negative when a gap left the band).
    pub fn margin(&self, min_ratio: f64, max_ratio: f64) -> f64 {
        (min_ratio - self.lower).min(self.upper - max_ratio)
    }
}

/// The outcome of one passage as every study keeps it: how it ended, its comfort indices and
/// its gap extremes; from these, whether it is feasible and whether it meets a_rst.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// How the run ended.
    pub status: Status,
    /// a_v,max: the train's peak car-body acceleration over the window (m/s², Eq. 20).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_v_max: f64,
    /// a_g,max: the guideway's peak mid-span acceleration (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_g_max: f64,
    /// Smallest gap over h0 (-; NaN without a gap).
    #[serde(deserialize_with = "lenient_f64")]
    pub gap_min_ratio: f64,
    /// Largest gap over h0 (-; NaN without a gap).
    #[serde(deserialize_with = "lenient_f64")]
    pub gap_max_ratio: f64,
    /// RMS deviation of the coil voltage from R0 i0 (V): the control used.
    #[serde(deserialize_with = "lenient_f64")]
    pub v_rms_dev: f64,
    /// Roughness index of this passage (m/s², `docs/model.md` 5.10).
    #[serde(deserialize_with = "lenient_f64")]
    pub roughness_index: f64,
}

impl Outcome {
    /// From a run's summary with nominal gap `h0` (m).
    pub fn of(s: &Summary, h0: f64) -> Outcome {
        Outcome {
            status: s.status,
            a_v_max: s.a_v_max,
            a_g_max: s.a_g_max,
            gap_min_ratio: s.gap_min.map_or(f64::NAN, |g| g / h0),
            gap_max_ratio: s.gap_max.map_or(f64::NAN, |g| g / h0),
            v_rms_dev: s.v_rms_dev.unwrap_or(f64::NAN),
            roughness_index: s.roughness_index,
        }
    }

    /// Feasible: status ok and every gap inside [`GAP_BAND`].
    pub fn is_feasible(&self) -> bool {
        is_feasible(self.status, self.gap_min_ratio, self.gap_max_ratio)
    }

    /// The largest gap excursion |h / h0 - 1| (-; 1 for a passage that did not end ok).
    pub fn excursion(&self) -> f64 {
        if self.status != Status::Ok {
            return 1.0;
        }
        (1.0 - self.gap_min_ratio).max(self.gap_max_ratio - 1.0)
    }

    /// The smallest margin to [`GAP_BAND`]'s edges (fraction of h0; negative outside).
    pub fn margin(&self) -> f64 {
        GAP_BAND.margin(self.gap_min_ratio, self.gap_max_ratio)
    }

    /// Meets `a_rst` (m/s²): feasible and a_v,max <= a_rst. The one meaning of "meets" in every
    /// table.
    pub fn meets(&self, a_rst: f64) -> bool {
        self.is_feasible() && self.a_v_max <= a_rst
    }
}

/// Feasible: a run that ended `status` ok with its gaps from `gap_min_ratio` to
/// `gap_max_ratio` (fractions of h0) inside [`GAP_BAND`]. For rows that keep the three apart.
pub fn is_feasible(status: Status, gap_min_ratio: f64, gap_max_ratio: f64) -> bool {
    status == Status::Ok && GAP_BAND.contains(gap_min_ratio, gap_max_ratio)
}

/// The feasibility-first choice of a constant setting from its outcomes on the tuning cases:
/// the setting with the fewest infeasible cases, then the least mean a_v,max, then the lowest
/// index. `settings` yields, per setting, its index and its outcomes' (feasible, a_v,max) pairs;
/// a setting with no outcome is skipped. Returns the chosen index with its infeasible count and
/// mean a_v,max, and how many settings were feasible on every case.
pub fn choose_constant<I, O>(settings: I) -> Option<ConstantChoice>
where
    I: IntoIterator<Item = (usize, O)>,
    O: IntoIterator<Item = (bool, f64)>,
{
    let mut best: Option<ConstantChoice> = None;
    let mut feasible_settings = 0;
    for (index, outcomes) in settings {
        let (mut bad, mut sum, mut n) = (0usize, 0.0, 0usize);
        for (feasible, a_v_max) in outcomes {
            bad += usize::from(!feasible);
            sum += a_v_max;
            n += 1;
        }
        if n == 0 {
            continue;
        }
        feasible_settings += usize::from(bad == 0);
        let mean = sum / n as f64;
        let better = best.as_ref().is_none_or(|b| {
            bad.cmp(&b.infeasible)
                .then(mean.total_cmp(&b.mean_a_v_max))
                .then(index.cmp(&b.index))
                .is_lt()
        });
        if better {
            best = Some(ConstantChoice {
                index,
                infeasible: bad,
                mean_a_v_max: mean,
                feasible_settings: 0,
            });
        }
    }
    best.map(|b| ConstantChoice {
        feasible_settings,
        ..b
    })
}

/// What [`choose_constant`] chose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConstantChoice {
    /// The chosen setting's index.
    pub index: usize,
    /// Tuning cases it failed (0 unless no setting kept every case).
    pub infeasible: usize,
    /// Its mean a_v,max over the tuning cases (m/s²).
    pub mean_a_v_max: f64,
    /// Settings feasible on every tuning case.
    pub feasible_settings: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_band_is_the_tables_and_the_bounds() {
        // The bound's and RL's 0.7 is the band's half-width, exactly.
        assert_eq!(GAP_BAND.half_width(), 0.7);
        assert_eq!(GapBand::symmetric(0.7).upper, GAP_BAND.upper);
        assert!(GAP_BAND.contains(0.31, 1.69));
        assert!(!GAP_BAND.contains(0.3, 1.0) && !GAP_BAND.contains(1.0, 1.7));
        assert!(!GAP_BAND.contains(f64::NAN, 1.0));
        assert!((GAP_BAND.margin(0.5, 1.6) - 0.1).abs() < 1e-12);
        assert!(GAP_BAND.margin(0.2, 1.0) < 0.0);
    }

    fn outcome(status: Status, a: f64, lo: f64, hi: f64) -> Outcome {
        Outcome {
            status,
            a_v_max: a,
            a_g_max: 0.0,
            gap_min_ratio: lo,
            gap_max_ratio: hi,
            v_rms_dev: 0.0,
            roughness_index: 0.0,
        }
    }

    #[test]
    fn meets_means_feasible_and_under_the_limit() {
        assert!(outcome(Status::Ok, 0.04, 0.5, 1.5).meets(0.05));
        // Under the limit but out of the band: not met.
        assert!(!outcome(Status::Ok, 0.04, 0.25, 1.5).meets(0.05));
        assert!(!outcome(Status::LevitationLost, 0.01, 0.5, 1.5).meets(0.05));
        assert_eq!(
            outcome(Status::NotConverged, 0.0, 0.5, 1.5).excursion(),
            1.0
        );
        assert!((outcome(Status::Ok, 0.0, 0.6, 1.2).excursion() - 0.4).abs() < 1e-12);
    }

    #[test]
    fn the_chooser_puts_feasibility_first() {
        let settings = vec![
            (0, vec![(true, 0.3), (true, 0.3)]),
            (1, vec![(false, 0.01), (true, 0.01)]),
            (2, vec![(true, 0.2), (true, 0.2)]),
            (3, vec![]),
            (4, vec![(true, 0.2), (true, 0.2)]),
        ];
        let c = choose_constant(settings).unwrap();
        assert_eq!((c.index, c.infeasible, c.feasible_settings), (2, 0, 3));
        assert!((c.mean_a_v_max - 0.2).abs() < 1e-15);
        // With every setting failing somewhere, the fewest failures win.
        let c = choose_constant(vec![
            (0, vec![(false, 0.1), (false, 0.1)]),
            (1, vec![(false, 0.9), (true, 0.9)]),
        ])
        .unwrap();
        assert_eq!((c.index, c.infeasible, c.feasible_settings), (1, 1, 0));
        assert!(choose_constant(Vec::<(usize, Vec<(bool, f64)>)>::new()).is_none());
    }
}
