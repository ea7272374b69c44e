"""Ensembles of packings: the case section and its errors, Welch checks on per-seed values,
the runs through the sweep executor, one steady window for both engines."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from harness.caseio import CaseError, load_case, parse_case
from harness.ensemble import ensemble_checks, seed_case_text, welch, with_seeds

ROOT = Path(__file__).resolve().parent.parent


def _tiny(engines=("reference",), strain=0.12, ensemble=None, **analysis) -> str:
    d = yaml.safe_load((ROOT / "cases" / "ci_small.yaml").read_text())
    d["name"] = "tiny_ens"
    d["engines"] = list(engines)
    d["packing"]["n_particles"] = 120
    d["protocol"]["shear"]["strain"] = strain
    d["analysis"] = {"tau_max": 0.02, "flatness_long_tau": 0.01, **analysis}
    d["checks"] = {"paper": [{"observable": "coordination", "band": 2.0, "reason": "tiny test"}]}
    if len(engines) == 2:
        d["checks"]["engines"] = [{"observable": "solid_fraction", "k": 3.0},
                                  {"observable": "friction_coefficient", "k": 3.0}]
    if ensemble is not None:
        d["ensemble"] = ensemble
    return yaml.safe_dump(d, sort_keys=False)


@pytest.fixture(autouse=True)
def _numba_threads_env(monkeypatch):
    """Runs executed in this process (one worker) set NUMBA_NUM_THREADS=1 like pool workers;
    restore the environment so that later tests can still start threaded runs."""
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)


# ------------------------------------------------------------------------------ case section
def test_ensemble_section_errors_name_the_line_and_field():
    text = _tiny(ensemble={"seeds": [1, 2], "n_seeds": 3})
    with pytest.raises(CaseError) as exc:
        parse_case(text, "e.yaml")
    msg = "\n".join(map(str, exc.value.problems))
    line = next(i for i, l in enumerate(text.splitlines(), 1) if l.startswith("ensemble:"))
    assert f"e.yaml:{line}" in msg and "exactly one of seeds and n_seeds" in msg
    for bad, needle in (({"seeds": [4, 4]}, "listed twice"), ({"n_seeds": 1}, "ensemble.n_seeds"),
                        ({"seeds": [1, 2], "first_seed": 3}, "only with n_seeds"),
                        ({"n_seeds": 4, "level": 0.7}, "ensemble.level"),
                        ({"n_seed": 4}, "ensemble.n_seed")):
        with pytest.raises(CaseError) as exc:
            parse_case(_tiny(ensemble=bad), "e.yaml")
        assert needle in "\n".join(map(str, exc.value.problems)), bad


def test_cases_without_ensemble_keep_their_hash_and_seeds_make_one_case_each(hash_by_hand):
    loaded = load_case(ROOT / "cases" / "demo.yaml")
    from harness.caseio import HASH_NEUTRAL_DEFAULTS

    d = loaded.case.model_dump(mode="json")
    assert d["ensemble"] is None and HASH_NEUTRAL_DEFAULTS[("ensemble",)] is None
    # later-added fields at their defaults, and permissions, do not count
    assert loaded.hash == hash_by_hand(loaded.case)
    ens = with_seeds(loaded, 3)
    assert ens.case.ensemble.seed_list(ens.case.packing.seed) == [42, 43, 44]
    assert ens.hash != loaded.hash
    text, name = seed_case_text(ens, 43)
    one = parse_case(text, "x.yaml")
    assert name == "demo-s43" and one.case.packing.seed == 43 and one.case.ensemble is None
    with pytest.raises(CaseError):
        with_seeds(loaded, 1)


# ------------------------------------------------------------------------------------ Welch
def test_welch_matches_scipy_and_states_its_level():
    from scipy.stats import ttest_ind

    rng = np.random.default_rng(1)
    a, b = rng.normal(0.76, 0.002, 16), rng.normal(0.765, 0.004, 12)
    w = welch(list(a), list(b), 0.01)
    ref = ttest_ind(a, b, equal_var=False)
    assert w["p_value"] == pytest.approx(ref.pvalue, rel=1e-9)
    assert w["t"] == pytest.approx(ref.statistic, rel=1e-9)
    assert w["passed"] == (w["p_value"] >= 0.01)


def _rows(values: dict) -> list[dict]:
    k = len(next(iter(values.values())))
    return [{"seed": s, "observables": {e: {"solid_fraction": {"value": v[s], "stderr": 1e-3}}
                                        for e, v in values.items()}} for s in range(k)]


def test_ensemble_checks_fail_on_a_real_difference_and_pass_without():
    loaded = parse_case(_tiny(engines=("reference", "yade"), ensemble={"n_seeds": 8}), "e.yaml")
    rng = np.random.default_rng(2)
    same = _rows({"reference": rng.normal(0.8, 0.002, 8), "yade": rng.normal(0.8, 0.002, 8)})
    apart = _rows({"reference": rng.normal(0.8, 0.002, 8), "yade": rng.normal(0.806, 0.002, 8)})
    c_same = ensemble_checks(loaded, same, ["reference", "yade"])[0]
    c_apart = ensemble_checks(loaded, apart, ["reference", "yade"])[0]
    assert c_same["status"] == "pass" and c_apart["status"] == "fail"
    for c in (c_same, c_apart):
        assert c["method"].startswith("Welch") and "0.01" in c["method"]
        assert len(c["per_seed"]["reference"]) == 8 and c["spread"]["yade"]["n"] == 8
        assert c["spread"]["reference"]["sd_over_rms_stderr"] == pytest.approx(
            c["spread"]["reference"]["sd_across_seeds"] / 1e-3)
    one = _rows({"reference": [0.8] + [None] * 7, "yade": rng.normal(0.8, 0.002, 8)})
    c_one = ensemble_checks(loaded, one, ["reference", "yade"])[0]
    assert c_one["status"] == "not computed" and "fewer than 2 computed seeds" in c_one["reason"]


# ---------------------------------------------------------------------- runs (real engines)
def test_reference_ensemble_runs_each_seed_and_checks_the_mean(tmp_path):
    from harness.compare import compare_case

    loaded = with_seeds(parse_case(_tiny(), "tiny.yaml"), 2)
    res = compare_case(loaded, tmp_path, workers=1, log=lambda *a: None)
    assert res["ensemble"]["seeds"] == [2002, 2003]
    (chk,) = res["checks"]
    assert chk["against"] == "paper" and chk["method"].startswith("ensemble mean of 2 seeds")
    vals = chk["per_seed"]["reference"]
    assert set(vals) == {"2002", "2003"} and vals["2002"] != vals["2003"]
    assert chk["value"] == pytest.approx(np.mean(list(vals.values())))
    for seed in (2002, 2003):
        s = json.loads((tmp_path / "tiny_ens" / "seeds" / f"tiny_ens-s{seed}" / "reference"
                        / "summary.json").read_text())
        assert s["observables"]["coordination"]["value"] == vals[str(seed)]
    again = compare_case(loaded, tmp_path, workers=1, log=lambda *a: None)
    assert again["reused"]["reference"] and again["checks"][0]["value"] == chk["value"]
    saved = json.loads((tmp_path / "tiny_ens" / "comparison.json").read_text())
    assert saved["ensemble"]["runs"]["reference"][1]["seed"] == 2003
    # each run's series read back on its window: the same per-seed means, errors pooled
    pooled = {r["observable"]: r for r in saved["ensemble"]["pooled_errors"]}
    z = pooled["coordination"]
    assert z["seeds"] == [2002, 2003] and z["values"] == [vals["2002"], vals["2003"]]
    assert all(se > 0 for se in z["pooled_stderr"]) and saved["ensemble"]["pooled_errors_reason"] is None


@pytest.mark.yade
def test_two_engine_ensemble_and_one_steady_window(tmp_path):
    """Both engines on two packings: Welch checks with per-seed values; and one steady window:
    when YADE's steady state starts later, the reference run is re-analysed from there for the
    check, its summary.json untouched."""
    from harness.compare import common_steady_window, compare_case
    from harness.report import write_case_report

    loaded = with_seeds(parse_case(_tiny(engines=("reference", "yade")), "tiny.yaml"), 2)
    res = compare_case(loaded, tmp_path, workers=1, log=lambda *a: None)
    eng = [c for c in res["checks"] if c["against"] == "yade"]
    assert len(eng) == 2 and all(c["method"].startswith("Welch") for c in eng)
    assert all(len(c["per_seed"]["yade"]) == 2 for c in eng)
    row = res["ensemble"]["per_seed"][0]
    w = row["steady_window"]
    assert w["start_strain"] == max(w["starts"].values())
    html = write_case_report(tmp_path, "tiny_ens").read_text()
    assert 'id="fig-seeds"' in html

    seed_loaded = parse_case(seed_case_text(loaded, 2002)[0], "tiny.yaml")
    seeds_dir = tmp_path / "tiny_ens" / "seeds"
    run = seeds_dir / "tiny_ens-s2002"
    summaries = {e: json.loads((run / e / "summary.json").read_text()) for e in ("reference", "yade")}
    before = (run / "reference" / "summary.json").read_bytes()
    late = float(summaries["reference"]["analysis"]["steady_state"]["start_strain"]) + 0.03
    summaries["yade"]["analysis"]["steady_state"]["start_strain"] = late
    win = common_steady_window(seed_loaded, seeds_dir, summaries, case_name="tiny_ens-s2002",
                               log=lambda *a: None)
    assert win["start_strain"] == late and win["reanalysed"] == ["reference"]
    ref = win["observables"]["reference"]["solid_fraction"]
    assert ref["value"] != summaries["reference"]["observables"]["solid_fraction"]["value"]
    assert (run / "reference" / "summary.json").read_bytes() == before
