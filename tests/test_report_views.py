"""What the reports say, read from their view models (harness.report.views, .sweep_report), not
from HTML: the checks table with a pass, a fail and a not-computed check, the runs, analysis and
bench tables, a case page's header and provenance, the index totals, and the sweep page's tables
and stability map. No engine runs and no figure is drawn (``figures=[]``), so these are quick.
"""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from harness.report import (FAIL, NOT_COMPUTED, PASS, CaseFiles, analysis_table, bench_block,
                            case_view, check_status, checks_table, overall_status, read_bench,
                            read_case, runs_table, verdict_counts)
from harness.report.sweep_report import (points_table, recommendations_table, scatter_table,
                                         stability_view)
from harness.report.verdicts import INCOMPLETE, NO_CHECKS, NO_COMPARISON
from harness.report.views import index_row, index_view


def _helpers():
    """tests/test_report.py's builders (loaded by path: works under any pytest import mode)."""
    spec = importlib.util.spec_from_file_location("_report_test_helpers_views",
                                                  Path(__file__).with_name("test_report.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _check(obs, engine, against, value, expected, status, **extra):
    return {"observable": obs, "engine": engine, "against": against, "value": value,
            "expected": expected, "tolerance": "k=3 x sqrt(se_ref^2 + se_yade^2) + 0",
            "passed": status == "pass", "status": status, **extra}


COMPARISON = {
    "case": "c", "tier": "ci", "engines": ["reference", "yade"], "passed": False,
    "reused": {"reference": False, "yade": True},
    "checks": [
        _check("solid_fraction", "reference", "yade", 0.8126, 0.8155, "pass", stderr=0.0012,
               expected_stderr=0.0011, tolerance_value=0.0049),
        _check("coordination", "reference", "yade", 2.4, 3.1, "fail", stderr=0.02,
               expected_stderr=0.02, tolerance_value=0.085, difference=-0.7),
        _check("spectral_exponent", "yade", "paper", None, 1.24, "not computed",
               reason="fewer than 3 log-k bins <in range>", source="beta ~ 1.24"),
    ]}


# ------------------------------------------------------------------------------ checks table
def test_checks_table_rows_and_verdict_classes():
    t = checks_table(COMPARISON)
    assert t.id == "checks-table"
    assert t.columns == ["#", "observable", "engine", "against", "value ± se", "expected",
                         "tolerance", "verdict", "note"]
    assert t.column("#") == ["1", "2", "3"]
    assert t.column("observable") == ["solid_fraction", "coordination", "spectral_exponent"]
    assert t.column("engine") == ["reference engine", "reference engine", "YADE"]
    assert t.column("verdict") == ["✔ PASS", "✘ FAIL", "– NOT COMPUTED"]
    assert [r.cells[7].css for r in t.rows] == ["verdict v-pass", "verdict v-fail", "verdict v-nc"]
    # values with their errors; a missing value says "not computed", never a number or a pass
    assert t.column("value ± se") == ["0.8126 ± 0.0012", "2.4 ± 0.02", "not computed"]
    assert t.column("expected") == ["0.8155 ± 0.0011", "3.1 ± 0.02", "1.24"]
    assert t.cell(0, "tolerance").text == "k=3 x sqrt(se_ref^2 + se_yade^2) + 0 (= 0.0049)"
    assert t.cell(1, "note").text == "difference -0.7"
    assert t.cell(2, "note").text == "not computed: fewer than 3 log-k bins <in range>; paper: beta ~ 1.24"
    assert t.cell(0, "value ± se").css == "num" and t.cell(0, "note").css == "note"


def test_verdicts_of_checks_and_case():
    assert [check_status(c) for c in COMPARISON["checks"]] == [PASS, FAIL, NOT_COMPUTED]
    assert verdict_counts(COMPARISON) == {"pass": 1, "fail": 1, "nc": 1, "total": 3}
    assert overall_status(COMPARISON) is FAIL
    nc_only = {"checks": [COMPARISON["checks"][0], COMPARISON["checks"][2]], "passed": True}
    assert overall_status(nc_only) is INCOMPLETE             # not computed is not a pass
    assert overall_status({"checks": [COMPARISON["checks"][0]], "passed": True}) is PASS
    assert overall_status({"checks": []}) is NO_CHECKS and overall_status(None) is NO_COMPARISON
    # a check with no status and no value is not computed; passed: false with status pass fails
    assert check_status({"value": None}) is NOT_COMPUTED
    assert check_status({"status": "pass", "passed": False, "value": 1.0}) is FAIL


def test_checks_table_without_a_comparison():
    t = checks_table(None)
    assert t.rows == [] and "run harness compare" in t.empty
    assert checks_table({"checks": []}).empty == "comparison.json lists no checks."


# ----------------------------------------------------------------------- runs, analysis, bench
def _summary(engine, **kw):
    return {"engine": engine, "engine_version": f"{engine} 1.0", "n_particles": 1000, "steps": 20000,
            "strain": 2.0, "wall_time_s": 12.5, "ns_per_particle_step": 85.25,
            "run_extra": {"threads": 1, "flavour": "exact"},
            "analysis": {"steady_state": {"start_strain": 0.5, "method": "fixed", "n_frames": 150,
                                          "frame_interval_strain": 0.01},
                         "errors": {"method": "blocks", "n_blocks": 8}, "nonaffine_source": "stored"},
            **kw}


def test_runs_and_analysis_tables(tmp_path):
    cf = CaseFiles(name="c", dir=tmp_path / "c", comparison=COMPARISON,
                   summaries={"reference": _summary("reference"), "yade": _summary("yade")},
                   trajectories={"reference": tmp_path / "c" / "reference" / "trajectory.h5"})
    t = runs_table(cf)
    assert t.id == "runs-table"
    assert t.column("engine") == ["reference engine", "YADE"]
    assert t.column("version") == ["reference 1.0", "yade 1.0"]
    assert t.column("discs") == ["1000", "1000"] and t.column("ns per particle-step") == ["85.25"] * 2
    assert t.column("reused") == ["no", "yes"]                  # from comparison.json's "reused"
    assert t.column("trajectory on disk") == ["yes", "no"]
    assert t.column("run details") == ["flavour = exact, threads = 1"] * 2
    a = analysis_table(cf)
    assert a.column("steady state from (strain)") == ["0.5", "0.5"]
    assert a.column("errors") == ["blocks, 8 blocks"] * 2 and a.column("non-affine source") == ["stored"] * 2
    empty = CaseFiles(name="e", dir=tmp_path / "e")
    assert runs_table(empty).rows == [] and runs_table(empty).empty == "no engine summary.json"


def test_bench_block(tmp_path):
    p = tmp_path / "bench.json"
    p.write_text(json.dumps([
        {"case": "c", "engine": "reference", "n_particles": 1000, "ns_per_particle_step": 85.25,
         "note": "<i>serial</i>", "exact": True},
        {"case": "other", "engine": "yade", "n_particles": 1000, "ns_per_particle_step": 610.0}]))
    b = bench_block(read_bench(p, "c"))
    assert b.source == str(p) and b.table.id == "bench-table"
    assert b.table.columns == ["case", "engine", "n_particles", "ns_per_particle_step", "note", "exact"]
    assert len(b.table.rows) == 1                              # only this case's rows
    assert b.table.column("ns_per_particle_step") == ["85.25"]
    assert b.table.column("note") == ["<i>serial</i>"]         # text: the template escapes it
    assert b.table.cell(0, "n_particles").css == "num" and b.table.cell(0, "exact").css == ""
    assert bench_block(None) is None


# ---------------------------------------------------------------------------- case and index
def test_case_view_of_results_with_missing_pieces(tmp_path):
    h = _helpers()
    h.missing_results(tmp_path)
    cf = read_case(tmp_path, h.MISSING)
    v = case_view(cf, figures=[])
    assert v.case.name == h.MISSING and v.case.tier == "ci" and v.case.engines == "reference"
    assert v.case.description == "(no description: case text not available)"
    assert v.overall is INCOMPLETE and v.counts == {"pass": 0, "fail": 0, "nc": 1, "total": 1}
    assert v.checks.column("verdict") == ["– NOT COMPUTED"]
    assert v.runs.column("engine") == ["reference engine"] and v.bench is None
    assert v.notes == ["reference engine: steady state: no shear-phase frames"]
    assert v.problems == [] and v.failed_attempts == [] and v.localization_warnings == []
    prov = dict(v.prov.case)
    assert prov["case hash"] == "0" * 64 and prov["seeds"] == "unknown (no case text)"
    assert v.prov.case_text is None and "no case.yaml beside the results" in v.prov.case_text_reason
    assert dict(v.prov.software)["git commit (at report time)"]
    row = index_row(cf, v, f"{h.MISSING}/report.html")
    assert row.n_figures == "0 of 0" and row.overall is INCOMPLETE
    idx = index_view([row, row], str(tmp_path), None)
    assert idx.totals == {"pass": 0, "fail": 0, "nc": 2, "total": 2} and idx.bench is None


def test_case_view_of_the_synthetic_results(tmp_path):
    """Both engines, case text from case.yaml with its hash checked, and the DIR/bench.json rows
    of this case."""
    h = _helpers()
    h.synthetic_results(tmp_path / "out", tmp_path / "work")
    v = case_view(read_case(tmp_path / "out", h.SYNTHETIC), figures=[])
    assert v.overall is FAIL and v.counts["total"] == 3
    assert v.checks.column("verdict") == ["✔ PASS", "✘ FAIL", "– NOT COMPUTED"]
    assert h.SCRIPT in v.case.description                     # raw: escaping is the template's
    prov = dict(v.prov.case)
    assert prov["case text from"] == f"{h.SYNTHETIC}/case.yaml (hash verified)"
    assert prov["seeds"] == "packing.seed = 2002"
    assert v.bench.table.column("engine") == ["reference", "yade"]
    assert v.runs.column("reused") == ["no", "yes"]
    assert v.legend.startswith("reference engine")


# ------------------------------------------------------------------------------------- sweep
SWEEP = {
    "name": "s", "description": "d", "base": "b.yaml", "observables": ["solid_fraction"],
    "points": [
        {"case": "s-1", "engine": "reference", "settings": {"numerics.dt_factor": 0.1},
         "particle_steps": 1e6, "wall_time_s": 3.25,
         "observables": {"solid_fraction": {"value": 0.81234, "stderr": 0.0011}}},
        {"case": "s-2", "engine": "reference", "settings": {"numerics.dt_factor": 0.3},
         "particle_steps": 3e5, "wall_time_s": None, "observables": {"solid_fraction": {"value": None}}},
        {"case": "s-3", "engine": "reference", "settings": {"numerics.dt_factor": 0.9},
         "error": "blow-up at step 3"}],
    "analysis": {"reference_point": {"case": "s-1"}, "fronts": {}, "recommendations": [
        {"observable": "solid_fraction", "tolerance": 0.002, "converged_value": 0.81234,
         "cheapest": {"settings": {"numerics.dt_factor": 0.1}, "error": 0.0,
                      "cost_relative_to_reference": 1.0}},
        {"observable": "solid_fraction", "tolerance": 0.0001, "converged_value": 0.81234,
         "cheapest": None}]}}


def test_sweep_tables():
    r = recommendations_table(SWEEP)
    assert [row.css for row in r.rows] == ["v-pass", "v-fail"]
    assert r.column("tolerance") == ["0.002", "0.0001"] and r.column("converged") == ["0.8123"] * 2
    assert r.cell(0, "cheapest settings").text == '{"numerics.dt_factor": 0.1}'
    none = r.rows[1].cells[3]
    # the none cell spans settings, error, error bound and cost; the notes column follows
    assert none.text == "none within tolerance" and none.span == 4 and len(r.rows[1].cells) == 5
    p = points_table(SWEEP)
    assert p.columns == ["settings", "engine", "particle-steps", "wall s", "solid_fraction"]
    assert p.rows[0].cells[4].text == "0.8123 ± 0.0011" and p.rows[0].cells[3].text == "3.2"
    assert p.rows[1].cells[4].text == "-" and p.rows[1].cells[3].text == "0.0"
    failed = p.rows[2]
    assert failed.css == "v-fail" and failed.cells[2].text == "blow-up at step 3" and failed.cells[2].span == 3
    assert scatter_table(SWEEP) is None                        # fewer than 3 points with errors


def test_stability_view():
    s = stability_view(None, "reports/stability.json")
    assert s.extremes is None and s.source == "reports/stability.json"
    s = stability_view({
        "extremes": [{"label": "friction coefficient 10", "status": "ran", "steps": 10,
                      "wall_time_s": 1.0, "observables": {"solid_fraction": 0.81}},
                     {"label": "dt x 3", "status": "stopped by the blow-up guard",
                      "message": "blow-up at step 3"}],
        "critical_dt": [{"rotation_and_friction": True, "damping": 0.0, "critical": 2.2,
                         "linear_bound": 1.155, "n": 200, "steps": 4000},
                        {"rotation_and_friction": False, "damping": 0.2, "critical": None,
                         "reason": "stable up to 3", "linear_bound": 2.0}]}, "st.json")
    assert s.extremes.id == "stability-extremes" and s.critical_dt.id == "stability-dt"
    assert [r.css for r in s.extremes.rows] == ["v-pass", "v-fail"]
    assert s.extremes.column("solid fraction") == ["0.8100", "-"]
    assert s.extremes.column("steps") == ["10", "-"] and s.extremes.column("wall s") == ["1.0", "0.0"]
    assert s.critical_dt.column("critical dt / sqrt(m_min/kn_max)") == ["2.200", "stable up to 3"]
    assert s.critical_dt.column("linear bound") == ["1.155", "2.000"]
    assert s.critical_dt.column("friction and rotation") == ["yes", "no"]


@pytest.mark.parametrize("name", ["paper_4000", "paper_yade_2000"])
def test_committed_paper_results_read_into_views(name):
    """The committed reduced results (no trajectories) give every check a verdict."""
    root = Path(__file__).resolve().parent.parent / "reports" / "paper"
    cf = read_case(root, name)
    assert cf.problems == [] and not cf.trajectories
    v = case_view(cf, figures=[])
    assert len(v.checks.rows) == v.counts["total"] == len(cf.comparison["checks"])
    assert set(v.checks.column("verdict")) <= {"✔ PASS", "✘ FAIL", "– NOT COMPUTED"}
    assert dict(v.prov.case)["case text from"] == f"{name}/case.yaml (hash verified)"
