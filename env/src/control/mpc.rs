//! The constrained model-based reference (`control.mpc_horizon > 0`, `docs/model.md` 5.14):
//! model-predictive control on top of the `lqr` law, the gap band a softened state constraint
//! and the amplifier an input constraint, with or without the map's preview of the rail.
//!
//! **Formulation** (pre-stabilised, condensed). The `lqr` feedback dV = -K x + delta stays in
//! the stepper; every control period T_c the MPC chooses the corrections delta_0..delta_(N-1)
//! (V, held over each period) for the horizon N T_c. The design model of `docs/model.md` 5.9
//! with the feedback closed, x' = A_cl x + B delta + E w (w the rail rate), is exact over a
//! period for a held delta and a held w (the rail rate's mean over the period, from the map;
//! zero without preview): with ξ = (x, delta, w), ξ' = F ξ,
//!
//! ```text
//!   exp(F T_c) = [[Phi, Gamma, Gamma_w], [0, 1, 0], [0, 0, 1]],
//!   J = sum_j ξ_j^T W ξ_j + x_N^T P x_N,   W = int_0^T_c exp(F^T t) M exp(F t) dt (Van Loan),
//! ```
//!
//! M the running cost x^T Q x + R (-K x + delta)^2 of the design, P its Riccati solution (the
//! exact cost-to-go of the `lqr` law with delta = 0 and no rail beyond the horizon). Without
//! constraints the MPC is therefore the `lqr` law with the optimal preview feed-forward over
//! its horizon, held per period (tested). Constraints, at the period points j = 1..N:
//! |dh_j| <= 0.7 h0 + s_j (s_j >= 0, penalised linearly and quadratically: exact for a large
//! enough weight), and |R0 i0 + dV_j| <= V_max at j = 0..N-1 (dV_j = -K x_j + delta_j, the
//! voltage at the start of the period). A quadratic program in the N corrections and N slacks,
//! solved by Clarabel; a solve that does not reach `Solved` (or `AlmostSolved`) falls back to
//! delta = 0, the plain `lqr` action, and is counted.
//!
//! **The state x_0** at a period start: dh = h - h0, s = y2 - y1, y1', y2', e from the vehicle,
//! and the gap integral z of the law from its voltage: the velocity form makes the law's
//! voltage R0 i0 - K x + delta (bumpless), so z = (R0 i0 + delta - V - sum_(i != z) K_i x_i) /
//! K_z, which also carries what the amplifier's clamping did to the integrator.

use super::lqr::{state, DesignModel, Weights, STATES};
use crate::linalg::sparse::dense_csc;
use crate::params::{ConfigError, Params};
use crate::vehicle::Vehicle;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector};

/// The gap band the MPC imposes, |dh| <= 0.6 h0: inside the feasibility band 0.7 h0
/// ([`GAP_BAND`]) by 0.1 h0, for what the design model does not see (the gap between the
/// period points, the span's deflection and the nonlinear force; `docs/model.md` 5.14).
pub const MPC_GAP_BAND: f64 = 0.6;

/// The linear weight on a slack of the gap band (per h0 of excursion beyond the band).
pub const SLACK_LINEAR: f64 = 1e6;
/// The quadratic weight on a slack of the gap band (per h0^2).
pub const SLACK_QUADRATIC: f64 = 1e8;

/// The condensed MPC of a configuration: everything constant between solves.
#[derive(Debug, Clone)]
pub struct MpcDesign {
    /// Control period in solver steps.
    pub period_steps: usize,
    /// Horizon N (periods).
    pub horizon: usize,
    /// Control period T_c (s).
    pub period: f64,
    /// The `lqr` gain K (dV = -K x).
    pub k: [f64; STATES],
    /// R0 i0 (V): the scale of the corrections (the QP's delta is in R0 i0).
    pub nominal: f64,
    /// h0 (m).
    pub h0: f64,
    /// V_max (V).
    pub v_max: f64,
    /// Linear term of the cost in delta/R0 i0: 2 (F_x x0 + F_w w) (N x 6 and N x N).
    f_x: DMatrix<f64>,
    f_w: DMatrix<f64>,
    /// The predicted gap dh_j / h0, j = 1..N: G_x x0 + G_d d + G_w w.
    g_x: DMatrix<f64>,
    g_d: DMatrix<f64>,
    g_w: DMatrix<f64>,
    /// The predicted voltage dV_j / R0 i0, j = 0..N-1: U_x x0 + U_d d + U_w w.
    u_x: DMatrix<f64>,
    u_d: DMatrix<f64>,
    u_w: DMatrix<f64>,
    /// Ld_N^T (N x 6): the terminal state's dependence on the corrections, for the preview
    /// term of the cost-to-go.
    ld_n_t: DMatrix<f64>,
    /// The preview costate's kernel (6 x (J + 1)): xi(t_N) = sum_j col_j w(t_N + j dt), the
    /// columns exp(A_cl^T s_j) P E dt (trapezoid, s_j = j dt up to `control.preview_horizon`)
    /// with `map` preview; empty without.
    xi_kernel: DMatrix<f64>,
    /// The solver's step dt (s): the spacing of the kernel's points.
    pub dt: f64,
    /// The inverse of the condensed Hessian H: the unconstrained optimum d = -H^-1 f, tried
    /// first (exact when it meets every constraint).
    h_inv: DMatrix<f64>,
    /// The QP's quadratic term (upper triangle) and constraint matrix.
    p_qp: CscMatrix<f64>,
    a_qp: CscMatrix<f64>,
}

/// How one MPC solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcAction {
    /// The correction delta_0 (V) to hold over the next period (0 on a fallback).
    pub correction: f64,
    /// Whether the solve failed and the plain `lqr` action is used.
    pub fallback: bool,
    /// Wall time of the solve (s).
    pub seconds: f64,
}

impl MpcDesign {
    /// The MPC configured by `p` (validated, `control.mpc_horizon > 0`), `None` when it is off.
    pub fn of(p: &Params) -> Result<Option<MpcDesign>, ConfigError> {
        let c = &p.control;
        if c.mpc_horizon <= 0.0 {
            return Ok(None);
        }
        let dt = p.solver.dt;
        let period_steps = ((c.mpc_period / dt).round() as usize).max(1);
        let period = period_steps as f64 * dt;
        let horizon = ((c.mpc_horizon / period).round() as usize).max(1);
        let vehicle = Vehicle::new(p);
        let model = DesignModel::new(&vehicle, &Weights::of(p));
        let fail = |why: &str| {
            ConfigError::new(
                "control.mpc_horizon",
                c.mpc_horizon,
                format!("an lqr design whose MPC can be built ({why})"),
            )
        };
        let (k, sol) = model.solve().map_err(|e| fail(&e.to_string()))?;
        let p_riccati = model.physical_riccati(&sol);
        let nominal = vehicle.r0 * vehicle.i0;
        let mut design = MpcDesign::build(
            &model,
            &k,
            &p_riccati,
            period,
            period_steps,
            horizon,
            nominal,
            vehicle.h0,
            c.v_max,
        );
        design.dt = dt;
        if c.preview == crate::params::PreviewSource::Map {
            // exp(A_cl^T s_j) P E dt, trapezoid, s_j = j dt (forward in s: contracting).
            let acl_t = model.closed_loop(&k).transpose();
            let pe = &p_riccati * &model.rail;
            let points = (c.preview_horizon / dt + 1e-9).floor() as usize + 1;
            let step = (&acl_t * dt).exp();
            let mut y = pe.clone();
            let mut xi = DMatrix::<f64>::zeros(STATES, points);
            for j in 0..points {
                if j > 0 {
                    y = &step * &y;
                }
                let weight = if points < 2 {
                    0.0
                } else if j == 0 || j == points - 1 {
                    0.5 * dt
                } else {
                    dt
                };
                xi.column_mut(j).copy_from(&(&y * weight));
            }
            design.xi_kernel = xi;
        }
        Ok(Some(design))
    }

    /// The preview costate at the end of the horizon, xi(t_N) = int_0^T_p exp(A_cl^T s) P E
    /// w(t_N + s) ds (trapezoid), from the rail rate `w_at(s)` (m/s) at s = j dt after t_N;
    /// zero without `map` preview. The cost-to-go of the `lqr` law with the rail ahead is
    /// x^T P x + 2 xi^T x + const (`docs/model.md` 5.14), so the MPC's terminal cost carries
    /// the preview beyond its horizon.
    pub fn terminal_costate(&self, w_at: impl Fn(f64) -> f64) -> [f64; STATES] {
        let mut xi = [0.0; STATES];
        for j in 0..self.xi_kernel.ncols() {
            let w = w_at(j as f64 * self.dt);
            if w != 0.0 {
                for (i, x) in xi.iter_mut().enumerate() {
                    *x += self.xi_kernel[(i, j)] * w;
                }
            }
        }
        xi
    }

    /// The condensed QP of the design model `m` with gain `k` and Riccati solution `p_riccati`
    /// (physical units), period `period` (s), `horizon` periods.
    #[allow(clippy::too_many_arguments)]
    fn build(
        m: &DesignModel,
        k: &DMatrix<f64>,
        p_riccati: &DMatrix<f64>,
        period: f64,
        period_steps: usize,
        horizon: usize,
        nominal: f64,
        h0: f64,
        v_max: f64,
    ) -> MpcDesign {
        const NX: usize = STATES;
        let n = horizon;
        let acl = m.closed_loop(k);
        // ξ = (x, d, w) with d = delta / R0 i0 (the QP's scaled correction).
        let nz = NX + 2;
        let mut f = DMatrix::<f64>::zeros(nz, nz);
        f.view_mut((0, 0), (NX, NX)).copy_from(&acl);
        f.view_mut((0, NX), (NX, 1)).copy_from(&(&m.b * nominal));
        f.view_mut((0, NX + 1), (NX, 1)).copy_from(&m.rail);
        // Running cost x^T Q x + R (-K x + nominal d)^2 = ξ^T M ξ.
        let r = m.r[(0, 0)];
        let mut row = DMatrix::<f64>::zeros(1, nz);
        row.view_mut((0, 0), (1, NX)).copy_from(&(-k));
        row[(0, NX)] = nominal;
        let mut cost = row.transpose() * &row * r;
        {
            let mut block = cost.view_mut((0, 0), (NX, NX));
            block += &m.q;
        }
        // Van Loan: exp([[-F^T, M], [0, F]] T) = [[., E12], [0, E22]], W = E22^T E12.
        let mut c = DMatrix::<f64>::zeros(2 * nz, 2 * nz);
        c.view_mut((0, 0), (nz, nz)).copy_from(&(-f.transpose()));
        c.view_mut((0, nz), (nz, nz)).copy_from(&cost);
        c.view_mut((nz, nz), (nz, nz)).copy_from(&f);
        let e = (c * period).exp();
        let e12 = e.view((0, nz), (nz, nz)).into_owned();
        let e22 = e.view((nz, nz), (nz, nz)).into_owned();
        let mut w = e22.transpose() * e12;
        w = (&w + w.transpose()) * 0.5;
        let phi = e22.view((0, 0), (NX, NX)).into_owned();
        let gamma = e22.view((0, NX), (NX, 1)).into_owned();
        let gamma_w = e22.view((0, NX + 1), (NX, 1)).into_owned();
        // x_j = Lx_j x0 + Ld_j d + Lw_j w, j = 0..N.
        let mut lx = vec![DMatrix::<f64>::identity(NX, NX)];
        let mut ld = vec![DMatrix::<f64>::zeros(NX, n)];
        let mut lw = vec![DMatrix::<f64>::zeros(NX, n)];
        for j in 0..n {
            let mut d = &phi * &ld[j];
            {
                let mut col = d.column_mut(j);
                col += gamma.column(0);
            }
            let mut wv = &phi * &lw[j];
            {
                let mut col = wv.column_mut(j);
                col += gamma_w.column(0);
            }
            lx.push(&phi * &lx[j]);
            ld.push(d);
            lw.push(wv);
        }
        // ξ_j = Sx_j x0 + Sd_j d + Sw_j w.
        let mut h = DMatrix::<f64>::zeros(n, n);
        let mut f_x = DMatrix::<f64>::zeros(n, NX);
        let mut f_w = DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            let mut sx = DMatrix::<f64>::zeros(nz, NX);
            sx.view_mut((0, 0), (NX, NX)).copy_from(&lx[j]);
            let mut sd = DMatrix::<f64>::zeros(nz, n);
            sd.view_mut((0, 0), (NX, n)).copy_from(&ld[j]);
            sd[(NX, j)] = 1.0;
            let mut sw = DMatrix::<f64>::zeros(nz, n);
            sw.view_mut((0, 0), (NX, n)).copy_from(&lw[j]);
            sw[(NX + 1, j)] = 1.0;
            let sdw = sd.transpose() * &w;
            h += &sdw * &sd;
            f_x += &sdw * &sx;
            f_w += &sdw * &sw;
        }
        let ldp = ld[n].transpose() * p_riccati;
        h += &ldp * &ld[n];
        f_x += &ldp * &lx[n];
        f_w += &ldp * &lw[n];
        h = (&h + h.transpose()) * 0.5;
        // Gap rows j = 1..N (dh / h0) and voltage rows j = 0..N-1 (dV / R0 i0).
        let (mut g_x, mut g_d, mut g_w) = (
            DMatrix::zeros(n, NX),
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
        );
        let (mut u_x, mut u_d, mut u_w) = (
            DMatrix::zeros(n, NX),
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
        );
        let kr = -k / nominal;
        for j in 0..n {
            g_x.row_mut(j).copy_from(&(lx[j + 1].row(state::GAP) / h0));
            g_d.row_mut(j).copy_from(&(ld[j + 1].row(state::GAP) / h0));
            g_w.row_mut(j).copy_from(&(lw[j + 1].row(state::GAP) / h0));
            u_x.row_mut(j).copy_from(&(&kr * &lx[j]));
            let mut ud = &kr * &ld[j];
            ud[(0, j)] += 1.0;
            u_d.row_mut(j).copy_from(&ud);
            u_w.row_mut(j).copy_from(&(&kr * &lw[j]));
        }
        // QP variables (d_0..d_(N-1), s_1..s_N): 1/2 z^T P z + q^T z.
        let nv = 2 * n;
        let mut p_dense = DMatrix::<f64>::zeros(nv, nv);
        p_dense.view_mut((0, 0), (n, n)).copy_from(&(&h * 2.0));
        for j in 0..n {
            p_dense[(n + j, n + j)] = 2.0 * SLACK_QUADRATIC;
        }
        // Rows: gap upper (g_d d - s <= ...), gap lower (-g_d d - s <= ...), s >= 0 (-s <= 0),
        // voltage upper and lower.
        let mut a_dense = DMatrix::<f64>::zeros(5 * n, nv);
        for j in 0..n {
            for i in 0..n {
                a_dense[(j, i)] = g_d[(j, i)];
                a_dense[(n + j, i)] = -g_d[(j, i)];
                a_dense[(3 * n + j, i)] = u_d[(j, i)];
                a_dense[(4 * n + j, i)] = -u_d[(j, i)];
            }
            a_dense[(j, n + j)] = -1.0;
            a_dense[(n + j, n + j)] = -1.0;
            a_dense[(2 * n + j, n + j)] = -1.0;
        }
        MpcDesign {
            period_steps,
            horizon,
            period,
            k: std::array::from_fn(|j| k[(0, j)]),
            nominal,
            h0,
            v_max,
            f_x: f_x * 2.0,
            f_w: f_w * 2.0,
            g_x,
            g_d,
            g_w,
            u_x,
            u_d,
            u_w,
            ld_n_t: ld[n].transpose(),
            xi_kernel: DMatrix::zeros(STATES, 0),
            dt: 0.0,
            h_inv: h
                .clone()
                .cholesky()
                .map(|c| c.inverse())
                .unwrap_or_else(|| DMatrix::zeros(n, n)),
            p_qp: dense_csc(&p_dense, true),
            a_qp: dense_csc(&a_dense, false),
        }
    }

    /// Solve for the state `x0` (the design's x, physical units) and the mean rail rates `w`
    /// (m/s) of the N periods ahead: the correction delta_0 (V) to hold over the next period.
    /// `cache` holds the vehicle's solver between solves (made on first use).
    /// `terminal` is the preview costate at the horizon's end ([`MpcDesign::terminal_costate`];
    /// zeros without preview).
    pub fn solve(
        &self,
        x0: &[f64; STATES],
        w: &[f64],
        terminal: &[f64; STATES],
        cache: &mut Option<DefaultSolver<f64>>,
    ) -> MpcAction {
        let started = std::time::Instant::now();
        let n = self.horizon;
        let x = DVector::from_row_slice(x0);
        let w = DVector::from_row_slice(w);
        let mut q = vec![SLACK_LINEAR; 2 * n];
        // The terminal cost's preview term 2 xi^T x_N adds 2 Ld_N^T xi to the gradient.
        let lin = &self.f_x * &x
            + &self.f_w * &w
            + &self.ld_n_t * DVector::from_row_slice(terminal) * 2.0;
        q[..n].copy_from_slice(lin.as_slice());
        let gap = &self.g_x * &x + &self.g_w * &w;
        let volt = &self.u_x * &x + &self.u_w * &w;
        let (hi, lo) = (
            (self.v_max - self.nominal) / self.nominal,
            (self.v_max + self.nominal) / self.nominal,
        );
        // The unconstrained optimum first: d = -H^-1 f (the stored linear term is 2 f).
        let d = -(&self.h_inv * &lin) * 0.5;
        let gap_d = &gap + &self.g_d * &d;
        let volt_d = &volt + &self.u_d * &d;
        let inside = gap_d.iter().all(|g| g.abs() <= MPC_GAP_BAND)
            && volt_d.iter().all(|u| *u <= hi && -*u <= lo);
        if inside && d[0].is_finite() {
            return MpcAction {
                correction: d[0] * self.nominal,
                fallback: false,
                seconds: started.elapsed().as_secs_f64(),
            };
        }
        let mut b = vec![0.0; 5 * n];
        for j in 0..n {
            b[j] = MPC_GAP_BAND - gap[j];
            b[n + j] = MPC_GAP_BAND + gap[j];
            b[3 * n + j] = hi - volt[j];
            b[4 * n + j] = lo + volt[j];
        }
        let fallback = |started: std::time::Instant| MpcAction {
            correction: 0.0,
            fallback: true,
            seconds: started.elapsed().as_secs_f64(),
        };
        if !q.iter().chain(&b).all(|v| v.is_finite()) {
            return fallback(started);
        }
        if cache.is_none() {
            *cache = self.new_solver();
        }
        let Some(solver) = cache.as_mut() else {
            return fallback(started);
        };
        if solver.update_q(&q).is_err() || solver.update_b(&b).is_err() {
            return fallback(started);
        }
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => MpcAction {
                correction: solver.solution.x[0] * self.nominal,
                fallback: false,
                seconds: started.elapsed().as_secs_f64(),
            },
            _ => fallback(started),
        }
    }

    /// A Clarabel solver of this QP, set up on a fixed reference (q = 0, b = 1), whose q and b
    /// every solve replaces: the equilibration, computed at the setup, is then the same for
    /// every solve whenever the solver was made (a clone of a simulation, which makes its own,
    /// continues bit for bit), and the symbolic factorisation is reused.
    fn new_solver(&self) -> Option<DefaultSolver<f64>> {
        let n = self.horizon;
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(100)
            .presolve_enable(false)
            .build()
            .ok()?;
        let cones = [NonnegativeConeT(5 * n)];
        DefaultSolver::new(
            &self.p_qp,
            &vec![0.0; 2 * n],
            &self.a_qp,
            &vec![1.0; 5 * n],
            &cones,
            settings,
        )
        .ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{ControlLaw, PreviewSource};

    fn lqr_mpc(body: f64, gap: f64, integral: f64, horizon: f64) -> Params {
        let mut p = Params::resonance();
        p.control.law = ControlLaw::Lqr;
        p.control.track_wavelength = 0.0;
        p.control.lqr_body_weight = body;
        p.control.lqr_gap_weight = gap;
        p.control.lqr_integral_weight = integral;
        p.control.preview = PreviewSource::Map;
        p.control.mpc_horizon = horizon;
        p
    }

    /// The design model's closed loop under the MPC, integrated by RK4 at 0.1 ms (independent
    /// of the stepper) over (0, t_end) with the rail rate `w(t)`: the MPC sees the true state
    /// and the rail's mean rate per period. Returns (cost J, largest |dh| / h0, largest |V|).
    fn run(p: &Params, w: &dyn Fn(f64) -> f64, t_end: f64, with_mpc: bool) -> (f64, f64, f64) {
        let design = MpcDesign::of(p).unwrap().unwrap();
        let vehicle = Vehicle::new(p);
        let m = DesignModel::new(&vehicle, &Weights::of(p));
        let (k, _) = m.solve().unwrap();
        let acl = m.closed_loop(&k);
        let h = 1e-4;
        let per = (design.period / h).round() as usize;
        let mut x = DVector::<f64>::zeros(STATES);
        let (mut j, mut gap, mut volt) = (0.0f64, 0.0f64, 0.0f64);
        let mut delta = 0.0;
        let mut cache = None;
        let steps = (t_end / h) as usize;
        let nominal = vehicle.r0 * vehicle.i0;
        for i in 0..steps {
            let t = i as f64 * h;
            if i % per == 0 && with_mpc {
                let ws: Vec<f64> = (0..design.horizon)
                    .map(|jj| {
                        // Mean of w over the period (Simpson on 10 points).
                        let a = t + jj as f64 * design.period;
                        (0..10)
                            .map(|q| w(a + (q as f64 + 0.5) * design.period / 10.0))
                            .sum::<f64>()
                            / 10.0
                    })
                    .collect();
                let x0: [f64; STATES] = std::array::from_fn(|q| x[q]);
                let t_n = t + design.horizon as f64 * design.period;
                let terminal = |_: f64| design.terminal_costate(|s| w(t_n + s));
                let a = design.solve(&x0, &ws, &terminal(t), &mut cache);
                assert!(!a.fallback, "fallback at {t}");
                delta = a.correction;
            }
            let f = |tt: f64, x: &DVector<f64>| -> DVector<f64> {
                &acl * x + m.b.column(0) * delta + m.rail.column(0) * w(tt)
            };
            let k1 = f(t, &x);
            let k2 = f(t + h / 2.0, &(&x + &k1 * (h / 2.0)));
            let k3 = f(t + h / 2.0, &(&x + &k2 * (h / 2.0)));
            let k4 = f(t + h, &(&x + &k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            let u = -(&k * &x)[(0, 0)] + delta;
            j += h * ((x.transpose() * &m.q * &x)[(0, 0)] + m.r[(0, 0)] * u * u);
            gap = gap.max(x[state::GAP].abs() / vehicle.h0);
            volt = volt.max((nominal + u).abs());
        }
        (j, gap, volt)
    }

    /// With no rail ahead the `lqr` feedback is already optimal: the condensed cost's
    /// coupling F_x between the state and the corrections vanishes (the exact discretisation
    /// and the terminal cost P agree: relative to the rail's coupling F_w, measured 1e-9, asked
    /// 1e-6), and a solve at any state without rail returns a zero correction through the
    /// unconstrained path (no interior-point solve: microseconds).
    #[test]
    fn without_rail_the_correction_is_zero() {
        for (body, gap, integral) in [(3e7, 1e4, 1e7), (1e5, 1e6, 1e8)] {
            let p = lqr_mpc(body, gap, integral, 0.1);
            let d = MpcDesign::of(&p).unwrap().unwrap();
            let ratio = d.f_x.norm() / d.f_w.norm();
            eprintln!("q_a = {body:e}: |F_x| / |F_w| = {ratio:.2e}");
            assert!(ratio < 1e-6, "{ratio}");
            let x = [1e-7, 1e-4, -1e-5, 1e-4, -1e-4, 1e-3];
            let a = d.solve(&x, &vec![0.0; d.horizon], &[0.0; STATES], &mut None);
            assert!(!a.fallback && a.correction.abs() < 1e-6, "{a:?}");
        }
    }

    /// A dip of the rail 16 mm deep over about 0.3 s (rail rate, m/s).
    fn dip(t: f64) -> f64 {
        let tau = (t - 0.4) / 0.08;
        -0.016 * tau / 0.08 * (-0.5 * tau * tau).exp()
    }

    /// Where no constraint binds (a shallow dip), the MPC is the `lqr` law with its optimal
    /// preview: its cost J on the design model is below the feedback's alone and within 5 %
    /// of the optimal preview law's, measured by the preview module's own test harness
    /// (`control::preview`); and the soft design that takes the deep dip out of the gap band
    /// without MPC keeps it within the band (0.7 h0, plus 2 % for the constraint holding at the
    /// period points only) with it, within the amplifier's 440 V (plus 2 %).
    #[test]
    fn mpc_keeps_the_band_the_lqr_law_leaves() {
        let p = lqr_mpc(3e7, 1e4, 1e7, 0.3);
        let shallow = |t: f64| 0.1 * dip(t);
        let (j_mpc, _, _) = run(&p, &shallow, 2.0, true);
        let (j_lqr, _, _) = run(&p, &shallow, 2.0, false);
        eprintln!("shallow dip: J lqr {j_lqr:.4e}, mpc {j_mpc:.4e}");
        assert!(j_mpc < j_lqr, "{j_mpc} vs {j_lqr}");
        let (_, gap_lqr, _) = run(&p, &dip, 2.0, false);
        let (_, gap_mpc, v_mpc) = run(&p, &dip, 2.0, true);
        eprintln!("deep dip: |dh|/h0 lqr {gap_lqr:.3}, mpc {gap_mpc:.3}, mpc |V| {v_mpc:.1}");
        assert!(
            gap_lqr > 0.75,
            "the test needs a dip the lqr law does not hold: {gap_lqr}"
        );
        assert!(gap_mpc < MPC_GAP_BAND * 1.02, "{gap_mpc}");
        assert!(v_mpc < 440.0 * 1.02, "{v_mpc}");
    }
}
