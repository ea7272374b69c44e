"""The committed paper reproduction (reports/paper/) stays what the code and the cases say it is.

Cheap (every run): the committed comparisons are what the current check code computes from the
committed summaries, for the case files as they are now (a changed case, band or paper value
shows up here); the paper-scale run is what the paper-scale issue promised (N = 4000, strain >= 2,
the five observables with standard errors); the README table and the report's statements are
generated from those files. ``--validate`` reruns the shortened paper_4000 (its first 0.5 of
strain) and asks that its steady means agree with the committed ones within their standard errors.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from harness.caseio import load_case
from harness.compare import engine_checks, paper_checks
from harness.paper_results import (FINDINGS_FILE, PREFIX_CASE, PREFIX_FILE, PREFIX_OBSERVABLES,
                                   PREFIX_STRAIN, load_findings, readme_block, readme_table,
                                   run_prefix, shortened_case_text, statements)

ROOT = Path(__file__).resolve().parent.parent
PAPER_DIR = ROOT / "reports" / "paper"
CASES = ("paper_4000", "paper_yade_2000", "paper_dt_k1e4", "paper_dt_yade_1000")
FIVE = ("solid_fraction", "coordination", "flatness_short", "flatness_long", "spectral_exponent",
        "diffusion_exponent")
KEYS = ("observable", "engine", "against", "value", "expected", "status", "tolerance_value")


def _json(path: Path) -> dict:
    assert path.is_file(), f"{path} is missing: run harness compare on the case into reports/paper"
    return json.loads(path.read_text())


def _committed(case: str) -> tuple[dict, dict]:
    comparison = _json(PAPER_DIR / case / "comparison.json")
    summaries = {e: _json(PAPER_DIR / case / e / "summary.json") for e in comparison["engines"]}
    return comparison, summaries


@pytest.mark.parametrize("case", CASES)
def test_committed_comparison_is_what_the_code_computes(case):
    loaded = load_case(ROOT / "cases" / f"{case}.yaml")
    comparison, summaries = _committed(case)
    assert comparison["case_hash"] == loaded.hash, \
        f"cases/{case}.yaml changed since reports/paper/{case} was made: rerun harness compare"
    for engine, s in summaries.items():
        assert s["case_hash"] == loaded.hash and s["engine"] == engine
    # engine checks use one steady window: the engines re-analysed from the later start have
    # their values in comparison.json (steady_window.values); paper checks use the summaries
    windowed = {e: dict(sm) for e, sm in summaries.items()}
    for e, values in ((comparison.get("steady_window") or {}).get("values") or {}).items():
        windowed[e]["observables"] = {**windowed[e]["observables"], **values}
    again = engine_checks(loaded, windowed) + paper_checks(loaded, summaries)
    assert [{k: c.get(k) for k in KEYS} for c in again] == \
        [{k: c.get(k) for k in KEYS} for c in comparison["checks"]]
    assert comparison["n_failed"] == sum(c["status"] == "fail" for c in again)


def test_paper_scale_run_reaches_the_papers_size_and_strain():
    """The run of record at the paper's size, strain and time step (1e-7 strain per step)."""
    _, summaries = _committed("paper_dt_k1e4")
    s = summaries["reference"]
    assert s["steps"] >= 2.0e7                      # "more than 2e7 steps were simulated"
    assert s["n_particles"] == 4000 and s["strain"] >= 2.0
    for name in FIVE:
        entry = s["observables"][name]
        assert entry["value"] is not None and math.isfinite(entry["value"]), name
        assert entry["stderr"] is not None and entry["stderr"] > 0, name
    assert s["wall_time_s"] > 0 and s["ns_per_particle_step"] > 0


def test_both_engines_ran_the_largest_yade_case():
    comparison, summaries = _committed("paper_yade_2000")
    assert set(summaries) == {"reference", "yade"}
    assert all(s["strain"] >= 2.0 and s["n_particles"] == 2000 for s in summaries.values())
    assert any(c["against"] == "yade" for c in comparison["checks"])


def test_readme_table_is_generated_from_the_committed_results():
    block = readme_block((ROOT / "README.md").read_text(encoding="utf-8"))
    assert block is not None, "README.md lacks the paper-table markers"
    assert block == readme_table(PAPER_DIR), \
        "README's paper table is stale: paste python -m harness.paper_results reports/paper"


def test_every_paper_observable_has_a_measured_explanation():
    findings = load_findings(PAPER_DIR / FINDINGS_FILE)
    for case in CASES:
        comparison, _ = _committed(case)
        sts = statements(comparison, findings)
        assert {st["observable"] for st in sts} >= set(FIVE)
        missing = [st["observable"] for st in sts if not st["from_findings"]]
        assert not missing, f"{FINDINGS_FILE} says nothing about {missing}"
        html = (PAPER_DIR / case / "report.html").read_text(encoding="utf-8")
        for st in sts:
            assert f'data-observable="{st["observable"]}" data-verdict="{st["verdict"]}"' in html, \
                f"reports/paper/{case}/report.html is stale: rerun harness report reports/paper"


def test_statement_verdicts_group_the_engines():
    def chk(obs, engine, status, value=1.0):
        return {"observable": obs, "engine": engine, "against": "paper", "value": value,
                "stderr": 0.1, "status": status, "tolerance": "+-0.5: band reason",
                "tolerance_value": 0.5}
    comparison = {"checks": [chk("coordination", "reference", "pass"), chk("coordination", "yade", "fail"),
                             chk("solid_fraction", "reference", "pass"),
                             chk("solid_fraction", "yade", "pass"),
                             chk("spectral_exponent", "yade", "not computed", None),
                             {"observable": "coordination", "against": "yade", "status": "fail"}]}
    sts = {st["observable"]: st for st in statements(comparison, {"solid_fraction": "because"})}
    assert [sts[k]["verdict"] for k in ("coordination", "solid_fraction", "spectral_exponent")] == \
        ["partly reproduced", "reproduced", "not computed"]
    assert sts["solid_fraction"]["why"] == "because" and sts["solid_fraction"]["from_findings"]
    assert sts["coordination"]["why"] == "(band) band reason"
    assert "YADE 1 ± 0.1 (fail)" in sts["coordination"]["text"]


def test_findings_file_errors_are_one_line(tmp_path):
    from harness.paper_results import FindingsError

    bad = tmp_path / FINDINGS_FILE
    bad.write_text("solid_fraction: fine\nsolid_fraction: twice\n")
    with pytest.raises(FindingsError) as exc:
        load_findings(bad)
    assert str(bad) in str(exc.value) and "\n" not in str(exc.value)
    bad.write_text("viscosity: not in the paper\n")
    with pytest.raises(FindingsError, match="viscosity: the paper states no value"):
        load_findings(bad)


# ------------------------------------------------------------------------------------ --validate
def test_committed_prefix_is_the_current_shortened_case():
    """prefix.json was made from the shortened version of cases/paper_4000.yaml as it is now."""
    from harness.caseio import parse_case

    prefix = _json(PAPER_DIR / PREFIX_CASE / PREFIX_FILE)
    text = shortened_case_text((ROOT / "cases" / f"{PREFIX_CASE}.yaml").read_text())
    assert parse_case(text).hash == prefix["case_hash"], \
        "cases/paper_4000.yaml changed: rerun python -m harness.paper_results --write-prefix"
    assert prefix["strain"] >= PREFIX_STRAIN - 1e-3
    assert set(prefix["observables"]) == set(PREFIX_OBSERVABLES)
    assert all(v["stderr"] > 0 for v in prefix["observables"].values())


@pytest.mark.validate
def test_shortened_rerun_agrees_with_the_committed_prefix(tmp_path):
    """The first 0.5 of shear strain of paper_4000 with the current code: the steady means (solid
    fraction, coordination with and without rattlers, macroscopic friction) must lie within 3
    combined standard errors of the committed ones (equal to round-off while the engine's
    arithmetic is unchanged)."""
    prefix = _json(PAPER_DIR / PREFIX_CASE / PREFIX_FILE)
    again = run_prefix(ROOT / "cases" / f"{PREFIX_CASE}.yaml", tmp_path)
    assert again["case_hash"] == prefix["case_hash"]
    for name in PREFIX_OBSERVABLES:
        a, b = again["observables"][name], prefix["observables"][name]
        tol = 3.0 * math.hypot(a["stderr"], b["stderr"])
        print(f"{name}: rerun {a['value']:.5f} ± {a['stderr']:.2g}, committed {b['value']:.5f} ± "
              f"{b['stderr']:.2g} ({prefix['engine_version']}), |diff| "
              f"{abs(a['value'] - b['value']):.3g} <= {tol:.3g}")
        assert abs(a["value"] - b["value"]) <= tol, name
