//! One Section 5.2 passage: 360 km/h, 16 modes, 12 vehicles, dt = 1 ms, 3300 steps, under the
//! default `ems` law, under `gap-feedback` and `lqr`, and on the printed-Av PSD guideway (with
//! its run-in, and launched riding the profile as the paper starts: the run-in's yardstick); and
//! on that guideway the references of the rough-track study (`docs/model.md` 5.13-5.14): `ems`,
//! `lqr` on the true gap alone, with `train` and `map` preview, and with MPC (0.1 s of 10 ms
//! periods) on the map, beside each other; and one batch step of the native vector env of 64
//! (`Maglev-v0` defaults, random gain actions), in env-steps/s.
use criterion::{criterion_group, criterion_main, Criterion};
use maglev_env::{Params, Simulation};
use std::hint::black_box;
use std::sync::Arc;

fn passage(c: &mut Criterion) {
    let params = Params::resonance();
    let model = Arc::new(maglev_env::Model::new(&params).expect("preset is valid"));
    c.bench_function("section_5_2_passage_ems", |b| {
        b.iter(|| {
            let mut sim = Simulation::new(Arc::clone(&model));
            black_box(sim.run_to_end())
        })
    });
    let mut gap_feedback = params.clone();
    gap_feedback.control.law = maglev_env::ControlLaw::GapFeedback;
    let model_gf = Arc::new(maglev_env::Model::new(&gap_feedback).expect("preset is valid"));
    c.bench_function("section_5_2_passage_gap_feedback", |b| {
        b.iter(|| black_box(Simulation::new(Arc::clone(&model_gf)).run_to_end()))
    });
    let mut lqr = params.clone();
    lqr.control.law = maglev_env::ControlLaw::Lqr;
    let model_lqr = Arc::new(maglev_env::Model::new(&lqr).expect("preset is valid"));
    c.bench_function("section_5_2_passage_lqr", |b| {
        b.iter(|| black_box(Simulation::new(Arc::clone(&model_lqr)).run_to_end()))
    });
    let mut psd = params.clone();
    psd.irregularity.kind = maglev_env::IrregularityKind::Psd;
    let model_psd = Arc::new(maglev_env::Model::new(&psd).expect("preset is valid"));
    c.bench_function("section_5_2_passage_psd_guideway", |b| {
        b.iter(|| black_box(Simulation::new(Arc::clone(&model_psd)).run_to_end()))
    });
    // The yardstick of the run-in's cost: the same passage launched riding the profile at
    // t = 0 (the paper's start, `train.run_in = 0`), on the same profile.
    let mut launched = psd.clone();
    launched.train.run_in = 0.0;
    let model_launched = Arc::new(
        maglev_env::Model::with_profile(&launched, Arc::clone(&model_psd.profile))
            .expect("preset is valid"),
    );
    c.bench_function("section_5_2_passage_psd_guideway_launched", |b| {
        b.iter(|| black_box(Simulation::new(Arc::clone(&model_launched)).run_to_end()))
    });
    c.bench_function("model_build_psd_profile", |b| {
        b.iter(|| black_box(maglev_env::Model::new(&psd)))
    });
}

/// The rough-track references on the printed-Av guideway (seed 1): a soft `lqr` design on the
/// true gap (q_a 1e7, q_h 1e4, q_I 1e8) alone, with preview, with MPC; `ems` beside them.
fn rough_track(c: &mut Criterion) {
    let mut psd = Params::resonance();
    psd.irregularity.kind = maglev_env::IrregularityKind::Psd;
    let mut lqr = psd.clone();
    lqr.control.law = maglev_env::ControlLaw::Lqr;
    lqr.control.track_wavelength = 0.0;
    lqr.control.lqr_body_weight = 1e7;
    lqr.control.lqr_gap_weight = 1e4;
    lqr.control.lqr_integral_weight = 1e8;
    let with = |f: &dyn Fn(&mut Params)| {
        let mut p = lqr.clone();
        f(&mut p);
        Arc::new(maglev_env::Model::new(&p).expect("valid configuration"))
    };
    let cases = [
        (
            "rough_passage_ems",
            Arc::new(maglev_env::Model::new(&psd).expect("valid")),
        ),
        ("rough_passage_lqr_true_gap", with(&|_| {})),
        (
            "rough_passage_lqr_preview_train",
            with(&|p| p.control.preview = maglev_env::PreviewSource::Train),
        ),
        (
            "rough_passage_lqr_preview_map",
            with(&|p| p.control.preview = maglev_env::PreviewSource::Map),
        ),
        (
            "rough_passage_mpc_map",
            with(&|p| {
                p.control.preview = maglev_env::PreviewSource::Map;
                p.control.mpc_horizon = 0.1;
            }),
        ),
    ];
    let mut group = c.benchmark_group("rough");
    group.sample_size(10);
    for (name, model) in cases {
        group.bench_function(name, |b| {
            b.iter(|| black_box(Simulation::new(Arc::clone(&model)).run_to_end()))
        });
    }
    group.finish();
}

/// The gap guard's cost (`control.guard = band`, `docs/model.md` 5.16), each passage beside
/// the same passage without it: `ems` on the printed Av at 360 km/h (the guard never acts:
/// what its check costs), and the comfort `lqr` design (q_a 1e10, q_h 1e7, lambda_c 100 m) on
/// twice the printed Av at 360 km/h, seed 2, where it acts in the run-in and the window.
fn guard(c: &mut Criterion) {
    let mut ems = Params::resonance();
    ems.irregularity.kind = maglev_env::IrregularityKind::Psd;
    let mut comfort = ems.clone();
    comfort.irregularity.seed = 2;
    comfort.irregularity.av_scale = 2.0;
    comfort.control.law = maglev_env::ControlLaw::Lqr;
    comfort.control.lqr_body_weight = 1e10;
    comfort.control.lqr_gap_weight = 1e7;
    comfort.control.track_wavelength = 100.0;
    let mut group = c.benchmark_group("guard");
    group.sample_size(20);
    for (name, base) in [("ems_printed_av", &ems), ("lqr_comfort_av2", &comfort)] {
        for guard in [maglev_env::GuardMode::None, maglev_env::GuardMode::Band] {
            let mut p = base.clone();
            p.control.guard = guard;
            let model = Arc::new(maglev_env::Model::new(&p).expect("valid configuration"));
            group.bench_function(format!("{name}_guard_{}", guard.name()), |b| {
                b.iter(|| black_box(Simulation::new(Arc::clone(&model)).run_to_end()))
            });
        }
    }
    group.finish();
}

/// The native vector env of 64 `Maglev-v0` defaults (12 vehicles, 10 ms control period),
/// stepped in one batch with random gain actions from a pool and next-step autoreset, as
/// `gym_speed.py` steps it through Python (without Python); throughput in env-steps.
fn vector_env(c: &mut Criterion) {
    let num = 64;
    let mut run = maglev_benchmarks::VectorRun::new(vec![360.0; num]);
    let pool = maglev_benchmarks::action_pool(16, num * run.act_dim());
    let mut group = c.benchmark_group("vector");
    group.throughput(criterion::Throughput::Elements(num as u64));
    let mut i = 0usize;
    group.bench_function("vector_env_64_random_actions", |b| {
        b.iter(|| {
            run.step(Some(&pool[i % 16]));
            i += 1;
        })
    });
    group.finish();
}

/// The cost of a line (`guideway.spans`, `docs/model.md` 2.1): the Section 5.2 passage at
/// 360 km/h on the printed-Av guideway (its run-in included) over one span, beside the same
/// train over a 40-span line (1.2 km of the preset's 30 m spans; the window 4.5x as long as the
/// span's: (40 L + N d) / v against (L + N d) / v, both after the same 600 m run-in), stepping
/// only the spans near the train, and over an 80-span line (the per-step cost independent of N:
/// 80 spans cost 2700 / 1500 = 1.8x the 40). The mark (issue 34): at most 6x the single span.
fn line(c: &mut Criterion) {
    let mut psd = Params::resonance();
    psd.irregularity.kind = maglev_env::IrregularityKind::Psd;
    let mut group = c.benchmark_group("line");
    group.sample_size(10);
    for spans in [1, 40, 80] {
        let mut p = psd.clone();
        p.guideway.spans = spans;
        let model = Arc::new(maglev_env::Model::new(&p).expect("valid configuration"));
        group.bench_function(format!("line_{spans}_spans_psd_360"), |b| {
            b.iter(|| black_box(Simulation::new(Arc::clone(&model)).run_to_end()))
        });
    }
    group.finish();
}

/// The cost of the other supports (`guideway.support`, `docs/model.md` 2.2): the Section 5.2
/// passage at 360 km/h on the printed-Av guideway over 2 spans on simple supports, beside the
/// same 2 spans continuous over their pier (one unit of 32 global Ritz modes, a basis of 64
/// sines: 64 x 32 products per vehicle for its shapes) and on bearings (2e9 N/m: 16 Ritz modes a
/// span over 34 basis functions).
fn support(c: &mut Criterion) {
    let mut psd = Params::resonance();
    psd.irregularity.kind = maglev_env::IrregularityKind::Psd;
    psd.guideway.spans = 2;
    let mut group = c.benchmark_group("support");
    group.sample_size(10);
    for (name, support, k_b) in [
        ("simple", maglev_env::Support::Simple, 0.0),
        ("continuous", maglev_env::Support::Continuous, 0.0),
        ("elastic", maglev_env::Support::Elastic, 2e9),
    ] {
        let mut p = psd.clone();
        (p.guideway.support, p.guideway.bearing_stiffness) = (support, k_b);
        let model = Arc::new(maglev_env::Model::new(&p).expect("valid configuration"));
        group.bench_function(format!("support_{name}_2_spans_psd_360"), |b| {
            b.iter(|| black_box(Simulation::new(Arc::clone(&model)).run_to_end()))
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    passage,
    rough_track,
    guard,
    vector_env,
    line,
    support
);
criterion_main!(benches);
