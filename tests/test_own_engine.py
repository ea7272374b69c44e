"""A third engine through the entry point group ``granulence_harness.engines``, and ``harness analyse``.

The example package ``examples/own_engine`` (the reference engine's fast flavour driven through the
adapter interface, written as a user adapts their own code) is installed with pip into a folder of
its own, which the harness subprocesses get on PYTHONPATH: entry points are then discovered exactly
as for a package a user installs.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

from harness.engines import registry

ROOT = Path(__file__).resolve().parents[1]
NAME = "reference_fast"


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
                    str(target), str(ROOT / "examples" / "own_engine")], check=True)
    assert (target / "granulence_example_engine.py").is_file()
    return target


def _harness(site: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(ROOT), env.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, "-m", "harness", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT)


@pytest.fixture(scope="module")
def analytic_run(site, tmp_path_factory):
    out = tmp_path_factory.mktemp("own_analytic")
    r = _harness(site, "compare", str(ROOT / "cases" / "analytic_normal_impact.yaml"), "--engines",
                 "reference", NAME, "--out", str(out))
    return out, r


def test_harness_engines_lists_the_installed_adapter(site):
    r = _harness(site, "engines")
    assert r.returncode == 0, r.stderr
    names = [ln.split()[0] for ln in r.stdout.splitlines()]
    assert names == ["reference", "yade", NAME], r.stdout
    assert "entry point granulence_example_engine:ADAPTER" in r.stdout


def test_third_engine_passes_the_analytic_case(analytic_run):
    out, r = analytic_run
    assert r.returncode == 0, r.stdout + r.stderr
    comp = json.loads((out / "analytic_normal_impact" / "comparison.json").read_text())
    assert comp["engines"] == ["reference", NAME]
    mine = [c for c in comp["checks"] if c["engine"] == NAME]
    # the closed forms (contact duration, restitution) hold for the fast flavour too
    assert {c["observable"] for c in mine} == {"contact_duration", "restitution_coefficient"}
    assert all(c["status"] == "pass" for c in mine), mine
    summary = json.loads((out / "analytic_normal_impact" / NAME / "summary.json").read_text())
    assert summary["engine"] == NAME and summary["engine_version"].startswith(f"{NAME} 1.0")
    html = (out / "analytic_normal_impact" / "report.html").read_text()
    assert "reference engine, fast flavour (example adapter)" in html


def test_a_second_compare_reuses_the_third_engines_run(site, analytic_run):
    out, _ = analytic_run
    r = _harness(site, "compare", str(ROOT / "cases" / "analytic_normal_impact.yaml"), "--engines",
                 "reference", NAME, "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert f"{NAME}: reusing" in r.stdout
    comp = json.loads((out / "analytic_normal_impact" / "comparison.json").read_text())
    assert comp["reused"] == {"reference": True, NAME: True}


@pytest.mark.yade
def test_third_engine_on_ci_small_is_checked_against_the_reference(site, tmp_path):
    r = _harness(site, "compare", str(ROOT / "cases" / "ci_small.yaml"), "--engines", "reference",
                 "yade", NAME, "--out", str(tmp_path))
    assert r.returncode in (0, 1), r.stdout + r.stderr      # 1: a check failed, not an error
    comp = json.loads((tmp_path / "ci_small" / "comparison.json").read_text())
    assert comp["engines"] == ["reference", "yade", NAME]
    from harness.caseio import load_case

    wanted = [c.observable for c in load_case(ROOT / "cases" / "ci_small.yaml").case.checks.engines]
    for other in ("yade", NAME):
        got = [c["observable"] for c in comp["checks"]
               if c["engine"] == "reference" and c["against"] == other]
        assert got == wanted, (other, got)
    # one steady window for all three engines
    window = comp["steady_window"]
    assert set(window["starts"]) == {"reference", "yade", NAME}
    assert window["start_strain"] == max(window["starts"].values())
    for e in ("reference", "yade", NAME):
        s = json.loads((tmp_path / "ci_small" / e / "summary.json").read_text())
        assert s["engine"] == e and s["observables"]["solid_fraction"]["value"] > 0.7
    html = (tmp_path / "ci_small" / "report.html").read_text()
    assert "YADE dashed (red/orange)" in html and "(example adapter) dash-dot (green)" in html


def test_unknown_engine_is_one_line_naming_the_registered_ones(site):
    r = _harness(site, "run", str(ROOT / "cases" / "ci_small.yaml"), "--engine", "mycode")
    assert r.returncode == 2
    err = r.stderr.strip().splitlines()[-1]
    assert "unknown engine 'mycode'" in err and "reference, yade, reference_fast" in err, err


# ----------------------------------------------------------------- the registry without pip
def _with_entry_points(monkeypatch, tmp_path, source: str, *eps: tuple[str, str]):
    (tmp_path / "my_adapters.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("my_adapters", None)
    fake = [EntryPoint(name, value, registry.ENTRY_POINT_GROUP) for name, value in eps]
    monkeypatch.setattr(registry, "_entry_points", lambda: fake)
    registry.reload()


ADAPTERS = '''
from harness.engines.registry import EngineAdapter
def _v(loaded): return "x 1"
def _run(req): raise RuntimeError("not run in this test")
GOOD = EngineAdapter(name="good", label="Good", version=_v, run=_run)
OTHER = EngineAdapter(name="other", label="Other", version=_v, run=_run)
def make(): return EngineAdapter(name="made", label="Made", version=_v, run=_run)
NOT_AN_ADAPTER = 42
'''


@pytest.fixture()
def fresh_registry():
    yield
    registry.reload()


def test_entry_points_good_and_broken(monkeypatch, tmp_path, fresh_registry):
    _with_entry_points(monkeypatch, tmp_path, ADAPTERS,
                       ("good", "my_adapters:GOOD"), ("made", "my_adapters:make"),
                       ("wrong", "my_adapters:OTHER"), ("yade", "my_adapters:GOOD"),
                       ("missing", "no_such_module:X"), ("number", "my_adapters:NOT_AN_ADAPTER"),
                       ("Bad-Name", "my_adapters:GOOD"))
    assert registry.names() == ["reference", "yade", "good", "made"]
    assert registry.get("good").source == "entry point my_adapters:GOOD"
    assert registry.style("good")["colour"] == "green" and registry.style("made")["colour"] == "purple"
    broken = registry.broken()
    assert "must be the same" in broken["wrong"]
    assert "would replace the built-in engine 'yade'" in broken["yade"]
    assert "failed to load (ModuleNotFoundError" in broken["missing"]
    assert "gives a int, not a" in broken["number"]
    assert "the name must match" in broken["Bad-Name"]
    with pytest.raises(registry.EngineRegistryError, match="engine 'missing': entry point"):
        registry.get("missing")
    for msg in broken.values():
        assert "\n" not in msg


def test_engine_pairs_put_the_reference_first():
    assert registry.engine_pairs(["yade", "reference", "mine"]) == [("reference", "yade"),
                                                                    ("reference", "mine")]
    assert registry.engine_pairs(["yade", "mine"]) == [("yade", "mine")]
    assert registry.engine_pairs(["reference"]) == []


def test_case_engines_must_be_registered_and_distinct():
    from harness.caseio import CaseError, parse_case

    text = (ROOT / "cases" / "ci_small.yaml").read_text()
    for engines, needle in (("[reference, mycode]", "unknown engine 'mycode'"),
                            ("[reference, reference]", "an engine is listed twice")):
        bad = text.replace("engines: [reference, yade]", f"engines: {engines}")
        assert bad != text
        with pytest.raises(CaseError) as exc:
            parse_case(bad, "ci_small.yaml")
        first = str(exc.value.problems[0])
        assert first.startswith("ci_small.yaml:") and "engines" in first and needle in first, first


def test_yade_rules_apply_to_an_engine_named_on_the_command_line(tmp_path):
    """A reference-only case with poisson = 0 is valid; asking YADE to run it is refused in one
    line naming the field (YADE's ks would be 0/0)."""
    from harness.caseio import parse_case
    from harness.compare import engine_selection
    from harness.engines import EngineError

    text = (ROOT / "cases" / "analytic_oblique_sliding.yaml").read_text()
    assert "engines: [reference, yade]" in text and "poisson: 0.5" in text
    text = text.replace("engines: [reference, yade]", "engines: [reference]")
    loaded = parse_case(text.replace("poisson: 0.5", "poisson: 0.0"), "p0.yaml")
    assert engine_selection(loaded, ["reference"]) == ["reference"]
    with pytest.raises(EngineError, match=r"p0.yaml: material.poisson: YADE computes ks .*needed "
                                          r"to run yade, which the case does not list"):
        engine_selection(loaded, ["reference", "yade"])


# ------------------------------------------------------------------------- harness analyse
def test_analyse_gives_the_runs_own_summary(site, analytic_run, tmp_path):
    out, _ = analytic_run
    run_dir = out / "analytic_normal_impact" / NAME
    target = tmp_path / "again.json"
    r = _harness(site, "analyse", str(run_dir / "trajectory.h5"), "--out", str(target))
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith(f"analytic_normal_impact / {NAME} ({NAME} 1.0")
    again, first = json.loads(target.read_text()), json.loads((run_dir / "summary.json").read_text())
    for key in ("observables", "curves", "engine", "engine_version", "steps", "strain", "case_hash"):
        assert again[key] == first[key], key


def test_analyse_refuses_bad_input_in_one_line(site, analytic_run, tmp_path):
    out, _ = analytic_run
    run_dir = out / "analytic_normal_impact" / "reference"
    r = _harness(site, "analyse", str(run_dir / "trajectory.h5"))   # summary.json is there
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "summary.json exists; give --out FILE or --force" in r.stderr
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    r = _harness(site, "analyse", str(junk), "--out", str(tmp_path / "s.json"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert f"{junk}: not a readable trajectory file" in r.stderr
    assert not (tmp_path / "s.json").exists()
