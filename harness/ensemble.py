"""Engine against engine over an ensemble of packings (``ensemble:`` in a case, or
``harness compare CASE --seeds K``).

Every engine runs the case on K packings (``packing.seed`` varied; one case per seed, named
``<case>-s<seed>``, under ``DIR/<case>/seeds/``) through the sweep executor (a local process
pool, or a ``dask.distributed`` cluster with ``--scheduler``). For each seed both engines are
analysed from one steady window (:func:`harness.compare.common_steady_window`). Then:

* an engine-against-engine check is Welch's two-sample t-test on the per-seed values:
  ``t = (mean_a - mean_b) / sqrt(s_a^2/K_a + s_b^2/K_b)`` with the Welch-Satterthwaite degrees
  of freedom; it passes when ``|mean_a - mean_b| <= t_{1 - level/2, dof} sqrt(...) + floor``
  (the case's ``floor``; for ``floor = 0`` that is the two-sided ``p >= level``). The case's
  ``k`` (a multiple of single-run errors) is not used;
* a paper check compares the ensemble mean (its error: the between-seed sd / sqrt(K)) with the
  paper's band.

Each check records the seeds, the per-seed values, the sd across seeds and the rms of the
standard errors the single runs claim (their ratio calibrates the single-run errors). Beside the
checks, ``ensemble.pooled_errors`` gives the steady-state means' errors with the correlation
time pooled over the seeds (:mod:`harness.ensemble_errors`), which see the slow part of the
correlation that one run's own mean absorbs.
"""
from __future__ import annotations

import copy
import math
import shutil
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from harness.atomic import write_json_atomic
from harness.caseio import CaseError, LoadedCase, Problem, parse_case
from harness.engines import EngineError, run_directory
from harness.models import checked, load_result
from harness.paper import PAPER_VALUES

WELCH = "Welch two-sample t-test on per-seed values, two-sided, level {level:g} (pass: p >= level)"
ENSEMBLE_MEAN = "ensemble mean of {k} seeds, standard error sd/sqrt(K) across seeds"


def with_seeds(loaded: LoadedCase, n_seeds: int) -> LoadedCase:
    """The case with ``ensemble: {n_seeds: K}`` (first seed: packing.seed); raises CaseError."""
    data = yaml.safe_load(loaded.text)
    if not isinstance(n_seeds, int) or n_seeds < 2:
        raise CaseError([Problem(loaded.path, 1, "--seeds", f"needs at least 2 seeds (found {n_seeds})")])
    data["ensemble"] = {"n_seeds": int(n_seeds)}
    level = getattr(loaded.case.ensemble, "level", None)
    if level is not None:
        data["ensemble"]["level"] = level
    return parse_case(yaml.safe_dump(data, sort_keys=False), loaded.path)


def seed_case_text(loaded: LoadedCase, seed: int) -> tuple[str, str]:
    """(case text, case name) of one packing of the ensemble: ``packing.seed`` set, no ensemble."""
    data = copy.deepcopy(yaml.safe_load(loaded.text))
    data.pop("ensemble", None)
    data["packing"]["seed"] = int(seed)
    suffix = f"-s{int(seed)}"
    data["name"] = loaded.case.name[: 64 - len(suffix)] + suffix
    return yaml.safe_dump(data, sort_keys=False), data["name"]


def welch(a: list[float], b: list[float], level: float, floor: float = 0.0) -> dict:
    """Welch's two-sample t-test of equal means; ``passed``: ``|diff| <= t_crit se + floor``."""
    from scipy.stats import t as student

    xa, xb = np.asarray(a, float), np.asarray(b, float)
    ka, kb = xa.size, xb.size
    va, vb = float(np.var(xa, ddof=1)), float(np.var(xb, ddof=1))
    se2 = va / ka + vb / kb
    diff = float(xa.mean() - xb.mean())
    if se2 > 0:
        dof = se2 ** 2 / ((va / ka) ** 2 / (ka - 1) + (vb / kb) ** 2 / (kb - 1))
    else:
        dof = float(ka + kb - 2)
    se = math.sqrt(se2)
    t_crit = float(student.ppf(1.0 - level / 2.0, dof))
    tol = t_crit * se + floor
    p = float(2.0 * student.sf(abs(diff) / se, dof)) if se > 0 else (1.0 if diff == 0 else 0.0)
    return {"difference": diff, "stderr_difference": se, "dof": float(dof), "t_crit": t_crit,
            "t": diff / se if se > 0 else None, "p_value": p, "tolerance_value": tol,
            "passed": abs(diff) <= tol}


PAIRED = ("paired difference over the common seeds: mean of d_s = a_s - b_s, standard error "
          "sd(d)/sqrt(K), resolved when |mean| > t_(1-{level:g}/2, K-1) x se")


def paired(a: dict, b: dict, level: float) -> Optional[dict]:
    """The difference of two settings run on the same packings (seed -> value each): the mean of
    the per-seed differences and its between-seed standard error ``sd(d)/sqrt(K)``, K - 1 degrees
    of freedom. Pairing removes what a packing gives both settings alike (its drawn
    polydispersity); for unrelated packings it is still an honest, if wider, estimate. ``resolved``
    (the difference is larger than its noise) when ``|mean| > t_{1-level/2, K-1} se``; a zero
    difference with zero spread (the same bits) is not resolved. None below 2 common seeds."""
    from scipy.stats import t as student

    common = sorted(set(a) & set(b))
    if len(common) < 2:
        return None
    d = np.array([float(a[s]) - float(b[s]) for s in common])
    k = d.size
    mean = float(d.mean())
    se = float(np.std(d, ddof=1)) / math.sqrt(k)
    t_crit = float(student.ppf(1.0 - level / 2.0, k - 1))
    p = float(2.0 * student.sf(abs(mean) / se, k - 1)) if se > 0 else (1.0 if mean == 0 else 0.0)
    return {"difference": mean, "stderr_difference": se, "dof": float(k - 1), "t_crit": t_crit,
            "p_value": p, "n_pairs": k, "seeds": common, "resolved": abs(mean) > t_crit * se}


def _series(per_seed: list[dict], engine: str, observable: str) -> tuple[list, list, list]:
    """(seeds, values, claimed stderrs) of one engine's computed per-seed values."""
    seeds, vals, ses = [], [], []
    for row in per_seed:
        o = row["observables"].get(engine, {}).get(observable) or {}
        if o.get("value") is not None:
            seeds.append(row["seed"])
            vals.append(float(o["value"]))
            ses.append(o.get("stderr"))
    return seeds, vals, ses


def _spread(vals: list, ses: list) -> dict:
    from harness.stats import scatter_over_claimed

    sd, rms, ratio = scatter_over_claimed(vals, ses)
    return {"n": len(vals), "mean": float(np.mean(vals)) if vals else None, "sd_across_seeds": sd,
            "stderr_of_mean": sd / math.sqrt(len(vals)) if sd is not None else None,
            "rms_claimed_stderr": rms, "n_claimed_stderr": sum(s is not None for s in ses),
            "sd_over_rms_stderr": ratio}


def ensemble_checks(loaded: LoadedCase, per_seed: list[dict], engines: list[str]) -> list[dict]:
    """Welch engine checks and ensemble-mean paper checks (see the module docstring)."""
    from harness.compare import _check, _short

    level = loaded.case.ensemble.level
    out = []
    from harness.engines.registry import engine_pairs

    for ea_name, eb_name in engine_pairs(list(engines)):
        for chk in loaded.case.checks.engines:
            sa, a, ea = _series(per_seed, ea_name, chk.observable)
            sb, b, eb = _series(per_seed, eb_name, chk.observable)
            method = WELCH.format(level=level)
            na, nb = _short(ea_name), _short(eb_name)
            tol_text = (f"t_(1-{level:g}/2, Welch dof) x sqrt(s_{na}^2/K_{na} + s_{nb}^2/K_{nb})"
                        f" + {chk.floor:g}")
            extra = {"method": method, "level": level,
                     "per_seed": {ea_name: dict(zip(map(str, sa), a)),
                                  eb_name: dict(zip(map(str, sb), b))},
                     "spread": {ea_name: _spread(a, ea), eb_name: _spread(b, eb)}}
            if len(a) < 2 or len(b) < 2:
                out.append(_check(chk.observable, ea_name, eb_name, None, None, tol_text, None,
                                  reason=f"fewer than 2 computed seeds ({ea_name} {len(a)}, "
                                         f"{eb_name} {len(b)})", **extra))
                continue
            w = welch(a, b, level, chk.floor)
            passed = w.pop("passed")
            out.append(_check(chk.observable, ea_name, eb_name, float(np.mean(a)),
                              float(np.mean(b)), tol_text, passed,
                              stderr=extra["spread"][ea_name]["stderr_of_mean"],
                              expected_stderr=extra["spread"][eb_name]["stderr_of_mean"],
                              **w, **extra))
    for chk in loaded.case.checks.paper:
        pv = PAPER_VALUES[chk.observable]
        for engine in engines:
            seeds, vals, ses = _series(per_seed, engine, chk.observable)
            spread = _spread(vals, ses)
            tol_text = f"+-{chk.band:g}: {chk.reason}"
            extra = {"method": ENSEMBLE_MEAN.format(k=len(vals)), "source": pv.sentence,
                     "per_seed": {engine: dict(zip(map(str, seeds), vals))}, "spread": spread}
            if len(vals) < 2:
                out.append(_check(chk.observable, engine, "paper", None, pv.value, tol_text, None,
                                  reason=f"fewer than 2 computed seeds ({len(vals)})", **extra))
                continue
            m = spread["mean"]
            out.append(_check(chk.observable, engine, "paper", m, pv.value, tol_text,
                              abs(m - pv.value) <= chk.band, stderr=spread["stderr_of_mean"],
                              tolerance_value=chk.band, **extra))
    return out


def _pooled_errors(runs: dict, per_seed: list[dict], engines: list[str], where: str
                   ) -> tuple[Optional[list], Optional[str]]:
    """The steady-state means' errors with the correlation time pooled over the seeds
    (:mod:`harness.ensemble_errors`), each seed on its common steady window; (None, why) when a
    run's series cannot be read back."""
    from harness.ensemble_errors import EnsembleErrorsError, pooled_rows, run_series

    per_engine: dict = {}
    try:
        for engine in engines:
            for rec, row in zip(runs[engine], per_seed):
                window = row.get("steady_window")
                start = window["start_strain"] if window else None
                expect = row["observables"].get(engine) if window else None
                per_engine.setdefault(engine, []).append(
                    (row["seed"], run_series(Path(rec["dir"]), start, expect)))
        return pooled_rows(per_engine, where), None
    except EnsembleErrorsError as exc:
        return None, str(exc)


def compare_ensemble(loaded: LoadedCase, out: Path, *, engines: Optional[list[str]] = None,
                     rerun: bool = False, log=print, scheduler: Optional[str] = None,
                     workers: Optional[int] = None) -> dict:
    """Run (or reuse) every engine on every seed, check, write ``DIR/<case>/comparison.json``."""
    from harness.compare import SCHEMA, common_steady_window, engine_selection, window_record
    from harness.sweep import _execute

    case = loaded.case
    names = engine_selection(loaded, engines)
    seeds = case.ensemble.seed_list(case.packing.seed)
    seeds_dir = Path(out) / case.name / "seeds"
    tasks, meta = [], []
    for seed in seeds:
        text, name = seed_case_text(loaded, seed)
        for engine in names:
            if rerun:
                shutil.rmtree(run_directory(seeds_dir, name, engine), ignore_errors=True)
            tasks.append((text, f"{name}.yaml", engine, str(seeds_dir)))
            meta.append((seed, name, engine))
    log(f"ensemble {case.name}: {len(seeds)} seeds x {len(names)} engines = {len(tasks)} runs "
        f"into {seeds_dir}")
    results = _execute(tasks, scheduler, workers, log)
    failed = [f"seed {s} ({e}): {r['error']}" for (s, _, e), r in zip(meta, results) if "error" in r]
    if failed:
        raise EngineError("ensemble runs failed: " + "; ".join(failed))
    runs: dict = {e: [] for e in names}
    per_seed = []
    for seed in seeds:
        text, name = seed_case_text(loaded, seed)
        seed_loaded = parse_case(text, f"{name}.yaml")
        summaries = {}
        for engine in names:
            path = run_directory(seeds_dir, name, engine) / "summary.json"
            summaries[engine] = load_result(path, "summary")
            r = next(r for (s, _, e), r in zip(meta, results) if s == seed and e == engine)
            runs[engine].append({"seed": seed, "case": name, "dir": str(path.parent),
                                 "cached": bool(r.get("cached"))})
        window = common_steady_window(seed_loaded, seeds_dir, summaries, case_name=name, log=log)
        observables = window["observables"] if window is not None else \
            {e: s.get("observables", {}) for e, s in summaries.items()}
        row = {"seed": seed, "case": name,
               "observables": {e: {k: {"value": v.get("value"), "stderr": v.get("stderr")}
                                   for k, v in o.items() if isinstance(v, dict) and "value" in v}
                               for e, o in observables.items()}}
        if window is not None:
            row["steady_window"] = window_record(window, [c.observable for c in case.checks.engines])
        per_seed.append(row)
    checks = ensemble_checks(loaded, per_seed, names)
    pooled, pooled_reason = _pooled_errors(runs, per_seed, names, str(seeds_dir))
    result = {"schema": SCHEMA, "case": case.name, "case_hash": loaded.hash, "tier": case.tier,
              "engines": names, "reused": {e: all(r["cached"] for r in runs[e]) for e in names},
              "ensemble": {"seeds": seeds, "level": case.ensemble.level, "runs": runs,
                           "runs_dir": str(seeds_dir), "per_seed": per_seed,
                           "pooled_errors": pooled, "pooled_errors_reason": pooled_reason},
              "passed": bool(checks) and all(c["passed"] for c in checks), "checks": checks,
              "n_checks": len(checks),
              "n_failed": sum(1 for c in checks if c["status"] == "fail"),
              "n_not_computed": sum(1 for c in checks if c["status"] == "not computed")}
    path = Path(out) / case.name / "comparison.json"
    write_json_atomic(path, checked(result, "comparison", path))
    from harness.tables import per_seed_table, write_csv

    write_csv(path.with_name("per_seed.csv"), per_seed_table(result))
    return result
