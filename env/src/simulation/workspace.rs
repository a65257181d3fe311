//! Scratch of a step: the trial state at t + dt, the rail under each vehicle, the forces on
//! the guideway, and the law's matrices with their inverses. Nothing here outlives a step except
//! what the next step recomputes; it is sized once and reused (also across [`super::Simulation::reset`]).

use super::iteration::equivalent_stiffness;
use super::state::ModalState;
use crate::control::{self, Controller};
use crate::guideway::Contact;
use crate::params::ConfigError;
use crate::solver::Newmark;
use crate::vehicle::{inverse, Dofs, Mat3, Vehicle};

/// [m_v], [c_v], [k_v] of a law (Eq. 12a-d), [m_v]^-1 and K_eq^-1 = (a0 [m_v] + a1 [c_v] +
/// [k_v])^-1 (Eq. 20b).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct LawMatrices {
    pub m: Mat3,
    pub c: Mat3,
    pub k: Mat3,
    pub m_inv: Mat3,
    pub k_eq_inv: Mat3,
}

impl LawMatrices {
    /// The matrices (m, c, k) and their inverses; `None` when [m_v] or K_eq is singular.
    pub fn new(nm: &Newmark, (m, c, k): (Mat3, Mat3, Mat3)) -> Option<LawMatrices> {
        let k_eq = equivalent_stiffness(nm, &m, &c, &k);
        Some(LawMatrices {
            m,
            c,
            k,
            m_inv: inverse(&m)?,
            k_eq_inv: inverse(&k_eq)?,
        })
    }

    /// The law in force for `controller`; an error naming the gains when singular.
    pub fn of_law(
        nm: &Newmark,
        vehicle: &Vehicle,
        controller: &Controller,
    ) -> Result<LawMatrices, ConfigError> {
        LawMatrices::new(nm, control::matrices(vehicle, controller)).ok_or_else(|| {
            ConfigError::new(
                "control",
                format!("Kp = {}, Ki = {}", controller.kp, controller.ki),
                "gains for which the vehicle's mass matrix and equivalent stiffness are regular",
            )
        })
    }
}

/// The span index of a vehicle off the line.
pub(super) const OFF_LINE: usize = usize::MAX;

/// The per-step scratch of a [`super::Simulation`].
#[derive(Debug, Clone)]
pub(super) struct Workspace {
    /// Trial modal state at t + dt.
    pub modal: ModalState,
    /// Trial vehicle states at t + dt.
    pub vehicles: Vec<Dofs>,
    /// Trial rail filters at t + dt.
    pub rail: Vec<[f64; 3]>,
    /// Mode shapes and slopes under each vehicle (flat, `modes` per vehicle; valid for the
    /// vehicles on the span).
    pub shape: Vec<f64>,
    pub slope: Vec<f64>,
    /// Mode curvatures under each vehicle (1/m^2, as `shape`): the Ritz modes only
    /// ([`crate::guideway::Guideway::shapes_on`]).
    pub curvature: Vec<f64>,
    /// Whether each vehicle is on the line at the time located last.
    pub on_span: Vec<bool>,
    /// The span each vehicle is on at the time located last ([`OFF_LINE`] off the line).
    pub span: Vec<usize>,
    /// The vehicles on the line, in increasing order.
    pub on_span_list: Vec<usize>,
    /// Spans and total guideway rate under each vehicle at the committed time t (for the
    /// support kinks).
    pub was_span: Vec<usize>,
    pub u_rate_old: Vec<f64>,
    /// The rail under each vehicle.
    pub contact: Vec<Contact>,
    /// Force of each vehicle on the guideway F_k (N).
    pub force: Vec<f64>,
    /// Coil voltage of each vehicle at the committed state (V), after the amplifier limit.
    pub volts: Vec<f64>,
    /// The modal loads p_n of Eq. 15 (N/m), span after span.
    pub load: Vec<f64>,
    /// The static settlement under each vehicle [s, v s'] (m, m/s) at the time located last
    /// (`docs/model.md` 2.1; zeros without settlement).
    pub settlement: Vec<[f64; 2]>,
    /// The spans stepped in the step to the committed time ([`super::Simulation::stepped_spans`]).
    pub stepped: std::ops::Range<usize>,
    /// The pseudo-force of each vehicle at its last correction in this step.
    pub pseudo_force: Vec<[f64; 3]>,
    /// The preview feed-forward's rate V_ff' (V/s) per vehicle at the trial time t + dt.
    pub feedforward_rate: Vec<f64>,
}

impl Workspace {
    /// Sized for `modes` modes a span, `dofs` modal coordinates and `n` vehicles.
    pub fn new(modes: usize, dofs: usize, n: usize) -> Workspace {
        Workspace {
            modal: ModalState::new(dofs),
            vehicles: vec![Dofs::default(); n],
            rail: vec![[0.0; 3]; n],
            shape: vec![0.0; modes * n],
            slope: vec![0.0; modes * n],
            curvature: vec![0.0; modes * n],
            on_span: vec![false; n],
            span: vec![OFF_LINE; n],
            on_span_list: Vec::with_capacity(n),
            was_span: vec![OFF_LINE; n],
            u_rate_old: vec![0.0; n],
            contact: vec![Contact::default(); n],
            force: vec![0.0; n],
            volts: vec![0.0; n],
            load: vec![0.0; dofs],
            settlement: vec![[0.0; 2]; n],
            stepped: 0..0,
            pseudo_force: vec![[0.0; 3]; n],
            feedforward_rate: vec![0.0; n],
        }
    }
}
