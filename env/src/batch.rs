//! The batch runner: many constant-gain passages, each a [`Params`] run to the end, in
//! parallel over the rayon pool, with the irregularity profile of each PSD realisation drawn
//! once and shared by every passage on it.
//!
//! Every passage is a pure function of its configuration, so [`run`] gives, passage for
//! passage, what [`crate::simulate`] gives, bit for bit, whatever the batch's order, size or
//! thread count (checked by the tests). Studies ([`crate::study`]), the trainer's database,
//! evaluations and lever, and the bindings' `simulate_batch` all run their passages here.
//!
//! ```
//! use maglev_env::{batch, Params};
//! let mut slow = Params::resonance();
//! slow.train.speed_kmh = 200.0;
//! let summaries = batch::run(&[slow.clone()], batch::Options::default(), &|_| {});
//! assert_eq!(summaries[0], maglev_env::simulate(&slow));
//! ```

use crate::irregularity::{span_quality, Profile};
use crate::metrics::Summary;
use crate::params::{ConfigError, IrregularityKind, Params};
use crate::simulation::{Model, Simulation};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;

/// How a batch runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    /// Over the rayon pool (the default), or one passage after the other on the calling
    /// thread; the summaries are the same either way.
    pub parallel: bool,
    /// Record each passage's history, so that its summary carries the ride-comfort indices
    /// ([`Summary::comfort`]); the other fields are the same either way.
    pub history: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            parallel: true,
            history: false,
        }
    }
}

/// Run every passage of `params` to the end with constant gains, as [`crate::simulate`]:
/// summary `i` is passage `i`'s, or the validation error of its configuration. A passage that
/// loses levitation or does not converge is a summary with its status, never an error.
/// `progress` is called with the index of each passage as it finishes (from the worker
/// threads, in no particular order), e.g. to advance a progress bar.
pub fn run(
    params: &[Params],
    options: Options,
    progress: &(dyn Fn(usize) + Sync),
) -> Vec<Result<Summary, ConfigError>> {
    let valid: Vec<Result<(), ConfigError>> = params.iter().map(Params::validate).collect();
    let profiles = profiles(params, &valid);
    let passage = |i: usize| {
        let summary = valid[i].clone().and_then(|()| {
            let model = Model::with_profile(&params[i], Arc::clone(&profiles[i]))?;
            let mut sim = Simulation::new(Arc::new(model));
            if options.history {
                sim.record_history();
            }
            Ok(sim.run_to_end())
        });
        progress(i);
        summary
    };
    if options.parallel {
        (0..params.len()).into_par_iter().map(passage).collect()
    } else {
        (0..params.len()).map(passage).collect()
    }
}

/// The irregularity profile of each passage, drawn once per realisation: valid passages with
/// the same `[irregularity]` and the same start of track share one profile, drawn over the
/// longest stretch any of them visits (the others get the smooth profile). A profile is a grid
/// from the start of track on, each sample the same whatever the grid's length, and a passage
/// reads only the samples of its own stretch ([`Model::track_range`]), so a passage on the
/// shared profile is the passage of [`Model::new`], bit for bit, at a fraction of the cost
/// (drawing a PSD profile costs several passages' worth of time).
fn profiles(params: &[Params], valid: &[Result<(), ConfigError>]) -> Vec<Arc<Profile>> {
    let smooth = Arc::new(Profile::smooth());
    let mut out = vec![Arc::clone(&smooth); params.len()];
    // (realisation, start of track) -> (first passage, start, end of track, passages)
    let mut groups: HashMap<String, (usize, f64, f64, Vec<usize>)> = HashMap::new();
    for (i, p) in params.iter().enumerate() {
        if p.irregularity.kind != IrregularityKind::Psd || valid[i].is_err() {
            continue;
        }
        let (from, to) = Model::track_range(p);
        let fade = Model::fade_start(p).map(|x| (x.to_bits(), p.fade_length().to_bits()));
        // A line graded span by span (`docs/model.md` 6.1) shapes the profile by its spans.
        let grading = (!span_quality(&p.guideway, &p.irregularity).is_empty())
            .then(|| (p.guideway.spans, p.guideway.length.to_bits()));
        let key = format!(
            "{:?} {} {fade:?} {grading:?}",
            p.irregularity,
            from.to_bits()
        );
        let g = groups.entry(key).or_insert((i, from, to, Vec::new()));
        g.2 = g.2.max(to);
        g.3.push(i);
    }
    for (first, from, to, members) in groups.into_values() {
        let profile = Arc::new(Model::profile(&params[first], from, to));
        for i in members {
            out[i] = Arc::clone(&profile);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Override, Overrides};
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn psd(seed: u64, speed_kmh: f64) -> Params {
        let mut p = Params::resonance();
        p.train.count = 3;
        p.irregularity.kind = IrregularityKind::Psd;
        p.irregularity.seed = seed;
        p.train.speed_kmh = speed_kmh;
        p
    }

    #[test]
    fn shared_profiles_give_the_summaries_of_simulate() {
        let batch = vec![
            psd(1, 150.0),
            psd(1, 600.0),
            psd(2, 360.0),
            psd(1, 360.0),
            Params::resonance(),
        ];
        let valid = vec![Ok(()); batch.len()];
        let shared = profiles(&batch, &valid);
        assert!(Arc::ptr_eq(&shared[0], &shared[1]) && Arc::ptr_eq(&shared[0], &shared[3]));
        assert!(!Arc::ptr_eq(&shared[0], &shared[2]) && shared[4].is_smooth());
        let finished = AtomicUsize::new(0);
        let count = |_: usize| {
            finished.fetch_add(1, Ordering::Relaxed);
        };
        let parallel = run(&batch, Options::default(), &count);
        let sequential = Options {
            parallel: false,
            ..Options::default()
        };
        assert_eq!(run(&batch, sequential, &count), parallel);
        assert_eq!(finished.load(Ordering::Relaxed), 2 * batch.len());
        for (p, summary) in batch.iter().zip(parallel) {
            let summary = summary.unwrap();
            assert_eq!(summary, crate::simulate(p).unwrap());
            assert!(summary.comfort.is_none());
        }
    }

    /// Lines graded span by span shape their profile by their spans: two lines of the same
    /// irregularity and different spans do not share it, and each gives the summary of
    /// `simulate` (the same lines ungraded still share theirs).
    #[test]
    fn graded_lines_share_a_profile_only_with_the_same_spans() {
        let line = |spans: usize, quality_change: f64| {
            let mut p = psd(1, 360.0);
            p.guideway.spans = spans;
            p.irregularity.quality_change = quality_change;
            p
        };
        let batch = vec![line(2, 0.5), line(3, 0.5), line(2, 0.0), line(3, 0.0)];
        let valid = vec![Ok(()); batch.len()];
        let shared = profiles(&batch, &valid);
        assert!(!Arc::ptr_eq(&shared[0], &shared[1]));
        assert!(Arc::ptr_eq(&shared[2], &shared[3]));
        for (p, summary) in batch.iter().zip(run(&batch, Options::default(), &|_| {})) {
            assert_eq!(summary.unwrap(), crate::simulate(p).unwrap());
        }
    }

    #[test]
    fn a_bad_passage_is_its_error_and_the_others_run() {
        let mut bad = psd(3, 300.0);
        bad.irregularity.components = 0;
        let mut lqr = Params::resonance();
        lqr.control.law = crate::ControlLaw::Lqr;
        let batch = [bad, Params::resonance(), lqr];
        let history = Options {
            history: true,
            ..Options::default()
        };
        let out = run(&batch, history, &|_| {});
        assert_eq!(out[0], Err(batch[0].validate().unwrap_err()));
        for (p, summary) in batch.iter().zip(&out).skip(1) {
            let summary = summary.as_ref().unwrap();
            let mut sim = Simulation::from_params(p).unwrap();
            sim.record_history();
            assert_eq!(*summary, sim.run_to_end());
            assert!(summary.comfort.is_some());
        }
        let lost = crate::params::configure(
            "resonance",
            Some(&Overrides(vec![(
                "control.law".into(),
                Override::Value(Some("paper".into())),
            )])),
        )
        .unwrap();
        let out = run(&[lost], Options::default(), &|_| {});
        assert_eq!(
            out[0].as_ref().unwrap().status,
            crate::Status::LevitationLost
        );
    }
}
