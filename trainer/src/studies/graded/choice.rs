//! Choosing settings of the gain box from passages: the table of outcomes per (case,
//! setting), the database's target per case and a_rst, and the schedules a method is compared
//! with (`docs/model.md` 5.10).
//!
//! - **feasible**: status ok and every gap in (0.3, 1.7) h0 ([`maglev_env::GAP_BAND`]);
//! - **robust** on a set of passages: feasible on every one with the gap excursion
//!   |h / h0 - 1| at most a limit below the band's 0.7, chosen on the database by
//!   leave-one-seed-out ([`excursion_limit`]): the margin the seeds a choice has not seen need;
//! - **target** ([`target`]): among the settings robust on every seed of a (speed, level), those
//!   that meet a_rst on every seed, the one of least cost J = a_v,max / a_rst +
//!   v_rms_dev / (R0 i0) (seed means: comfort measured against the requirement plus control
//!   measured against the static voltage, so a tight a_rst buys comfort and a loose one saves
//!   control); else the lowest mean a_v,max; with no robust setting, the smallest worst
//!   excursion;
//! - **best constant** ([`best_constant`]): the one setting feasible on every case, then
//!   meeting a_rst on the most, then the lowest mean a_v,max;
//! - **level schedule** ([`level_schedule`]): per level, the best constant of that level's
//!   cases (robust instead of feasible);
//! - **oracle schedule** ([`oracle_schedule`]): per (speed, level), the setting feasible on
//!   every seed with the lowest mean a_v,max.

use std::collections::BTreeMap;

use super::database::{Features, GradedCase, GradedRow, Outcome};
use maglev_env::outcome::choose_constant;

/// The candidate limits of the gap excursion |h / h0 - 1| of a robust choice, loosest first
/// (the band is 0.7): [`excursion_limit`] takes the loosest that the leave-one-seed-out check
/// passes.
pub const EXCURSION_LIMITS: [f64; 6] = [0.6, 0.55, 0.5, 0.45, 0.4, 0.35];

/// The outcomes of every setting on every case, case-major.
#[derive(Debug, Clone)]
pub struct Table {
    /// The cases, in row order.
    pub cases: Vec<GradedCase>,
    /// Each case's features (the reference run's).
    pub features: Vec<Features>,
    /// Number of settings per case.
    pub settings: usize,
    /// `outcomes[case * settings + setting]`.
    pub outcomes: Vec<Outcome>,
    /// The `settings` text of each outcome, same order.
    pub texts: Vec<String>,
    /// The share of each passage's vehicle-steps in which the gap guard acted (0 without it),
    /// same order.
    pub interventions: Vec<f64>,
    /// The static coil voltage R0 i0 (V), the scale of control in the target's cost.
    pub v_nominal: f64,
    /// The largest gap excursion of a robust setting ([`excursion_limit`]).
    pub limit: f64,
}

/// A (speed, level) group key: the bits of both.
pub type GroupKey = (u64, u64);

/// The key of a case's (speed, level) group.
pub fn group_key(c: &GradedCase) -> GroupKey {
    (c.av_scale.to_bits(), c.speed_kmh.to_bits())
}

impl Table {
    /// From the rows of [`super::database::run`] (every case with `settings` rows in order).
    pub fn from_rows(rows: &[GradedRow], settings: usize, v_nominal: f64) -> Table {
        let mut t = Table {
            cases: Vec::new(),
            features: Vec::new(),
            settings,
            outcomes: Vec::with_capacity(rows.len()),
            texts: Vec::with_capacity(rows.len()),
            interventions: Vec::with_capacity(rows.len()),
            v_nominal,
            limit: EXCURSION_LIMITS[0],
        };
        for chunk in rows.chunks(settings.max(1)) {
            let r = &chunk[0];
            t.cases.push(GradedCase {
                speed_kmh: r.speed_kmh,
                av_scale: r.av_scale,
                seed: r.seed,
            });
            t.features.push(Features {
                a_g_max: r.ref_a_g_max,
                roughness_index: r.ref_roughness_index,
            });
            t.outcomes.extend(chunk.iter().map(GradedRow::outcome));
            t.texts.extend(chunk.iter().map(|r| r.settings.clone()));
            t.interventions
                .extend(chunk.iter().map(|r| r.guard_interventions));
        }
        t
    }

    /// The cases for which `keep` holds, with their outcomes.
    pub fn subset(&self, keep: impl Fn(&GradedCase) -> bool) -> Table {
        let mut t = Table {
            cases: Vec::new(),
            features: Vec::new(),
            settings: self.settings,
            outcomes: Vec::new(),
            texts: Vec::new(),
            interventions: Vec::new(),
            v_nominal: self.v_nominal,
            limit: self.limit,
        };
        for (i, c) in self.cases.iter().enumerate() {
            if keep(c) {
                t.cases.push(*c);
                t.features.push(self.features[i]);
                let range = i * self.settings..(i + 1) * self.settings;
                t.outcomes.extend_from_slice(&self.outcomes[range.clone()]);
                t.interventions
                    .extend_from_slice(&self.interventions[range.clone()]);
                t.texts.extend_from_slice(&self.texts[range]);
            }
        }
        t
    }

    /// The outcome of `setting` on case `case`.
    pub fn at(&self, case: usize, setting: usize) -> &Outcome {
        &self.outcomes[case * self.settings + setting]
    }

    /// The case indices of each (speed, level) group, in key order.
    pub fn groups(&self) -> BTreeMap<GroupKey, Vec<usize>> {
        let mut out: BTreeMap<GroupKey, Vec<usize>> = BTreeMap::new();
        for (i, c) in self.cases.iter().enumerate() {
            out.entry(group_key(c)).or_default().push(i);
        }
        out
    }

    /// The case indices of each level, in level order.
    pub fn levels(&self) -> BTreeMap<u64, Vec<usize>> {
        let mut out: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
        for (i, c) in self.cases.iter().enumerate() {
            out.entry(c.av_scale.to_bits()).or_default().push(i);
        }
        out
    }

    fn mean(&self, cases: &[usize], s: usize, f: impl Fn(&Outcome) -> f64) -> f64 {
        cases.iter().map(|&c| f(self.at(c, s))).sum::<f64>() / cases.len().max(1) as f64
    }

    fn worst_excursion(&self, cases: &[usize], s: usize) -> f64 {
        cases
            .iter()
            .map(|&c| self.at(c, s).excursion())
            .fold(0.0, f64::max)
    }

    fn robust(&self, cases: &[usize], s: usize) -> bool {
        cases.iter().all(|&c| {
            let o = self.at(c, s);
            o.is_feasible() && o.excursion() <= self.limit
        })
    }

    fn feasible(&self, cases: &[usize], s: usize) -> bool {
        cases.iter().all(|&c| self.at(c, s).is_feasible())
    }

    fn met(&self, cases: &[usize], s: usize, a_rst: f64) -> usize {
        cases
            .iter()
            .filter(|&&c| self.at(c, s).meets(a_rst))
            .count()
    }
}

/// The lowest key first, ties to the earlier setting.
fn argmin<K: PartialOrd>(
    settings: impl Iterator<Item = usize>,
    key: impl Fn(usize) -> K,
) -> Option<usize> {
    let mut best: Option<(usize, K)> = None;
    for s in settings {
        let k = key(s);
        if best.as_ref().is_none_or(|(_, b)| k < *b) {
            best = Some((s, k));
        }
    }
    best.map(|(s, _)| s)
}

/// The database's target for the cases `cases` (the seeds of one speed and level) at `a_rst`:
/// see the module docs.
pub fn target(table: &Table, cases: &[usize], a_rst: f64) -> usize {
    let all = 0..table.settings;
    let robust: Vec<usize> = all.clone().filter(|&s| table.robust(cases, s)).collect();
    let meeting: Vec<usize> = robust
        .iter()
        .copied()
        .filter(|&s| table.met(cases, s, a_rst) == cases.len())
        .collect();
    let cost = |o: &Outcome| o.a_v_max / a_rst + o.v_rms_dev / table.v_nominal;
    if let Some(s) = argmin(meeting.into_iter(), |s| table.mean(cases, s, cost)) {
        return s;
    }
    if let Some(s) = argmin(robust.into_iter(), |s| table.mean(cases, s, |o| o.a_v_max)) {
        return s;
    }
    argmin(all, |s| table.worst_excursion(cases, s)).unwrap_or(0)
}

/// The loosest of [`EXCURSION_LIMITS`] under which choosing by [`target`] on all seeds but
/// one never leaves the band on the seed left out (every (speed, level), every a_rst, every
/// seed in turn): the margin that unseen seeds need, measured on the database alone. With one
/// seed, or when no limit passes, the tightest.
pub fn excursion_limit(table: &Table, a_rst: &[f64]) -> (f64, Vec<(f64, usize)>) {
    let mut report = Vec::new();
    let groups = table.groups();
    for &limit in &EXCURSION_LIMITS {
        let t = Table {
            limit,
            ..table.clone()
        };
        let mut failures = 0;
        let mut checked = 0;
        for cases in groups.values() {
            if cases.len() < 2 {
                continue;
            }
            for (i, &left_out) in cases.iter().enumerate() {
                let rest: Vec<usize> = cases
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, &c)| c)
                    .collect();
                for &a in a_rst {
                    checked += 1;
                    let s = target(&t, &rest, a);
                    failures += usize::from(!t.at(left_out, s).is_feasible());
                }
            }
        }
        report.push((limit, failures));
        if checked > 0 && failures == 0 {
            return (limit, report);
        }
    }
    (EXCURSION_LIMITS[EXCURSION_LIMITS.len() - 1], report)
}

/// The best constant over `cases` at `a_rst`: among the settings feasible (robust when
/// `robust`) on every case, the most cases meeting a_rst, then the lowest mean a_v,max;
/// `None` when no setting qualifies.
pub fn best_over(table: &Table, cases: &[usize], a_rst: f64, robust: bool) -> Option<usize> {
    let ok = |s: usize| {
        if robust {
            table.robust(cases, s)
        } else {
            table.feasible(cases, s)
        }
    };
    argmin((0..table.settings).filter(|&s| ok(s)), |s| {
        (
            std::cmp::Reverse(table.met(cases, s, a_rst)),
            OrderedMean(table.mean(cases, s, |o| o.a_v_max)),
        )
    })
}

/// The best constant of the whole table (hindsight on its cases: an oracle of one setting).
pub fn best_constant(table: &Table, a_rst: f64) -> Option<usize> {
    let all: Vec<usize> = (0..table.cases.len()).collect();
    best_over(table, &all, a_rst, false)
}

/// Per level (its bits), the robust best constant of that level's cases, falling back to the
/// feasible one, then to the smallest worst excursion.
pub fn level_schedule(table: &Table, a_rst: f64) -> BTreeMap<u64, usize> {
    table
        .levels()
        .into_iter()
        .map(|(level, cases)| {
            let s = best_over(table, &cases, a_rst, true)
                .or_else(|| best_over(table, &cases, a_rst, false))
                .or_else(|| argmin(0..table.settings, |s| table.worst_excursion(&cases, s)))
                .unwrap_or(0);
            (level, s)
        })
        .collect()
}

/// Per (speed, level), the setting feasible on every seed with the lowest mean a_v,max (else
/// the fewest infeasible seeds, then the lowest mean a_v,max): the oracle schedule.
pub fn oracle_schedule(table: &Table) -> BTreeMap<GroupKey, usize> {
    table
        .groups()
        .into_iter()
        .map(|(key, cases)| {
            let settings = (0..table.settings).map(|s| {
                let cases = &cases;
                (
                    s,
                    cases.iter().map(move |&c| {
                        let o = table.at(c, s);
                        (o.is_feasible(), o.a_v_max)
                    }),
                )
            });
            let s = choose_constant(settings).map_or(0, |c| c.index);
            (key, s)
        })
        .collect()
}

/// A float compared with NaN last.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OrderedMean(f64);

impl PartialOrd for OrderedMean {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        let key = |x: f64| if x.is_nan() { f64::INFINITY } else { x };
        key(self.0).partial_cmp(&key(other.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use maglev_env::Status;

    fn outcome(a_v: f64, v_rms: f64, gap_min: f64) -> Outcome {
        Outcome {
            status: Status::Ok,
            a_v_max: a_v,
            a_g_max: 1.0,
            gap_min_ratio: gap_min,
            gap_max_ratio: 2.0 - gap_min,
            v_rms_dev: v_rms,
            roughness_index: 1.0,
        }
    }

    /// Three settings on two seeds of one case: `a` robust, meets 0.1, much control; `b`
    /// robust, meets, little control; `c` lowest a_v but one seed leaves the band.
    fn table() -> Table {
        let case = |seed| GradedCase {
            speed_kmh: 300.0,
            av_scale: 0.1,
            seed,
        };
        Table {
            cases: vec![case(1), case(2)],
            features: vec![
                Features {
                    a_g_max: 1.0,
                    roughness_index: 1.0
                };
                2
            ],
            settings: 3,
            outcomes: vec![
                outcome(0.05, 9.0, 0.8),
                outcome(0.08, 2.0, 0.7),
                outcome(0.01, 1.0, 0.5),
                outcome(0.06, 9.0, 0.8),
                outcome(0.09, 2.0, 0.7),
                outcome(0.02, 1.0, 0.25),
            ],
            texts: vec![String::new(); 6],
            interventions: vec![0.0; 6],
            v_nominal: 20.0,
            limit: 0.6,
        }
    }

    #[test]
    fn the_target_meets_at_least_cost_among_robust_settings() {
        let t = table();
        // J = a_v / a_rst + v_rms / 20 V: a 0.55 + 0.45 = 1.0, b 0.85 + 0.1 = 0.95.
        assert_eq!(target(&t, &[0, 1], 0.1), 1, "b: meets at the least cost");
        assert_eq!(target(&t, &[0, 1], 0.07), 0, "only a meets 0.07");
        assert_eq!(
            target(&t, &[0, 1], 0.01),
            0,
            "none meets: lowest a_v among robust"
        );
        // c is robust on seed 1 alone (excursion 0.5) and meets there at the least cost.
        assert_eq!(target(&t, &[0], 0.1), 2);
        // Left out, seed 2 sees c leave the band under 0.6; at 0.45 c is not robust on seed 1.
        let (limit, report) = excursion_limit(&t, &[0.1]);
        assert_eq!(report[0], (0.6, 1));
        assert_eq!(limit, 0.45);
    }

    #[test]
    fn schedules_never_choose_an_infeasible_setting_when_a_feasible_one_exists() {
        let t = table();
        assert_eq!(best_constant(&t, 0.07), Some(0));
        assert_eq!(
            best_constant(&t, 0.1),
            Some(0),
            "a and b meet twice; a has lower a_v"
        );
        let oracle = oracle_schedule(&t);
        assert_eq!(oracle.values().copied().collect::<Vec<_>>(), [0]);
        assert_eq!(
            level_schedule(&t, 0.1)
                .values()
                .copied()
                .collect::<Vec<_>>(),
            [0]
        );
        assert!(!t.at(1, 2).is_feasible());
    }
}
