"""Sweeps: points keyed by content hash (reruns are cache hits), local pool and dask give the
same results, Pareto fronts and recommendations, clear errors for bad sweep files."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.caseio import CaseError
from harness.sweep import _pareto, load_sweep, run_sweep

ROOT = Path(__file__).resolve().parent.parent

SWEEP = """\
name: tiny
base: {base}
engines: [reference]
axes:
  packing.n_particles: [120]
  protocol.shear.strain: [0.03, 0.06]
observables: [solid_fraction, coordination]
tolerances:
  solid_fraction: [0.001, 1.0]
"""


@pytest.fixture
def sweep_file(tmp_path):
    p = tmp_path / "tiny.yaml"
    p.write_text(SWEEP.format(base=ROOT / "cases" / "ci_small.yaml"))
    return p


def _values(result):
    return sorted((p["settings"]["protocol.shear.strain"], json.dumps(p["observables"], sort_keys=True))
                  for p in result["points"])


@pytest.mark.slow
def test_local_pool_and_dask_agree_and_reruns_are_cache_hits(sweep_file, tmp_path):
    distributed = pytest.importorskip("distributed")
    local = run_sweep(sweep_file, tmp_path / "local", workers=2, log=lambda *a: None)
    assert len(local["points"]) == 2 and not any("error" in p for p in local["points"])
    assert not any(p["cached"] for p in local["points"])
    again = run_sweep(sweep_file, tmp_path / "local", workers=1, log=lambda *a: None)
    assert all(p["cached"] for p in again["points"])
    assert _values(again) == _values(local)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = run_sweep(sweep_file, tmp_path / "dask", scheduler=cluster.scheduler_address,
                           log=lambda *a: None)
    assert _values(remote) == _values(local)  # bitwise: the serial engine is deterministic
    rec = {(r["observable"], r["tolerance"]): r for r in local["analysis"]["recommendations"]}
    # the cost is particle-steps x the ns per particle-step each run measured, so which of two
    # tiny runs is cheaper follows the machine's load; both keep the solid fraction within 1.0,
    # so the cheapest is the one whose recorded cost is lower; the reference is the longer run
    groups = {g["settings"]["protocol.shear.strain"]: g for g in local["analysis"]["groups"]}
    cost = local["analysis"]["cost_measure"]
    assert groups[0.03]["particle_steps"] < groups[0.06]["particle_steps"]
    assert rec[("solid_fraction", 1.0)]["cheapest"]["settings"]["protocol.shear.strain"] == \
        min(groups, key=lambda strain: groups[strain][cost])
    assert local["analysis"]["reference_point"]["settings"]["protocol.shear.strain"] == 0.06
    saved = json.loads((tmp_path / "local" / "sweeps" / "tiny" / "sweep.json").read_text())
    assert saved["schema"] == "harness.sweep/2"
    assert "<svg" in (tmp_path / "local" / "sweeps" / "tiny" / "report.html").read_text()


def test_sweep_report_shows_the_stability_map(tmp_path):
    """harness report re-renders a sweep with the stability map beside it (or says how to make it)."""
    from harness.sweep import write_sweep_report

    d = tmp_path / "sweeps" / "s"
    d.mkdir(parents=True)
    result = {"schema": "harness.sweep/1", "name": "s", "description": "d", "base": "b.yaml",
              "axes": {"packing.seed": [1]}, "observables": ["solid_fraction"], "points": [],
              "wall_time_s": 0.0, "scheduler": "local pool (1 workers)",
              "analysis": {"reference_point": None, "recommendations": [], "fronts": {}}}
    (d / "sweep.json").write_text(json.dumps(result))
    missing = write_sweep_report(d, tmp_path / "stability.json").read_text()
    assert "No stability map" in missing and "python -m harness.stability" in missing
    (tmp_path / "stability.json").write_text(json.dumps({
        "extremes": [{"label": "friction coefficient 10", "status": "ran", "steps": 10,
                      "wall_time_s": 1.0, "observables": {"solid_fraction": 0.81}},
                     {"label": "dt <script>", "status": "stopped by the blow-up guard",
                      "message": "blow-up at step 3"}],
        "critical_dt": [{"rotation_and_friction": True, "damping": 0.0, "critical": 2.2,
                         "linear_bound": 1.155, "n": 200, "steps": 4000}]}))
    page = write_sweep_report(d, tmp_path / "stability.json").read_text()
    assert "id='stability-extremes'" in page and "0.8100" in page and "blow-up at step 3" in page
    assert "2.200" in page and "1.155" in page and "<script>" not in page


def test_sweep_report_rerenders_byte_for_byte(tmp_path):
    """The sweep page (inline SVG fronts, stability map) drawn twice from the same files is the
    same bytes: no date in the SVG, ids from a fixed salt per front (apart within the page)."""
    import re

    from harness.sweep import write_sweep_report

    d = tmp_path / "sweeps" / "s"
    d.mkdir(parents=True)
    pts = [{"case": f"s-{k}", "engine": "reference", "settings": {"numerics.dt_factor": f},
            "particle_steps": ps, "wall_time_s": 1.0 + k, "cached": False,
            "observables": {"solid_fraction": {"value": 0.81 + e, "stderr": 0.001},
                            "coordination": {"value": 3.9 - e, "stderr": 0.01}}}
           for k, (f, ps, e) in enumerate([(0.1, 3_000_000, 0.0), (0.3, 1_000_000, 0.002),
                                                 (0.6, 500_000, 0.01)])]
    fronts = {obs: [{"case": p["case"], "engine": "reference", "particle_steps": p["particle_steps"],
                     "wall_time_s": p["wall_time_s"], "settings": p["settings"],
                     "error": abs(p["observables"][obs]["value"] - pts[0]["observables"][obs]["value"]),
                     "pareto": True} for p in pts] for obs in ("solid_fraction", "coordination")}
    result = {"schema": "harness.sweep/1", "name": "s", "description": "d", "base": "b.yaml",
              "axes": {"numerics.dt_factor": [0.1, 0.3, 0.6]},
              "observables": ["solid_fraction", "coordination"], "points": pts,
              "wall_time_s": 3.0, "scheduler": "local pool (1 workers)",
              "analysis": {"reference_point": {"case": "s-0", "engine": "reference",
                                               "settings": {"numerics.dt_factor": 0.1}},
                           "fronts": fronts, "recommendations": []}}
    (d / "sweep.json").write_text(json.dumps(result))
    (tmp_path / "stability.json").write_text(json.dumps({"extremes": [], "critical_dt": [
        {"rotation_and_friction": True, "damping": 0.0, "critical": 2.2, "linear_bound": 1.155}]}))
    first = write_sweep_report(d, tmp_path / "stability.json").read_bytes()
    second = write_sweep_report(d, tmp_path / "stability.json").read_bytes()
    assert first == second
    page = first.decode()
    assert page.count("<svg") == 2 and "<dc:date>" not in page
    assert "id='front-solid_fraction'" in page and "id='front-coordination'" in page
    clips = [set(re.findall(r'<clipPath id="([^"]+)"', svg)) for svg in page.split("<svg")[1:]]
    assert all(clips) and not clips[0] & clips[1]


def test_scatter_against_stderr():
    from harness.sweep import scatter_against_stderr

    pts = [{"observables": {"a": {"value": v, "stderr": 0.5}}} for v in (1.0, 2.0, 3.0)]
    (row,) = scatter_against_stderr({"observables": ["a"], "points": pts})
    assert row["n"] == 3 and row["mean"] == 2.0 and row["sd"] == 1.0 and row["ratio"] == 2.0
    # two engines are two ensembles: never pooled; a value without an error is counted apart
    both = [dict(p, engine="reference") for p in pts] + \
        [{"engine": "yade", "observables": {"a": {"value": v, "stderr": 0.1}}} for v in (5.0, 5.2, 5.4)] + \
        [{"engine": "yade", "observables": {"a": {"value": 9.0, "stderr": None}}}]
    ref, yade = scatter_against_stderr({"observables": ["a"], "points": both})
    assert (ref["engine"], ref["ratio"]) == ("reference", 2.0)
    assert yade["engine"] == "yade" and yade["mean"] == pytest.approx(5.2)
    assert yade["ratio"] == pytest.approx(2.0) and yade["n_without_stderr"] == 1


def test_pareto_front():
    costs = [1, 2, 3, 4, 5]
    errors = [5.0, 3.0, 4.0, 1.0, 1.0]
    assert _pareto(costs, errors) == [True, True, False, True, False]


def test_bad_axis_value_points_at_the_axes_line(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(SWEEP.format(base=ROOT / "cases" / "ci_small.yaml").replace("[0.03, 0.06]", "[0.03, -1.0]"))
    with pytest.raises(CaseError) as info:
        load_sweep(p)
    [problem] = info.value.problems
    assert problem.line == 6 and problem.path == "axes.protocol.shear.strain"
    assert "protocol.shear.strain" in problem.message and "> 0" in problem.message


def test_unknown_sweep_key(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(SWEEP.format(base=ROOT / "cases" / "ci_small.yaml") + "colour: red\n")
    with pytest.raises(CaseError) as info:
        load_sweep(p)
    assert str(info.value.problems[0]).startswith(f"{p}:10: colour: unknown key")


def test_shipped_sweeps_are_valid():
    for path in sorted((ROOT / "cases" / "sweeps").glob("*.yaml")):
        spec, base = load_sweep(path)
        assert spec.name == path.stem
