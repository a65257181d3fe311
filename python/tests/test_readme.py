"""The README's Gymnasium example runs as printed (with a shorter SAC budget)."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"


def test_the_readme_gymnasium_example_runs():
    pytest.importorskip("stable_baselines3")
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "the README has no python example"
    code = blocks[0]
    for name in ("Maglev-v0", "MaglevGraded-v0", "make_vec", "stable_baselines3"):
        assert name in code, name
    # The same example, trained for 200 steps instead of the README's budget.
    code, n = re.subn(r"\.learn\([0-9_]+\)", ".learn(200)", code)
    assert n == 1
    scope: dict = {}
    exec(compile(code, str(README), "exec"), scope)
    assert scope["obs"].shape == scope["env"].observation_space.shape
    assert scope["envs"].num_envs == 64
