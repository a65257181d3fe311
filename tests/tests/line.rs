//! Validation of a line of spans (`guideway.spans`, `guideway.settlement`; `docs/model.md` 2.1).
//!
//! Each test compares the line with something independent of it: the single span of the paper
//! (bit for bit, or Fryba's closed form for a moving force), the static deflection of a simple
//! beam under a point load, and the chord between settled supports.

use maglev_env::guideway::Guideway;
use maglev_env::{IrregularityKind, Model, Params, Simulation, Status, VehicleModel};
use maglev_validation::fryba_mid_span;
use std::f64::consts::PI;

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

/// A resonance-preset line of `spans` spans on the PSD guideway (seed 3), one vehicle.
fn graded_line(spans: usize, span_scale: Vec<f64>) -> Params {
    let mut p = Params::resonance();
    p.irregularity.kind = IrregularityKind::Psd;
    p.irregularity.seed = 3;
    p.guideway.spans = spans;
    p.irregularity.span_scale = span_scale;
    p.train.count = 1;
    p
}

/// Track quality per span (`irregularity.span_scale`, `docs/model.md` 6.1): away from the
/// piers' ramps, span j's profile is sqrt(f_j) times the ungraded one, sample for sample
/// (to round-off, 1e-15 relative); across a ramp r' and r'' stay the derivatives of r (the
/// product rule of the C2 blend): the central differences of r and r' on the table's grid
/// match them to 2 % of their largest values there, the table's own interpolation error.
#[test]
fn span_scale_grades_each_span() {
    use maglev_env::irregularity::{quality_ramp, Profile};
    let factors = vec![1.0, 0.01, 0.25];
    let graded = Model::new(&graded_line(3, factors.clone())).unwrap();
    let plain = Model::new(&graded_line(3, Vec::new())).unwrap();
    let (l, ramp) = (graded.params.guideway.length, quality_ramp(30.0));
    let dx = Profile::grid_spacing(&graded.params.irregularity);
    let mut x = -50.0;
    while x < 3.0 * l + 50.0 {
        let near_pier = (1..3).any(|p| (x - p as f64 * l).abs() < 0.5 * ramp + dx);
        if !near_pier {
            let j = (x / l).floor().clamp(0.0, 2.0) as usize;
            let (a, b) = (graded.profile.at(x), plain.profile.at(x));
            for d in 0..3 {
                let exact = factors[j].sqrt() * b[d];
                assert!(
                    (a[d] - exact).abs() <= 1e-15 * exact.abs().max(1e-12),
                    "x {x} d {d}"
                );
            }
        }
        x += 0.37;
    }
    for pier in [l, 2.0 * l] {
        let (mut err, mut scale) = ([0.0f64; 2], [0.0f64; 2]);
        let mut x = pier - 0.5 * ramp;
        while x < pier + 0.5 * ramp {
            let (lo, mid, hi) = (
                graded.profile.at(x - dx),
                graded.profile.at(x),
                graded.profile.at(x + dx),
            );
            for d in 0..2 {
                let fd = (hi[d] - lo[d]) / (2.0 * dx);
                err[d] = err[d].max((fd - mid[d + 1]).abs());
                scale[d] = scale[d].max(mid[d + 1].abs());
            }
            x += 0.5 * dx;
        }
        for d in 0..2 {
            assert!(
                err[d] < 0.02 * scale[d],
                "pier {pier}: r^({}) {:e} vs {:e}",
                d + 1,
                err[d],
                scale[d]
            );
        }
    }
}

/// The Markov draw of the track quality (`irregularity.quality_change`): seeded, over the
/// graded levels only; with change probability 1 every pier changes the level, with 0.2 a
/// fraction of the piers within 4 sigma of 0.2 (2000 spans: sigma = 0.009) do, and every
/// level is drawn for 1/6 of the spans within 4 sigma of the uniform stationary share.
#[test]
fn quality_draw_is_a_seeded_markov_chain() {
    use maglev_env::benchmark::AV_SCALE_LEVELS;
    use maglev_env::irregularity::span_quality;
    let mut p = graded_line(2000, Vec::new());
    p.irregularity.quality_change = 0.2;
    let draw = span_quality(&p.guideway, &p.irregularity);
    assert_eq!(draw, span_quality(&p.guideway, &p.irregularity));
    assert_eq!(draw.len(), 2000);
    assert!(draw.iter().all(|f| AV_SCALE_LEVELS.contains(f)));
    let changes = draw.windows(2).filter(|w| w[0] != w[1]).count() as f64 / 1999.0;
    assert!((changes - 0.2).abs() < 4.0 * 0.009, "{changes}");
    for level in AV_SCALE_LEVELS {
        let share = draw.iter().filter(|&&f| f == level).count() as f64 / 2000.0;
        // Runs of mean length 5 (1 / 0.2): about 400 independent runs, sigma
        // sqrt((1/6)(5/6) / 400) = 0.019.
        assert!(
            (share - 1.0 / 6.0).abs() < 4.0 * 0.019,
            "level {level}: {share}"
        );
    }
    p.irregularity.quality_change = 1.0;
    let every = span_quality(&p.guideway, &p.irregularity);
    assert!(every.windows(2).all(|w| w[0] != w[1]));
    p.irregularity.seed = 4;
    assert_ne!(every, span_quality(&p.guideway, &p.irregularity));
}

/// The windowed roughness index (`control.roughness_window` W) against the running sums of
/// the passage's index: at every state it is sqrt((S(t) - S(t - W/v)) / (n(t) - n(t - W/v)))
/// from the passage's sum S and count n of squared sensed rail accelerations, to 1e-9
/// relative; with W = 0 it is the passage's index exactly, and with a window longer than the
/// passage to round-off.
#[test]
fn roughness_window_is_the_recent_rms() {
    let mut p = graded_line(3, vec![1.0, 0.01, 0.25]);
    p.control.roughness_window = 20.0;
    let mut sim = Simulation::from_params(&p).unwrap();
    let states = (20.0 / (p.speed() * p.solver.dt)).ceil() as usize;
    let mut sums = vec![(0.0, 0usize)];
    let mut checked = 0;
    while !sim.is_done() {
        assert_eq!(sim.advance(1), Status::Ok);
        let m = sim.maxima();
        sums.push((m.rail_acceleration_sq, m.rail_acceleration_samples));
        let (now, then) = (
            sums[sums.len() - 1],
            sums[sums.len().saturating_sub(states + 1)],
        );
        if now.1 > then.1 {
            let exact = ((now.0 - then.0) / (now.1 - then.1) as f64).sqrt();
            let got = sim.roughness_index();
            assert!(
                (got / exact - 1.0).abs() < 1e-9,
                "t {}: {got} vs {exact}",
                sim.time()
            );
            checked += 1;
        }
    }
    assert!(checked > 500, "{checked}");
    let mut whole = p.clone();
    whole.control.roughness_window = 0.0;
    let mut sim = Simulation::from_params(&whole).unwrap();
    sim.advance(300);
    assert_eq!(sim.roughness_index(), sim.maxima().roughness_index());
    // A window longer than the passage (100 km at 36 km/h: 1e7 states, held as the run's
    // 11,501) is the passage's index, to round-off.
    let mut long = p.clone();
    (long.control.roughness_window, long.train.speed_kmh) = (1e5, 36.0);
    let mut sim = Simulation::from_params(&long).unwrap();
    while !sim.is_done() {
        sim.advance(1);
    }
    let (got, passage) = (sim.roughness_index(), sim.maxima().roughness_index());
    assert!((got / passage - 1.0).abs() < 1e-12, "{got} vs {passage}");
}

/// The windowed index senses the track the train is on: on a line graded [1, 0.01], once the
/// window lies on the smoother second span it reads what a line of 0.01 throughout reads
/// there (within 2 %, measured 0.3 %: the deflection under the magnet differs with what the
/// vehicle ran before), and about sqrt(0.01) = 0.1 of its value over the first span (within
/// 15 %, measured 0.101: the rail's part scales as sqrt(f), the span's deflection adds a
/// floor); the passage's index still remembers the first span.
#[test]
fn roughness_window_follows_the_track_quality() {
    let run = |scale: Vec<f64>, at: f64| {
        let mut p = graded_line(2, scale);
        p.control.roughness_window = 15.0;
        let mut sim = Simulation::from_params(&p).unwrap();
        while sim.lead_position() < at {
            assert_eq!(sim.advance(1), Status::Ok);
        }
        (sim.roughness_index(), sim.maxima().roughness_index())
    };
    let l = Params::resonance().guideway.length;
    let (rough, _) = run(vec![1.0, 0.01], 0.9 * l);
    let (graded, passage) = run(vec![1.0, 0.01], 1.9 * l);
    let (uniform, _) = run(vec![0.01, 0.01], 1.9 * l);
    assert!(
        (graded / uniform - 1.0).abs() < 0.02,
        "{graded} vs {uniform}"
    );
    assert!(
        (graded / rough / 0.1 - 1.0).abs() < 0.15,
        "{graded} vs {rough}"
    );
    assert!(passage > 2.0 * graded, "{passage} vs {graded}");
}

/// A slow single maglev vehicle (36 km/h, default law, smooth rail) on a line of 3 spans gives
/// every span the single span's largest mid-span deflection: within 1e-4 (measured 3.1e-6;
/// what differs is the vehicle's state as it enters a span, which at 10 m/s it has all but
/// forgotten by mid-span), and that is the static P L^3 / (48 EI) within 2 % (measured
/// +0.65 %: the dynamic increment at 10 m/s).
#[test]
fn a_slow_vehicle_gives_every_span_the_single_span_deflection() {
    let mut p = Params::resonance();
    p.train.count = 1;
    p.train.speed_kmh = 36.0;
    let peak_of = |spans: usize| {
        let mut q = p.clone();
        q.guideway.spans = spans;
        let mut sim = Simulation::from_params(&q).unwrap();
        let mut peak = vec![0.0f64; spans];
        while !sim.is_done() {
            assert_eq!(sim.advance(1), Status::Ok);
            for (j, m) in peak.iter_mut().enumerate() {
                *m = m.max(sim.span_mid_deflection(j).abs());
            }
        }
        peak
    };
    let single = peak_of(1)[0];
    let line = peak_of(3);
    for (j, u) in line.iter().enumerate() {
        assert!(
            (u / single - 1.0).abs() < 1e-4,
            "span {j}: {u:e} vs {single:e}"
        );
    }
    let static_mid = p.p0() * p.guideway.length.powi(3) / (48.0 * p.guideway.ei);
    assert!(
        (single / static_mid - 1.0).abs() < 0.02,
        "{single:e} vs {static_mid:e}"
    );
}
