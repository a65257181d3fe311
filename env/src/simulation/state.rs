//! The committed state of a run at time t: what a step advances and a clone continues from.

use crate::vehicle::Dofs;

/// Modal state of the guideway: q_n, q_n', q_n'' (m, m/s, m/s^2), n = 1..modes (Eq. 13-14).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModalState {
    /// Generalised coordinates q_n (m).
    pub q: Vec<f64>,
    /// Their rates q_n' (m/s).
    pub qd: Vec<f64>,
    /// Their accelerations q_n'' (m/s^2).
    pub qdd: Vec<f64>,
}

impl ModalState {
    /// At rest, `modes` modes.
    pub fn new(modes: usize) -> ModalState {
        ModalState {
            q: vec![0.0; modes],
            qd: vec![0.0; modes],
            qdd: vec![0.0; modes],
        }
    }

    /// Back to rest, keeping the buffers.
    pub fn reset(&mut self) {
        for v in [&mut self.q, &mut self.qd, &mut self.qdd] {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
    }

    /// Copy `other` into `self` without allocating (same number of modes).
    pub fn assign(&mut self, other: &ModalState) {
        self.q.copy_from_slice(&other.q);
        self.qd.copy_from_slice(&other.qd);
        self.qdd.copy_from_slice(&other.qdd);
    }
}

/// The predictor's memory: the displacement increments of the last two steps (m; A/m for e),
/// from which the next step's increment is extrapolated linearly, d = 2 d_n - d_(n-1)
/// (`docs/model.md`, "Predictor").
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Increments {
    /// Per vehicle: [last, before last] increments of (y1, y2, e).
    pub vehicles: Vec<[[f64; 3]; 2]>,
    /// Per mode: [last, before last] increments of q_n.
    pub modes: Vec<[f64; 2]>,
}

impl Increments {
    /// No history (the first step predicts a zero increment).
    pub fn new(modes: usize, vehicles: usize) -> Increments {
        Increments {
            vehicles: vec![[[0.0; 3]; 2]; vehicles],
            modes: vec![[0.0; 2]; modes],
        }
    }

    /// Forget the history, keeping the buffers.
    pub fn reset(&mut self) {
        self.vehicles.iter_mut().for_each(|v| *v = [[0.0; 3]; 2]);
        self.modes.iter_mut().for_each(|m| *m = [0.0; 2]);
    }

    /// The extrapolated increment 2 d_n - d_(n-1).
    #[inline]
    pub fn extrapolate([last, before]: [f64; 2]) -> f64 {
        2.0 * last - before
    }
}

/// Everything that evolves during a run, at the committed time t. Cloning it (with the
/// [`crate::Simulation`] that owns it) continues the run bit for bit.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Simulated time t = steps dt (s).
    pub time: f64,
    /// Newmark steps taken.
    pub steps: usize,
    /// The guideway's modal state.
    pub modal: ModalState,
    /// Each vehicle's (y1, y2, e) and rates.
    pub vehicles: Vec<Dofs>,
    /// Rail filter per vehicle (`docs/model.md` 5.4): the low-passed rail position rho_f
    /// (m, positive down) and its rates (m/s, m/s^2).
    pub rail: Vec<[f64; 3]>,
    /// Amplifier state per vehicle: 0 linear, +1 / -1 held at +V_max / -V_max
    /// (`docs/model.md` 5.6).
    pub saturation: Vec<i8>,
    /// The gap guard's flux reference e_g per vehicle (A/m; `docs/model.md` 5.16): the law
    /// regulates e - e_g in place of the flux error e; zero while the predicted gap is inside
    /// the guard's band.
    pub guard_flux: Vec<f64>,
    /// Voltage correction per vehicle (V), added to the control law's output.
    pub voltage: Vec<f64>,
    /// The predictor's memory.
    pub increments: Increments,
    /// The preview memory (`docs/model.md` 5.13), `ring` samples per vehicle (flat, vehicle
    /// by vehicle), each the rail rate and acceleration (rho', rho'') (m/s, m/s^2): `map`, the
    /// profile ahead of the vehicle at the steps n..n + J; `train`, what the vehicle sensed at
    /// its last `ring` steps. Step m is in slot m mod `ring`. Empty without preview.
    pub preview: Vec<[f64; 2]>,
    /// The preview feed-forward's rate V_ff' (V/s) per vehicle at the committed time (zero
    /// without preview).
    pub feedforward_rate: Vec<f64>,
}

impl State {
    /// At rest at t = 0 for `modes` modes and `vehicles` vehicles.
    pub fn new(modes: usize, vehicles: usize) -> State {
        State {
            time: 0.0,
            steps: 0,
            modal: ModalState::new(modes),
            vehicles: vec![Dofs::default(); vehicles],
            rail: vec![[0.0; 3]; vehicles],
            saturation: vec![0; vehicles],
            guard_flux: vec![0.0; vehicles],
            voltage: vec![0.0; vehicles],
            increments: Increments::new(modes, vehicles),
            preview: Vec::new(),
            feedforward_rate: vec![0.0; vehicles],
        }
    }

    /// Back to rest at t = 0, keeping the buffers.
    pub fn reset(&mut self) {
        self.time = 0.0;
        self.steps = 0;
        self.modal.reset();
        self.vehicles.iter_mut().for_each(|d| *d = Dofs::default());
        self.rail.iter_mut().for_each(|r| *r = [0.0; 3]);
        self.saturation.iter_mut().for_each(|s| *s = 0);
        self.guard_flux.iter_mut().for_each(|v| *v = 0.0);
        self.voltage.iter_mut().for_each(|v| *v = 0.0);
        self.increments.reset();
        self.preview.iter_mut().for_each(|s| *s = [0.0; 2]);
        self.feedforward_rate.iter_mut().for_each(|v| *v = 0.0);
    }
}
