//! Validation of the supports other than the paper's simple ones (`guideway.support`,
//! `docs/model.md` 2.2): a beam continuous over two spans and a span on elastic bearings,
//! against their closed forms (frequency equations solved here by bisection, static
//! deflections by superposition), and the simple span as the limit of both.

use maglev_env::guideway::Guideway;
use maglev_env::{Params, Simulation, Status, Support, VehicleModel};
use std::f64::consts::PI;

/// The resonance guideway with `spans` spans on `support` (bearings of `k_b` N/m on
/// `elastic`).
fn guideway(spans: usize, support: Support, k_b: f64) -> Params {
    let mut p = Params::resonance();
    p.guideway.spans = spans;
    p.guideway.support = support;
    p.guideway.bearing_stiffness = k_b;
    p.validate().unwrap();
    p
}

/// The roots of `f` on (lo, hi) from sign changes on a grid of `n` cells, each refined by
/// bisection to machine precision.
fn roots(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let h = (hi - lo) / n as f64;
    let mut out = Vec::new();
    for i in 0..n {
        let (mut a, mut b) = (lo + i as f64 * h, lo + (i + 1) as f64 * h);
        if f(a).signum() == f(b).signum() {
            continue;
        }
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if f(m).signum() == f(a).signum() {
                a = m;
            } else {
                b = m;
            }
        }
        out.push(0.5 * (a + b));
    }
    out
}

/// The static deflection (m, downward) at x of the modal line of `g` under a point load `load`
/// at `a` (m): q_i = (2 / L_u) P phi_i(a) / k_i unit by unit (Eq. 14 with q'' = q' = 0).
fn static_deflection(g: &Guideway, load: f64, a: f64, x: f64) -> f64 {
    let m = g.modes();
    let mut q = vec![0.0; g.dofs()];
    let (j, local) = g.span_at(a).unwrap();
    let (mut shape, mut slope, mut curvature) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    g.shapes_on(j, local, &mut shape, &mut slope, &mut curvature);
    let range = g.span_range(j);
    for (i, qi) in q[range].iter_mut().enumerate() {
        *qi = 2.0 / g.unit_length() * load * shape[i] / g.stiffness[i];
    }
    g.deflection_at(&q, x)
}

/// A simply supported beam of span `l` under a load `p` at `a`: the deflection at x
/// (m, downward; the textbook's two branches).
fn simple_beam(ei: f64, l: f64, p: f64, a: f64, x: f64) -> f64 {
    let b = l - a;
    if x <= a {
        p * b * x * (l * l - b * b - x * x) / (6.0 * ei * l)
    } else {
        p * a * (l - x) * (2.0 * l * x - x * x - a * a) / (6.0 * ei * l)
    }
}

/// Two equal continuous spans L under a load P at a (0 <= a <= L) by superposition: the
/// simple beam of 2 L under P less the one under the pier's reaction R = P a (3 L^2 - a^2) /
/// (2 L^3) at L (the reaction that makes the deflection at the pier zero).
fn two_span_beam(ei: f64, l: f64, p: f64, a: f64, x: f64) -> f64 {
    let reaction = p * a * (3.0 * l * l - a * a) / (2.0 * l.powi(3));
    simple_beam(ei, 2.0 * l, p, a, x) - simple_beam(ei, 2.0 * l, reaction, l, x)
}

/// The continuous two-span beam's first six frequencies against its frequency equations:
/// the antisymmetric modes are the simple span's (lambda = n pi), the symmetric ones the
/// propped cantilever's (tan lambda = tanh lambda), omega = (lambda / L)^2 sqrt(EI / m).
/// Tolerance 1e-4 relative: the Ritz values lie above the exact ones and converge like the
/// basis (64 sines over 2 L; measured within 4.4e-5, the symmetric modes, whose shear jumps
/// at the pier, the slowest).
#[test]
fn continuous_two_spans_have_the_closed_form_frequencies() {
    let p = guideway(2, Support::Continuous, 0.0);
    let g = Guideway::new(&p.guideway);
    assert_eq!((g.modes(), g.units(), g.dofs()), (32, 1, 32));
    // a_g's cut-off is the unit's max(30 Hz, 1.5 f1, f3): f3 = 4 f1 = 16 Hz here, so 30 Hz.
    assert_eq!(g.mid_span_cutoff(), 30.0);
    let (l, ei, m) = (p.guideway.length, p.guideway.ei, p.guideway.mass);
    let mut lambda: Vec<f64> = roots(|z| z.tan() - z.tanh(), 3.5, 10.5, 7000)
        .into_iter()
        // tan's poles change sign too: keep the true roots.
        .filter(|z| (z.tan() - z.tanh()).abs() < 1e-6)
        .collect();
    lambda.extend([PI, 2.0 * PI, 3.0 * PI]);
    lambda.sort_by(f64::total_cmp);
    assert_eq!(lambda.len(), 6, "{lambda:?}");
    for (n, z) in lambda.iter().enumerate() {
        let exact = (z / l).powi(2) * (ei / m).sqrt();
        let ritz = g.omega(n + 1);
        assert!(
            (ritz / exact - 1.0).abs() < 1e-4 && ritz >= exact * (1.0 - 1e-9),
            "mode {}: {ritz} vs {exact} rad/s",
            n + 1
        );
    }
}

/// The continuous two-span beam under a static point load at L/4, L/2, 0.8 L and 1.3 L: the
/// modal static deflection along the whole beam is the closed form's within 0.2 % of its
/// peak (32 modes; measured 0.013 % at most), and zero at the pier.
#[test]
fn continuous_two_spans_deflect_as_the_closed_form() {
    let p = guideway(2, Support::Continuous, 0.0);
    let g = Guideway::new(&p.guideway);
    let (l, ei, load) = (p.guideway.length, p.guideway.ei, p.p0());
    for a in [0.25 * l, 0.5 * l, 0.8 * l, 1.3 * l] {
        // The closed form for a load on the second span by symmetry.
        let exact = |x: f64| {
            if a <= l {
                two_span_beam(ei, l, load, a, x)
            } else {
                two_span_beam(ei, l, load, 2.0 * l - a, 2.0 * l - x)
            }
        };
        let xs: Vec<f64> = (0..=240).map(|i| i as f64 * 2.0 * l / 240.0).collect();
        let peak = xs.iter().map(|&x| exact(x).abs()).fold(0.0, f64::max);
        let err = xs
            .iter()
            .map(|&x| (static_deflection(&g, load, a, x) - exact(x)).abs())
            .fold(0.0, f64::max);
        assert!(
            err < 2e-3 * peak,
            "load at {a} m: error {err:e} of peak {peak:e}"
        );
        assert!(static_deflection(&g, load, a, l).abs() < 1e-3 * peak);
    }
}

/// A slow constant force (1 m/s, alpha = 0.004) crossing the continuous two-span beam: the
/// deflection under it follows the closed-form static deflection within 1 % of the peak along
/// both spans (the dynamic part is of order alpha; measured 0.022 %), the pier stays at rest, and the
/// unloaded span lifts while the force is on the other (the continuity the simple spans do
/// not have).
#[test]
fn a_slow_force_deflects_a_continuous_beam_statically() {
    let mut p = guideway(2, Support::Continuous, 0.0);
    p.vehicle.model = VehicleModel::MovingForce;
    p.train.count = 1;
    p.train.speed_kmh = 3.6;
    let (l, ei, load) = (p.guideway.length, p.guideway.ei, p.p0());
    let mut sim = Simulation::from_params(&p).unwrap();
    let (mut err, mut peak, mut pier) = (0.0f64, 0.0f64, 0.0f64);
    let (mut lift, mut exact_lift) = (0.0f64, 0.0f64);
    while !sim.is_done() {
        assert_eq!(sim.advance(10), Status::Ok);
        let x = sim.lead_position();
        if !(0.0..=2.0 * l).contains(&x) {
            continue;
        }
        let exact = if x <= l {
            two_span_beam(ei, l, load, x, x)
        } else {
            two_span_beam(ei, l, load, 2.0 * l - x, 2.0 * l - x)
        };
        err = err.max((sim.deflection_at(x) - exact).abs());
        peak = peak.max(exact.abs());
        pier = pier.max(sim.deflection_at(l).abs());
        if (0.4 * l..0.7 * l).contains(&x) {
            lift = lift.min(sim.span_mid_deflection(1));
            exact_lift = exact_lift.min(two_span_beam(ei, l, load, x, 1.5 * l));
        }
    }
    assert!(err < 0.01 * peak, "error {err:e} of peak {peak:e}");
    assert!(pier < 1e-3 * peak, "pier {pier:e}");
    // The unloaded span's mid-span lifts most under a load near L / sqrt(3) on the other.
    assert!(exact_lift < 0.0);
    assert!(
        (lift / exact_lift - 1.0).abs() < 0.02,
        "lift {lift:e} vs {exact_lift:e}"
    );
}

/// A span on two bearings k_b against the frequency equations of a beam on end springs
/// (x from mid-span, a = L / 2, beta^4 = m omega^2 / EI): symmetric modes
/// EI beta^3 (tan beta a + tanh beta a) = 2 k_b, antisymmetric EI beta^3 (coth beta a -
/// cot beta a) = 2 k_b, both multiplied through so that they have no poles. k_b = 2e9 N/m
/// brings the bounce and pitch of the girder (15 and 26 Hz rigid) among the first modes.
/// Tolerance 1e-4 relative (measured within 3e-6).
#[test]
fn a_span_on_bearings_has_the_closed_form_frequencies() {
    let k_b = 2e9;
    let p = guideway(1, Support::Elastic, k_b);
    let g = Guideway::new(&p.guideway);
    let (l, ei, m) = (p.guideway.length, p.guideway.ei, p.guideway.mass);
    let a = 0.5 * l;
    let symmetric = |b: f64| {
        let (s, c, t) = ((b * a).sin(), (b * a).cos(), (b * a).tanh());
        ei * b.powi(3) * (s + c * t) - 2.0 * k_b * c
    };
    let antisymmetric = |b: f64| {
        let (s, c, t) = ((b * a).sin(), (b * a).cos(), (b * a).tanh());
        ei * b.powi(3) * (s - c * t) - 2.0 * k_b * s * t
    };
    let top = 8.0 * PI / l;
    let mut beta = roots(symmetric, 1e-6, top, 20_000);
    beta.extend(roots(antisymmetric, 1e-6, top, 20_000));
    beta.sort_by(f64::total_cmp);
    assert!(beta.len() >= 6, "{beta:?}");
    for (n, b) in beta.iter().take(6).enumerate() {
        let exact = b * b * (ei / m).sqrt();
        let ritz = g.omega(n + 1);
        assert!(
            (ritz / exact - 1.0).abs() < 1e-4,
            "mode {}: {ritz} vs {exact} rad/s",
            n + 1
        );
    }
    // Softer than the simple span, stiffer than the rigid girder on springs.
    let simple = Guideway::new(&Params::resonance().guideway);
    assert!(g.omega(1) < simple.omega(1));
    assert!(g.omega(1) < (2.0 * k_b / (m * l)).sqrt());
}

/// A span on bearings under a static point load at L/4, L/2 and 0.9 L: the modal deflection
/// under the load is the simple span's P a^2 b^2 / (3 EI L) plus the bearings' chord
/// P (a^2 + b^2) / (L^2 k_b), within 0.1 % (16 modes; measured 0.033 % at 0.9 L).
#[test]
fn a_span_on_bearings_deflects_as_the_closed_form() {
    let k_b = 2e9;
    let p = guideway(1, Support::Elastic, k_b);
    let g = Guideway::new(&p.guideway);
    let (l, ei, load) = (p.guideway.length, p.guideway.ei, p.p0());
    for a in [0.25 * l, 0.5 * l, 0.9 * l] {
        let b = l - a;
        let exact = load * a * a * b * b / (3.0 * ei * l) + load * (a * a + b * b) / (l * l * k_b);
        let modal = static_deflection(&g, load, a, a);
        assert!(
            (modal / exact - 1.0).abs() < 1e-3,
            "load at {a} m: {modal:e} vs {exact:e}"
        );
    }
    // The ends settle by their reactions, R / k_b.
    let a = 0.25 * l;
    let left = static_deflection(&g, load, a, 0.0);
    assert!((left / (load * 0.75 / k_b) - 1.0).abs() < 1e-3, "{left:e}");
}

/// The simple span is the limit of both. A continuous beam of one span gives the sines'
/// frequencies (1e-12). Bearings are a compliance in series: every frequency lies below the
/// simple span's by an amount proportional to 1 / k_b as k_b grows (first order: 1e13 N/m
/// moves each of the first 8 modes 10x as far as 1e14 within 1 %), and it stays below 0.2 %
/// at 1e13 for all 16. A maglev passage over either gives the simple span's a_v,max and
/// a_g,max within 0.1 %.
#[test]
fn the_simple_span_is_the_limit_of_both() {
    let simple = Params::resonance();
    let g = Guideway::new(&simple.guideway);
    let one = guideway(1, Support::Continuous, 0.0);
    let h = Guideway::new(&one.guideway);
    for n in 1..=16 {
        assert!((h.omega(n) / g.omega(n) - 1.0).abs() < 1e-12, "mode {n}");
    }
    let drop = |k_b: f64, n: usize| {
        let mut p = simple.guideway.clone();
        (p.support, p.bearing_stiffness) = (Support::Elastic, k_b);
        1.0 - Guideway::new(&p).omega(n) / g.omega(n)
    };
    for n in 1..=16 {
        let (d13, d14) = (drop(1e13, n), drop(1e14, n));
        assert!(d13 > 0.0 && d13 < 2e-3, "mode {n}: {d13:e}");
        // Above mode 8 the Ritz error of the top modes (1e-5) is no longer small beside d14.
        assert!(
            n > 8 || (d13 / (10.0 * d14) - 1.0).abs() < 0.01,
            "mode {n}: {d13:e} vs {d14:e}"
        );
    }
    let stiff = guideway(1, Support::Elastic, 1e13);
    let base = Simulation::from_params(&simple).unwrap().run_to_end();
    for q in [&stiff, &one] {
        let s = Simulation::from_params(q).unwrap().run_to_end();
        assert_eq!(s.status, Status::Ok);
        for (name, a, b) in [
            ("a_v,max", s.a_v_max, base.a_v_max),
            ("a_g,max", s.a_g_max, base.a_g_max),
        ] {
            assert!(
                (a / b - 1.0).abs() < 1e-3,
                "{:?} {name}: {a} vs {b}",
                q.guideway.support
            );
        }
    }
}

/// A maglev train at 360 km/h (the simple span's resonance) over a line of 3 spans on bearings
/// and over a continuous two-span beam: both passages end ok, and both respond less than the
/// simple spans (continuity stiffens the line; bearings detune it from the resonance).
#[test]
fn trains_cross_lines_on_bearings_and_continuous_beams() {
    let run = |p: &Params| {
        let s = Simulation::from_params(p).unwrap().run_to_end();
        assert_eq!(s.status, Status::Ok, "{:?}", p.guideway.support);
        s
    };
    let simple3 = run(&guideway(3, Support::Simple, 0.0));
    let elastic3 = run(&guideway(3, Support::Elastic, 2e9));
    let simple2 = run(&guideway(2, Support::Simple, 0.0));
    let continuous2 = run(&guideway(2, Support::Continuous, 0.0));
    // Continuity stiffens the line: the mid-span deflection falls (measured 1.62 from 2.85 mm).
    assert!(continuous2.u_mid_max < 0.7 * simple2.u_mid_max);
    // The bearings lower f1 below the resonance of 360 km/h (d f1 = 4 Hz): the mid-span
    // deflection falls too (measured 2.50 from 2.85 mm), the response is no longer resonant.
    assert!(elastic3.u_mid_max < simple3.u_mid_max);
}

/// The support keys are validated: bearings only with `elastic` and required by it, within
/// their range; a continuous beam of at most 10 spans and 200 modes in all, without
/// settlement.
#[test]
fn the_support_keys_are_validated() {
    let err = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Params::load("resonance", None, &sets).unwrap_err()
    };
    let e = err(&["guideway.bearing_stiffness=1e9"]);
    assert_eq!(e.field, "guideway.bearing_stiffness");
    assert!(e.allowed.contains("elastic"), "{}", e.allowed);
    let e = err(&["guideway.support=\"elastic\""]);
    assert_eq!(e.field, "guideway.bearing_stiffness");
    assert_eq!(
        err(&[
            "guideway.support=\"elastic\"",
            "guideway.bearing_stiffness=-1"
        ])
        .field,
        "guideway.bearing_stiffness"
    );
    let e = err(&["guideway.support=\"continuous\"", "guideway.spans=11"]);
    assert_eq!(
        (e.field.as_str(), e.value.as_str()),
        ("guideway.spans", "11")
    );
    let e = err(&[
        "guideway.support=\"continuous\"",
        "guideway.spans=10",
        "guideway.modes=21",
    ]);
    assert_eq!(e.field, "guideway.modes");
    let e = err(&[
        "guideway.support=\"continuous\"",
        "guideway.spans=2",
        "guideway.settlement=[0.001]",
    ]);
    assert_eq!(e.field, "guideway.support");
    assert_eq!(
        err(&["guideway.support=\"hinged\""]).field,
        "guideway.support"
    );
    let ok = Params::load(
        "resonance",
        None,
        &[
            "guideway.support=\"elastic\"".into(),
            "guideway.bearing_stiffness=3e9".into(),
            "guideway.spans=4".into(),
            "guideway.settlement=[0.001, 0, 0.002]".into(),
        ],
    )
    .unwrap();
    assert_eq!(ok.guideway.support, Support::Elastic);
}
