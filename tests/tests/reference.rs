#![allow(clippy::needless_range_loop)]
//! An independent reference for the coupled maglev model (issue "Reliability", item 1).
//!
//! Written here, sharing no equation with the stepper: the coil equation of Eq. 7-8 *as printed*
//! (not differentiated), with the flux gamma = i/h, the PI integral and the gap integral as
//! explicit states, the control voltage computed from the state at every instant (so support
//! kinks make V jump by itself), the modal beam of Eq. 13-15 with sin/cos evaluated directly,
//! and the classical fourth-order Runge-Kutta scheme at dt / 20. What it takes from the crate is
//! data only: the parameters, the law's gains (`Controller`: the rule of docs/model.md 5.3 is
//! a design choice, not the dynamics) and the track profile r(x) (the input, not the model).
//!
//! It checks the stepper's velocity form, its bumpless support-kink steps, its rail filter and
//! its start state against the undifferentiated equations.

use maglev_env::{
    ControlLaw, Controller, IrregularityKind, Model, Params, Simulation, Status, Summary,
};
use std::f64::consts::{PI, SQRT_2};
use std::sync::Arc;

/// States per vehicle: y1, y1', y2, y2', gamma, int e, int (dh_f + beta y2'), rho_f, rho_f'.
const NV: usize = 9;

struct Reference {
    p: Params,
    model: Arc<Model>,
    c: Controller,
    modes: usize,
    /// Constant of the control voltage per vehicle: V(0) = R0 i0 (equilibrium).
    offset: Vec<f64>,
}

/// What a reference run reports, sampled like the stepper (every dt, from t = dt).
struct RefResult {
    status: Status,
    failure_time: Option<f64>,
    a_v_max: Vec<f64>,
    gap_min: f64,
    v_max: f64,
}

impl Reference {
    fn new(p: &Params) -> Reference {
        let model = Arc::new(Model::new(p).unwrap());
        let c = Controller::new(p);
        let mut r = Reference {
            p: p.clone(),
            modes: p.guideway.modes,
            c,
            offset: vec![0.0; p.train.count],
            model,
        };
        let x0 = r.initial_state();
        let nominal = p.vehicle.r0 * p.vehicle.i0;
        for k in 0..p.train.count {
            let (v_law, _) = r.vehicle(&x0, 0.0, k);
            r.offset[k] = nominal - v_law.0;
        }
        r
    }

    fn gamma0(&self) -> f64 {
        self.p.vehicle.i0 / self.p.vehicle.h0
    }

    fn position(&self, k: usize, t: f64) -> f64 {
        self.p.speed() * t - k as f64 * self.p.train.spacing
    }

    fn rail_frequency(&self) -> Option<f64> {
        (self.c.law == ControlLaw::Ems && self.c.track_wavelength > 0.0)
            .then(|| 2.0 * PI * self.p.speed() / self.c.track_wavelength)
    }

    /// Rest on the profile: gaps h0, no gap rate, flux gamma0, integrals zero, filter settled.
    fn initial_state(&self) -> Vec<f64> {
        let n = self.p.train.count;
        let mut x = vec![0.0; 2 * self.modes + NV * n];
        let v = self.p.speed();
        for k in 0..n {
            let [r, dr, _] = self.model.profile.at(self.position(k, 0.0));
            let s = &mut x[2 * self.modes + NV * k..2 * self.modes + NV * (k + 1)];
            s[0] = -r;
            s[1] = -v * dr;
            s[2] = -r;
            s[3] = -v * dr;
            s[4] = self.gamma0();
            s[7] = -r;
            s[8] = -v * dr;
        }
        x
    }

    /// Guideway kinematics under vehicle k: (u, du/dt along the vehicle, on span).
    fn rail(&self, x: &[f64], t: f64, k: usize) -> (f64, f64, bool) {
        let xk = self.position(k, t);
        let l = self.p.guideway.length;
        if !(0.0..=l).contains(&xk) {
            return (0.0, 0.0, false);
        }
        let v = self.p.speed();
        let (mut u, mut ut, mut ux) = (0.0, 0.0, 0.0);
        for n in 0..self.modes {
            let kn = (n + 1) as f64 * PI / l;
            u += x[n] * (kn * xk).sin();
            ut += x[self.modes + n] * (kn * xk).sin();
            ux += x[n] * kn * (kn * xk).cos();
        }
        (u, ut + v * ux, true)
    }

    /// The law's voltage (without the constant) and the derivatives of vehicle k's states:
    /// ((V_law, G, on span, x_k, gap), derivatives).
    #[allow(clippy::type_complexity)]
    fn vehicle(&self, x: &[f64], t: f64, k: usize) -> ((f64, f64, bool, f64, f64), [f64; NV]) {
        let veh = &self.p.vehicle;
        let p0 = self.p.p0();
        let g0 = self.gamma0();
        let big_gamma = self.p.gamma0_inductance();
        let v = self.p.speed();
        let s = &x[2 * self.modes + NV * k..2 * self.modes + NV * (k + 1)];
        let (y1, y1d, y2, y2d, gamma, z, w, rf, rfd) =
            (s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8]);
        let (u, u_rate, on) = self.rail(x, t, k);
        let xk = self.position(k, t);
        let [r, dr, _] = self.model.profile.at(xk);
        let h = veh.h0 + y1 - u + r;
        let hd = y1d - u_rate + v * dr;
        let e = g0 - gamma;
        let force = p0 * (gamma / g0).powi(2);
        let y1dd = (-veh.cv * (y1d - y2d) - veh.kv * (y1 - y2) + p0 - force) / veh.m1;
        let y2dd = (-veh.cv * (y2d - y1d) - veh.kv * (y2 - y1)) / veh.m2;
        let rho = u - r;
        let (dh, dhd, rfdd) = match self.rail_frequency() {
            Some(wf) => (y1 - rf, y1d - rfd, wf * wf * (rho - rf) - SQRT_2 * wf * rfd),
            None => (h - veh.h0, hd, 0.0),
        };
        let g = &self.c.outer;
        let v_law = self.c.kp * e
            + self.c.ki * z
            + g.kg * dh
            + g.kd * dhd
            + g.kv * y1d
            + g.ka * y1dd
            + g.ki_gap * w;
        let beta = if g.ki_gap != 0.0 {
            g.kb / g.ki_gap
        } else {
            0.0
        };
        let volts = self.offset[k] + v_law;
        let gamma_d = (volts - veh.r0 * h * gamma) / big_gamma;
        (
            (v_law, force, on, xk, h),
            [y1d, y1dd, y2d, y2dd, gamma_d, e, dh + beta * y2d, rfd, rfdd],
        )
    }

    fn derivative(&self, x: &[f64], t: f64, out: &mut [f64]) {
        let g = &self.p.guideway;
        let l = g.length;
        let m = self.modes;
        let mut load = vec![0.0; m];
        for k in 0..self.p.train.count {
            let ((_, force, on, xk, _), d) = self.vehicle(x, t, k);
            out[2 * m + NV * k..2 * m + NV * (k + 1)].copy_from_slice(&d);
            if on {
                for n in 0..m {
                    load[n] += 2.0 / l * force * ((n + 1) as f64 * PI * xk / l).sin();
                }
            }
        }
        for n in 0..m {
            let kn = g.ei * ((n + 1) as f64 * PI / l).powi(4);
            out[n] = x[m + n];
            out[m + n] = (load[n] - g.damping * x[m + n] - kn * x[n]) / g.mass;
        }
    }

    fn run(&self, substeps: usize) -> RefResult {
        let dt_out = self.p.solver.dt;
        let h = dt_out / substeps as f64;
        let steps = self.p.steps();
        let n = self.p.train.count;
        let mut x = self.initial_state();
        let len = x.len();
        let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
            vec![0.0; len],
            vec![0.0; len],
            vec![0.0; len],
            vec![0.0; len],
            vec![0.0; len],
        );
        let mut out = RefResult {
            status: Status::Ok,
            failure_time: None,
            a_v_max: vec![0.0; n],
            gap_min: f64::INFINITY,
            v_max: 0.0,
        };
        let h0 = self.p.vehicle.h0;
        for step in 0..steps {
            for sub in 0..substeps {
                let t = (step * substeps + sub) as f64 * h;
                self.derivative(&x, t, &mut k1);
                for i in 0..len {
                    tmp[i] = x[i] + 0.5 * h * k1[i];
                }
                self.derivative(&tmp, t + 0.5 * h, &mut k2);
                for i in 0..len {
                    tmp[i] = x[i] + 0.5 * h * k2[i];
                }
                self.derivative(&tmp, t + 0.5 * h, &mut k3);
                for i in 0..len {
                    tmp[i] = x[i] + h * k3[i];
                }
                self.derivative(&tmp, t + h, &mut k4);
                for i in 0..len {
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            let t = (step + 1) as f64 * dt_out;
            self.derivative(&x, t, &mut k1);
            for k in 0..n {
                let ((v_law, _, _, _, gap), _) = self.vehicle(&x, t, k);
                let a2 = k1[2 * self.modes + NV * k + 3];
                out.a_v_max[k] = out.a_v_max[k].max(a2.abs());
                out.v_max = out.v_max.max((self.offset[k] + v_law).abs());
                if !(gap > 0.0 && gap < 2.0 * h0) {
                    out.status = Status::LevitationLost;
                    out.failure_time = Some(t);
                    return out;
                }
                out.gap_min = out.gap_min.min(gap);
            }
        }
        out
    }
}

fn stepper(p: &Params) -> Summary {
    Simulation::from_params(p).unwrap().run_to_end()
}

/// `v_tol`: relative tolerance on the largest coil voltage.
fn assert_agree(p: &Params, what: &str, v_tol: f64) {
    let s = stepper(p);
    let r = Reference::new(p).run(20);
    assert_eq!(s.status, Status::Ok, "{what}: stepper {:?}", s.failure);
    assert_eq!(r.status, Status::Ok, "{what}: reference lost levitation");
    let n = p.train.count;
    for (k, name) in [(0, "first"), (n - 1, "last")] {
        let (a, b) = (s.a_v_max_per_vehicle[k], r.a_v_max[k]);
        println!(
            "{what}: {name} vehicle a_v,max stepper {a:.6} reference {b:.6} ({:+.3} %)",
            100.0 * (a / b - 1.0)
        );
        assert!(
            (a / b - 1.0).abs() < 0.01,
            "{what}, {name} vehicle: {a} vs {b}"
        );
    }
    let (g, gr) = (s.gap_min.unwrap(), r.gap_min);
    println!(
        "{what}: gap min stepper {g:.6} reference {gr:.6}; V max stepper {:.2} reference {:.2}",
        s.v_max_used.unwrap(),
        r.v_max
    );
    assert!(
        (g - gr).abs() < 0.01 * p.vehicle.h0,
        "{what}: gap min {g} vs {gr}"
    );
    assert!(
        (s.v_max_used.unwrap() / r.v_max - 1.0).abs() < v_tol,
        "{what}: V max"
    );
}

/// Section 5.2 (360 km/h, 12 vehicles) under every law that levitates: `ems` (the default,
/// rail filter on), `ems` with the filter off (support-kink steps at work) and `gap-feedback`
/// (both with the voltage limit lifted: the reference has no amplifier).
/// a_v,max of the first and last vehicle within 1 % (measured: 0.05 % for `ems`, 0.8 % for
/// `gap-feedback`), the smallest gap
/// within 1 % of h0, the largest coil voltage within 2 % (5 % where it is a support-kink spike).
#[test]
#[ignore = "slow: three passages at dt/20 with RK4 (about 2 s in release)"]
fn stepper_agrees_with_the_undifferentiated_reference() {
    let p = Params::resonance();
    assert_agree(&p, "ems", 0.02);
    // Without the rail filter kd steps V by about 540 V where a vehicle crosses a support: the
    // reference has no amplifier, so the limit is lifted for the comparison.
    let mut q = p.clone();
    q.control.track_wavelength = 0.0;
    q.control.v_max = 1e6;
    // There the peak V is the support-kink spike: the stepper applies the step at the end of the
    // step of the crossing, the reference at the crossing instant, and both sample every dt a
    // spike that decays within milliseconds: 5 %.
    assert_agree(&q, "ems, no rail filter", 0.05);
    q.control.law = ControlLaw::GapFeedback;
    assert_agree(&q, "gap-feedback", 0.05);
}

/// One run on the paper's irregular guideway (printed Av), at 200 km/h where the amplifier
/// stays inside its range (the reference has no limit).
#[test]
#[ignore = "slow: one passage at dt/20 with RK4"]
fn stepper_agrees_on_the_irregular_guideway() {
    let mut p = Params::resonance();
    p.train.speed_kmh = 200.0;
    p.irregularity.kind = IrregularityKind::Psd;
    p.irregularity.seed = 7;
    // The paper's start, riding the profile at t = 0, which the reference starts from too.
    p.train.run_in = 0.0;
    assert_agree(&p, "ems, printed-Av guideway, 200 km/h", 0.02);
}

/// The paper's law loses levitation at the same time in both (within 5 ms).
#[test]
fn paper_law_fails_at_the_same_time() {
    let mut p = Params::resonance();
    p.control.law = ControlLaw::Paper;
    p.control.kp = Some(0.24);
    let s = stepper(&p);
    let r = Reference::new(&p).run(20);
    assert_eq!(s.status, Status::LevitationLost);
    assert_eq!(r.status, Status::LevitationLost);
    let (a, b) = (s.failure.unwrap().time, r.failure_time.unwrap());
    println!("paper law fails at {a:.4} s (stepper) and {b:.4} s (reference)");
    assert!((a - b).abs() < 5e-3, "{a} vs {b}");
}
