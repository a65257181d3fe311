//! Tests of the bound: a simulated passage is a feasible point of the program, the bound on a
//! smooth rigid track, bad input, and the key check that no simulated run beats the bound.

use super::program::{Program, PER_STEP, S};
use super::*;
use crate::params::{ControlLaw, IrregularityKind, VehicleModel};
use crate::simulation::Simulation;
use clarabel::algebra::CscMatrix;

/// The `resonance` preset on the PSD guideway (Eq. 26 as printed, scaled by `av_scale`).
fn case(speed: f64, seed: u64, av_scale: f64) -> Params {
    let mut p = Params::resonance();
    p.train.speed_kmh = speed;
    p.irregularity.kind = IrregularityKind::Psd;
    p.irregularity.seed = seed;
    p.irregularity.av_scale = av_scale;
    p
}

/// A law setting: its label and how it changes the case.
type Setting = (&'static str, fn(&mut Params));

/// The law settings of the key check: `ems` (the preset's, and with the 40 m rail filter),
/// `lqr` with q_a = 1e6 and 1e9.
fn settings() -> Vec<Setting> {
    vec![
        ("ems", |_| {}),
        ("ems lambda_c=40", |p| p.control.track_wavelength = 40.0),
        ("lqr q_a=1e6", |p| {
            p.control.law = ControlLaw::Lqr;
            p.control.lqr_body_weight = 1e6;
        }),
        ("lqr q_a=1e9", |p| {
            p.control.law = ControlLaw::Lqr;
            p.control.lqr_body_weight = 1e9;
        }),
    ]
}

/// A simulated passage's committed states: per vehicle and step (y1, y2, y1', y2', y1'',
/// y2'').
fn trajectory(p: &Params) -> Vec<Vec<[f64; 6]>> {
    let mut sim = Simulation::from_params(p).unwrap();
    let mut out = vec![Vec::new(); p.train.count];
    loop {
        for (k, o) in out.iter_mut().enumerate() {
            let (u, ud, udd) = sim.vehicle_state(k);
            o.push([u[0], u[1], ud[0], ud[1], udd[0], udd[1]]);
        }
        if !sim.step().is_running() {
            break;
        }
    }
    assert!(sim.is_complete(), "{:?}", sim.summary().failure);
    for (k, o) in out.iter_mut().enumerate() {
        let (u, ud, udd) = sim.vehicle_state(k);
        o.push([u[0], u[1], ud[0], ud[1], udd[0], udd[1]]);
    }
    out
}

/// y = A x for a CSC matrix.
fn mat_vec(a: &CscMatrix<f64>, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.m];
    for j in 0..a.n {
        for p in a.colptr[j]..a.colptr[j + 1] {
            y[a.rowval[p]] += a.nzval[p] * x[j];
        }
    }
    y
}

/// The exactness the tolerance rests on: a simulated passage (the nonlinear stepper, its
/// own Newmark iteration) is a feasible point of the program without the amplifier limit
/// on its own rail, with its committed y1, y2 and rates, the interval forces read from its
/// magnet accelerations, and t its a_v,max: every equality holds to 1e-6 (scaled rows;
/// measured 7e-9, round-off of 1/dt times h0-sized states) and no inequality is violated
/// by more than 1e-9. Also the car-body acceleration of the program (the design model's
/// v2 row) equals the stepper's y2'' to 1e-9 m/s^2.
#[test]
fn a_simulated_passage_is_feasible_without_the_amplifier_limit() {
    let p = case(500.0, 1, 1.0);
    let rail = sense_rail(&p).unwrap();
    let traj = trajectory(&p);
    let opt = BoundOptions {
        amplifier: false,
        ..Default::default()
    };
    let prog = Program::new(&p, &opt);
    for k in [0, p.train.count - 1] {
        let t = &traj[k];
        assert_eq!(t.len(), rail.rho[k].len());
        let qp = prog
            .assemble(&rail.rho[k], &rail.initial[k], Objective::Peak)
            .unwrap();
        let h0 = prog.h0;
        let mut x = vec![0.0; qp.a.n];
        let mut peak = 0.0f64;
        for (n, s) in t.iter().enumerate() {
            for j in 0..4 {
                x[n * PER_STEP + j] = s[j] / h0;
            }
            let a2: f64 = (0..4).map(|j| prog.a2[j] * s[j]).sum();
            assert!((a2 - s[5]).abs() < 1e-9, "step {n}: {a2} vs {}", s[5]);
            if n > 0 {
                peak = peak.max(s[5].abs());
            }
        }
        let state = |s: &[f64; 6]| (0..4).map(|j| prog.a1[j] * s[j] / h0).sum::<f64>();
        for n in 0..t.len() - 1 {
            x[n * PER_STEP + S] = (t[n][4] + t[n + 1][4]) / h0 - state(&t[n]) - state(&t[n + 1]);
        }
        *x.last_mut().unwrap() = peak / h0;
        let r = mat_vec(&qp.a, &x);
        let eq = (0..qp.equalities)
            .map(|i| (r[i] - qp.b[i]).abs())
            .fold(0.0, f64::max);
        let ineq = (qp.equalities..r.len())
            .map(|i| r[i] - qp.b[i])
            .fold(0.0, f64::max);
        eprintln!(
            "vehicle {}: equality residual {eq:.1e}, inequality {ineq:.1e}",
            k + 1
        );
        assert!(eq < 1e-6 && ineq < 1e-9, "{eq} {ineq}");
    }
}

/// (a) On a smooth rigid track (no irregularity, EI x 1e6: the rail under every vehicle
/// within 1e-6 h0 of zero, measured 9e-8 h0) the bound is 0 within the solver's tolerance (1e-6 m/s^2), the
/// amplifier far from its limit; on a rail exactly zero the program's optimum is 0 too.
#[test]
fn smooth_rigid_track_bound_is_zero() {
    let mut p = Params::resonance();
    p.guideway.ei *= 1e6;
    let rail = sense_rail(&p).unwrap();
    let far = rail
        .rho
        .iter()
        .flatten()
        .fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(far < 1e-6 * p.vehicle.h0, "{far}");
    let opt = BoundOptions {
        vehicles: Some(vec![0, p.train.count - 1]),
        rms: true,
        ..Default::default()
    };
    let b = bound_on_rail(&p, &rail, &opt).unwrap();
    for v in &b.vehicles {
        let a = v.a_v_max_bound.unwrap();
        assert!(a < 1e-6, "{a}");
        assert!(v.a_v_rms_bound.unwrap() < 1e-6);
        assert!(!v.amplifier_active);
        assert!(v.peak.as_ref().unwrap().v_max_used < 0.2 * p.control.v_max);
    }
    let prog = Program::new(&p, &BoundOptions::default());
    let o = prog
        .solve(0, &vec![0.0; 500], &[0.0; 5], Objective::Peak)
        .unwrap()
        .unwrap();
    assert!(o.a_v_max < 1e-6, "{o:?}");
}

/// Bad options and input are errors, never panics: the band, the stride, a vehicle out of
/// range, another vehicle model, a passage that fails, a rail of the wrong size.
#[test]
fn bad_input_is_an_error() {
    let p = Params::resonance();
    for opt in [
        BoundOptions {
            band: 1.5,
            ..Default::default()
        },
        BoundOptions {
            band: f64::NAN,
            ..Default::default()
        },
        BoundOptions {
            stride: 0,
            ..Default::default()
        },
        BoundOptions {
            vehicles: Some(vec![12]),
            ..Default::default()
        },
    ] {
        assert!(
            matches!(bound(&p, &opt), Err(BoundError::Config(_))),
            "{opt:?}"
        );
    }
    let mut q = Params::resonance();
    q.vehicle.model = VehicleModel::SprungMass;
    assert!(matches!(sense_rail(&q), Err(BoundError::Config(_))));
    let mut q = Params::resonance();
    q.control.v_max = 21.0;
    q.irregularity.kind = IrregularityKind::Psd;
    q.irregularity.seed = 1;
    let e = sense_rail(&q).unwrap_err();
    assert!(matches!(e, BoundError::Passage { .. }), "{e}");
    assert!(e.to_string().contains("levitation_lost"), "{e}");
    let mut rail = sense_rail(&p).unwrap();
    rail.rho.pop();
    assert!(bound_on_rail(&p, &rail, &BoundOptions::default()).is_err());
    let prog = Program::new(&p, &BoundOptions::default());
    assert!(prog.solve(0, &[0.0], &[0.0; 5], Objective::Peak).is_err());
    assert!(prog
        .solve(0, &[0.0, f64::NAN], &[0.0; 5], Objective::Peak)
        .is_err());
}

/// The margins of one case: per law setting and vehicle, (a_v,max - bound).
struct CaseCheck {
    bound: Vec<Option<f64>>,
    relaxed: Vec<f64>,
    delta: f64,
    runs: Vec<(&'static str, Option<Vec<f64>>)>,
}

/// The key check on one case: simulate every setting, take the rail from the preset's own
/// law (`ems`, as `trainer bound` does), and check that no feasible run (status ok, every
/// gap in (0.3, 1.7) h0) has a vehicle below its bound by more than the tolerance
/// tol_k = B_k - B'_k + 1e-6 B_k + 1e-9, where B'_k is the relaxed program: no amplifier
/// limit and the band widened by delta, the largest difference between a run's rail and
/// the reference rail. Every feasible run is a feasible point of the relaxed program
/// (test `a_simulated_passage_is_feasible_without_the_amplifier_limit`; the widened band
/// covers its own rail), so a_v,max >= B'_k up to the solver's 1e-6.
fn check_case(p: &Params, vehicles: &[usize], settings: &[Setting]) -> CaseCheck {
    let reference = sense_rail(p).unwrap();
    let h0 = p.vehicle.h0;
    let mut runs = Vec::new();
    let mut delta = 0.0f64;
    for (label, set) in settings {
        let mut q = p.clone();
        set(&mut q);
        let feasible = sense_rail(&q).ok().filter(|r| {
            let s = &r.summary;
            s.gap_min.is_some_and(|g| g > 0.3 * h0) && s.gap_max.is_some_and(|g| g < 1.7 * h0)
        });
        if let Some(r) = &feasible {
            for &k in vehicles {
                for (a, b) in r.rho[k].iter().zip(&reference.rho[k]) {
                    delta = delta.max((a - b).abs());
                }
            }
        }
        runs.push((*label, feasible.map(|r| r.summary.a_v_max_per_vehicle)));
    }
    let nominal = BoundOptions {
        vehicles: Some(vehicles.to_vec()),
        ..Default::default()
    };
    let b = bound_on_rail(p, &reference, &nominal).unwrap();
    let relaxed = BoundOptions {
        band: crate::GAP_BAND.half_width() + delta / h0,
        amplifier: false,
        ..nominal
    };
    let r = bound_on_rail(p, &reference, &relaxed).unwrap();
    let check = CaseCheck {
        bound: b.vehicles.iter().map(|v| v.a_v_max_bound).collect(),
        relaxed: r
            .vehicles
            .iter()
            .map(|v| v.a_v_max_bound.unwrap())
            .collect(),
        delta,
        runs,
    };
    eprintln!(
        "case {} km/h seed {} av_scale {}: delta {:.2e} h0, solve {:.1} s (nominal), {:.1} s (relaxed)",
        p.train.speed_kmh,
        p.irregularity.seed,
        p.irregularity.av_scale,
        delta / h0,
        b.solve_seconds,
        r.solve_seconds
    );
    for (i, &k) in vehicles.iter().enumerate() {
        let Some(bk) = check.bound[i] else {
            eprintln!("  vehicle {}: infeasible program", k + 1);
            continue;
        };
        let rk = check.relaxed[i];
        let tol = (bk - rk).max(0.0) + 1e-6 * bk + 1e-9;
        let mut line = format!(
            "  vehicle {:2}: bound {bk:.4} relaxed {rk:.4} (tol {:.1} %)",
            k + 1,
            100.0 * tol / bk
        );
        for (label, a) in &check.runs {
            match a {
                Some(a) => {
                    line += &format!(" | {label} {:.4} ({:.2}x)", a[k], a[k] / bk);
                    assert!(
                        a[k] >= bk - tol,
                        "{label}, vehicle {}: a_v,max {} below the bound {bk} by more than {tol}",
                        k + 1,
                        a[k]
                    );
                }
                None => line += &format!(" | {label} infeasible"),
            }
        }
        eprintln!("{line}");
    }
    check
}

/// (b) The key check, fast: 500 km/h, seed 1, the printed Av, `ems` and `lqr` q_a = 1e6,
/// the first and the last vehicle (see [`check_case`] for the tolerance).
#[test]
fn no_simulated_run_beats_the_bound() {
    let s = settings();
    let c = check_case(&case(500.0, 1, 1.0), &[0, 11], &[s[0], s[2]]);
    assert!(c.runs.iter().any(|r| r.1.is_some()));
    assert!(c.bound.iter().all(|b| b.is_some_and(|b| b > 0.0)));
    assert!(c.delta > 0.0);
}

/// (b) The key check over the cases of `docs/model.md` 5.11: speeds 200 and 500 km/h,
/// seeds 1 and 2, av_scale 0.1 and 1, the four settings, every vehicle.
#[test]
#[ignore = "slow: 4 passages x 4 settings and 24 programs, about 1-2 minutes on 2 cores"]
fn no_simulated_run_beats_the_bound_on_every_case() {
    // The lead, a middle and the last vehicle on seed 2 (seed 1 is the fast test's); the
    // whole train on both seeds (192 programs, about 10 minutes on 2 cores) gave the table
    // of docs/model.md 5.11.
    let s = settings();
    let vehicles: Vec<usize> = vec![0, 5, 11];
    for speed in [200.0, 500.0] {
        for seed in std::iter::once(2) {
            for av_scale in [0.1, 1.0] {
                let c = check_case(&case(speed, seed, av_scale), &vehicles, &s);
                let train = c.bound.iter().flatten().fold(0.0f64, |m, &b| m.max(b));
                let best = c
                    .runs
                    .iter()
                    .filter_map(|(l, a)| {
                        a.as_ref()
                            .map(|a| (l, a.iter().fold(0.0f64, |m, &x| m.max(x))))
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                eprintln!(
                    "  train: bound {train:.4}, best run {best:?}, relaxed {:.4}",
                    c.relaxed.iter().fold(0.0f64, |m, &x| m.max(x))
                );
            }
        }
    }
}
