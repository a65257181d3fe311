"""The NumPy yardstick (``benchmarks/numpy_reference.py``) stays the Rust stepper's scheme: short
passages agree with ``maglev_gym.simulate`` to round-off, on every path of the step (rail
filter, support kinks, the amplifier limit entered and left, loss of levitation), and the
comparison flags a scheme that differs."""

import importlib.util
import sys
from pathlib import Path

import pytest

import maglev_gym

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "numpy_reference.py"


@pytest.fixture(scope="module")
def ref():
    if not SCRIPT.exists():
        pytest.skip(f"{SCRIPT} not found (tests run outside the repository)")
    spec = importlib.util.spec_from_file_location("numpy_reference", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["numpy_reference"] = module
    spec.loader.exec_module(module)
    return module


SHORT = {"train.count": 3, "solver.t_end": 0.45}  # vehicle 0 enters at 0 and leaves at 0.3 s


@pytest.mark.parametrize(
    "overrides, what",
    [
        ({}, "ems with the rail filter"),
        ({"control.law": "gap-feedback"}, "gap-feedback: support kinks on entry and exit"),
        ({"control.v_max": 25.0}, "ems at the voltage limit"),
        (
            {"control.law": "gap-feedback", "control.v_max": 60.0},
            "gap-feedback at the voltage limit",
        ),
        ({"control.track_wavelength": 0.0}, "ems without the rail filter"),
        (
            {"control.bandwidth_exponent": 0.25, "control.omega_0": 300.0},
            "ems with the tr06 form of the bandwidth rule (n = 0.25)",
        ),
        (
            {"guideway.modes": 5, "train.speed_kmh": 250.0, "control.ki": 8.0},
            "other modes, speed, gains",
        ),
    ],
)
def test_short_passage_agrees_with_rust(ref, overrides, what):
    ov = {**SHORT, **overrides}
    numpy_summary = ref.NumpyPassage(maglev_gym.params("resonance", ov)).run()
    rust_summary = maglev_gym.simulate("resonance", ov)
    cmp = ref.compare(numpy_summary, rust_summary, 1e-9)
    assert cmp["agree"], (what, cmp)
    assert numpy_summary["status"] == "ok"
    assert numpy_summary["a_v_max_per_vehicle"] == pytest.approx(
        rust_summary["a_v_max_per_vehicle"], rel=1e-9
    )
    if "control.v_max" in overrides:
        assert rust_summary["saturated_fraction"] > 0.0  # the limit path was exercised


def test_paper_law_loses_levitation_at_the_same_step(ref):
    ov = {"train.count": 2, "control.law": "paper", "control.kp": 0.24}
    numpy_summary = ref.NumpyPassage(maglev_gym.params("resonance", ov)).run()
    rust_summary = maglev_gym.simulate("resonance", ov)
    assert rust_summary["status"] == "levitation_lost"
    cmp = ref.compare(numpy_summary, rust_summary, 1e-6)
    assert cmp["agree"], cmp
    assert numpy_summary["failure"]["time"] == pytest.approx(0.687)


def test_a_different_scheme_is_flagged(ref):
    """The comparison can fail: a NumPy passage with other gains, or without the convective
    terms of the guideway kinematics under the vehicles (v du/dx, 2 v u_xt, v^2 u_xx),
    disagrees beyond 1e-6."""
    rust_summary = maglev_gym.simulate("resonance", SHORT)
    other_gain = ref.NumpyPassage(
        maglev_gym.params("resonance", {**SHORT, "control.ki": 2.3})
    ).run()
    assert not ref.compare(other_gain, rust_summary, 1e-6)["agree"]

    class NoConvectiveRate(ref.NumpyPassage):
        def _locate(self, t):
            super()._locate(t)
            n, m = self.count, self.modes
            self.C[n : 2 * n, :m] = 0.0  # u_rate = du/dt only
            self.C[2 * n : 3 * n, : 2 * m] = 0.0  # u_acc = d2u/dt2 only
            self.C[3 * n :] = -self.r0g0 * self.C[n : 2 * n]  # the ems law's linear rail term

    dropped = NoConvectiveRate(maglev_gym.params("resonance", SHORT)).run()
    cmp = ref.compare(dropped, rust_summary, 1e-6)
    assert not cmp["agree"] and cmp["worst_rel_diff"] > 1e-5


def test_refuses_what_it_does_not_implement(ref):
    with pytest.raises(NotImplementedError):
        ref.NumpyPassage(maglev_gym.params("resonance", {"irregularity.kind": "psd"}))
    with pytest.raises(NotImplementedError):
        ref.NumpyPassage(maglev_gym.params("biggs"))


def test_script_exit_status(ref, capsys):
    args = [
        "--law",
        "ems",
        "--set",
        "train.count=2",
        "--set",
        "solver.t_end=0.2",
        "--repeat",
        "1",
        "--rust-repeat",
        "2",
    ]
    assert ref.main(args) == 0
    out = capsys.readouterr().out
    assert "AGREE" in out and "ratio NumPy / Rust" in out
