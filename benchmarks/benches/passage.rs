//! One Section 5.2 passage: 360 km/h, 16 modes, 12 vehicles, dt = 1 ms, 3300 steps, under the
//! default `ems` law, under `gap-feedback` and `lqr`, and on the printed-Av PSD guideway.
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

criterion_group!(benches, passage);
criterion_main!(benches);
