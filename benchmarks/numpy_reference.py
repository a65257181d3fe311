#!/usr/bin/env python3
"""The NumPy yardstick: the Rust stepper's scheme, vectorised in NumPy, timed beside the Rust core.

    python benchmarks/numpy_reference.py [--law ems|gap-feedback|paper|all] [--set key=value]...
                                         [--repeat 3] [--rust-repeat 50] [--tolerance 1e-6]
                                         [--quick] [--json OUT]

One passage of the configuration (default: the ``resonance`` preset, Section 5.2: 360 km/h,
16 modes, 12 vehicles, dt = 1 ms, 3300 steps) is run twice in the same process:

- by :class:`NumpyPassage` below: the same equations (``docs/model.md`` 2-5, 7), the same
  incremental-iterative Newmark scheme (predictor with an extrapolated increment, Gauss-Seidel iteration
  of rail filter, vehicles and guideway modes, the acceleration-equivalent convergence norm,
  then support kinks, the coil amplifier limit and the observers), vectorised over vehicles and
  modes: every operation of a step acts on all vehicles (3 x N arrays) or all modes at once;
  the only Python loops are over steps and iterations, which are sequential by nature;
- by the Rust core through ``maglev_gym.simulate(...)``, in batches that last as long as one
  NumPy passage, interleaved with the NumPy passages, so that both are timed over spans of the
  same length on a shared machine (``simulate`` includes building the model from the
  configuration, about 1 % of a passage).

It prints both times per passage, CPU time of the process (``time.process_time``: what other
processes on a shared machine do not inflate) and wall time, their ratio (issue 9's target:
Rust at least 400x faster; judged on CPU time),
and the agreement of a_v,max (first and last vehicle, and over all), a_g,max, u_mid,max, the gap
range and the largest coil voltage. The schemes are the same, so they agree to round-off
(about 1e-12 relative); the script exits with status 1 when any figure differs by more than
``--tolerance`` (relative, default 1e-6), or when status, step count, iteration count or the
failure (time and vehicle) differ.

Where the gains come from: the configuration (the preset with the overrides) is read from the
Rust core (``maglev_gym.params``); the derived constants (p0, Gamma0, Kp from zeta, the ``ems``
outer gains of the pole-placement rule, the rail filter, the vehicle matrices, their Newmark
equivalent stiffness and its inverse) are **re-derived here** from the documented formulas
(``docs/model.md`` 4, 5.3-5.4; ``env/src/control/ems.rs`` ``ems_gains``;
``env/src/control/equations.rs`` ``velocity_form``): the package does not expose the derived gains, so the agreement also checks
the derivation.

Scope: the ``maglev`` vehicle model on the smooth guideway (``irregularity.kind = "none"``) with
any of the three laws, the voltage limit included. The PSD profile (ChaCha8 phases) and the
other vehicle models are not reimplemented; the script refuses them.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from typing import Any, Dict, List, Mapping, Optional

import numpy as np

GRAVITY = 9.81  # maglev_env::params::GRAVITY

#: Figures compared between the two implementations.
COMPARED = (
    "a_v_max_first",
    "a_v_max_last",
    "a_v_max",
    "a_g_max",
    "u_mid_max",
    "gap_min",
    "gap_max",
    "v_max_used",
    "saturated_fraction",
)


def _inverse(a: np.ndarray) -> np.ndarray:
    inv = np.linalg.inv(a)
    if not np.all(np.isfinite(inv)):
        raise ValueError("singular matrix")
    return inv


# Rows of the per-vehicle work array Z (15 x N): the pseudo-force, then the state S[w, j] in
# row 3 + 4 w + j, w = 0, 1, 2 (displacement, velocity, acceleration), j = 0, 1, 2, 3
# (y1, y2, e, the rail filter rho_f).
F1, F3 = 0, 2
Y1, E, RHO = 3, 5, 6
Y1D, ED, RHOD = 7, 9, 10
Y2DD, RHODD = 12, 14


def _row(w: int, j: int) -> int:
    return 3 + 4 * w + j


class NumpyPassage:
    """One run of the Rust stepper's scheme in NumPy (``env/src/simulation``).

    ``config`` is the nested configuration dict of ``maglev_gym.params(preset, overrides)``.
    State: the modal state ``Q[w, n]`` (w = displacement, velocity, acceleration; n = mode) and,
    for the vehicles, one work array ``Z`` (15 x N, rows above) that holds the pseudo-force
    and the state, so that a vehicle's whole Newmark correction (unbalanced force, K_eq^-1,
    the increments of u, u', u'' and the scaled norm terms) is one matrix product with a
    precomputed 15 x 15 matrix. The trial state of a step is ``Q1``, ``Z1``.
    """

    def __init__(self, config: Mapping[str, Any]):
        g, veh, tr = config["guideway"], config["vehicle"], config["train"]
        ctl, irr, sol = config["control"], config["irregularity"], config["solver"]
        if veh["model"] != "maglev":
            raise NotImplementedError("the NumPy reference implements vehicle.model = maglev only")
        if irr["kind"] != "none":
            raise NotImplementedError("the NumPy reference implements the smooth guideway only")

        # Guideway (docs/model.md 2; guideway.rs).
        self.length = float(g["length"])
        self.mass = float(g["mass"])
        self.damping = float(g["damping"])
        modes = int(g["modes"])
        self.modes = modes
        self.mode_numbers = np.arange(1, modes + 1, dtype=float)
        self.wavenumber = self.mode_numbers * math.pi / self.length
        kn = self.wavenumber
        self.stiffness = float(g["ei"]) * ((kn * kn) * (kn * kn))
        self.mid_shape = np.sin(self.mode_numbers * math.pi / 2.0)
        # The reported mid-span acceleration a_g sums the modes up to max(30 Hz, 1.5 f1, f3),
        # f3 = 9 f1 (guideway.rs ``mid_span_acceleration``, docs/model.md 7.1); the deflection
        # keeps every mode.
        hz = np.sqrt(self.stiffness / self.mass) / (2.0 * math.pi)
        f1 = math.sqrt(float(g["ei"]) * (math.pi / self.length) ** 4 / self.mass) / (2.0 * math.pi)
        cutoff = max(30.0, 1.5 * f1, 9.0 * f1) * (1.0 + 1e-9)
        self.mid_shape_resolved = np.where(hz <= cutoff, self.mid_shape, 0.0)

        # Newmark constants (solver.rs).
        dt, beta, gamma = float(sol["dt"]), float(sol["beta"]), float(sol["gamma"])
        self.dt = dt
        self.a0 = 1.0 / (beta * dt * dt)
        self.a1 = gamma / (beta * dt)
        self.a2 = 1.0 / (beta * dt)
        self.a3 = 1.0 / (2.0 * beta) - 1.0
        self.a6 = (1.0 - gamma) * dt
        self.a7 = gamma * dt
        self.coef = np.array([1.0, self.a1, self.a0])
        self.coef_col = self.coef[:, None]
        self.beam_k_eq_inv = 1.0 / (self.a0 * self.mass + self.a1 * self.damping + self.stiffness)
        # Modal internal force m q'' + c q' + k_n q divided by K_n,eq, as rows over (q, q', q'').
        self.beam_internal = (
            np.vstack([self.stiffness, np.full(modes, self.damping), np.full(modes, self.mass)])
            * self.beam_k_eq_inv
        )
        self.tol2 = float(sol["tolerance"]) ** 2
        self.max_iterations = int(sol["max_iterations"])

        # Train (params/mod.rs: speed, t_end, steps).
        self.count = int(tr["count"])
        self.spacing = float(tr["spacing"])
        self.speed = float(tr["speed_kmh"]) / 3.6
        # -v^2 kn^2: the mode-shape factor of v^2 u_xx in the total guideway acceleration.
        self.acc_shape = (-self.speed * self.speed) * (self.wavenumber * self.wavenumber)
        t_end = sol.get("t_end")
        if t_end is None:
            t_end = (self.length + self.count * self.spacing) / self.speed
        self.steps = max(1, math.ceil(float(t_end) / dt - 1e-9))
        self.offsets = np.arange(self.count, dtype=float) * self.spacing

        # Vehicle (vehicle.rs, params p0 and Gamma0).
        self.m1, self.m2 = float(veh["m1"]), float(veh["m2"])
        self.cv, self.kv = float(veh["cv"]), float(veh["kv"])
        self.h0, self.i0, self.r0 = float(veh["h0"]), float(veh["i0"]), float(veh["r0"])
        p0 = veh.get("p0")
        self.p0 = float(p0) if p0 is not None else (self.m1 + self.m2) * GRAVITY
        self.gamma0 = self.i0 / self.h0
        self.inductance = 2.0 * self.p0 * (self.h0 / self.i0) ** 2
        self.e_to_length = self.h0 / self.gamma0
        self.r0g0 = self.r0 * self.gamma0
        # Modal load per unit magnet-force factor, divided by K_n,eq: (2/L) p0 / K_n,eq.
        self.load_scale = (2.0 / self.length) * self.p0 * self.beam_k_eq_inv

        # Control law (control/).
        self.law = ctl["law"]
        ki = float(ctl["ki"])
        kp = ctl.get("kp")
        kp = (
            float(kp)
            if kp is not None
            else 2.0 * float(ctl["zeta"]) * math.sqrt(self.inductance * ki)
        )
        self.kp, self.ki = kp, ki
        self.v_limit = float(ctl["v_max"])
        zero = dict(kg=0.0, kd=0.0, kv=0.0, ka=0.0, kb=0.0, ki_gap=0.0)
        if self.law == "ems":
            self.outer = self.ems_gains(ctl, kp, ki)
            wavelength = float(ctl["track_wavelength"])
        elif self.law == "gap-feedback":
            self.outer = dict(zero, kg=float(ctl["kg"]), kd=float(ctl["kd"]))
            wavelength = 0.0
        elif self.law == "paper":
            self.outer = dict(zero)
            wavelength = 0.0
        else:
            raise ValueError(f"unknown control law {self.law!r}")
        # Rail filter (docs/model.md 5.4; coil.rs rebuild_rail_filter).
        self.filtered = wavelength > 0.0
        if self.filtered:
            w = 2.0 * math.pi * self.speed / wavelength
            stiffness, damping = w * w, math.sqrt(2.0) * w
            k_eq_inv = 1.0 / (self.a0 + self.a1 * damping + stiffness)
            # correction = k_eq_inv (stiffness rho - (rho_f'' + damping rho_f' + stiffness rho_f))
            self.rail_drive = k_eq_inv * stiffness
            self.rail_internal = k_eq_inv * np.array([stiffness, damping, 1.0])
            self.rail_damping = damping
        # The magnet-acceleration pseudo-force coefficient ka 2 p0 / (m1 gamma0^2).
        self.ka_coef = self.outer["ka"] * 2.0 * self.p0 / (self.m1 * self.gamma0 * self.gamma0)

        # Matrices of the law and of the open coil (saturated, docs/model.md 5.6).
        self.law_mats = self._matrices(kp, ki, self.outer, self.filtered)
        self.sat_mats = self._matrices(0.0, 0.0, zero, False)
        # e-row difference law - open coil over (u, u', u'') (coil.rs law_voltage_rate).
        self.law_row_diff = self.law_mats["A"][2] - self.sat_mats["A"][2]
        self._reset()

    # -- derived constants ----------------------------------------------------------------

    def ems_gains(self, ctl: Mapping[str, Any], kp: float, ki: float) -> Dict[str, float]:
        """The ``ems`` pole-placement rule (docs/model.md 5.3, control/ems.rs ``ems_gains``)."""
        big_gamma = self.inductance
        c1 = 2.0 * self.p0 / (self.gamma0 * self.m1)
        omega_e = math.sqrt(ki / big_gamma)
        omega_0, n = float(ctl["omega_0"]), float(ctl["bandwidth_exponent"])
        # At n = 0.5 the square root, as control/ems.rs computes it (bit-identical).
        w = math.sqrt(omega_0 * omega_e) if n == 0.5 else omega_0 ** (1.0 - n) * omega_e**n
        self.bandwidth = w
        a3, a2, a1, a0 = 4.0 * w, 6.0 * w * w, 4.0 * (w * w * w), (w * w) * (w * w)
        k_rate = (a2 * big_gamma - ki) / c1
        blend, body = float(ctl["rate_blend"]), float(ctl["body_feedback"])
        return dict(
            kg=a1 * big_gamma / c1 + self.r0 * self.gamma0,
            kd=(1.0 - blend) * k_rate,
            kv=blend * k_rate,
            ka=(a3 * big_gamma - self.r0 * self.h0 - kp) / c1,
            kb=body * a0 * big_gamma / c1,
            ki_gap=a0 * big_gamma / c1,
        )

    def _matrices(
        self, kp: float, ki: float, g: Mapping[str, float], filtered: bool
    ) -> Dict[str, np.ndarray]:
        """[m_v], [c_v], [k_v] of docs/model.md 4 (control/equations.rs ``velocity_form``), A = [k | c | m],
        the inverse of [m_v], and the fused correction matrix W (15 x 15) of one vehicle:
        W @ Z gives the increments of the 12 state rows (Newmark: du, a1 du, a0 du with
        du = K_eq^-1 (f - A x + rail terms)) and the 3 acceleration-scaled corrections of the
        convergence norm (docs/model.md 7.3)."""
        acc = g["ka"] / self.m1
        fpf = 2.0 * self.p0 / self.gamma0
        m = np.array(
            [
                [self.m1, 0.0, 0.0],
                [0.0, self.m2, 0.0],
                [g["kd"] + g["kv"] - acc * self.cv, acc * self.cv, self.inductance],
            ]
        )
        c = np.array(
            [
                [self.cv, -self.cv, 0.0],
                [-self.cv, self.cv, 0.0],
                [
                    g["kg"] - self.r0 * self.gamma0 - acc * self.kv,
                    g["kb"] + acc * self.kv,
                    kp + self.r0 * self.h0 + acc * fpf,
                ],
            ]
        )
        k = np.array([[self.kv, -self.kv, -fpf], [-self.kv, self.kv, 0.0], [g["ki_gap"], 0.0, ki]])
        k_eq_inv = _inverse(self.a0 * m + self.a1 * c + k)
        # Unbalanced force = M_f @ Z: the pseudo-force rows, minus A x, plus (filtered law) the
        # law's rail terms kI rho_f + kg rho_f' + kd rho_f'' in the e-row.
        m_f = np.zeros((3, 15))
        m_f[:, :3] = np.eye(3)
        for w, mat in enumerate((k, c, m)):
            for j in range(3):
                m_f[:, _row(w, j)] = -mat[:, j]
        if filtered:
            m_f[2, RHO], m_f[2, RHOD], m_f[2, RHODD] = g["ki_gap"], g["kg"], g["kd"]
        delta = k_eq_inv @ m_f
        fused = np.zeros((15, 15))
        for w in range(3):
            for j in range(3):
                fused[_row(w, j) - 3] = self.coef[w] * delta[j]
        scale = self.a0 * np.array([1.0, 1.0, self.e_to_length])
        fused[12:] = scale[:, None] * delta
        return dict(
            m=m, c=c, k=k, A=np.hstack([k, c, m]), CK=np.hstack([k, c]), m_inv=_inverse(m), W=fused
        )

    # -- state ----------------------------------------------------------------------------

    def _reset(self) -> None:
        n, modes = self.count, self.modes
        self.Q = np.zeros((3, modes))
        self.Q1 = np.zeros((3, modes))
        self.Z = np.zeros((15, n))
        self.Z1 = np.zeros((15, n))
        # Contact matrix: (u, u_rate, u_acc, lin) under every vehicle = C @ (q, q', q'') (4N x 3
        # modes), filled each step by _locate (docs/model.md 3: u = phi q, u_rate = phi q'
        # + v dphi q, u_acc = phi q'' + 2 v dphi q' - v^2 kn^2 phi q); lin is the part of the
        # e-row pseudo-force linear in the guideway kinematics.
        self.C = np.zeros((4 * n, 3 * modes))
        self.on_span = np.zeros(n, dtype=bool)
        self.saturation = np.zeros(n, dtype=np.int8)
        self._set_gains_per_vehicle()
        self.time = 0.0
        self.step_index = 0
        self.iterations = 0
        # The predictor's memory: the last two steps' increments of q and of (y1, y2, e).
        self.inc_q = np.zeros((2, modes))
        self.inc_u = np.zeros((2, 3, n))
        self.status = "ok"
        self.failure: Optional[Dict[str, Any]] = None
        self.a_v_max = np.zeros(n)
        self.a_g_max = 0.0
        self.u_mid_max = 0.0
        # Start at rest in static equilibrium (the smooth guideway): every gap h0, V = R0 i0.
        self._locate(0.0)
        self.contact = self.C @ self.Q.reshape(-1)
        self._refresh_accelerations()
        gap = self._gap()
        self.gap_min = float(gap.min())
        self.gap_max = float(gap.max())
        self.v_max_used = float(np.abs(self._voltage(gap)).max())
        self.saturated_steps = 0

    def _set_gains_per_vehicle(self) -> None:
        """Gains and matrices per vehicle: scalars and shared matrices while every coil is
        linear; per-vehicle arrays (zero law gains, open-coil matrices where saturated) else."""
        o = self.outer
        if not self.saturation.any():
            self.any_saturated = False
            self.gains = (o["kg"], o["kd"], o["ki_gap"], self.ka_coef)
            return
        self.any_saturated = True
        linear = (self.saturation == 0).astype(float)
        self.gains = (
            o["kg"] * linear,
            o["kd"] * linear,
            o["ki_gap"] * linear,
            self.ka_coef * linear,
        )
        sel = (self.saturation != 0)[:, None, None]
        law, sat = self.law_mats, self.sat_mats
        self.v_W = np.where(sel, sat["W"], law["W"])
        self.v_CK = np.where(sel, sat["CK"], law["CK"])
        self.v_m_inv = np.where(sel, sat["m_inv"], law["m_inv"])

    # -- the step -------------------------------------------------------------------------

    def _locate(self, t: float) -> None:
        """Positions, on-span flags, mode shapes and slopes under every vehicle at t, written
        into the contact matrix C (iteration.rs ``locate_vehicles``)."""
        n, modes = self.count, self.modes
        x = self.speed * t - self.offsets
        on = (x >= 0.0) & (x <= self.length)
        self.on_span = on
        theta = np.multiply.outer(math.pi * x / self.length, self.mode_numbers)
        phi = np.sin(theta)
        phi *= on[:, None]
        dphi = np.cos(theta)
        dphi *= self.wavenumber * on[:, None]
        c = self.C
        rate, acc = c[n : 2 * n], c[2 * n : 3 * n]
        c[:n, :modes] = phi
        rate[:, :modes] = self.speed * dphi
        rate[:, modes : 2 * modes] = phi
        acc[:, :modes] = phi * self.acc_shape
        acc[:, modes : 2 * modes] = (2.0 * self.speed) * dphi
        acc[:, 2 * modes :] = phi
        # The law's pseudo-force terms linear in the kinematics (iteration.rs pseudo_force):
        # filtered, R0 gamma0 (r' - u'); else (R0 gamma0 - kg)(r' - u') - kd (r'' - u'')
        # - kI (r - u), with the gains per vehicle (zero where saturated).
        if self.filtered:
            np.multiply(rate, -self.r0g0, out=c[3 * n :])
        else:
            kg, kd, ki_gap, _ = self.gains
            col = (lambda a: a[:, None]) if self.any_saturated else (lambda a: a)
            c[3 * n :] = (-(self.r0g0 - col(kg))) * rate + col(kd) * acc + col(ki_gap) * c[:n]
        self.load = phi * self.load_scale

    def _predict(self, s: np.ndarray, d: np.ndarray) -> None:
        """Newmark predictor with zero increment, rows (u, u', u'') (solver.rs ``predict``)."""
        a_new = -self.a2 * s[1] - self.a3 * s[2]
        d[0] = s[0]
        d[1] = s[1] + self.a6 * s[2] + self.a7 * a_new
        d[2] = a_new

    def _iterate(self) -> float:
        """One iteration of the partitioned scheme on the trial state (Simulation::step's
        loop body): guideway kinematics, rail filter, vehicles, guideway modes; returns the
        squared acceleration-equivalent norm of the corrections (docs/model.md 7)."""
        n, z, q1 = self.count, self.Z1, self.Q1
        contact = self.C @ q1.reshape(-1)
        self.contact = contact
        cu = contact[:n]
        if self.filtered:
            # rho_f'' + 2 zeta omega_f rho_f' + omega_f^2 rho_f = omega_f^2 rho, rho = u_d - r.
            d = self.rail_drive * cu - self.rail_internal @ z[RHO::4]
            z[RHO::4] += self.coef_col * d
        # Pseudo-force (iteration.rs pseudo_force) into rows F1, F3.
        e, ed = z[E], z[ED]
        np.multiply(e, e, out=z[F1])
        z[F1] *= -self.p0 / (self.gamma0 * self.gamma0)
        gap_dev = z[Y1] - cu
        gap_rate = z[Y1D] - contact[n : 2 * n]
        # coil = -R0 ((h - h0) e' + h' e); ka term ka (2 p0 / (m1 gamma0^2)) e e'.
        f3 = z[F3]
        np.multiply(self.gains[3] * e - self.r0 * gap_dev, ed, out=f3)
        f3 -= self.r0 * (gap_rate * e)
        f3 += contact[3 * n :]
        # Vehicle corrections: unbalanced force, K_eq^-1, increments, norm terms (one product).
        if self.any_saturated:
            out = np.einsum("kij,jk->ik", self.v_W, z)
        else:
            out = self.law_mats["W"] @ z
        z[3:] += out[:12]
        s = out[12:].reshape(-1)
        norm2 = s @ s
        # Magnet forces at the corrected state, their modal loads and the mode corrections.
        ratio = 1.0 - z[E] / self.gamma0
        ratio *= ratio
        d = ratio @ self.load - (self.beam_internal * q1).sum(axis=0)
        q1 += self.coef_col * d
        d *= self.a0
        return float(norm2 + d @ d)

    def _pseudo_force(self, gains: tuple) -> np.ndarray:
        """{f_v} of docs/model.md 4 at the committed state with the law gains ``gains`` (kg, kd,
        kI, ka coefficient), written out term by term (iteration.rs ``pseudo_force``)."""
        n, z, c = self.count, self.Z, self.contact
        kg, kd, ki_gap, ka = gains
        cu, cur, cua = c[:n], c[n : 2 * n], c[2 * n : 3 * n]
        e, ed = z[E], z[ED]
        coil = -self.r0 * ((z[Y1] - cu) * ed + (z[Y1D] - cur) * e)
        if self.filtered:
            f3 = self.r0g0 * (-cur) + kg * z[RHOD] + kd * z[RHODD] + ki_gap * z[RHO] + coil
        else:
            f3 = (self.r0g0 - kg) * (-cur) - kd * (-cua) - ki_gap * (-cu) + coil
        f = np.zeros((3, n))
        f[0] = -self.p0 * (e / self.gamma0) ** 2
        f[2] = f3 + (ka * e) * ed
        return f

    def _state(self, rows: int) -> np.ndarray:
        """(u; u'; u'') of the committed state, the first ``rows`` // 3 of them, (rows x N)."""
        z = self.Z
        return np.vstack([z[_row(w, 0) : _row(w, 3)] for w in range(rows // 3)])

    def _refresh_accelerations(self) -> None:
        """u'' = [m_v]^-1 (f - [c_v] u' - [k_v] u) at the committed state, every vehicle."""
        f = self._pseudo_force(self.gains)
        x = self._state(6)
        if self.any_saturated:
            acc = np.einsum("kij,jk->ik", self.v_m_inv, f - np.einsum("kij,jk->ik", self.v_CK, x))
        else:
            acc = self.law_mats["m_inv"] @ (f - self.law_mats["CK"] @ x)
        self.Z[_row(2, 0) : _row(2, 3)] = acc

    def _gap(self) -> np.ndarray:
        return self.h0 + self.Z[Y1] - self.contact[: self.count]

    def _voltage(self, gap: np.ndarray) -> np.ndarray:
        """V = R0 h gamma - Gamma0 e' (docs/model.md 5.5)."""
        return self.r0 * gap * (self.gamma0 - self.Z[E]) - self.inductance * self.Z[ED]

    def _apply_support_kinks(self, was_on: np.ndarray, u_rate_old: np.ndarray) -> bool:
        """docs/model.md 5.8: e' jumps by -kd [h'] / Gamma0 where a vehicle crossed a support."""
        kd = 0.0 if self.filtered else self.outer["kd"]
        if kd == 0.0:
            return False
        crossed = self.on_span != was_on
        if not crossed.any():
            return False
        n = self.count
        jump = -(self.contact[n : 2 * n] - u_rate_old)
        self.Z[ED] -= np.where(crossed, kd * jump / self.inductance, 0.0)
        self._refresh_accelerations()
        return True

    def _apply_amplifier_limit(self, voltage: np.ndarray) -> bool:
        """docs/model.md 5.6 (coil.rs ``apply_amplifier_limit``), vectorised over vehicles."""
        limit = self.v_limit
        side = self.saturation
        if not side.any() and not (np.abs(voltage) > limit).any():
            return False
        linear = side == 0
        enter = linear & (np.abs(voltage) > limit)
        target = limit * side.astype(float)
        held_step = ~linear & (voltage != target)
        jump = np.where(
            enter, np.copysign(limit, voltage) - voltage, np.where(held_step, target - voltage, 0.0)
        )
        stepped = enter | held_step
        self.Z[ED] -= np.where(stepped, jump / self.inductance, 0.0)
        new_side = side.copy()
        new_side[enter] = np.where(voltage[enter] > 0.0, 1, -1)
        release = np.zeros_like(enter)
        if (~linear).any():
            rate = self._law_voltage_rate()
            release = ~linear & (rate * side < 0.0)
            new_side[release] = 0
        if not (stepped.any() or release.any()):
            return False
        self.saturation = new_side
        self._set_gains_per_vehicle()
        self._refresh_accelerations()
        return True

    def _law_voltage_rate(self) -> np.ndarray:
        """V' the law would command at the committed state: the law's e-row minus the open
        coil's (coil.rs ``law_voltage_rate``)."""
        o = self.outer
        f_law = self._pseudo_force((o["kg"], o["kd"], o["ki_gap"], self.ka_coef))[2]
        f_open = self._pseudo_force((0.0, 0.0, 0.0, 0.0))[2]
        return f_open - f_law + self.law_row_diff @ self._state(9)

    def _fail(self, status: str, vehicle: Optional[int], reason: str) -> None:
        self.status = status
        self.failure = dict(time=self.time, vehicle=vehicle, reason=reason)

    def step(self) -> None:
        """One Newmark step t -> t + dt (simulation/step.rs ``Simulation::step``)."""
        if self.status != "ok":
            return
        n = self.count
        t1 = (self.step_index + 1) * self.dt
        was_on = self.on_span
        u_rate_old = self.contact[n : 2 * n]
        self._locate(t1)
        self._predict(self.Q, self.Q1)
        self._predict(self.Z[3:].reshape(3, 4 * n), self.Z1[3:].reshape(3, 4 * n))
        # The increment guessed by linear extrapolation of the last two steps' increments,
        # d = 2 d_n - d_(n-1), for the modes and the vehicle dofs y1, y2, e (not the rail
        # filter), applied as a correction would (solver.rs ``predict_with``, docs/model.md 7).
        guess_q = 2.0 * self.inc_q[0] - self.inc_q[1]
        self.Q1[0] += guess_q
        self.Q1[1] += self.a1 * guess_q
        self.Q1[2] += self.a0 * guess_q
        guess_u = 2.0 * self.inc_u[0] - self.inc_u[1]
        self.Z1[_row(0, 0) : _row(0, 3)] += guess_u
        self.Z1[_row(1, 0) : _row(1, 3)] += self.a1 * guess_u
        self.Z1[_row(2, 0) : _row(2, 3)] += self.a0 * guess_u
        converged = False
        norm2 = 0.0
        for _ in range(self.max_iterations):
            self.iterations += 1
            norm2 = self._iterate()
            if not math.isfinite(norm2):
                break
            if norm2 <= self.tol2:
                converged = True
                break
        # Commit t + dt, remembering the increments.
        self.inc_q = np.stack([self.Q1[0] - self.Q[0], self.inc_q[0]])
        self.inc_u = np.stack(
            [self.Z1[_row(0, 0) : _row(0, 3)] - self.Z[_row(0, 0) : _row(0, 3)], self.inc_u[0]]
        )
        self.Q, self.Q1 = self.Q1, self.Q
        self.Z, self.Z1 = self.Z1, self.Z
        self.time = t1
        self.step_index += 1
        self.contact = self.C @ self.Q.reshape(-1)
        self._apply_support_kinks(was_on, u_rate_old)
        gap = self._gap()
        voltage = self._voltage(gap)
        if self._apply_amplifier_limit(voltage):
            voltage = self._voltage(gap)
        if not math.isfinite(norm2):
            self._fail("levitation_lost", None, "a state became non-finite")
        elif not converged:
            self._fail(
                "not_converged",
                None,
                f"unbalance {math.sqrt(norm2):.3e} m/s^2 above tolerance after {self.max_iterations} iterations",
            )
        if self.status == "ok":
            self._observe(gap, voltage)

    def _observe(self, gap: np.ndarray, voltage: np.ndarray) -> None:
        """Running maxima and the levitation check (observe.rs ``observe``)."""
        np.maximum(self.a_v_max, np.abs(self.Z[Y2DD]), out=self.a_v_max)
        u_mid = float(self.Q[0] @ self.mid_shape)
        a_mid = float(self.Q[2] @ self.mid_shape_resolved)
        self.a_g_max = max(self.a_g_max, abs(a_mid))
        self.u_mid_max = max(self.u_mid_max, abs(u_mid))
        low, high = float(gap.min()), float(gap.max())
        if not (low > 0.0 and high < 2.0 * self.h0):
            bad = ~((gap > 0.0) & (gap < 2.0 * self.h0))
            k = int(np.argmax(bad))
            if k > 0:
                self.gap_min = min(self.gap_min, float(gap[:k].min()))
                self.gap_max = max(self.gap_max, float(gap[:k].max()))
            h = float(gap[k])
            reason = (
                f"gap {h:.5f} m left (0, {2 * self.h0:.5f}) m"
                if math.isfinite(h)
                else "gap became non-finite"
            )
            self._fail("levitation_lost", k, reason)
            return
        self.gap_min = min(self.gap_min, low)
        self.gap_max = max(self.gap_max, high)
        self.v_max_used = max(self.v_max_used, float(np.abs(voltage).max()))
        if self.any_saturated:
            self.saturated_steps += int(np.count_nonzero(self.saturation))

    def run(self) -> Dict[str, Any]:
        """Run to the end of the passage (or the first failure); the summary as ``simulate``."""
        while self.status == "ok" and self.step_index < self.steps:
            self.step()
        return self.summary()

    def summary(self) -> Dict[str, Any]:
        steps = self.step_index
        return dict(
            status=self.status,
            a_v_max=float(self.a_v_max.max()),
            a_g_max=self.a_g_max,
            u_mid_max=self.u_mid_max,
            gap_min=self.gap_min,
            gap_max=self.gap_max,
            t_end=self.time,
            steps=steps,
            mean_iterations=self.iterations / steps if steps else 0.0,
            a_v_max_per_vehicle=self.a_v_max.tolist(),
            a_v_max_first=float(self.a_v_max[0]),
            a_v_max_last=float(self.a_v_max[-1]),
            v_max_used=self.v_max_used,
            saturated_fraction=self.saturated_steps / (steps * self.count) if steps else 0.0,
            failure=self.failure,
        )


# -- comparison and timing ------------------------------------------------------------------


def _failure_key(summary: Mapping[str, Any]) -> Optional[tuple]:
    f = summary.get("failure")
    return None if f is None else (round(f["time"] / 1e-9), f["vehicle"])


def compare(
    numpy_summary: Mapping[str, Any], rust_summary: Mapping[str, Any], tolerance: float
) -> Dict[str, Any]:
    """Relative differences of the :data:`COMPARED` figures and whether they all agree within
    ``tolerance`` with equal status, step count, iteration count and failure (time, vehicle)."""
    rows = []
    ok = True
    for key in COMPARED:
        a, b = numpy_summary.get(key), rust_summary.get(key)
        if a is None or b is None:
            rows.append(dict(figure=key, numpy=a, rust=b, rel_diff=None))
            ok = ok and a is None and b is None
            continue
        rel = abs(a - b) / max(abs(b), 1e-300)
        rows.append(dict(figure=key, numpy=a, rust=b, rel_diff=rel))
        ok = ok and rel <= tolerance
    same = {
        "status": numpy_summary["status"] == rust_summary["status"],
        "steps": numpy_summary["steps"] == rust_summary["steps"],
        "iterations": round(numpy_summary["mean_iterations"] * numpy_summary["steps"])
        == round(rust_summary["mean_iterations"] * rust_summary["steps"]),
        "failure": _failure_key(numpy_summary) == _failure_key(rust_summary),
    }
    ok = ok and all(same.values())
    worst = max((r["rel_diff"] for r in rows if r["rel_diff"] is not None), default=0.0)
    return dict(rows=rows, same=same, worst_rel_diff=worst, agree=ok, tolerance=tolerance)


def time_both(
    preset: str,
    overrides: Mapping[str, Any],
    config: Mapping[str, Any],
    repeat: int,
    rust_repeat: int,
) -> Dict[str, Any]:
    """Interleaved timing in ``repeat`` rounds, each one NumPy passage and then one batch of
    Rust passages (``maglev_gym.simulate``) that lasts about as long (at least ``rust_repeat``
    passages): both implementations are timed over spans of the same length, so that the load of
    a shared machine weighs on both alike. Returns (NumPy seconds per passage per round, NumPy
    summary, Rust seconds per passage per round (batch mean), Rust summary)."""
    import maglev_gym

    rust_summary = maglev_gym.simulate(preset, overrides)  # warm-up
    t0 = time.perf_counter()
    for _ in range(3):
        maglev_gym.simulate(preset, overrides)
    rust_single = (time.perf_counter() - t0) / 3
    np_times: List[float] = []
    np_cpu: List[float] = []
    rs_times: List[float] = []
    rs_cpu: List[float] = []
    batches: List[int] = []
    np_summary: Dict[str, Any] = {}
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        np_summary = NumpyPassage(config).run()
        np_times.append(time.perf_counter() - t0)
        np_cpu.append(time.process_time() - c0)
        batch = max(rust_repeat, math.ceil(np_times[-1] / rust_single))
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(batch):
            maglev_gym.simulate(preset, overrides)
        rs_times.append((time.perf_counter() - t0) / batch)
        rs_cpu.append((time.process_time() - c0) / batch)
        batches.append(batch)
    return dict(
        numpy_times=np_times,
        numpy_cpu=np_cpu,
        numpy_summary=np_summary,
        rust_times=rs_times,
        rust_cpu=rs_cpu,
        rust_batches=batches,
        rust_summary=rust_summary,
    )


def parse_value(text: str) -> Any:
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--preset", default="resonance")
    p.add_argument(
        "--law",
        default="all",
        choices=["ems", "gap-feedback", "paper", "all"],
        help="control law (all: ems, then gap-feedback; default all)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override, e.g. train.count=6",
    )
    p.add_argument(
        "--repeat",
        type=int,
        default=3,
        help="rounds per law: one NumPy passage, one Rust batch each",
    )
    p.add_argument(
        "--rust-repeat",
        type=int,
        default=10,
        help="at least this many Rust passages per round (a batch lasts as long as a NumPy passage)",
    )
    p.add_argument(
        "--tolerance", type=float, default=1e-6, help="largest relative difference accepted"
    )
    p.add_argument("--quick", action="store_true", help="one round per law")
    p.add_argument("--json", default=None, help="also write the results as JSON")
    args = p.parse_args(argv)
    if args.quick:
        args.repeat = 1

    import maglev_gym

    base: Dict[str, Any] = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            p.error(f"--set {item!r}: expected KEY=VALUE")
        base[key] = parse_value(value)
    laws = ["ems", "gap-feedback"] if args.law == "all" else [args.law]
    load = os.getloadavg()
    print(
        f"# NumPy yardstick vs Rust core, preset {args.preset}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, numpy {np.__version__}"
    )
    results = []
    all_agree = True
    for law in laws:
        overrides = dict(base)
        overrides.setdefault("control.law", law)
        config = maglev_gym.params(args.preset, overrides)
        timing = time_both(args.preset, overrides, config, args.repeat, args.rust_repeat)
        np_times, np_summary = timing["numpy_times"], timing["numpy_summary"]
        rs_times, rs_summary = timing["rust_times"], timing["rust_summary"]
        np_ms, rs_ms = min(np_times) * 1e3, min(rs_times) * 1e3
        np_med, rs_med = statistics.median(np_times) * 1e3, statistics.median(rs_times) * 1e3
        cmp = compare(np_summary, rs_summary, args.tolerance)
        all_agree = all_agree and cmp["agree"]
        steps = rs_summary["steps"]
        g, tr = config["guideway"], config["train"]
        print(
            f"\n## law {law}: {tr['count']} vehicles, {g['modes']} modes, {tr['speed_kmh']} km/h, "
            f"{steps} steps, {rs_summary['mean_iterations']:.3f} iterations per step (Rust), "
            f"{np_summary['mean_iterations']:.3f} (NumPy)"
        )
        np_c, rs_c = min(timing["numpy_cpu"]) * 1e3, min(timing["rust_cpu"]) * 1e3
        b = timing["rust_batches"]
        print(
            "| implementation | CPU ms per passage (best round) | wall ms (best round) | wall ms (median round) "
            "| rounds x passages | CPU us per step |"
        )
        print("|---|---|---|---|---|---|")
        print(
            f"| NumPy {np.__version__} (vectorised) | {np_c:.1f} | {np_ms:.1f} | {np_med:.1f} | "
            f"{len(np_times)} x 1 | {np_c * 1e3 / steps:.1f} |"
        )
        print(
            f"| Rust (maglev_gym.simulate) | {rs_c:.3f} | {rs_ms:.3f} | {rs_med:.3f} | "
            f"{len(rs_times)} x {min(b)}-{max(b)} | {rs_c * 1e3 / steps:.3f} |"
        )
        ratio = np_c / rs_c
        print(
            f"\nratio NumPy / Rust: {ratio:.0f}x in CPU time (issue 9 target: >= 400x: "
            f"{'met' if ratio >= 400 else 'not met'}); wall time {np_ms / rs_ms:.0f}x best round, "
            f"{np_med / rs_med:.0f}x median round"
        )
        print("\n| figure | NumPy | Rust | relative difference |")
        print("|---|---|---|---|")
        for r in cmp["rows"]:
            rel = "-" if r["rel_diff"] is None else f"{r['rel_diff']:.2e}"
            fmt = lambda v: "-" if v is None else f"{v:.9g}"  # noqa: E731
            print(f"| {r['figure']} | {fmt(r['numpy'])} | {fmt(r['rust'])} | {rel} |")
        print(
            f"status {np_summary['status']} / {rs_summary['status']}, same status/steps/iterations: "
            f"{cmp['same']}; worst relative difference {cmp['worst_rel_diff']:.2e} "
            f"(tolerance {args.tolerance:g}): {'AGREE' if cmp['agree'] else 'DISAGREE'}"
        )
        results.append(
            dict(
                law=law,
                overrides=overrides,
                steps=steps,
                numpy_ms=np_ms,
                numpy_median_ms=np_med,
                numpy_times_s=np_times,
                rust_ms=rs_ms,
                rust_median_ms=rs_med,
                rust_times_s=rs_times,
                rust_batches=timing["rust_batches"],
                ratio_cpu=ratio,
                ratio_wall_best=np_ms / rs_ms,
                numpy_cpu_ms=np_c,
                rust_cpu_ms=rs_c,
                comparison=cmp,
                numpy_mean_iterations=np_summary["mean_iterations"],
                rust_mean_iterations=rs_summary["mean_iterations"],
            )
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(dict(preset=args.preset, load_average=load, results=results), fh, indent=2)
    if not all_agree:
        print("error: the NumPy reference and the Rust core disagree", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
