"""The single Gymnasium environment ``Maglev-v0``."""

from __future__ import annotations

from typing import Any, Mapping, Optional, SupportsFloat, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _core
from ._config import (
    ARstArg,
    AvScaleArg,
    SpeedArg,
    as_actions,
    draw_start,
    known_names,
    pick_options,
    stats_info,
)
from .render import render_side_view

__all__ = ["MaglevEnv"]


class MaglevEnv(gym.Env[np.ndarray, np.ndarray]):
    r"""
    ## Description

    A train of N identical maglev vehicles (two-dof oscillators with a PI flux controller)
    crosses a simply supported flexible guideway span at constant speed, after J.D. Yau,
    "Vibration control of maglev vehicles traveling over a flexible guideway". The coupled
    vehicle/guideway dynamics are integrated in Rust (``maglev_env``: modal beam, Newmark
    incremental-iterative solver, dt = 1 ms). An episode is **one passage** of the train over
    the span, from the first vehicle entering until the last one has left
    (t_end = (L + N d) / v). The agent acts every ``control_period`` (10 ms of simulated time by
    default, i.e. 10 Newmark steps per environment step). The default ``resonance`` preset is
    Section 5.2 of the paper: 12 vehicles at d = 25 m over a 30 m span, 360 km/h (resonance),
    with the ``ems`` control law: the paper's PI on the flux error as the inner loop plus gap,
    gap-rate, accelerometer, car-body velocity and gap-integral feedback whose gains follow from
    (Kp, Ki) by a pole-placement rule (``docs/model.md`` 5.3), through a coil amplifier limited
    to 440 V. The paper's pure flux PI, ``law="paper"``, is open-loop unstable and loses
    levitation after about 0.7 s.

    ## Action Space

    ``action_mode="gains"`` (default): ``Box(-1, 1, (3,), float32)``: learned gain scheduling of
    the law's gain vector (``maglev_env::control::gains``), applied to the whole train for the
    next control period. Components outside [-1, 1] are clipped; a = -1 gives the low end, +1
    the high end, log-uniform or linear in between (``spec["action"]`` lists each component's
    name, key, unit, range and scale).

    | law | Num | Action | Scale | Range |
    |-----|-----|--------|-------|-------|
    | ``ems`` | 0 | integral gain Ki (``control.ki``) | log | 0.25 .. 10 V m/A/s |
    | ``ems`` | 1 | rail-filter cut-off wavelength lambda_c (``control.track_wavelength``) | log | 10 .. 100 m |
    | ``ems`` | 2 | car-body feedback beta (``control.body_feedback``) | linear | 0 .. 0.1 s |
    | ``lqr`` | 0 | car-body acceleration weight q_a (``control.lqr_body_weight``) | log, 8 points per decade | 1e5 .. 1e10 |
    | ``lqr`` | 1 | gap weight q_h (``control.lqr_gap_weight``) | log, 8 points per decade | 1e4 .. 1e8 |
    | ``lqr`` | 2 | rail-filter cut-off wavelength lambda_c | log | 10 .. 100 m |
    | ``paper``, ``gap-feedback`` | 0, 1 | Ki; damping ratio zeta | log; linear | 0.25 .. 10; 0.2 .. 1.0 |

    Under ``ems`` the proportional gain follows the paper's rule Kp = 2 zeta sqrt(Gamma0 Ki) at
    the configured zeta (Gamma0 the coil inductance factor, 0.041 H m for the resonance
    preset). The ``lqr`` weights are snapped to 8 points per decade, each design solved once per
    environment, so that a constant action is exactly the configuration with those values
    (``trainer simulate --set control.law=lqr --set control.lqr_body_weight=...``). Gain changes
    are bumpless: every law is in velocity form, so the coil voltage stays continuous.

    ``action_mode="voltage"``: ``Box(-1, 1, (N,), float32)``: one voltage correction per
    vehicle, a_k * ``voltage_limit`` volts (default 5 V; the nominal coil voltage R0 i0 is 20 V),
    added to the PI output (configured gains) for the next control period.

    ## Observation Space

    ``Box(low, high, (6 + 7 N,), float32)`` (90 values for 12 vehicles). Every value is scaled to
    order one and clipped to its bounds; non-finite values (only possible at the failing step
    of a lost levitation) are reported as 0.

    | Num | Observation | Scaling | Min | Max | Unit of the raw value |
    |-----|-------------|---------|-----|-----|------|
    | 0 | train speed v | v / 600 km/h | 0 | 4 | km/h |
    | 1 | lead vehicle position | x_1 / (v t_end) | 0 | 1 | m |
    | 2 | mid-span deflection u_d(L/2) (down +) | u / (p0 L^3 / 48 EI) | -20 | 20 | m |
    | 3 | mid-span guideway acceleration | a / (1 m/s^2) | -20 | 20 | m/s^2 |
    | 4 | prescribed car-body acceleration a_rst of the episode | a_rst / 0.2 m/s^2 | 0 | 10 | m/s^2 |
    | 5 | roughness index so far | ln(1 + RI / 0.1 m/s^2) | 0 | 10 | m/s^2 |
    | 6 + 7k | gap deviation of vehicle k | (h_k - h0) / h0 | -1 | 1 | m |
    | 7 + 7k | car-body acceleration of vehicle k (down +) | a_v / a_rst | -20 | 20 | m/s^2 |
    | 8 + 7k | flux error e_k = gamma0 - i/h | e / gamma0 | -2 | 2 | A/m |
    | 9 + 7k | vehicle k on the span | 0 or 1 | 0 | 1 | - |
    | 10 + 7k | car-body absolute velocity y2' of vehicle k (down +) | y2' / 0.01 m/s | -20 | 20 | m/s |
    | 11 + 7k | suspension stroke y2 - y1 of vehicle k | (y2 - y1) / 1 mm | -20 | 20 | m |
    | 12 + 7k | magnet absolute velocity y1' of vehicle k (down +) | y1' / 0.01 m/s | -20 | 20 | m/s |

    Channel 5, the roughness index RI (``info["roughness_index"]``, m/s^2), is the running RMS
    over the vehicles and the steps so far of the second time difference of the rail position
    each magnet senses (its integrated accelerometer less its gap sensor, ``docs/model.md``
    5.10): what the train can know of the track it is on. At 350 km/h it reads about 0.28 m/s^2
    on a smooth span and 0.73 / 1.2 / 2.1 / 3.7 / 6.7 at av_scale 0.01 / 0.03 / 0.1 / 0.3 / 1.

    Vehicle k = 0 enters the span first. Channels 10-12 + 7k are the states that a vehicle
    measures and the ``ems``/``lqr`` laws feed back (y2' an integrated accelerometer, y1 and y2
    from static equilibrium): with them a memoryless policy can damp the car body skyhook-like.
    At 360 km/h with the fixed PI their peaks are about 0.6, 2.3 and 4.6. For vehicle models without a gap (``biggs``), the gap
    and flux channels are 0. Channel 4 is constant over an episode: with an ``a_rst`` range one
    policy serves every a_rst of the range (a_rst is accepted in [0.001, 2] m/s^2, so the
    channel never clips).

    ## Rewards

    With A_t the peak |car-body acceleration| over all vehicles and all Newmark steps of the
    control period, r = A_t / a_rst, E_t = mean_k ((V_k - R0 i0) / (R0 i0))^2 the control
    effort (relative coil-voltage deviation at the end of the period), P_t = max_{s <= t} A_s
    the running peak and G_t the largest |h - h0| / h0 over the vehicles and the period:

        cost_t = w_acc r^2 + w_exceed max(0, r - 1) + w_effort E_t
                 + w_peak (P_t - P_{t-1}) / a_rst
                 + w_gap max(0, (G_t - gap_margin) / (gap_limit - gap_margin)),
        reward_t = -min(cost_t, cost_cap)

    The w_peak terms of a passage add up to w_peak a_v,max / a_rst, the benchmark's objective.
    When levitation is lost, the gap leaves the band (1 -/+ gap_limit) h0, or the solver does
    not converge, the reward of that step is ``-(loss_penalty + cost_cap * remaining_steps)``,
    so that failing is always worse than any completed passage. Defaults: w_acc = 1,
    w_exceed = 1, w_effort = 0.1, w_peak = 0, w_gap = 0, gap_margin = 0.5, gap_limit = 1 (only a
    lost levitation fails), cost_cap = 10, loss_penalty = 100, a_rst = 0.10 m/s^2 (the
    episode's a_rst, channel 4). ``MaglevGraded-v0`` sets the weights of the graded task
    (``maglev_gym.GRADED``: w_acc 0.002, w_exceed 0, w_effort 0.001, w_peak 1, w_gap 10 from
    gap_margin 0.3, gap_limit 0.7, the band (0.3, 1.7) h0 of the benchmark's feasibility,
    cost_cap 2, loss_penalty 100, control_period 0.05 s; why: ``results/rl/README.md``).

    ## Starting State

    The lead vehicle at the span entrance (x = 0, t = 0) on the undeflected guideway. On a
    smooth guideway every vehicle is at static equilibrium; on an irregular one each is in
    steady motion: ``reset`` has played the run-in (``run_in`` metres, 600 by default, from rest
    with the irregularity faded in; ``run_in=0`` launches each vehicle riding the profile as
    the paper does) up to ``hand_over`` seconds (1 by default) before the lead vehicle reaches
    the span: the policy's actions take over there, and the measured window (``a_v_max``, the
    peak terms) starts at t = 0. Gains as configured (Ki = 2.28, Kp = 0.24 for ``resonance``). The speed
    is fixed, or drawn uniformly per episode from ``speed_kmh = (low, high)`` with the
    environment's ``np_random``; so is a_rst from ``a_rst = (low, high)``; with
    ``irregularity="psd"`` a fresh irregularity profile (Eq. 26 of the paper) is generated per
    episode from a seed drawn from ``np_random``, scaled by the episode's ``av_scale`` (fixed,
    uniform over a range, or one of a list of levels; draw order: speed, a_rst, av_scale,
    seed; a fixed value draws nothing). ``reset(options={"speed_kmh": v, "a_rst": a,
    "av_scale": s})`` forces the speed, the a_rst and/or the track quality of that episode
    (any a_rst in [0.001, 2] m/s^2 and av_scale in [0, 1000], inside the range or not). Without
    ``irregularity="psd"`` the episodes run on the configuration's irregularity: e.g.
    ``config={"irregularity.kind": "psd", "irregularity.seed": 1001}`` is the fixed PSD
    guideway of ``maglev_gym.simulate`` with those overrides (and of
    ``trainer simulate --set irregularity.kind=psd --set irregularity.seed=1001``).

    ## Episode End

    The episode is *terminated* when the passage is complete (t >= t_end), when levitation
    is lost (a gap leaves (0, 2 h0)), when a gap leaves the band (1 -/+ gap_limit) h0
    (``info["left_gap_band"]`` = 1) or when the solver fails to converge. It is never truncated by
    the environment itself. ``info`` carries the statistics ``maglev_gym.STAT_NAMES``:
    ``status`` ("ok", "levitation_lost", "not_converged"), ``a_v_max`` and ``a_g_max`` so far
    (m/s^2; the core's summary), the gains in use ``ki``, ``kp``, ``zeta``, the simulated
    ``time`` (s), ``speed_kmh``, ``a_rst`` (m/s^2), the environment ``steps``, and the reward terms of the last
    step: ``reward_cost`` and its terms ``cost_acceleration`` (w_acc r^2), ``cost_exceedance``
    (w_exceed max(0, r - 1)), ``cost_effort`` (w_effort E_t), ``cost_peak``, ``cost_gap``, and
    ``failure_penalty``; then the episode's ``av_scale``, the ``roughness_index`` so far
    (m/s^2), the ``gap_excursion`` so far (max |h - h0| / h0), ``left_gap_band`` (0 or 1), and
    the gain vector in force: ``track_wavelength`` (m), ``body_feedback`` (s, ``ems``),
    ``lqr_body_weight`` and ``lqr_gap_weight`` (``lqr``; 0 under the other laws). Then the
    safe-RL signals: ``cost``, the step's constraint cost (not in the reward, the
    Safety-Gymnasium convention): the gap margin used beyond ``gap_margin``,
    min(1, max(0, (G_t - gap_margin) / (gap_limit - gap_margin))), plus 1 on the step that left
    the band or lost levitation; and ``guard_interventions``, the share of the vehicle-steps so
    far in which the gap guard acted (``config={"control.guard": "band"}``,
    ``docs/model.md`` 5.16; 0 without it).

    ## Arguments

    ```python
    import gymnasium as gym
    import maglev_gym
    env = gym.make("Maglev-v0", preset="resonance", config={"train.count": 6},
                   speed_kmh=(100, 600), irregularity="psd", a_rst=0.10)
    ```

    * ``preset``: ``"resonance"`` (default), ``"tr06"`` or ``"biggs"``.
    * ``config``: overrides with the keys of the TOML configuration, flat
      (``{"train.count": 6}``) or nested (``{"train": {"count": 6}}``); ``None`` for the optional
      ``control.kp``, ``vehicle.p0``, ``solver.t_end`` means "derived". Bad keys or values raise
      ``maglev_gym.ConfigError`` (a ``ValueError``) with ``field``, ``value`` and ``allowed``.
    * ``speed_kmh``: ``None`` (the configuration's speed), a fixed speed, or a ``(low, high)``
      range sampled per episode (km/h).
    * ``irregularity``: ``"none"`` (default: the configuration's, smooth in every preset) or
      ``"psd"``: the paper's irregular guideway, a fresh realisation per episode of the PSD of
      Eq. 26 as printed (Av = 1.5e-7 m rad, Omega_r = 2.06e-6 rad/m, Omega_c = 0.825 rad/m) over
      wavelengths 1-100 m (sigma_r = 1.454 mm, sigma_r^2 the integral of the one-sided S over
      the band). Under the default law and gains the gap stays within (0.3, 1.7) h0 up to
      450 km/h (Ki >= 2.28; 250 km/h at Ki = 0.25); faster it can leave that band or lose
      levitation (``docs/model.md`` 5.7).
    * ``av_scale``: the track quality, the factor on Av of Eq. 26 (``irregularity.av_scale``):
      ``None`` (the configuration's, 1), a number, a ``(low, high)`` tuple drawn uniformly per
      episode, or a list of levels of which one is drawn per episode, e.g.
      ``[0, 0.01, 0.03, 0.1, 0.3, 1]`` (the trainer's graded levels). Only a PSD guideway
      (``irregularity="psd"``) has a track to grade; amplitudes scale as sqrt(av_scale).
    * ``law``: ``None`` (the configuration's, ``ems`` in the ``resonance`` and ``tr06`` presets)
      or a law name (``"ems"``, ``"paper"``, ``"gap-feedback"``, ``"lqr"``).
    * ``a_rst``: prescribed car-body acceleration (m/s^2), default ``_core.DEFAULT_A_RST``
      (0.10), or a ``(low, high)`` range sampled uniformly per episode; each value in
      [0.001, 2] m/s^2.
    * ``run_in``: metres the train runs in on the approach before each episode on an irregular
      guideway (``train.run_in``; ``None``: the configuration's, 600 m; 0: the paper's launch
      riding the profile). ``reset`` plays the run-in, so the first observation is a train in
      steady motion, ``hand_over`` seconds before the lead vehicle reaches the span.
    * ``hand_over``: seconds of the run-in over which the policy already acts (default 1.0,
      whole control periods, at most the run-in; 0: the first action at t = 0), so that the
      design it chooses has settled when the measured window starts at t = 0 (a design put in
      force at t = 0 is a transient of its own, ``results/rl/README.md``). Those steps count
      only the gap (the ``w_gap`` term, the band and a lost levitation); ``info["time"]`` is
      negative there.
    * ``control_period``: simulated seconds per environment step, a multiple of dt (default 0.01).
    * ``action_mode``: ``"gains"`` (default) or ``"voltage"``; ``voltage_limit`` (V, default 5).
    * ``w_acc``, ``w_exceed``, ``w_effort``, ``w_peak``, ``w_gap``, ``cost_cap``,
      ``loss_penalty``: reward weights; ``gap_margin`` (where the gap term starts) and
      ``gap_limit`` (the band that fails an episode), fractions of h0.
    * ``render_mode``: ``None`` or ``"rgb_array"`` (a side view of the deflected guideway and
      the vehicles, deflections and gaps exaggerated).

    The options are those of ``maglev_env::rl::EnvOptions`` (``maglev_gym.OPTIONS`` holds
    their defaults); they are checked in Rust.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        preset: str = "resonance",
        config: Optional[Mapping[str, Any]] = None,
        speed_kmh: SpeedArg = None,
        irregularity: Optional[str] = "none",
        av_scale: AvScaleArg = None,
        law: Optional[str] = None,
        run_in: Optional[float] = None,
        hand_over: float = 1.0,
        a_rst: ARstArg = _core.DEFAULT_A_RST,
        control_period: float = 0.01,
        action_mode: str = "gains",
        voltage_limit: float = 5.0,
        w_acc: float = 1.0,
        w_exceed: float = 1.0,
        w_effort: float = 0.1,
        w_peak: float = 0.0,
        w_gap: float = 0.0,
        gap_margin: float = 0.5,
        gap_limit: float = 1.0,
        cost_cap: float = 10.0,
        loss_penalty: float = 100.0,
        render_mode: Optional[str] = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}: expected None or 'rgb_array'")
        self.render_mode = render_mode
        self._core = _core.Core(1, pick_options(locals()))
        core = self._core
        spec = core.spec
        obs = spec["observation"]
        low, high = np.array(obs["low"], np.float32), np.array(obs["high"], np.float32)
        self.observation_space = spaces.Box(low=low, high=high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(spec["act_dim"],), dtype=np.float32)
        self._spec = spec
        self._act_shape: Tuple[int, ...] = (spec["act_dim"],)
        self._obs = core.obs[0]
        self._stats = core.stats[0]
        # The episode draws (speed, a_rst, av_scale): their names are the reset options.
        self._draw_names: Tuple[str, ...] = tuple(d["name"] for d in spec["draws"])
        self.metadata = dict(self.metadata, render_fps=round(1.0 / (spec["substeps"] * spec["dt"])))

    # ------------------------------------------------------------------ properties
    @property
    def core(self) -> _core.Core:
        """The native core (one environment)."""
        return self._core

    @property
    def num_vehicles(self) -> int:
        return self._spec["count"]

    @property
    def observation_names(self) -> list:
        return list(self._spec["observation"]["names"])

    # ------------------------------------------------------------------ API
    def reset(
        self, *, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> Tuple[np.ndarray, dict]:
        if isinstance(seed, np.integer):
            seed = int(seed)
        super().reset(seed=seed)
        if options is not None and not isinstance(options, dict):
            raise ValueError(
                f"reset options {options!r}: a dict such as {{'speed_kmh': 300.0}} or None"
            )
        if options:
            unknown = set(options) - set(self._draw_names)
            if unknown:
                names = sorted(map(repr, unknown))
                raise ValueError(
                    f"reset options {names}: only {known_names(self._draw_names)} are known"
                )
        psd_seed, draws = draw_start(self.np_random, self._spec["draws"], self._spec["psd"], options)
        self._core.reset1(psd_seed, draws)
        return self._obs.copy(), stats_info(self._stats)

    def step(self, action: np.ndarray) -> Tuple[np.ndarray, SupportsFloat, bool, bool, dict]:
        reward, terminated = self._core.step1(as_actions(action, self._act_shape))
        return self._obs.copy(), reward, terminated, False, stats_info(self._stats)

    def render(self) -> Optional[np.ndarray]:  # type: ignore[override]
        if self.render_mode is None:
            gym.logger.warn(
                "Calling render without specifying render_mode: use "
                'gymnasium.make("Maglev-v0", render_mode="rgb_array")'
            )
            return None
        return render_side_view(self._core, 0)

    def summary(self) -> dict:
        """The core's summary of the episode so far (as ``maglev_gym.simulate`` returns)."""
        return self._core.summary(0)

    def coil_voltages(self) -> np.ndarray:
        """Coil voltage of each vehicle (V)."""
        return self._core.voltages(0)

    def episode_params(self) -> dict:
        """The resolved configuration of the current episode (speed, irregularity seed...)."""
        return self._core.episode_params(0)

    def close(self) -> None:
        pass

    # ------------------------------------------------------------------ copy and pickle
    # The core's buffers are shared with numpy views (``_obs``, ``_stats``): a copy gets views
    # of its own core's buffers. ``copy.deepcopy`` clones the Rust state; ``pickle`` replays the
    # episode from its record (``maglev_gym._core.Core``). The numpy generator travels as is.
    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        for view in ("_obs", "_stats"):
            state.pop(view, None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._obs = self._core.obs[0]
        self._stats = self._core.stats[0]
