"""The CI check on the test suite itself (scripts/check_tests.py): it must catch an
`#[ignore]` without a reason and a test count below the recorded floor."""

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "check_tests.py"
if not SCRIPT.exists():  # pragma: no cover - the package tested outside the repository
    pytest.skip("scripts/check_tests.py is not beside the tests", allow_module_level=True)
spec = importlib.util.spec_from_file_location("check_tests", SCRIPT)
check = importlib.util.module_from_spec(spec)
spec.loader.exec_module(check)


def test_ignores_without_a_reason_are_found(tmp_path):
    src = tmp_path / "crate" / "src"
    src.mkdir(parents=True)
    (src / "lib.rs").write_text(
        "#[test]\n#[ignore]\nfn a() {}\n"
        '#[test]\n#[ignore = ""]\nfn b() {}\n'
        '#[test]\n#[ignore = "slow: fine"]\nfn c() {}\n'
        "// #[ignore] in a comment is not an attribute\n"
    )
    (tmp_path / "target").mkdir()
    (tmp_path / "target" / "gen.rs").write_text("#[ignore]\n")
    problems = check.unreasoned_ignores(tmp_path)
    assert [p.split(":")[1] for p in problems] == ["2", "5"], problems


def test_the_repository_has_no_unreasoned_ignore():
    assert check.unreasoned_ignores(check.ROOT) == []


def test_counts_and_floor(tmp_path):
    rust = (
        "test result: ok. 12 passed; 0 failed; 1 ignored; 0 measured\n"
        "   Doc-tests maglev_env\n"
        "test result: ok. 3 passed; 0 failed; 0 ignored; 0 measured\n"
    )
    assert check.rust_count(rust) == 15
    assert check.pytest_count("....\n95 passed, 3 skipped, 17 warnings in 31.00s\n") == 98
    assert check.pytest_count("===== 7 passed in 1.2s =====") == 7
    with pytest.raises(ValueError):
        check.pytest_count("no summary here")
    floor = tmp_path / "floor.txt"
    check.write_floor(floor, {"rust": 15, "pytest": 98})
    assert check.read_floor(floor) == {"rust": 15, "pytest": 98}
    assert check.count_problems({"rust": 15, "pytest": 98}, check.read_floor(floor)) == []
    dropped = check.count_problems({"rust": 14, "pytest": 99}, check.read_floor(floor))
    assert len(dropped) == 1 and dropped[0].startswith("rust: 14 tests ran")
    floor.write_text("rust 3\n")
    with pytest.raises(ValueError, match="no floor"):
        check.read_floor(floor)


def test_the_recorded_floor_is_readable():
    floor = check.read_floor(check.FLOOR)
    assert floor["rust"] > 100 and floor["pytest"] > 100
