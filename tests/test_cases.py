"""Every benchmark case in cases/: analytic and ci cases run on both engines and must pass their
checks; validation and demo cases only with --validate. A new case file is picked up here
without touching this file."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.caseio import load_case
from harness.compare import compare_case, format_table

ROOT = Path(__file__).resolve().parent.parent
CASES = sorted((ROOT / "cases").glob("*.yaml"))


def _tier(path: Path) -> str:
    return load_case(path).case.tier


def _params(tiers: tuple[str, ...], *marks):
    out = []
    for path in CASES:
        tier = _tier(path)
        if tier in tiers:
            case_marks = list(marks)
            if "yade" in load_case(path).case.engines:
                case_marks.append(pytest.mark.yade)
            if tier in ("validation", "paper"):
                case_marks.append(pytest.mark.validate)
            out.append(pytest.param(path, id=path.stem, marks=case_marks))
    return out


@pytest.fixture(scope="session")
def out_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("compare")


def _run(path: Path, out: Path, capsys) -> dict:
    loaded = load_case(path)
    result = compare_case(loaded, out, log=lambda *a: None)
    with capsys.disabled():
        print(f"\n[{loaded.case.name}]\n" + format_table(result))
    return result


@pytest.mark.parametrize("path", _params(("analytic",)))
def test_analytic_case_passes_on_every_engine(path, out_dir, capsys):
    result = _run(path, out_dir, capsys)
    loaded = load_case(path)
    assert result["n_checks"] == len(loaded.case.checks.analytic) * len(loaded.case.engines)
    assert result["passed"], [c for c in result["checks"] if not c["passed"]]


@pytest.mark.slow
@pytest.mark.parametrize("path", _params(("ci",)))
def test_ci_case_passes(path, out_dir, capsys):
    result = _run(path, out_dir, capsys)
    assert result["n_checks"] > 0
    assert result["passed"], [c for c in result["checks"] if not c["passed"]]
    saved = json.loads((out_dir / result["case"] / "comparison.json").read_text())
    assert saved["schema"] == "harness.comparison/2" and saved["passed"] is True


# The engines must agree on every long case; a check against the paper may fail, "not
# reproduced" is a finding (paper cases: tests/test_paper_results.py checks the committed results
# and reruns the start of paper_4000).
@pytest.mark.parametrize("path", _params(("validation", "demo"), pytest.mark.validate))
def test_long_case_engines_agree(path, out_dir, capsys):
    result = _run(path, out_dir, capsys)
    engine_checks = [c for c in result["checks"] if c["against"] != "paper"]
    assert engine_checks, "the case has no engine checks"
    assert all(c["passed"] for c in engine_checks), [c for c in engine_checks if not c["passed"]]


def test_every_tier_is_covered():
    tiers = {_tier(p) for p in CASES}
    assert {"analytic", "ci", "demo"} <= tiers
