"""HTML reports (harness.report) from files only: real analytic runs, synthetic summaries with
every curve, and summaries with missing pieces; escaping; the index.

The helpers ``synthetic_results`` and ``missing_results`` build result folders without running an
engine (summaries from synthetic trajectories through the real analysis); the browser test reuses
them.
"""
from __future__ import annotations

import html
import json
import re
from pathlib import Path

import numpy as np
import pytest

from harness.atomic import write_json_atomic
from harness.caseio import load_case, parse_case
from harness.report import (FIGURE_IDS, read_bench, write_case_report, write_reports)

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = "<script>alert(1)</script>"
SYNTHETIC = "synthetic_full"
MISSING = "synthetic_missing"


# ---------------------------------------------------------------------------------- helpers
def _escaped_case_text(src: Path, name: str) -> str:
    """``src`` renamed to ``name`` with a description holding HTML."""
    text = src.read_text()
    text = re.sub(r"(?m)^name: .*$", f"name: {name}", text, count=1)
    text = re.sub(r"(?ms)^description: >\n(  .*?\n)+",
                  f'description: \'Has HTML: {SCRIPT} & <b>bold</b> "quoted"\'\n', text, count=1)
    assert SCRIPT in text
    return text


def _synthetic_summary(tmp: Path, engine: str, case: str, seed: int) -> dict:
    """A summary of a synthetic random-walk trajectory, through the real analysis; the
    trajectory is deleted afterwards (the report must work from JSON alone)."""
    from harness.case import Analysis
    from harness.observables.synthetic import contacts_from_pairs, write_synthetic
    from harness.summary import _clean, analyse_trajectory
    from harness.trajectory import Trajectory

    rng = np.random.default_rng(seed)
    n, frames = 160, 161
    pairs = np.stack([rng.integers(0, n, 2 * n), rng.integers(0, n, 2 * n)], axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    radius = rng.uniform(0.25, 0.75, n)
    radius *= 0.5 / radius.mean()
    path = write_synthetic(
        tmp / f"{engine}.h5", radius=radius, s0=rng.uniform(size=(n, 2)), l0=16.0, h0=16.0,
        n_frames=frames, interval=0.01, tilt0=0.1,
        increments=lambda k: 0.02 * rng.laplace(size=(n, 2)),
        contacts=lambda k, x, c: contacts_from_pairs(pairs) if k % 2 == 0 else None,
        fluctuation=lambda k, x, c: rng.normal(size=x.shape), engine=engine)
    with Trajectory(path) as traj:
        body = analyse_trajectory(traj, Analysis(steady_state_strain=0.0, tau_max=0.8, n_tau=10))
    path.unlink()
    return _clean({"schema": "harness.summary/1", "case": case, "engine": engine,
                   "engine_version": f"{engine} 0.0-test", "n_particles": n, "steps": 1600,
                   "strain": 1.6, "wall_time_s": 1.5, "ns_per_particle_step": 123.4,
                   "case_hash": "0" * 64, "run_extra": {"threads": 1}, **body})


def _check(obs, engine, against, value, expected, status, **extra):
    d = {"observable": obs, "engine": engine, "against": against, "value": value,
         "expected": expected, "tolerance": "k=3 x sqrt(se_ref^2 + se_yade^2) + 0",
         "passed": status == "pass", "status": status}
    d.update(extra)
    return d


def synthetic_results(out: Path, work: Path) -> Path:
    """``out/synthetic_full``: both engines' summaries (no trajectories), a comparison with a
    pass, a fail and a not-computed check, a divergence file, a case.yaml whose description holds
    HTML, and ``out/bench.json``. Returns the case folder."""
    case_dir = out / SYNTHETIC
    text = _escaped_case_text(ROOT / "cases" / "ci_small.yaml", SYNTHETIC)
    h = parse_case(text).hash
    (case_dir).mkdir(parents=True, exist_ok=True)
    (case_dir / "case.yaml").write_text(text)
    work.mkdir(parents=True, exist_ok=True)
    for i, engine in enumerate(("reference", "yade")):
        s = _synthetic_summary(work, engine, SYNTHETIC, seed=11 + i)
        s["case_hash"] = h
        write_json_atomic(case_dir / engine / "summary.json", s)
    checks = [
        _check("solid_fraction", "reference", "yade", 0.8126, 0.8155, "pass", stderr=0.0012,
               expected_stderr=0.0011, tolerance_value=0.0049),
        _check("coordination", "reference", "yade", 2.4, 3.1, "fail", stderr=0.02,
               expected_stderr=0.02, tolerance_value=0.085),
        _check("spectral_exponent", "yade", "paper", None, 1.24, "not computed",
               reason="fewer than 3 log-k bins <in range>", source="The exponent is beta ~ 1.24"),
    ]
    write_json_atomic(case_dir / "comparison.json", {
        "schema": "harness.comparison/1", "case": SYNTHETIC, "case_hash": h, "tier": "ci",
        "engines": ["reference", "yade"], "reused": {"reference": False, "yade": True},
        "passed": False, "checks": checks, "n_checks": 3, "n_failed": 1, "n_not_computed": 1})
    rng = np.random.default_rng(3)
    runs = []
    for lam in (0.2, 0.0):
        grow = np.concatenate([[0.0], 1e-16 * np.exp(np.linspace(0, 30, 3000) + 0.3 * rng.normal(size=3000))])
        runs.append({"damping": lam, "compaction_steps": 50, "shear_rate": 0.25,
                     "flips_reference": [120], "flips_yade": [120],
                     "reference_vs_yade": {"dx_over_dmin": grow.tolist(), "steps": 3000,
                                           "first_contact_mismatch_step": 2500},
                     "yade_vs_yade_verlet0": {"dx_over_dmin": (0.5 * grow).tolist(), "steps": 3000,
                                              "first_contact_mismatch_step": None},
                     "wall_time_s": {"reference": 1.0, "yade": 4.0}})
    write_json_atomic(case_dir / "divergence.json", {"schema": "harness.divergence/1",
                                                     "case": SYNTHETIC, "runs": runs})
    write_json_atomic(out / "bench.json", [
        {"case": SYNTHETIC, "engine": "reference", "n_particles": 1000, "threads": 1,
         "ns_per_particle_step": 85.25, "note": "<i>serial</i>"},
        {"case": SYNTHETIC, "engine": "yade", "n_particles": 1000, "threads": 1,
         "ns_per_particle_step": 610.0, "note": None}])
    return case_dir


def missing_results(out: Path) -> Path:
    """``out/synthetic_missing``: one engine whose summary lacks almost every curve, a
    comparison with a single not-computed check, no case text anywhere (both files still
    carry every key their models require: harness.models)."""
    case_dir = out / MISSING
    write_json_atomic(case_dir / "reference" / "summary.json", {
        "schema": "harness.summary/1", "case": MISSING, "engine": "reference",
        "engine_version": "reference test", "n_particles": 10, "steps": 5, "strain": 0.0,
        "wall_time_s": 0.1, "ns_per_particle_step": 9.0,
        "analysis": {"units": {"length": "mean diameter D"}, "mean_diameter": 1.0,
                     "steady_state": {"reason": "no shear-phase frames"}, "errors": {},
                     "nonaffine_source": None, "spectrum_source": None, "settings": {}},
        "observables": {"flatness": {"tau": [], "x": [], "y": [],
                                     "reason": "no shear-phase frames <phase 2>"}},
        "curves": {"pdf": {"short": {"reason": "window None not available", "tau": None}},
                   "snapshot": {"reason": "fewer than 2 steady-state frames"}},
        "notes": ["steady state: no shear-phase frames"]})
    write_json_atomic(case_dir / "comparison.json", {
        "schema": "harness.comparison/1", "case": MISSING, "case_hash": "0" * 64, "tier": "ci",
        "engines": ["reference"], "reused": {"reference": False}, "passed": False,
        "n_checks": 1, "n_failed": 0, "n_not_computed": 1,
        "checks": [{"observable": "flatness_long", "engine": "reference", "against": "paper",
                    "value": None, "expected": 0.0, "tolerance": "+-0.5: wide", "passed": False,
                    "status": "not computed", "reason": "no shear-phase frames"}]})
    return case_dir


def figures_of(page: str) -> dict:
    """figure id -> 'ok' | 'missing' (from the data-status attribute)."""
    return dict(re.findall(r'<figure class="fig[^"]*" id="([^"]+)" data-status="(ok|missing)"', page))


def rows_with(page: str, text: str) -> list[str]:
    return [r for r in re.findall(r"<tr>.*?</tr>", page, flags=re.S) if text in r]


# --------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def analytic_out(tmp_path_factory):
    """Real reference-engine runs of an analytic case and of a copy whose description holds HTML."""
    from harness.compare import compare_case

    out = tmp_path_factory.mktemp("reports")
    copy = tmp_path_factory.mktemp("cases") / "analytic_escape.yaml"
    copy.write_text(_escaped_case_text(ROOT / "cases" / "analytic_normal_impact.yaml", "analytic_escape"))
    for path in (ROOT / "cases" / "analytic_normal_impact.yaml", copy):
        res = compare_case(load_case(path), out, engines=["reference"], log=lambda *a: None)
        assert res["n_checks"] == 2
    return out


@pytest.fixture(scope="module")
def synthetic_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("synthetic")
    synthetic_results(out, tmp_path_factory.mktemp("work"))
    missing_results(out)
    assert write_reports(out) == out / "index.html"
    return out


# ------------------------------------------------------------------------------------ tests
def test_report_of_real_analytic_run(analytic_out):
    path = write_case_report(analytic_out, "analytic_normal_impact")
    assert path == analytic_out / "analytic_normal_impact" / "report.html"
    page = path.read_text()
    assert page.startswith("<!DOCTYPE html>")
    for obs in ("contact_duration", "restitution_coefficient"):
        (row,) = rows_with(page, obs)
        assert "✔ PASS" in row and "v-pass" in row
    assert 'id="overall-verdict">✔ PASS' in page
    # analytic runs have no shear phase: every paper figure is there, saying why it is empty
    status = figures_of(page)
    assert set(FIGURE_IDS) <= set(status) and all(status[i] == "missing" for i in FIGURE_IDS)
    assert "no shear-phase frames" in page and "not available" in page
    # provenance: case text (from the trajectory) with its verified hash, versions, seeds, machine
    loaded = load_case(ROOT / "cases" / "analytic_normal_impact.yaml")
    assert loaded.hash in page and "(hash verified)" in page
    assert html.escape(loaded.text.splitlines()[0]) in page
    assert "reference 0.1.0" in page and "ns per particle-step" in page
    assert "explicit bodies" in page and "CPUs" in page and "git commit" in page
    # self-contained: no external resource of any kind
    assert not re.search(r'(src|href)="(https?:)?//', page) and "<script" not in page.lower()
    assert (analytic_out / "analytic_normal_impact" / "case.yaml").read_text() == loaded.text
    # a copy left by an earlier version of the case is replaced by the trajectory's text
    (analytic_out / "analytic_normal_impact" / "case.yaml").write_text("name: stale\n")
    write_case_report(analytic_out, "analytic_normal_impact")
    assert (analytic_out / "analytic_normal_impact" / "case.yaml").read_text() == loaded.text


def test_case_description_with_html_is_escaped(analytic_out):
    page = write_case_report(analytic_out, "analytic_escape").read_text()
    assert SCRIPT not in page and "<b>bold</b>" not in page
    assert html.escape(SCRIPT) in page and "&lt;b&gt;bold&lt;/b&gt;" in page
    assert "<script" not in page.lower()
    m = re.search(r'<p class="description" id="case-description">(.*?)</p>', page, re.S)
    assert m and html.escape(SCRIPT) in m.group(1)


def test_full_synthetic_report_draws_every_figure(synthetic_out):
    page = (synthetic_out / SYNTHETIC / "report.html").read_text()
    status = figures_of(page)
    assert all(status.get(i) == "ok" for i in FIGURE_IDS + ("fig-divergence", "fig-homogeneity")), status
    imgs = re.findall(r'<img src="data:image/(svg\+xml|png);base64,([A-Za-z0-9+/=]+)"', page)
    assert len(imgs) == 8 and all(len(b) > 1000 for _, b in imgs)
    # both engines are overlaid and the paper's values are drawn (legend text in the SVGs)
    import base64

    svgs = "".join(base64.b64decode(b).decode() for kind, b in imgs if kind == "svg+xml")
    assert "reference engine" in page and "YADE" in page
    assert "<svg" in svgs
    # verdict table: colour classes and texts, not computed never shown as pass
    (ok,) = rows_with(page, "solid_fraction")
    (bad,) = rows_with(page, "coordination")
    (nc,) = rows_with(page, "spectral_exponent")
    assert "✔ PASS" in ok and "v-pass" in ok and "0.8126 ± 0.0012" in ok
    assert "✘ FAIL" in bad and "v-fail" in bad
    assert "NOT COMPUTED" in nc and "v-nc" in nc and "PASS" not in nc
    assert "fewer than 3 log-k bins &lt;in range&gt;" in nc
    assert 'id="overall-verdict">✘ FAIL' in page
    # divergence table and bench table (rows of this case; HTML in a cell escaped)
    assert 'id="divergence-table"' in page and ">2500<" in page
    assert 'id="bench-table"' in page and "&lt;i&gt;serial&lt;/i&gt;" in page and "85.25" in page
    # case text from case.yaml (escaped) with its hash verified
    assert "(hash verified)" in page and html.escape(SCRIPT) in page and SCRIPT not in page
    assert "packing.seed = 2002" in page


def test_report_with_missing_pieces_says_so(synthetic_out):
    page = write_case_report(synthetic_out, MISSING).read_text()
    status = figures_of(page)
    assert all(status.get(i) == "missing" for i in FIGURE_IDS)
    assert "fig-divergence" not in status and 'id="bench-table"' in page  # DIR/bench.json shown
    assert "<img" not in page
    assert "fewer than 2 steady-state frames" in page
    assert "no shear-phase frames &lt;phase 2&gt;" in page
    assert "summary.json has no &#39;particle_path&#39; curve" in page
    (nc,) = rows_with(page, "flatness_long")
    assert "NOT COMPUTED" in nc and "PASS" not in nc
    assert "INCOMPLETE (not computed)" in page
    assert "case text not available" in page


def test_index_links_every_case_with_its_verdict(synthetic_out, analytic_out):
    page = (synthetic_out / "index.html").read_text()
    links = re.findall(r'<a href="([^"]+)">([^<]+)</a>', page)
    assert (f"{SYNTHETIC}/report.html", SYNTHETIC) in links
    assert (f"{MISSING}/report.html", MISSING) in links
    for href, _ in links:
        assert (synthetic_out / href).is_file()
    row = re.search(rf'<tr data-case="{SYNTHETIC}">(.*?)</tr>', page, re.S).group(1)
    assert "✘ FAIL" in row and re.findall(r'<td class="num">(\d+)</td>', row) == ["1", "1", "1"]
    row = re.search(rf'<tr data-case="{MISSING}">(.*?)</tr>', page, re.S).group(1)
    assert "NOT COMPUTED" in row or "INCOMPLETE" in row
    assert "1 passed" in page and "1 failed" in page and "2 not computed" in page
    assert html.escape(SCRIPT) in page and SCRIPT not in page
    # the analytic folder: two cases, both passing
    page = write_reports(analytic_out).read_text()
    for case in ("analytic_normal_impact", "analytic_escape"):
        row = re.search(rf'<tr data-case="{case}">(.*?)</tr>', page, re.S).group(1)
        assert "✔ PASS" in row and f'href="{case}/report.html"' in row


def test_rerendering_gives_the_same_bytes(synthetic_out):
    """A report drawn again from the same files is byte-identical (no date on the page, SVG ids
    from a fixed salt, no metadata in the figures): a committed report changes only with its
    inputs."""
    import base64

    pages = [synthetic_out / SYNTHETIC / "report.html", synthetic_out / MISSING / "report.html",
             synthetic_out / "index.html"]
    first = [p.read_bytes() for p in pages]
    write_reports(synthetic_out)
    assert [p.read_bytes() for p in pages] == first
    write_case_report(synthetic_out, SYNTHETIC)
    assert pages[0].read_bytes() == first[0]
    page = first[0].decode()
    svgs = [base64.b64decode(b).decode() for b in
            re.findall(r'<img src="data:image/svg\+xml;base64,([A-Za-z0-9+/=]+)"', page)]
    assert svgs and not any("<dc:date>" in s for s in svgs)
    assert not re.search(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", page)   # no time of writing


def test_write_reports_on_an_empty_folder(tmp_path):
    page = write_reports(tmp_path / "nothing").read_text()
    assert "No case results" in page


def test_bench_formats(tmp_path):
    p = tmp_path / "bench.json"
    p.write_text(json.dumps({"note": "n", "rows": [{"a": 1, "b": 2.5}, {"a": 3, "c": "x"}]}))
    b = read_bench(p)
    assert b["columns"] == ["a", "b", "c"] and b["rows"] == [[1, 2.5, None], [3, None, "x"]]
    p.write_text(json.dumps({"columns": ["engine", "ns"], "rows": [["reference", 80.0]]}))
    assert read_bench(p)["rows"] == [["reference", 80.0]]
    p.write_text(json.dumps([{"case": "a", "v": 1}, {"case": "b", "v": 2}]))
    assert read_bench(p, "b")["rows"] == [["b", 2]]
    p.write_text("{not json")
    assert "error" in read_bench(p)
    assert read_bench(tmp_path / "absent.json") is None


def test_figure_data_bounds():
    """Snapshot and path extracts stay small for big runs."""
    from harness.observables import figure_data

    class NA:
        source_used = "stored"
        mean_diameter = 1.0
        steady_state = None

        def __init__(self, f, n):
            rng = np.random.default_rng(0)
            self.frames = np.arange(f)
            self.strain = 0.001 * np.arange(f)
            walk = np.cumsum(rng.normal(size=(f, 1, 2)), axis=0) * 0.01
            self.displacement = np.broadcast_to(walk, (f, n, 2))     # a view: no 400 MB array

    class Traj:
        def __init__(self, f, n):
            rng = np.random.default_rng(1)
            self.box = np.tile(np.array([[80.0, 5.0], [0.0, 80.0]]), (f, 1, 1))
            self.strain = 0.001 * np.arange(f)
            self.radius = rng.uniform(0.25, 0.75, n)
            self._x = rng.uniform(-100, 200, size=(n, 2))

        def position(self, k):
            return self._x

    f, n = 4001, 6000
    na, traj = NA(f, n), Traj(f, n)
    snap = figure_data.snapshot(traj, na, window_frames=3)
    assert snap["n_particles"] == n and snap["n_shown"] <= figure_data.MAX_ARROWS
    assert len(snap["x"]) == len(snap["dx"]) == len(snap["particle_ids"]) == snap["n_shown"]
    H = np.array(snap["cell"])
    s = np.column_stack([snap["x"], snap["y"]]) @ np.linalg.inv(H).T
    assert s.min() >= -1e-3 and s.max() <= 1 + 1e-3            # wrapped into the cell
    assert snap["window_frames"] == 3 and snap["tau"] == pytest.approx(0.003)
    path = figure_data.particle_path(traj, na)
    assert path["n_points"] <= figure_data.MAX_PATH_POINTS and path["strain"][-1] == pytest.approx(4.0)
    assert path["x"][0] == 0 and path["y"][0] == 0
    assert len(json.dumps(snap)) < 400_000


def test_bench_json_of_harness_bench(tmp_path):
    """The object ``harness bench --json`` writes: rows, the YADE row, variants, machine."""
    p = tmp_path / "bench.json"
    p.write_text(json.dumps({
        "schema": "harness.bench/1",
        "rows": [{"engine": "reference", "n": 1000, "variant": "exact", "threads": 1,
                  "ns_per_particle_step": 90.0}],
        "machine": {"platform": "Linux-x", "cpus": 2, "python": "3.11", "processor": "x86_64"},
        "yade": {"engine": "yade", "n": 4000, "threads": 1, "ns_per_particle_step": 700.0,
                 "ratio_to_reference": 7.5},
        "reference_same_run": {"engine": "reference", "n": 4000, "threads": 1,
                               "ns_per_particle_step": 93.0},
        "variants": [{"engine": "reference", "n": 4000, "label": "no servo",
                      "ns_per_particle_step": 80.0, "relative_to_full": 0.86}],
        "startup": {"cold_compile_s": 30.0, "cached_start_s": 2.0}}))
    b = read_bench(p)
    engines = [r[b["columns"].index("engine")] for r in b["rows"]]
    assert engines == ["reference", "reference", "yade", "reference"]
    assert "ratio_to_reference" in b["columns"] and "label" in b["columns"]
    assert "2 CPUs" in b["note"] and "cold_compile_s = 30" in b["note"]
