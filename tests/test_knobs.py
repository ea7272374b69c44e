"""Speed against accuracy in every knob: the paired differences and their 'not resolved' status,
the large-N fit, the physics-changed label and its rule, the fronts over settings, the README
table generator, the sweep files, and tiny sweeps through the real reference engine (an ensemble
of packings, the flavours, the rotation switch, a size axis; rerun from the cache, on dask)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from harness.caseio import CaseError, parse_case
from harness.ensemble import paired
from harness.finite_size import fit, smallest_size
from harness.sweep import SweepSpec, load_sweep, run_sweep
from harness.sweep_analysis import analyse

ROOT = Path(__file__).resolve().parent.parent
OBS = "solid_fraction"


# ------------------------------------------------------------------------- constructed data
def _runs(name, settings, values, *, ps=1_000_000, ns=40.0, se=1e-3):
    """The runs of one setting over packings (seed -> value), as run_point returns them."""
    return [{"case": f"{name}-s{s}", "point": name, "engine": "reference", "settings": settings,
             "seed": s, "cached": False, "wall_time_s": 1.0, "particle_steps": ps,
             "ns_per_particle_step": ns, "observables": {OBS: {"value": v, "stderr": se}}}
            for s, v in values.items()]


def _spec(axes, reference, tolerances=(0.01,), **extra):
    return SweepSpec.model_validate({"name": "k", "base": "b.yaml", "axes": axes,
                                     "observables": [OBS], "tolerances": {OBS: list(tolerances)},
                                     "ensemble": {"seeds": list(range(1, 9)), "level": 0.01},
                                     "reference": reference, **extra})


#: what each of eight packings gives (they scatter by 0.01)
PACKING = dict(zip(range(1, 9), 0.81 + 0.01 * np.random.default_rng(7).standard_normal(8)))


def _noisy(offset: float, noise: float, seed: int) -> dict:
    """PACKING shifted by ``offset`` plus per-seed noise of sd ``noise`` (its own generator)."""
    rng = np.random.default_rng(seed)
    return {s: v + offset + noise * rng.standard_normal() for s, v in PACKING.items()}


def test_paired_difference_resolves_a_known_offset_that_welch_cannot():
    """Per-seed values with a known offset 0.005 on packings that scatter by 0.01: the paired
    difference finds it (resolved, within its error of 0.005); the same values without an offset
    (up to noise far below the packings' scatter) are not resolved; the same bits are not."""
    from harness.ensemble import welch

    shifted = _noisy(0.005, 1e-4, 1)
    p = paired(shifted, PACKING, 0.01)
    assert p["resolved"] and abs(p["difference"] - 0.005) < 3 * p["stderr_difference"]
    assert welch(list(shifted.values()), list(PACKING.values()), 0.01)["passed"]  # unpaired: lost
    assert not paired(_noisy(0.0, 1e-4, 2), PACKING, 0.01)["resolved"]
    same = paired(dict(PACKING), PACKING, 0.01)
    assert same["difference"] == 0.0 and same["stderr_difference"] == 0.0 and not same["resolved"]
    assert paired({1: 0.8}, {1: 0.8, 2: 0.9}, 0.01) is None        # one common seed: no error


def test_statuses_of_a_sweep_over_packings():
    axes = {"numerics.dt_factor": [0.1, 0.5, 1.0]}
    pts = (_runs("fine", {"numerics.dt_factor": 0.1}, PACKING, ps=10_000_000)
           + _runs("mid", {"numerics.dt_factor": 0.5}, _noisy(0.0, 1e-4, 3), ps=2_000_000)
           + _runs("coarse", {"numerics.dt_factor": 1.0},
                   {s: v + 0.004 for s, v in PACKING.items()}, ps=1_000_000))
    a = analyse(_spec(axes, {"numerics.dt_factor": 0.1}, tolerances=(0.001, 0.01)), pts)
    st = {g["settings"]["numerics.dt_factor"]: g["observables"][OBS] for g in a["groups"]}
    assert st[0.1]["status"] == "reference" and st[0.5]["status"] == "not resolved"
    assert st[1.0]["status"] == "resolved" and st[1.0]["difference"] == pytest.approx(0.004)
    assert "paired difference" in st[0.5]["method"] and st[0.5]["n"] == 8
    assert st[0.5]["mean"] == pytest.approx(np.mean(list(PACKING.values())), abs=1e-4)
    # within 0.001 only the not-resolved mid step (its bound |d| + t se is small); within 0.01
    # the coarse one too, the cheapest
    rec = {r["tolerance"]: r["cheapest"] for r in a["recommendations"]}
    assert rec[0.001]["settings"] == {"numerics.dt_factor": 0.5}
    assert rec[0.01]["settings"] == {"numerics.dt_factor": 1.0}
    assert rec[0.01]["cost_relative_to_reference"] == pytest.approx(0.1)
    assert a["cost_measure"] == "cost_s" and not any(g["physics_changed"] for g in a["groups"])


def test_single_runs_use_their_claimed_errors():
    pts = [dict(r, seed=None, point=None) for r in
           _runs("a", {"stiffness_number": 1e3}, {1: 0.810}, ps=1, se=0.001)
           + _runs("b", {"stiffness_number": 1e4}, {1: 0.816}, ps=3, se=0.001)
           + _runs("c", {"stiffness_number": 1e5}, {1: 0.8162}, ps=9, se=0.001)]
    spec = SweepSpec.model_validate({"name": "k", "base": "b.yaml",
                                     "axes": {"stiffness_number": [1e3, 1e4, 1e5]},
                                     "observables": [OBS]})
    st = {g["settings"]["stiffness_number"]: g["observables"][OBS] for g in analyse(spec, pts)["groups"]}
    assert st[1e5]["status"] == "reference"                          # the costliest
    assert st[1e3]["status"] == "resolved" and st[1e4]["status"] == "not resolved"
    assert st[1e4]["stderr_difference"] == pytest.approx(np.hypot(0.001, 0.001))
    assert "single runs" in st[1e4]["method"]


def test_physics_changed_is_labelled_and_never_cheaper_unless_within_errors():
    """Two cheaper settings change the physics: one moves the observable (resolved) and is
    neither on the front nor recommended however cheap; one agrees within errors and is
    recommended, labelled so. A same-physics setting is recommended where the first was not."""
    axes = {"material.rotation": [True, False], "numerics.dt_factor": [0.1, 0.2]}
    pts = (_runs("full", {"material.rotation": True, "numerics.dt_factor": 0.1}, PACKING, ps=4_000_000)
           + _runs("step", {"material.rotation": True, "numerics.dt_factor": 0.2},
                   _noisy(2e-4, 1e-4, 4), ps=2_000_000)
           + _runs("norot", {"material.rotation": False, "numerics.dt_factor": 0.1},
                   {s: v - 0.003 for s, v in PACKING.items()}, ps=4_000_000, ns=10.0))
    spec = _spec(axes, {"material.rotation": True, "numerics.dt_factor": 0.1}, tolerances=(0.005,))
    a = analyse(spec, pts)
    g = {x["case"]: x for x in a["groups"]}
    assert g["norot"]["physics_changed"] and g["norot"]["changed_physics"] == ["material.rotation"]
    assert g["norot"]["observables"][OBS]["status"] == "resolved" and g["norot"]["differs_on"] == [OBS]
    assert not g["step"]["physics_changed"]
    front = {r["case"]: r for r in a["fronts"][OBS]}
    assert not front["norot"]["eligible"] and not front["norot"]["pareto"]
    assert front["norot"]["cost_s"] < front["step"]["cost_s"]       # cheaper, and still left out
    (rec,) = a["recommendations"]
    assert rec["cheapest"]["case"] == "step" and not rec["cheapest"]["physics_changed"]
    assert "change the physics left out" in rec["note"]
    # the same switch agreeing within errors: recommended as the cheapest, labelled
    close = _noisy(0.0, 1e-4, 5)
    agree = [dict(r, observables={OBS: {"value": close[r["seed"]], "stderr": 1e-3}})
             if r["point"] == "norot" else r for r in pts]
    (rec,) = analyse(spec, agree)["recommendations"]
    assert rec["cheapest"]["case"] == "norot" and rec["cheapest"]["physics_changed"]
    assert rec["cheapest"]["status"] == "not resolved" and rec["cheapest"]["differs_on"] == []
    from harness.report.sweep_report import physics_label

    assert physics_label(rec["cheapest"]) == "physics changed; agrees within errors"


def test_front_over_settings_uses_cost_and_error_bound():
    """Cost = particle-steps x ns: the fast flavour (same steps, fewer ns) dominates the exact
    one at equal error; a costlier but less accurate setting is off the front."""
    axes = {"numerics.dt_factor": [0.1, 0.4], "numerics.variant": ["exact", "fast"]}
    s = lambda d, v: {"numerics.dt_factor": d, "numerics.variant": v}  # noqa: E731
    pts = (_runs("ref", s(0.1, "exact"), PACKING, ps=4_000_000, ns=40.0)
           + _runs("fast", s(0.1, "fast"), {k: v + 1e-5 for k, v in PACKING.items()}, ps=4_000_000, ns=30.0)
           + _runs("big", s(0.4, "exact"), {k: v + 0.002 for k, v in PACKING.items()}, ps=1_000_000, ns=40.0)
           + _runs("bigfast", s(0.4, "fast"), {k: v + 0.003 for k, v in PACKING.items()},
                   ps=1_000_000, ns=45.0))
    a = analyse(_spec(axes, s(0.1, "exact")), pts)
    front = {r["case"]: r for r in a["fronts"][OBS]}
    assert front["fast"]["cost_s"] == pytest.approx(0.12) and front["ref"]["cost_s"] == pytest.approx(0.16)
    assert front["fast"]["pareto"] and front["big"]["pareto"]
    assert not front["bigfast"]["pareto"]             # costlier than 'big' and further off
    assert front["ref"]["pareto"]                     # error bound 0: nothing is more accurate


# -------------------------------------------------------------------------------- finite size
def test_finite_size_fit_recovers_a_known_limit_and_says_no_trend_when_flat():
    sizes = [250, 500, 1000, 2000, 4000, 8000]
    se = [0.002 * (1000 / n) ** 0.5 for n in sizes]
    rng = np.random.default_rng(3)
    a_true, b_true = 0.82, -0.3
    vals = [a_true + b_true * n ** -0.5 + s * rng.standard_normal() for n, s in zip(sizes, se)]
    r = fit(sizes, vals, se)
    assert r["status"] == "extrapolated" and abs(r["limit"] - a_true) < 3 * r["limit_stderr"]
    assert r["dof"] == 4 and r["p_value"] > 0.01 and r["b"] < 0
    n_min = smallest_size(r, sizes, vals, se, 0.01)
    assert n_min is not None and n_min >= 500
    assert smallest_size(r, sizes, vals, se, 1e-6) is None          # even N = 8000 is not
    flat_rng = np.random.default_rng(100)
    flat = [0.82 + s * flat_rng.standard_normal() for s in se]
    r = fit(sizes, flat, se)
    assert r["status"] == "no trend" and r["limit"] == pytest.approx(r["weighted_mean"])
    assert smallest_size(r, sizes, flat, se, 0.05) == 250
    curved = [0.82 + 50.0 / n for n in sizes]                         # 1/N, not 1/sqrt(N)
    assert fit(sizes, curved, [1e-4] * 6)["status"] == "poor fit"
    assert fit(sizes, curved, [1e-4] * 6)["limit"] is None
    assert fit(sizes[:2], vals[:2], se[:2])["status"] == "too few sizes"


# ---------------------------------------------------------------------------- sweep files
def _sweep_text(**override) -> str:
    text = ("name: bad\nbase: " + str(ROOT / "cases" / "ci_small.yaml") + "\nengines: [reference]\n"
            "axes:\n  packing.n_particles: [120]\n  numerics.variant: [exact, fast]\n"
            "ensemble: {n_seeds: 2}\nobservables: [solid_fraction]\n")
    for old, new in override.items():
        text = text.replace(old, new)
    return text


@pytest.mark.parametrize("change, where, needle", [
    ({"  numerics.variant: [exact, fast]\n": "  numerics.variant: [exact, fast]\n  packing.seed: [1, 2]\n"},
     (7, "axes.packing.seed"), "remove this axis or the ensemble section"),
    ({"ensemble: {n_seeds: 2}\n": "ensemble: {n_seeds: 1}\n"}, (7, "ensemble.n_seeds"), ">= 2"),
    ({"ensemble: {n_seeds: 2}\n": "ensemble: {seeds: [3, 3]}\n"}, (7, "ensemble.seeds"), "listed twice"),
    ({"observables: [solid_fraction]\n": "observables: [solid_fraction]\nreference: {numerics.dt_factor: 0.1}\n"},
     (9, "reference.numerics.dt_factor"), "not an axis of this sweep"),
    ({"observables: [solid_fraction]\n": "observables: [solid_fraction]\nreference: {numerics.variant: slow}\n"},
     (9, "reference"), "no point of the grid"),
    ({"observables: [solid_fraction]\n": "observables: [solid_fraction]\nphysics_axes: [material.rotation]\n"},
     (9, "physics_axes[0]"), "not an axis"),
    ({"engines: [reference]\n": "engines: [reference]\ncombine: zip\n"}, (4, "combine"), "equal length"),
])
def test_bad_sweep_files_give_one_line_naming_file_field_and_fix(tmp_path, change, where, needle):
    p = tmp_path / "bad.yaml"
    p.write_text(_sweep_text(**change))
    with pytest.raises(CaseError) as info:
        load_sweep(p)
    first = info.value.problems[0]
    assert (first.line, first.path) == where and needle in first.message
    assert str(first).startswith(f"{p}:{where[0]}: {where[1]}: ") and "\n" not in str(first)


def test_harness_validate_checks_sweep_files(tmp_path, capsys):
    from harness import cli

    bad = tmp_path / "bad.yaml"
    bad.write_text(_sweep_text(**{"ensemble: {n_seeds: 2}\n": "ensemble: {n_seeds: 1}\n"}))
    good = ROOT / "cases" / "sweeps" / "physics.yaml"
    assert cli.main(["validate", str(good), str(bad)]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "ok sweep physics (24 runs)"
    assert out[1].startswith(f"{bad}:7: ensemble.n_seeds: ") and len(out) == 2


def test_shipped_knob_sweeps_validate_and_estimate():
    from harness.sweep import estimate

    expect = {"time_step": (320, 16), "time_step_slow": (160, 8), "system_size": (48, 8),
              "physics": (24, 8)}
    for name, (runs, seeds) in expect.items():
        spec, base = load_sweep(ROOT / "cases" / "sweeps" / f"{name}.yaml")
        assert len(spec.ensemble.seed_list(0)) == seeds
        e = estimate(spec, base)
        assert e["n_runs"] == runs and e["stepping_s"]["reference"] > 0
    # from 0.02 past the linear bound up to (not beyond) the measured one, friction and rotation
    # on, no damping (reports/stability.json)
    stability = json.loads((ROOT / "reports" / "stability.json").read_text())
    measured = next(r["critical"] for r in stability["critical_dt"]
                    if r["rotation_and_friction"] and r["damping"] == 0.0)
    for name in ("time_step", "time_step_slow"):
        spec, _ = load_sweep(ROOT / "cases" / "sweeps" / f"{name}.yaml")
        values = spec.axes["numerics.dt_factor"]
        assert len(values) >= 5 and min(values) == 0.02
        assert 2.0 / 3.0 ** 0.5 < max(values) < measured   # past the linear bound 1.1547


def test_version_1_sweep_files_read_as_version_2():
    from harness.models import SWEEP_SCHEMA, load_result

    d = load_result(ROOT / "reports" / "sweeps" / "friction" / "sweep.json", "sweep")
    assert SWEEP_SCHEMA == "harness.sweep/2" and d["schema"] == SWEEP_SCHEMA
    assert d.get("ensemble") is None and d["analysis"].get("groups") is None


# ---------------------------------------------------------------------------- README table
def _fake_sweep(tmp_path, name="time_step"):
    from harness.sweep_analysis import analyse as run_analysis

    axes = {"numerics.dt_factor": [0.1, 0.4]}
    pts = (_runs("ref", {"numerics.dt_factor": 0.1}, PACKING, ps=4_000_000)
           + _runs("big", {"numerics.dt_factor": 0.4}, {k: v + 1e-5 for k, v in PACKING.items()},
                   ps=1_000_000))
    spec = _spec(axes, {"numerics.dt_factor": 0.1}, tolerances=(0.001, 0.01))
    result = {"schema": "harness.sweep/2", "name": name, "description": "", "base": "b.yaml",
              "axes": axes, "observables": [OBS], "ensemble": {"seeds": list(range(1, 9)), "level": 0.01},
              "points": pts, "wall_time_s": 1.0, "scheduler": "local pool (1 workers)",
              "analysis": run_analysis(spec, pts)}
    d = tmp_path / "sweeps" / name
    d.mkdir(parents=True)
    (d / "sweep.json").write_text(json.dumps(result))
    return tmp_path / "sweeps"


def test_readme_table_is_written_between_markers_and_idempotent(tmp_path, capsys):
    from harness.knobs_table import TABLE_END, TABLE_START, main

    sweeps = _fake_sweep(tmp_path)
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\nbefore\n\n{TABLE_START}\nold\n{TABLE_END}\n\nafter\n")
    assert main([str(sweeps), "--readme", str(readme)]) == 0
    first = readme.read_text()
    assert first.startswith("# x\n\nbefore\n\n") and first.endswith(f"{TABLE_END}\n\nafter\n")
    assert "| `solid_fraction` | 0.001 | dt_factor = 0.4: cost x0.25, error <= " in first
    assert "* `time_step`: reference dt_factor = 0.1, 8 packings, 16 runs" in first
    assert "old" not in first
    assert main([str(sweeps), "--readme", str(readme)]) == 0
    assert readme.read_text() == first
    err = capsys.readouterr().err
    assert "time_step_slow/sweep.json: not run yet, left out (run `harness sweep " in err


@pytest.mark.parametrize("what", ["no markers", "no readme", "no sweep", "bad sweep", "no dir"])
def test_readme_table_bad_input_is_one_line_naming_file_and_fix(tmp_path, capsys, what):
    from harness.knobs_table import main

    sweeps = _fake_sweep(tmp_path)
    readme = tmp_path / "README.md"
    readme.write_text("# no markers here\n")
    args = [str(sweeps), "--readme", str(readme), "--sweeps", "time_step"]
    if what == "no readme":
        args[2] = str(tmp_path / "MISSING.md")
    elif what == "no sweep":
        args.append("physics")
    elif what == "bad sweep":
        (sweeps / "time_step" / "sweep.json").write_text(json.dumps({"schema": "harness.sweep/2"}))
    elif what == "no dir":
        args[0] = str(tmp_path / "nowhere")
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    named, fix = {"no markers": (str(readme), "add them where the table goes"),
                  "no readme": ("MISSING.md", "give the README"),
                  "no sweep": (str(sweeps / "physics" / "sweep.json"),
                               "run `harness sweep cases/sweeps/physics.yaml"),
                  "bad sweep": (str(sweeps / "time_step" / "sweep.json"), "fix: rerun `harness sweep`"),
                  "no dir": ("nowhere", "give the folder")}[what]
    assert named in err and fix in err
    assert readme.read_text() == "# no markers here\n"


# --------------------------------------------------------------------- through the engine
TINY = """\
name: knobs_tiny
base: {base}
engines: [reference]
combine: zip
axes:
  packing.n_particles: [120, 120, 120]
  protocol.shear.strain: [0.2, 0.2, 0.2]
  numerics.variant: [exact, fast, exact]
  material.rotation: [true, true, false]
ensemble: {{n_seeds: 3, first_seed: 11}}
observables: [solid_fraction, coordination, friction_coefficient]
reference: {{numerics.variant: exact, material.rotation: true}}
tolerances:
  solid_fraction: [0.005, 0.05]
  coordination: [0.3, 1.0]
  friction_coefficient: [0.05, 0.2]
"""


def test_tiny_sweep_over_packings_flavours_and_rotation(tmp_path):
    """Three settings x three packings on the real engine: exact against fast (the same physics,
    other rounding) is never resolved; no rotation is labelled physics changed and recommended
    only where it agrees within errors; the compute is stated; a rerun is all cache hits with
    the same values, also on a dask cluster."""
    path = tmp_path / "knobs_tiny.yaml"
    path.write_text(TINY.format(base=ROOT / "cases" / "ci_small.yaml"))
    out = tmp_path / "out"
    result = run_sweep(path, out, workers=1, log=lambda *a: None)
    assert len(result["points"]) == 9 and not any("error" in p for p in result["points"])
    assert sorted({p["seed"] for p in result["points"]}) == [11, 12, 13]
    assert all(p["case"] == f"{p['point']}-s{p['seed']}" for p in result["points"])
    a = result["analysis"]
    g = {(x["settings"]["numerics.variant"], x["settings"]["material.rotation"]): x for x in a["groups"]}
    fast, norot = g[("fast", True)], g[("exact", False)]
    for obs, d in fast["observables"].items():
        assert d["status"] == "not resolved", (obs, d)
        assert abs(d["difference"]) <= d["t_crit"] * d["stderr_difference"]
        assert d["method"].startswith("paired difference") and d["n"] == 3
    assert not fast["physics_changed"] and norot["changed_physics"] == ["material.rotation"]
    for rec in a["recommendations"]:
        c = rec["cheapest"]
        if c is not None and c["physics_changed"]:
            assert norot["observables"][rec["observable"]]["status"] == "not resolved"
    for rows in a["fronts"].values():
        for r in rows:
            assert not (r["physics_changed"] and r["pareto"] and r["status"] != "not resolved")
    c = result["compute"]
    assert c["runs"] == 9 and c["reused"] == 0 and c["particle_steps"] == sum(
        p["particle_steps"] for p in result["points"]) and c["core_hours"] > 0
    sweep_dir = out / "sweeps" / "knobs_tiny"
    saved = json.loads((sweep_dir / "sweep.json").read_text())
    assert saved["schema"] == "harness.sweep/2" and saved["ensemble"]["n_seeds"] == 3
    page = (sweep_dir / "report.html").read_text()
    assert "id='sweep-settings'" in page and "physics changed" in page and "id='sweep-compute'" in page
    assert ",seed," in (sweep_dir / "sweep.csv").read_text().splitlines()[0]

    def values(res):
        return sorted((p["case"], json.dumps(p["observables"], sort_keys=True)) for p in res["points"])

    again = run_sweep(path, out, workers=1, log=lambda *a: None)
    assert all(p["cached"] for p in again["points"]) and values(again) == values(result)
    assert again["compute"]["reused"] == 9
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = run_sweep(path, out, scheduler=cluster.scheduler_address, log=lambda *a: None)
    assert all(p["cached"] for p in remote["points"]) and values(remote) == values(result)


def test_tiny_size_sweep_gets_a_finite_size_section(tmp_path):
    text = TINY.format(base=ROOT / "cases" / "ci_small.yaml").replace("combine: zip\n", "")
    text = text.split("axes:")[0] + (
        "axes:\n  packing.n_particles: [100, 140, 200]\n  protocol.shear.strain: [0.2]\n"
        "ensemble: {n_seeds: 2, first_seed: 21}\nobservables: [solid_fraction, coordination]\n")
    path = tmp_path / "knobs_tiny.yaml"
    path.write_text(text)
    result = run_sweep(path, tmp_path / "out", workers=1, log=lambda *a: None)
    fits = {f["observable"]: f for f in result["analysis"]["finite_size"]}
    assert set(fits) == {"solid_fraction", "coordination"}
    for f in fits.values():
        assert f["sizes"] == [100, 140, 200] and f["n_sizes"] <= 3
        assert f["status"] in ("too few sizes", "poor fit", "no trend", "extrapolated")
        assert (f["limit"] is None) == (f["status"] in ("too few sizes", "poor fit"))
        assert [s["tolerance"] for s in f["smallest_size"]]
    assert result["analysis"]["reference_point"]["settings"]["packing.n_particles"] == 200
    page = (tmp_path / "out" / "sweeps" / "knobs_tiny" / "report.html").read_text()
    assert "id='sweep-finite-size'" in page


# ------------------------------------------------------------------ all knobs of a family
def _family_sweep(tmp_path, name, axis, settings, ref, context, *, case_hash="h1"):
    """A sweep over ``axis`` (value -> (offset from the reference, particle-steps)) with the
    packings of PACKING shifted by each offset, and a recorded context."""
    from harness.sweep_analysis import analyse as run_analysis

    pts = []
    for k, (value, (offset, ps)) in enumerate(settings.items()):
        pts += _runs(f"{name}{k}", {axis: value}, _noisy(offset, 1e-5, 10 + k), ps=ps)
    spec = _spec({axis: list(settings)}, {axis: ref}, tolerances=(0.0015, 0.0035, 0.01))
    result = {"schema": "harness.sweep/2", "name": name, "description": "", "base": "b.yaml",
              "axes": {axis: list(settings)}, "observables": [OBS],
              "ensemble": {"seeds": list(range(1, 9)), "level": 0.01}, "points": pts,
              "wall_time_s": 1.0, "scheduler": "local pool (1 workers)",
              "context": {"case_hash": case_hash, "settings": {axis: context}},
              "analysis": run_analysis(spec, pts)}
    d = tmp_path / "sweeps" / name
    d.mkdir(parents=True, exist_ok=True)
    (d / "sweep.json").write_text(json.dumps(result))
    return result


def _family(tmp_path):
    a = _family_sweep(tmp_path, "time_step_slow", "numerics.dt_factor",
                      {0.05: (0.0, 8_000_000), 0.1: (0.001, 4_000_000), 0.4: (0.004, 1_000_000)},
                      0.05, 0.1)
    b = _family_sweep(tmp_path, "system_size", "packing.n_particles",
                      {500: (0.007, 2_000_000), 1000: (0.002, 4_000_000), 4000: (0.0, 16_000_000)},
                      4000, 1000)
    return a, b


def test_family_front_adds_the_context_bound_of_every_other_knob(tmp_path):
    """Two sweeps about one context (dt_factor 0.1, N = 1000) with known offsets: every row's
    combined bound is its own bound plus the other sweep's context bound, the context is listed
    once, the front and the cheapest setting per tolerance follow the combined bounds, and a
    sweep of another context or without one is not combined."""
    from harness.knobs_front import context_group, families, family_fronts

    a, b = _family(tmp_path)
    other = _family_sweep(tmp_path, "physics", "material.rotation", {True: (0.0, 4_000_000),
                                                                     False: (0.01, 3_000_000)},
                          True, True, case_hash="h2")
    old = dict(b, name="zz_old", context=None)
    fams = families([b, other, a, old])
    assert [[s["name"] for s in f["members"]] for f in fams] == [["system_size", "time_step_slow"]]
    fam = family_fronts(fams[0])
    assert fam["context"] == {"packing.n_particles": 1000, "numerics.dt_factor": 0.1}
    assert fam["reference"] == {"packing.n_particles": 4000, "numerics.dt_factor": 0.05}
    f = fam["fronts"][OBS]
    ctx_a = context_group(a)["observables"][OBS]["error_bound"]
    ctx_b = context_group(b)["observables"][OBS]["error_bound"]
    assert abs(ctx_a - 0.001) < 5e-4 and abs(ctx_b - 0.002) < 5e-4
    rows = {(r["sweep"], json.dumps(r["knobs"])): r for r in f["rows"]}
    assert len(f["rows"]) == 5 and sum(r["context"] for r in f["rows"]) == 1
    for (sweep, _), r in rows.items():
        other_bound = ctx_a if sweep == "system_size" else ctx_b
        assert r["error_bound"] == pytest.approx(r["own_error_bound"] + other_bound, rel=1e-12)
    pareto = {k for k, r in rows.items() if r["pareto"]}
    assert ("system_size", '{"packing.n_particles": 500}') not in pareto  # dearer, no better
    assert ("time_step_slow", '{"numerics.dt_factor": 0.4}') in pareto
    best = {r["tolerance"]: r["cheapest"] for r in f["recommendations"]}
    assert best[0.01]["knobs"] == {"numerics.dt_factor": 0.4}
    assert best[0.0035]["context"]
    assert best[0.0015]["knobs"] == {"packing.n_particles": 4000}
    rec = next(r for r in f["recommendations"] if r["tolerance"] == 0.01)
    assert rec["cost_relative_to_context"] == pytest.approx(0.25)


def test_knobs_page_and_readme_column_from_a_family(tmp_path):
    """`harness report` writes sweeps/knobs.html for a family (its table and one front per
    observable); the README table gets one column for it; without a family no page is written."""
    from harness.cli import main as cli
    from harness.knobs_table import readme_table
    from harness.models import load_result

    _family(tmp_path)
    assert cli(["report", str(tmp_path)]) == 0
    page = (tmp_path / "sweeps" / "knobs.html").read_text()
    assert "id='knobs-cheapest'" in page and "knobs-front-h1-solid_fraction" in page
    assert "triangle inequality" in page
    sweeps = [load_result(tmp_path / "sweeps" / n / "sweep.json", "sweep")
              for n in ("time_step_slow", "system_size")]
    table = readme_table(sweeps)
    head = table.splitlines()[0]
    assert head.endswith("| all knobs of system_size + time_step_slow |")
    line = next(x for x in table.splitlines() if x.startswith(f"| `{OBS}` | 0.01 |"))
    assert line.split(" | ")[-1].startswith("dt_factor = 0.4 (`time_step_slow`): cost x0.25 of the context")
    lone = tmp_path / "lone"
    _family_sweep(lone, "time_step", "numerics.dt_factor", {0.05: (0.0, 2), 0.1: (0.001, 1)}, 0.05, 0.1)
    assert cli(["report", str(lone)]) == 0 and not (lone / "sweeps" / "knobs.html").exists()


def test_sweep_context_is_shared_by_the_knob_sweeps_about_one_setting(tmp_path):
    """The slow time-step, size and physics sweeps turn their knobs about the demo at I = 1e-3
    (one context hash, whose settings name a point of each grid); the demo-rate time-step sweep
    has another; a default written out as a one-valued axis hashes as the default left implicit,
    and so does a thread count (the threaded step is bitwise the serial one)."""
    from harness.sweep import grid, load_sweep, sweep_context

    ctx = {n: sweep_context(*load_sweep(ROOT / "cases" / "sweeps" / f"{n}.yaml"))
           for n in ("time_step", "time_step_slow", "system_size", "physics")}
    assert len({ctx[n]["case_hash"] for n in ("time_step_slow", "system_size", "physics")}) == 1
    assert ctx["time_step"]["case_hash"] != ctx["physics"]["case_hash"]
    assert ctx["system_size"]["settings"] == {"packing.n_particles": 1000}
    assert ctx["time_step_slow"]["settings"] == {"numerics.dt_factor": 0.1, "numerics.variant": "exact"}
    for n, c in ctx.items():
        spec, _ = load_sweep(ROOT / "cases" / "sweeps" / f"{n}.yaml")
        assert any(all(p[k] == v for k, v in c["settings"].items()) for p in grid(spec)), n
    text = (ROOT / "cases" / "sweeps" / "system_size.yaml").read_text().replace(
        "base: ../demo.yaml", f"base: {ROOT / 'cases' / 'demo.yaml'}")
    plain, explicit = tmp_path / "plain.yaml", tmp_path / "explicit.yaml"
    plain.write_text(text)
    explicit.write_text(text.replace("  protocol.shear.inertial_number: [1.0e-3]\n",
                                     "  protocol.shear.inertial_number: [1.0e-3]\n"
                                     "  numerics.variant: [exact]\n  numerics.threads: [2]\n"))
    assert sweep_context(*load_sweep(explicit)) == sweep_context(*load_sweep(plain))
    # a sweep over packings only turns no knob: no context point, never a family member
    seeds = sweep_context(*load_sweep(ROOT / "cases" / "sweeps" / "seeds_slow.yaml"))
    assert seeds == {"case_hash": ctx["physics"]["case_hash"], "settings": {}}


def test_readme_knobs_table_is_generated_from_the_committed_sweeps():
    """The README block is what the generator makes of reports/sweeps now (a stale table, or one
    pasted by hand, fails here)."""
    from harness.knobs_table import TABLE_END, TABLE_START, load_sweeps, readme_table

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert TABLE_START in text and TABLE_END in text, "README.md lacks the knobs-table markers"
    block = text[text.index(TABLE_START) + len(TABLE_START):text.index(TABLE_END)].strip()
    assert block == readme_table(load_sweeps(ROOT / "reports" / "sweeps")).strip(), \
        "README's knobs table is stale: run python -m harness.knobs_table reports/sweeps --readme README.md"


def test_granting_beyond_linear_bound_renames_no_point(tmp_path):
    """The time-step sweeps grant numerics.beyond_linear_bound to every point (steps 1.3 and 1.5);
    the points below the bound keep the names they had without it, so their runs are reused."""
    from harness.sweep import planned_runs

    path = ROOT / "cases" / "sweeps" / "time_step.yaml"
    spec, base = load_sweep(path)
    assert spec.axes["numerics.beyond_linear_bound"] == [True] and max(spec.axes["numerics.dt_factor"]) > 1.155
    text = path.read_text().replace("  numerics.beyond_linear_bound: [true]\n", "").replace(
        ", 1.3, 1.5]", "]").replace("base: ../demo.yaml", f"base: {ROOT / 'cases' / 'demo.yaml'}")
    bare = tmp_path / "time_step_bare.yaml"
    bare.write_text(text)
    spec0, base0 = load_sweep(bare)
    granted = {r["point"] for r in planned_runs(spec, base, Path("."))}
    without = {r["point"] for r in planned_runs(spec0, base0, Path("."))}
    assert len(without) == 16 and without < granted
    # and each run's case hash (what a cached summary is matched on) is the one it had

    def hashes(s, b):
        return {r["task"][1]: parse_case(r["task"][0], r["task"][1]).hash
                for r in planned_runs(s, b, Path("."))}

    old, new = hashes(spec0, base0), hashes(spec, base)
    assert len(old) == 256 and all(new[name] == h for name, h in old.items())
