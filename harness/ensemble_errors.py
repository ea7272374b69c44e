"""One run's error bars against an ensemble's, for the steady-state means of a seed sweep.

    python -m harness.ensemble_errors reports/sweeps/demo_ensemble            # prints the table
    python -m harness.ensemble_errors reports/sweeps/demo_ensemble --write    # + pooled_errors.json

A sweep whose points differ only by ``packing.seed`` (``cases/sweeps/demo_ensemble.yaml``,
``seeds_slow.yaml``, ``demo_fast.yaml``) runs one case from K packings. For each steady-state
mean of :data:`FRAME_MEANS` and each engine this reads every run's series back from its
``trajectory.h5`` (the steady window its summary records; the recomputed mean must equal the
summary's value) and compares the scatter of the K values with two errors per run:

* ``own``: the error the run claims in its summary (its own correlation time,
  :func:`harness.stats.block_mean_auto`);
* ``pooled``: the same run's error with the correlation time pooled over the K runs about their
  grand mean (:func:`harness.stats.pooled_stderrs`), which keeps the part of the
  autocorrelation that one run's own mean absorbs.

An ensemble comparison (``harness compare CASE --seeds K``) records the same rows in its
``comparison.json`` (``ensemble.pooled_errors``), each seed on its common steady window.

sd across seeds / rms(error) is about 1 when the errors are right; for 16 runs its 95 % range is
about 0.65 to 1.35. The trajectories are not committed: ``harness sweep FILE`` keeps them in the
sweep's directory (rerunning a sweep whose trajectories are gone recreates them). ``--write``
stores the table in ``DIR/pooled_errors.json`` (schema :data:`SCHEMA`). A directory that is not
a sweep, or runs without a trajectory: one line on stderr naming the file and the fix, exit 2.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Optional

import numpy as np

from harness.stats import POOLED_TAU, pooled_stderrs, scatter_over_claimed

SCHEMA = "harness.pooled_errors/1"
#: Where ``--write`` puts the table, beside the sweep's sweep.json (its report reads it).
POOLED_FILE = "pooled_errors.json"
PROG = "harness.ensemble_errors"
#: The steady-state means whose per-frame series the check reads back.
FRAME_MEANS = ("solid_fraction", "coordination", "coordination_nonrattler", "rattler_fraction",
               "friction_coefficient")
#: Lags [strain] at which the table gives the pooled autocorrelation.
ACF_LAGS = (0.1, 0.2, 0.4, 0.8)
#: Recomputed value against the summary's: the same analysis on the same file.
VALUE_RTOL = 1e-12


class EnsembleErrorsError(ValueError):
    """An input the table cannot be made from; ``str()`` is one line: file and fix."""


def run_series(run_dir: Path, start_strain: Optional[float] = None,
               expect: Optional[dict] = None) -> dict[str, dict]:
    """{observable: {"series", "sample_strain", "value", "stderr", "tau_int_strain"}} of one
    run: its steady window as its summary records it, or from ``start_strain`` (an ensemble's
    common window) with ``expect`` ({observable: {"value", "stderr"}}, that window's values)
    in place of the summary's. Raises EnsembleErrorsError when the summary or the trajectory is
    missing or the recomputed mean differs from the expected one."""
    from harness.observables.frames import SteadyState
    from harness.observables.structure import PackingStructure, StressRatio
    from harness.trajectory import Trajectory

    spath, tpath = run_dir / "summary.json", run_dir / "trajectory.h5"
    for p, what in ((spath, "summary"), (tpath, "trajectory")):
        if not p.exists():
            raise EnsembleErrorsError(f"{p}: no {what}; rerun the sweep (harness sweep FILE) to "
                                      f"recreate its runs")
    summary = json.loads(spath.read_text())
    start = start_strain if start_strain is not None else \
        (summary.get("analysis", {}).get("steady_state") or {}).get("start_strain")
    if start is None:
        raise EnsembleErrorsError(f"{spath}: analysis.steady_state.start_strain missing; "
                                  f"re-analyse the run (harness compare)")
    with Trajectory(tpath) as traj:
        steady = SteadyState(float(start)).compute(traj)
        ps = PackingStructure(steady=steady).compute(traj)
        sr = StressRatio(steady=steady).compute(traj)
        frame_strain = float(steady.interval)
        contact = ps.contact_strain
        series = {"solid_fraction": ps.phi_series, "coordination": ps.z_series,
                  "coordination_nonrattler": ps.zm_series,
                  "rattler_fraction": ps.rattler_series, "friction_coefficient": sr.series[1]}
        estimates = {"solid_fraction": ps.solid_fraction, "coordination": ps.coordination,
                     "coordination_nonrattler": ps.coordination_nonrattler,
                     "rattler_fraction": ps.rattler_fraction,
                     "friction_coefficient": sr.friction_coefficient}
    contact_strain = (float((contact[-1] - contact[0]) / (contact.size - 1))
                      if contact.size >= 2 else None)
    out = {}
    for name in FRAME_MEANS:
        entry = ((expect if expect is not None else summary.get("observables")) or {}).get(name) or {}
        est = estimates[name]
        if entry.get("value") is None or not est.ok:
            continue
        if not math.isclose(est.value, entry["value"], rel_tol=VALUE_RTOL, abs_tol=0.0):
            raise EnsembleErrorsError(
                f"{spath}: {name} recomputed from the trajectory is {est.value!r}, the summary "
                f"says {entry['value']!r}; re-analyse the run (harness compare) before this check")
        x = np.asarray(series[name], dtype=np.float64)
        out[name] = {"series": x[np.isfinite(x)],
                     "sample_strain": frame_strain if name in ("solid_fraction",
                                                               "friction_coefficient")
                     else contact_strain,
                     "value": float(entry["value"]), "stderr": entry.get("stderr"),
                     "tau_int_strain": est.extra.get("tau_int_strain") if est.extra else None}
    return out


def sweep_runs(sweep_dir: Path) -> dict[str, list[tuple[int, Path]]]:
    """{engine: [(seed, run directory)]} of a committed seed sweep (points varying only by
    ``packing.seed``). Raises EnsembleErrorsError otherwise."""
    path = sweep_dir / "sweep.json"
    if not path.exists():
        raise EnsembleErrorsError(f"{path}: not found; give the directory of a seed sweep "
                                  f"(e.g. reports/sweeps/demo_ensemble)")
    data = json.loads(path.read_text())
    runs: dict[str, list] = {}
    others: set = set()
    for p in data.get("points", []):
        if "error" in p:
            continue
        settings = dict(p.get("settings") or {})
        seed = settings.pop("packing.seed", None)
        if seed is None:
            raise EnsembleErrorsError(f"{path}: point {p.get('case')} has no packing.seed; this "
                                      f"check needs a sweep over seeds only")
        others.add(json.dumps({k: v for k, v in settings.items()}, sort_keys=True))
        runs.setdefault(p["engine"], []).append((int(seed), sweep_dir / p["case"] / p["engine"]))
    if len(others) > 1:
        raise EnsembleErrorsError(f"{path}: its points differ by more than the seed ({len(others)} "
                                  f"settings); give a sweep over seeds only")
    if not runs:
        raise EnsembleErrorsError(f"{path}: no completed points")
    return {e: sorted(r) for e, r in sorted(runs.items())}


def _acf_at(rho: np.ndarray, unit: Optional[float]) -> dict:
    """{lag strain: autocorrelation} at :data:`ACF_LAGS` that the shortest run reaches."""
    if not unit:
        return {}
    out = {}
    for lag in ACF_LAGS:
        k = int(round(lag / unit))
        if k < rho.size:
            out[f"{lag:g}"] = float(rho[k])
    return out


def _ratio(values: list[float], ses: list[float]) -> Optional[float]:
    return scatter_over_claimed(values, ses)[2] if len(values) >= 3 else None


def ensemble_errors(sweep_dir: Path) -> dict:
    """The table of the module docstring as a dict (``rows``: one per observable and engine)."""
    per_engine = {engine: [(seed, run_series(d)) for seed, d in runs]
                  for engine, runs in sweep_runs(sweep_dir).items()}
    return {"schema": SCHEMA, "sweep": sweep_dir.name, "method": POOLED_TAU,
            "command": f"python -m {PROG} {sweep_dir.as_posix()} --write",
            "rows": pooled_rows(per_engine, str(sweep_dir))}


def pooled_rows(per_engine: dict[str, list[tuple[int, dict]]], where: str) -> list[dict]:
    """One row per observable of :data:`FRAME_MEANS` and engine from ``{engine: [(seed,
    run_series(...))]}``: per-seed values, own and pooled errors, their ratios to the scatter,
    both correlation times and the pooled autocorrelation at :data:`ACF_LAGS`."""
    rows = []
    for engine, per_run in per_engine.items():
        for name in FRAME_MEANS:
            have = [(s, r[name]) for s, r in per_run if name in r]
            if len(have) < 2:
                continue
            strains = {round(r["sample_strain"], 9) for _, r in have if r["sample_strain"]}
            if len(strains) > 1:
                raise EnsembleErrorsError(f"{where}: {engine} {name} sampled at different "
                                          f"strain intervals {sorted(strains)}; a pooled "
                                          f"correlation time needs one interval")
            unit = have[0][1]["sample_strain"]
            values = [r["value"] for _, r in have]
            own = [(r["value"], r["stderr"]) for _, r in have if r["stderr"] is not None]
            pooled, pt = pooled_stderrs([r["series"] for _, r in have])
            own_tau = [r["tau_int_strain"] for _, r in have if r["tau_int_strain"] is not None]
            rows.append({
                "observable": name, "engine": engine, "n": len(values),
                "seeds": [s for s, _ in have], "values": values,
                "own_stderr": [r["stderr"] for _, r in have], "pooled_stderr": pooled,
                "sd_across_seeds": float(np.std(values, ddof=1)),
                "sd_over_rms_own": _ratio([v for v, _ in own], [e for _, e in own]),
                "n_own": len(own),
                "sd_over_rms_pooled": _ratio(values, pooled),
                "own_tau_int_strain_median": float(np.median(own_tau)) if own_tau else None,
                "pooled_tau_int_strain": pt.tau_int * unit if unit else None,
                "pooled_window_strain": pt.window * unit if unit else None,
                "pooled_autocorrelation": _acf_at(pt.autocorrelation, unit),
            })
    return rows


def _fmt(x: Optional[float], spec: str = ".2f") -> str:
    return "-" if x is None else format(x, spec)


def table(result: dict) -> str:
    """Markdown: per observable and engine, sd / rms(error) with each run's own correlation time
    and with the ensemble's, the two correlation times [strain], and the pooled autocorrelation
    at :data:`ACF_LAGS` [strain]."""
    lags = " / ".join(f"{x:g}" for x in ACF_LAGS)
    lines = ["| observable | engine | runs | sd / rms own se | sd / rms pooled se | "
             f"tau_int own (median) | tau_int pooled | pooled autocorrelation at {lags} |",
             "|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        own = _fmt(r["sd_over_rms_own"])
        if r["n_own"] < r["n"]:
            own += f" ({r['n_own']} of {r['n']} with an error)"
        lines.append(f"| `{r['observable']}` | {r['engine']} | {r['n']} | {own} | "
                     f"{_fmt(r['sd_over_rms_pooled'])} | "
                     f"{_fmt(r['own_tau_int_strain_median'], '.3f')} | "
                     f"{_fmt(r['pooled_tau_int_strain'], '.3f')} | "
                     + " / ".join(_fmt(r["pooled_autocorrelation"].get(f"{x:g}"))
                                  for x in ACF_LAGS) + " |")
    return "\n".join(lines)


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog=f"python -m {PROG}", description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dir", type=Path, help="directory of a seed sweep (with sweep.json)")
    ap.add_argument("--write", action="store_true", help="also write DIR/pooled_errors.json")
    args = ap.parse_args(argv)
    try:
        result = ensemble_errors(args.sweep_dir)
    except EnsembleErrorsError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    print(table(result))
    if args.write:
        from harness.atomic import write_json_atomic

        write_json_atomic(args.sweep_dir / POOLED_FILE, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
