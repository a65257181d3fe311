import ast
import inspect
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import maglev_gym
from maglev_gym import _core

PKG = Path(maglev_gym.__file__).parent


def test_make_with_module_prefix_without_import():
    code = (
        "import gymnasium as gym, sys\n"
        "assert 'maglev_gym' not in sys.modules\n"
        "env = gym.make('maglev_gym:Maglev-v0')\n"
        "obs, info = env.reset(seed=0)\n"
        "print(type(env.unwrapped).__name__, obs.shape)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["MaglevEnv", "(90,)"]


def test_import_registers_once():
    spec = gym.spec("Maglev-v0")
    graded = gym.spec("MaglevGraded-v0")
    for s in (spec, graded):
        assert s.entry_point == "maglev_gym.env:MaglevEnv"
        assert s.vector_entry_point == "maglev_gym.vector:MaglevVectorEnv"
    assert graded.kwargs == maglev_gym.GRADED
    maglev_gym._register()  # idempotent, no override warning
    assert gym.spec("Maglev-v0") is spec and gym.spec("MaglevGraded-v0") is graded


def test_the_cores_graded_catalog():
    """The graded study's lists (maglev_env::benchmark): the track levels, the graded case's
    speeds and hold-out seeds, the database seeds; the evaluation conditions are unchanged; the
    benchmark header has gap_max_ratio right after gap_min_ratio."""
    assert _core.AV_SCALE_LEVELS == (0.0, 0.01, 0.03, 0.1, 0.3, 1.0)
    assert maglev_gym.GRADED["av_scale"] == list(_core.AV_SCALE_LEVELS)
    assert _core.CONDITIONS == ("training", "unseen", "irregular")
    assert set(_core.CASES) == {*_core.CONDITIONS, "graded"}
    speeds, seeds = _core.CASES["graded"]
    assert speeds == tuple(float(v) for v in range(100, 601, 50))
    assert seeds == _core.GRADED_SEEDS and len(seeds) >= 1
    assert len(_core.GRADED_DATABASE_SEEDS) >= 1
    assert not set(_core.GRADED_DATABASE_SEEDS) & set(_core.GRADED_SEEDS)  # hold-out seeds
    for columns in (_core.EXTERNAL_COLUMNS, _core.EFFORT_COLUMNS):
        i = columns.index("gap_min_ratio")
        assert columns[i + 1] == "gap_max_ratio"


def test_py_typed_and_stub_present():
    assert (PKG / "py.typed").is_file()
    assert (PKG / "_core.pyi").is_file()


def _stub_names():
    tree = ast.parse((PKG / "_core.pyi").read_text())
    top, classes = set(), {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            top.add(node.target.id)
        elif isinstance(node, ast.Assign):
            top.update(t.id for t in node.targets)
        elif isinstance(node, ast.ClassDef):
            top.add(node.name)
            classes[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
    return top, classes


def test_stub_matches_module():
    top, classes = _stub_names()
    public = {n for n in dir(_core) if not n.startswith("_") or n == "__version__"}
    assert top - {"__all__"} == public, (top ^ public)
    assert sorted(_core.__all__) == sorted(public)
    for cls, members in classes.items():
        real = {n for n in vars(getattr(_core, cls)) if not n.startswith("_")}
        members = {n for n in members if not n.startswith("_")}
        assert members == real, (cls, members ^ real)


def test_stub_signatures_match_text_signatures():
    tree = ast.parse((PKG / "_core.pyi").read_text())
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    for name, node in funcs.items():
        sig = inspect.signature(getattr(_core, name))
        stub_params = [a.arg for a in node.args.args + node.args.kwonlyargs]
        assert list(sig.parameters) == stub_params, name
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Core")
    for node in cls.body:
        if isinstance(node, ast.FunctionDef) and not node.decorator_list:
            if node.name == "__new__":
                sig = inspect.signature(_core.Core)
            else:
                sig = inspect.signature(getattr(_core.Core, node.name))
            stub_params = [a.arg for a in node.args.args + node.args.kwonlyargs]
            stub_params = [p for p in stub_params if p not in ("self", "cls")]
            got = [p for p in sig.parameters if p not in ("self", "cls")]
            assert got == stub_params, (node.name, got, stub_params)


def test_mypy_stubtest():
    pytest.importorskip("mypy")
    env = dict(os.environ)
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "maglev_gym._core"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert out.returncode == 0, out.stdout + out.stderr


def test_public_api():
    for name in maglev_gym.__all__:
        assert hasattr(maglev_gym, name), name
    assert maglev_gym.PRESETS == ["resonance", "tr06", "biggs"]
    p = maglev_gym.params("resonance", {"train": {"count": 6}})
    assert p["train"]["count"] == 6 and p["control"]["law"] == "ems"
    assert maglev_gym.__version__ == "0.1.0"


def test_importing_from_the_source_folder_says_what_to_do():
    # Inside python/ the source folder maglev_gym (without the compiled _core) shadows the
    # installed package: the error says so and what to do, not "circular import".
    src = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, "-c", "import maglev_gym"], cwd=src,
                         capture_output=True, text=True)
    assert out.returncode != 0
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: maglev_gym: the compiled core"), out.stderr
    assert "source folder" in last and "pip install ./python" in last, last
    assert "circular import" not in last


def test_experiments_without_the_rl_extra_name_the_extra():
    # stable-baselines3 made unimportable (None in sys.modules): the CLI names the extra.
    code = (
        "import sys, runpy\n"
        "sys.modules['stable_baselines3'] = None\n"
        "sys.argv = ['experiments', 'train', '--timesteps', '10', '--out', sys.argv[1]]\n"
        "runpy.run_module('maglev_gym.experiments', run_name='__main__')\n"
    )
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([sys.executable, "-c", code, str(Path(tmp) / "run")],
                             capture_output=True, text=True)
    assert out.returncode == 1, out.stderr
    assert "Traceback" not in out.stderr, out.stderr
    assert "pip install 'maglev_gym[rl]'" in out.stderr, out.stderr
    assert "stable_baselines3" in out.stderr, out.stderr
