"""``harness compare``: run the engines a case names, check them, write ``comparison.json``.

Three kinds of check, each stated in the case file (``checks``):

* engine against engine: ``|a - b| <= k sqrt(se_a^2 + se_b^2) + floor`` on one packing
  (``"method": "combined standard errors"``), both engines analysed from the same steady window
  (the later of the two starts; ``steady_window`` in comparison.json); over an ensemble of
  packings (``ensemble:`` in the case or ``--seeds K``) a Welch two-sample t-test on the
  per-seed values (:mod:`harness.ensemble`);
* engine against the paper: ``|a - paper| <= band`` (the paper's value and sentence live in
  :mod:`harness.paper`, the band and its reason in the case);
* engine against a closed form (:mod:`harness.analytic`): relative error <= tolerance.

A check whose value could not be computed (a run too short for a fit, say) is reported with
status ``not computed`` and counts as not passed. Runs are reused when their ``summary.json``
has the same case hash and engine version (``--rerun`` forces new runs).
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Optional

from harness.atomic import write_json_atomic
from harness.caseio import CaseError, LoadedCase, load_case
from harness.engines import EngineError, run_directory, run_engine
from harness.models import COMPARISON_SCHEMA, checked, load_result
from harness.paper import PAPER_VALUES

SCHEMA = COMPARISON_SCHEMA
EXIT_OK, EXIT_FAIL, EXIT_BAD = 0, 1, 2


def current_engine_version(engine: str, loaded: LoadedCase) -> str:
    """The version string a fresh run of ``engine`` would record (for run reuse)."""
    from harness.engines.registry import get

    return get(engine).version(loaded)


def cached_summary(loaded: LoadedCase, engine: str, out: Path) -> Optional[dict]:
    """The summary of an earlier run of the same case and engine version, or None."""
    path = run_directory(out, loaded.case.name, engine) / "summary.json"
    traj = path.parent / "trajectory.h5"
    if not path.exists() or not traj.exists():
        return None
    try:
        summary = load_result(path, "summary")
    except (OSError, ValueError):  # unreadable, or not a valid summary (ResultFileError): rerun
        return None
    if summary.get("case_hash") != loaded.hash:
        return None
    try:
        if summary.get("engine_version") != current_engine_version(engine, loaded):
            return None
    except Exception:
        return None
    from harness.run_state import attempt_failed
    from harness.summary import ANALYSIS_VERSION

    if attempt_failed(path.parent) or not _trajectory_matches(traj, summary):
        return None
    if summary.get("analysis", {}).get("version") != ANALYSIS_VERSION:
        summary = reanalyse_summary(loaded, path, summary)
    return summary


def _trajectory_matches(traj_path: Path, summary: dict) -> bool:
    """Whether ``trajectory.h5`` opens, ends at the summary's step and its last frame reads (a
    truncated or damaged file makes the run be redone instead of reusing its summary)."""
    from harness.trajectory import Trajectory

    try:
        with Trajectory(traj_path) as t:
            if t.n_frames == 0 or int(t.step[-1]) != int(summary.get("steps", -1)):
                return False
            t.position(t.n_frames - 1)
            t.velocity(t.n_frames - 1)
            if t.contact_step.shape[0]:
                t.contacts(int(t.contact_step.shape[0]) - 1)
    except Exception:
        return False
    return True


#: How the notes of the analysis begin (a re-analysis replaces them; the run's own notes stay).
ANALYSIS_NOTES = ("steady state:", "tracer velocities:", "pair dispersion:", "homogeneity:")


def reanalyse_summary(loaded: LoadedCase, path: Path, summary: dict) -> dict:
    """A summary made by an older analysis, re-analysed from its trajectory (the run is kept:
    steps, timings and versions stay) and rewritten at ``path``."""
    from harness.summary import analyse_trajectory, write_summary
    from harness.trajectory import Trajectory

    with Trajectory(path.parent / "trajectory.h5") as traj:
        body = analyse_trajectory(traj, loaded.case.analysis)
    notes = [n for n in summary.get("notes", []) if not n.startswith(ANALYSIS_NOTES)]
    new = {**summary, **body}
    new["notes"] = body["notes"] + [n for n in notes if n not in body["notes"]]
    write_summary(path, new)
    return json.loads(path.read_text())


#: ``method`` of a single-run engine-against-engine check.
COMBINED = "combined standard errors: |a - b| <= k sqrt(se_a^2 + se_b^2) + floor"


def _value(summary: dict, observable: str) -> tuple[Optional[float], Optional[float], str]:
    entry = summary.get("observables", {}).get(observable)
    if not isinstance(entry, dict):
        return None, None, f"{observable} is not in the summary"
    return (entry.get("value"), entry.get("stderr"),
            entry.get("reason") or entry.get("stderr_reason") or "")


def common_steady_window(loaded: LoadedCase, out: Path, summaries: dict,
                         case_name: Optional[str] = None, log=print) -> Optional[dict]:
    """Every engine from one steady window: the latest of the engines' steady-state starts.

    An engine whose steady state starts earlier is re-analysed from its trajectory with
    ``steady_state_strain`` = the latest start (its summary.json on disk is not touched).
    Returns ``{"start_strain", "starts": {engine: strain}, "reanalysed": [engines],
    "observables": {engine: observables}}`` (the observables the engine checks use), or None
    without two engines or steady states."""
    from harness.summary import _clean, analyse_trajectory
    from harness.trajectory import Trajectory

    if len(summaries) < 2:
        return None
    starts = {}
    for engine, summ in summaries.items():
        st = summ.get("analysis", {}).get("steady_state", {}) or {}
        if st.get("start_strain") is None or st.get("reason"):
            return None
        starts[engine] = float(st["start_strain"])
    later = max(starts.values())
    out_w = {"start_strain": later, "starts": starts, "reanalysed": [],
             "rule": "the later of the engines' steady-state starts; the earlier engine is "
                     "re-analysed from its trajectory from there (its summary.json is unchanged)",
             "observables": {e: s.get("observables", {}) for e, s in summaries.items()}}
    settings = loaded.case.analysis
    if settings.steady_state_strain is not None:
        out_w["rule"] = "analysis.steady_state_strain of the case (the same for both engines)"
        return out_w
    for engine, start in starts.items():
        if start >= later:
            continue
        traj_path = run_directory(out, case_name or loaded.case.name, engine) / "trajectory.h5"
        log(f"{engine}: re-analysing from strain {later:.4g} (the later steady-state start)")
        with Trajectory(traj_path) as traj:
            body = analyse_trajectory(traj, settings.model_copy(update={"steady_state_strain": later}))
        out_w["observables"][engine] = _clean(body["observables"])
        out_w["reanalysed"].append(engine)
    return out_w


def _check(observable: str, engine: str, against: str, value, expected, tolerance: str,
           passed: Optional[bool], reason: str = "", **extra) -> dict:
    status = "not computed" if passed is None else ("pass" if passed else "fail")
    d = {"observable": observable, "engine": engine, "against": against, "value": value,
         "expected": expected, "tolerance": tolerance, "passed": bool(passed), "status": status}
    if reason:
        d["reason"] = reason
    d.update(extra)
    return d


def engine_checks(loaded: LoadedCase, summaries: dict, window: Optional[dict] = None) -> list[dict]:
    """Single-run engine-against-engine checks, the first engine (``reference`` when it ran)
    against each of the others (:func:`harness.engines.registry.engine_pairs`); ``window``
    (:func:`common_steady_window`): the observables of every engine from one steady window."""
    from harness.engines.registry import engine_pairs

    out = []
    obs = {e: {"observables": window["observables"][e]} for e in summaries} \
        if window is not None else summaries
    for base, other in engine_pairs(list(summaries)):
        for chk in loaded.case.checks.engines:
            a, sa, ra = _value(obs[base], chk.observable)
            b, sb, rb = _value(obs[other], chk.observable)
            tol_text = f"k={chk.k:g} x sqrt(se_{_short(base)}^2 + se_{_short(other)}^2) + {chk.floor:g}"
            if a is None or b is None or sa is None or sb is None:
                out.append(_check(chk.observable, base, other, a, b, tol_text, None,
                                  reason="; ".join(r for r in (ra, rb) if r) or "no standard error",
                                  method=COMBINED))
                continue
            tol = chk.k * math.sqrt(sa * sa + sb * sb) + chk.floor
            out.append(_check(chk.observable, base, other, a, b, tol_text, abs(a - b) <= tol,
                              stderr=sa, expected_stderr=sb, tolerance_value=tol, difference=a - b,
                              method=COMBINED))
    return out


def _short(engine: str) -> str:
    """The engine's name in a tolerance formula ('ref' for the reference engine, as before)."""
    return "ref" if engine == "reference" else engine


#: ``against`` of the checks that are not engine against engine
NOT_ENGINE = ("paper", "analytic")


def paper_checks(loaded: LoadedCase, summaries: dict) -> list[dict]:
    out = []
    for chk in loaded.case.checks.paper:
        pv = PAPER_VALUES[chk.observable]
        for engine, summary in summaries.items():
            v, se, reason = _value(summary, chk.observable)
            tol_text = f"+-{chk.band:g}: {chk.reason}"
            if v is None:
                out.append(_check(chk.observable, engine, "paper", None, pv.value, tol_text, None,
                                  reason=reason or "not computed", source=pv.sentence))
                continue
            out.append(_check(chk.observable, engine, "paper", v, pv.value, tol_text,
                              abs(v - pv.value) <= chk.band, stderr=se, tolerance_value=chk.band,
                              source=pv.sentence))
    return out


def analytic_checks(loaded: LoadedCase, out_dir: Path, engines: list[str]) -> list[dict]:
    from harness.analytic import AnalyticError, measure
    from harness.trajectory import Trajectory

    out = []
    for engine in engines:
        traj_path = run_directory(out_dir, loaded.case.name, engine) / "trajectory.h5"
        with Trajectory(traj_path) as traj:
            for chk in loaded.case.checks.analytic:
                tol_text = f"relative {chk.tolerance:g}"
                try:
                    m = measure(loaded.case, chk.quantity, traj)
                except AnalyticError as exc:
                    out.append(_check(chk.quantity, engine, "analytic", None, None, tol_text, None,
                                      reason=str(exc), source=chk.source))
                    continue
                if m.value is None:
                    out.append(_check(chk.quantity, engine, "analytic", None, m.expected, tol_text,
                                      None, reason=m.reason, source=chk.source))
                    continue
                rel = abs(m.value - m.expected) / abs(m.expected) if m.expected != 0 else abs(m.value)
                out.append(_check(chk.quantity, engine, "analytic", m.value, m.expected, tol_text,
                                  rel <= chk.tolerance, relative_error=rel, source=chk.source))
    return out


def compare_case(loaded: LoadedCase, out: Path, *, engines: Optional[list[str]] = None,
                 rerun: bool = False, log=print, scheduler: Optional[str] = None,
                 workers: Optional[int] = None) -> dict:
    """Run (or reuse) the engines, evaluate the checks, write comparison.json; returns it.

    A case with an ``ensemble`` runs through :func:`harness.ensemble.compare_ensemble` (the
    sweep executor: a local pool of ``workers`` or the dask ``scheduler``)."""
    if loaded.case.ensemble is not None:
        from harness.ensemble import compare_ensemble

        return compare_ensemble(loaded, Path(out), engines=engines, rerun=rerun, log=log,
                                scheduler=scheduler, workers=workers)
    out = Path(out)
    names = engine_selection(loaded, engines)
    summaries = {}
    reused = {}
    for engine in names:
        cached = None if rerun else cached_summary(loaded, engine, out)
        if cached is not None:
            summaries[engine] = cached
            reused[engine] = True
            log(f"{engine}: reusing {run_directory(out, loaded.case.name, engine)}")
            continue
        log(f"{engine}: running {loaded.case.name} ...")
        summaries[engine] = run_engine(loaded, engine, out)
        reused[engine] = False
    window = common_steady_window(loaded, out, summaries, log=log)
    checks = engine_checks(loaded, summaries, window) + paper_checks(loaded, summaries) + \
        analytic_checks(loaded, out, names)
    left_out = [] if len(summaries) >= 2 else [c.observable for c in loaded.case.checks.engines]
    result = {"schema": SCHEMA, "case": loaded.case.name, "case_hash": loaded.hash,
              "tier": loaded.case.tier, "engines": names, "reused": reused,
              "left_out": {"engine_checks": left_out,
                           "reason": f"only {', '.join(names)} ran" if left_out else ""},
              "passed": bool(checks) and all(c["passed"] for c in checks), "checks": checks,
              "n_checks": len(checks),
              "n_failed": sum(1 for c in checks if c["status"] == "fail"),
              "n_not_computed": sum(1 for c in checks if c["status"] == "not computed")}
    if window is not None:
        result["steady_window"] = window_record(window, [c["observable"] for c in checks
                                                         if c["against"] not in NOT_ENGINE])
    path = out / loaded.case.name / "comparison.json"
    write_json_atomic(path, checked(result, "comparison", path))
    return result


def engine_selection(loaded: LoadedCase, engines: Optional[list[str]]) -> list[str]:
    """The engines a comparison runs: the case's ``engines`` when ``engines`` is None, else the
    ones named (registered engines the case does not list included: a user's own engine runs
    the project's cases unchanged), in the order named."""
    if engines is None:
        return list(loaded.case.engines)
    from harness.engines.registry import EngineRegistryError, get

    for e in engines:
        try:
            get(e)
        except EngineRegistryError as exc:
            raise EngineError(str(exc)) from None
    listed = [e for e in loaded.case.engines if e in engines]
    extra = [e for e in dict.fromkeys(engines) if e not in loaded.case.engines]
    if extra:
        # the case's engine-specific rules (YADE's, say) for the engines it does not list
        from harness.case_rules import cross_field_problems

        widened = loaded.case.model_copy(update={"engines": loaded.case.engines + extra})
        problems = cross_field_problems(widened)
        if problems:
            path, msg = problems[0]
            raise EngineError(f"{loaded.path}: {'.'.join(map(str, path))}: {msg} (needed to run "
                              f"{', '.join(extra)}, which the case does not list)")
    return listed + extra


def window_record(window: dict, observables: list[str]) -> dict:
    """The JSON record of a common steady window: starts, and the re-analysed values."""
    rec = {k: window[k] for k in ("start_strain", "starts", "reanalysed", "rule")}
    rec["values"] = {e: {o: {"value": window["observables"][e].get(o, {}).get("value"),
                             "stderr": window["observables"][e].get(o, {}).get("stderr")}
                         for o in observables}
                     for e in window["reanalysed"]}
    return rec


def _fmt(v, se=None) -> str:
    if v is None:
        return "-"
    s = f"{v:.4g}"
    return s + (f" +- {se:.2g}" if se is not None else "")


def format_table(result: dict, summaries: Optional[dict] = None) -> str:
    """One line per check: observable, engine, value, expected, tolerance, verdict."""
    rows = [("observable", "engine", "against", "value", "expected", "verdict")]
    for c in result["checks"]:
        rows.append((c["observable"], c["engine"], c["against"], _fmt(c["value"], c.get("stderr")),
                     _fmt(c["expected"], c.get("expected_stderr")),
                     c["status"].upper() + (f" ({c['reason']})" if c.get("reason") and c["status"] != "pass" else "")))
    widths = [max(len(str(r[i])) for r in rows) for i in range(5)]
    lines = ["  ".join(str(r[i]).ljust(widths[i]) for i in range(5)) + "  " + r[5] for r in rows]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)


def compare_case_cli(case_path: str, out: Path, *, engines: Optional[list[str]] = None,
                     rerun: bool = False, seeds: Optional[int] = None,
                     scheduler: Optional[str] = None, workers: Optional[int] = None) -> int:
    """CLI body of ``harness compare``: exit 0 all pass, 1 a check failed, 2 bad input/engine.

    ``seeds``: run an ensemble of that many packings (seeds packing.seed, packing.seed + 1, ...;
    replaces the case's ``ensemble`` section)."""
    try:
        loaded = load_case(case_path)
        if seeds is not None:
            from harness.ensemble import with_seeds

            loaded = with_seeds(loaded, seeds)
    except CaseError as exc:
        for p in exc.problems:
            print(p, file=sys.stderr)
        return EXIT_BAD
    from harness.trajectory import TrajectoryFormatError

    try:
        result = compare_case(loaded, out, engines=engines, rerun=rerun, scheduler=scheduler,
                              workers=workers)
    except (EngineError, TrajectoryFormatError) as exc:
        print(f"harness compare: {str(exc).splitlines()[0]}", file=sys.stderr)
        return EXIT_BAD
    print(format_table(result))
    try:
        from harness.report import write_case_report

        report = write_case_report(Path(out), loaded.case.name)
        print(f"report: {report}")
    except ImportError:  # pragma: no cover - report module not installed
        pass
    verdict = "PASS" if result["passed"] else "FAIL"
    skipped = result.get("left_out", {}).get("engine_checks") or []
    skipped_text = (f"; {len(skipped)} engine-against-engine checks left out ("
                    f"{result['left_out']['reason']})") if skipped else ""
    print(f"{loaded.case.name}: {verdict} ({result['n_checks']} checks, {result['n_failed']} failed, "
          f"{result['n_not_computed']} not computed{skipped_text})")
    return EXIT_OK if result["passed"] else EXIT_FAIL
