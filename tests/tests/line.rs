//! Validation of a line of spans (`guideway.spans`, `guideway.settlement`; `docs/model.md` 2.1).
//!
//! Each test compares the line with something independent of it: the single span of the paper
//! (bit for bit, or Fryba's closed form for a moving force), the static deflection of a simple
//! beam under a point load, and the chord between settled supports.

use maglev_env::guideway::Guideway;
use maglev_env::{IrregularityKind, Params, Simulation, Status, VehicleModel};
use std::f64::consts::PI;

/// Fryba's closed form for a constant force P crossing an undamped simple beam, mid-span
/// deflection at time t after it entered (the same series as `validation.rs`, alpha < 1).
fn fryba_mid_span(p0: f64, l: f64, ei: f64, w1: f64, alpha: f64, t: f64, terms: usize) -> f64 {
    let v0 = 2.0 * p0 * l.powi(3) / (PI.powi(4) * ei);
    let w = alpha * w1;
    (1..=terms)
        .map(|n| {
            let nf = n as f64;
            let s = (nf * PI / 2.0).sin();
            let term = ((nf * w * t).sin() - alpha / nf * (nf * nf * w1 * t).sin())
                / (nf * nf * (nf * nf - alpha * alpha));
            s * term
        })
        .sum::<f64>()
        * v0
}

/// A slow constant force crossing a line of 3 undamped simple spans: every span's mid-span
/// deflection, while the force is on it, is the single span's (Fryba's closed form, time from
/// the force's arrival on that span), within 1 % of its peak (the budget of
/// `moving_force_matches_fryba`: 16 modes, Newmark at dt = 2e-4 s); a span is an exact zero
/// before the force reaches it (simple supports do not couple the spans). The peak itself is
/// within 12 % of the static P L^3 / (48 EI) (alpha = 0.1: the dynamic increment).
#[test]
fn line_of_spans_repeats_the_span() {
    let mut p = Params::resonance();
    p.vehicle.model = VehicleModel::MovingForce;
    p.guideway.damping = 0.0;
    p.guideway.spans = 3;
    p.train.count = 1;
    let g = Guideway::new(&p.guideway);
    let (l, ei, w1, alpha) = (p.guideway.length, p.guideway.ei, g.omega(1), 0.1);
    let speed = alpha * w1 * l / PI;
    p.train.speed_kmh = speed * 3.6;
    p.solver.dt = 2e-4;
    p.solver.t_end = Some(3.0 * l / speed);
    let mut sim = Simulation::from_params(&p).unwrap();
    let static_mid = p.p0() * l.powi(3) / (48.0 * ei);
    let mut err = [0.0f64; 3];
    let mut peak = [0.0f64; 3];
    while !sim.is_done() {
        assert_eq!(sim.advance(1), Status::Ok);
        let (t, x) = (sim.time(), sim.lead_position());
        let on = ((x / l) as usize).min(2);
        for j in 0..3 {
            let u = sim.span_mid_deflection(j);
            if j > on || x <= j as f64 * l {
                assert_eq!(u, 0.0, "span {j} ahead of the force at x = {x} m");
            } else if j == on {
                let exact = fryba_mid_span(p.p0(), l, ei, w1, alpha, t - j as f64 * l / speed, 400);
                err[j] = err[j].max((u - exact).abs());
                peak[j] = peak[j].max(exact.abs());
            }
        }
    }
    for j in 0..3 {
        assert!(
            err[j] < 0.01 * peak[j],
            "span {j}: error {:e} vs peak {:e}",
            err[j],
            peak[j]
        );
        assert!(
            (peak[j] / static_mid - 1.0).abs() < 0.12,
            "span {j}: {:e}",
            peak[j]
        );
    }
}

/// The first span of a line is the paper's single span, bit for bit, until the lead vehicle
/// leaves it (the maglev train of the resonance preset, default law, smooth rail): the spans
/// ahead are not stepped and act on nothing before a vehicle reaches them.
#[test]
fn first_span_of_a_line_is_the_single_span() {
    let p = Params::resonance();
    let mut line = p.clone();
    line.guideway.spans = 4;
    let (mut one, mut four) = (
        Simulation::from_params(&p).unwrap(),
        Simulation::from_params(&line).unwrap(),
    );
    let mut steps = 0;
    loop {
        one.advance(1);
        four.advance(1);
        // At the pier x = L the line's lead is on span 1, whose slope there differs.
        if four.lead_position() >= p.guideway.length {
            break;
        }
        for k in 0..p.train.count {
            assert_eq!(one.vehicle_state(k), four.vehicle_state(k), "vehicle {k}");
            assert_eq!(one.gap(k), four.gap(k));
        }
        assert_eq!(one.mid_span_deflection(), four.span_mid_deflection(0));
        assert_eq!(four.span_mid_deflection(1), 0.0);
        steps += 1;
    }
    assert!(steps > 100, "{steps} steps compared");
}

/// Only the spans near the train are stepped: on a 12-span line, a span the whole train has
/// left by more than max(d, v T_1) keeps its state exactly from step to step (frozen), and
/// the passage ends Ok with every vehicle off the line.
#[test]
fn stepped_spans_follow_the_train() {
    let mut p = Params::resonance();
    p.guideway.spans = 12;
    let mut sim = Simulation::from_params(&p).unwrap();
    let (l, d) = (p.guideway.length, p.train.spacing);
    let f1 = Guideway::new(&p.guideway).fundamental_hz();
    let ring_down = d.max(p.speed() / f1);
    let mut frozen_checked = 0;
    let mut last = [f64::NAN; 12];
    while !sim.is_done() {
        sim.advance(1);
        let tail = sim.lead_position() - (p.train.count as f64 - 1.0) * d;
        for (j, was) in last.iter_mut().enumerate() {
            let u = sim.span_mid_deflection(j);
            // Allow one step of slack at the boundary.
            if j < 11 && tail - ring_down > (j + 1) as f64 * l + p.speed() * p.solver.dt {
                assert_eq!(u, *was, "span {j} frozen");
                frozen_checked += 1;
            }
            *was = u;
        }
    }
    assert_eq!(sim.summary().status, Status::Ok);
    assert!(frozen_checked > 1000, "{frozen_checked}");
    assert!(sim.span_mid_deflection(0) != 0.0, "span 0 was loaded");
}

/// The largest |y1 - s(x) - u_static(x)| (m) of a single vehicle crossing two spans whose
/// middle pier settled `s1` (m) at `speed` (m/s), smooth rail, over the line, and the same for
/// the settled run less the unsettled one less the chord alone.
fn settlement_tracking(speed: f64, s1: f64) -> (f64, f64) {
    let mut p = Params::resonance();
    p.irregularity.kind = IrregularityKind::None;
    p.guideway.spans = 2;
    p.train.count = 1;
    p.train.speed_kmh = speed * 3.6;
    // The rail filter off: the `ems` law's magnet then follows the rail (`docs/model.md` 5.4).
    p.control.track_wavelength = 0.0;
    let mut settled = p.clone();
    settled.guideway.settlement = vec![s1];
    let (l, ei, load) = (p.guideway.length, p.guideway.ei, p.p0());
    let mut flat = Simulation::from_params(&p).unwrap();
    let mut sim = Simulation::from_params(&settled).unwrap();
    let (mut worst, mut worst_chord, mut checked) = (0.0f64, 0.0f64, 0);
    while !sim.is_done() {
        assert_eq!(sim.advance(1), Status::Ok);
        flat.advance(1);
        let x = sim.lead_position();
        if !(0.0..=2.0 * l).contains(&x) {
            continue;
        }
        let j = (x / l).min(1.0) as usize;
        let a = x - j as f64 * l;
        let chord = if j == 0 {
            s1 * a / l
        } else {
            s1 * (1.0 - a / l)
        };
        let b = l - a;
        let static_load = load * a * a * b * b / (3.0 * ei * l);
        let y1 = sim.vehicle_state(0).0[0];
        worst = worst.max((y1 - chord - static_load).abs());
        worst_chord = worst_chord.max((y1 - flat.vehicle_state(0).0[0] - chord).abs());
        checked += 1;
    }
    assert!(checked > 1000);
    (worst, worst_chord)
}

/// Settlement: a slow single vehicle on two spans whose middle pier settled 5 mm. A simple
/// span settles as a rigid body, so quasi-statically the magnet follows the rail
/// y1 = s(x) + u_static(x): the chord s(x) between the supports (the static part) plus the
/// point-load deflection u_static = P a^2 b^2 / (3 EI L) under the vehicle (the dynamic part;
/// a, b its distances to the supports), with the rail filter off (with it on the magnet
/// rides through wavelengths below 20 m by design, `docs/model.md` 5.4). The gap loop follows
/// the rail's slope v s' with a lag proportional to v (a type-1 loop's ramp error), so the
/// error converges to 0 linearly in v: from 2 to 1 m/s it halves (within 20 %; measured
/// 1.88), and at 1 m/s it is below 0.3 % of the settlement (measured 6.6 um, 0.13 %); the
/// settled run less the unsettled one is the chord within the same bound (measured 7.1 um).
#[test]
fn settlement_is_followed_quasi_statically() {
    let s1 = 5e-3;
    let (fast, slow) = (settlement_tracking(2.0, s1), settlement_tracking(1.0, s1));
    let rate = fast.0 / slow.0;
    assert!(
        (rate / 2.0 - 1.0).abs() < 0.2,
        "error ratio 2 -> 1 m/s: {rate}"
    );
    let (worst, worst_chord) = slow;
    assert!(worst < 3e-3 * s1, "magnet off the rail by {worst:e} m");
    assert!(
        worst_chord < 3e-3 * s1,
        "chord difference off by {worst_chord:e} m"
    );
}

/// Invalid lines get a clear error naming the field.
#[test]
fn line_parameters_are_validated() {
    type Edit = fn(&mut Params);
    let cases: [(Edit, &str); 4] = [
        (|p| p.guideway.spans = 0, "guideway.spans"),
        (
            |p| {
                p.guideway.spans = 3;
                p.guideway.settlement = vec![1e-3];
            },
            "guideway.settlement",
        ),
        (
            |p| {
                p.guideway.spans = 2;
                p.guideway.settlement = vec![f64::NAN];
            },
            "guideway.settlement[0]",
        ),
        (
            |p| p.guideway.settlement_sd = -1.0,
            "guideway.settlement_sd",
        ),
    ];
    for (edit, field) in cases {
        let mut p = Params::resonance();
        edit(&mut p);
        let Err(err) = Simulation::from_params(&p) else {
            panic!("{field}: accepted");
        };
        let err = err.to_string();
        assert!(err.contains(field), "{err}");
    }
}

/// A seeded settlement draw is deterministic, seed-dependent, and scaled by its sigma.
#[test]
fn settlement_draw_is_seeded() {
    use maglev_env::guideway::pier_settlements;
    let mut p = Params::resonance().guideway;
    p.spans = 41;
    p.settlement_sd = 2e-3;
    let a = pier_settlements(&p, 7);
    assert_eq!(a, pier_settlements(&p, 7));
    assert_ne!(a, pier_settlements(&p, 8));
    assert_eq!(a.len(), 40);
    let rms = (a.iter().map(|s| s * s).sum::<f64>() / 40.0).sqrt();
    // 40 draws: the sample rms is within 35 % of sigma with probability > 0.99.
    assert!((rms / 2e-3 - 1.0).abs() < 0.35, "rms {rms:e}");
}
