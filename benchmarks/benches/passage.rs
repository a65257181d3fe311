//! One Section 5.2 passage: 360 km/h, 16 modes, 12 vehicles, dt = 1 ms, 3300 steps, under the
//! default `ems` law, under `gap-feedback` and `lqr`, and on the printed-Av PSD guideway; and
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

/// The native vector env of 64 `Maglev-v0` defaults (12 vehicles, 10 ms control period),
/// stepped in one batch with random gain actions from a pool and next-step autoreset, as
/// `gym_speed.py` steps it through Python (without Python); throughput in env-steps.
fn vector_env(c: &mut Criterion) {
    use maglev_env::rl::{Buffers, Env, EnvOptions, Starts, VectorEnv, STATS};
    let num = 64;
    let env = Env::new(EnvOptions::default()).expect("default options");
    let (d, a) = (env.spec().observation.len(), env.spec().act_dim);
    let mut vector = VectorEnv::new(env, num).expect("64 environments");
    let (mut obs, mut stats) = (vec![0.0f32; num * d], vec![0.0; num * STATS]);
    let (mut rewards, mut terminated) = (vec![0.0; num], vec![false; num]);
    let speeds = vec![360.0; num];
    let (seeds, a_rsts, av_scales) = (vec![0u64; num], vec![0.1; num], vec![1.0; num]);
    let starts = Starts {
        speeds_kmh: &speeds,
        seeds: &seeds,
        a_rsts: &a_rsts,
        av_scales: &av_scales,
    };
    let mut buffers = Buffers {
        obs: &mut obs,
        stats: &mut stats,
        rewards: &mut rewards,
        terminated: &mut terminated,
    };
    vector
        .reset(&vec![true; num], &starts, &mut buffers)
        .expect("reset");
    // Actions in [-1, 1] from a fixed linear congruential sequence.
    let mut state = 12345u64;
    let pool: Vec<Vec<f32>> = (0..16)
        .map(|_| {
            (0..num * a)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
                })
                .collect()
        })
        .collect();
    let mut group = c.benchmark_group("vector");
    group.throughput(criterion::Throughput::Elements(num as u64));
    let (mut i, mut mask) = (0usize, vec![false; num]);
    group.bench_function("vector_env_64_random_actions", |b| {
        b.iter(|| {
            vector
                .step(&pool[i % 16], &mask, &starts, &mut buffers)
                .expect("valid actions");
            mask.copy_from_slice(buffers.terminated);
            i += 1;
        })
    });
    group.finish();
}

criterion_group!(benches, passage, rough_track, vector_env);
criterion_main!(benches);
