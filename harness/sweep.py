"""``harness sweep SWEEP.yaml``: the speed-accuracy trade, measured.

A sweep is a base case plus axes (dotted case fields such as ``protocol.shear.inertial_number``,
``numerics.dt_factor``, ``packing.n_particles``, ``numerics.variant``, or the two derived axes
``stiffness_number`` = kn/P0 (sets ``material.young``) and ``engine``). Each point is a case of
its own, named by the content hash of its settings, run with the usual adapters: a rerun is a
cache hit (same case hash and engine version) and an interrupted sweep resumes where it stopped.
Points run on a local process pool, or with ``--scheduler ADDRESS`` on a ``dask.distributed``
cluster (one numba thread per point; for SLURM start the cluster with dask-jobqueue, e.g.
``SLURMCluster(cores=1, processes=1, memory="4GB").scale(jobs=32)`` and pass its
``scheduler_address``).

For every point: wall time, particle-steps, each observable with its standard error, and its
error against the most accurate point (given by ``reference`` or, by default, the costliest);
then per observable the Pareto front of cost against error and the cheapest settings that keep
the observable within each tolerance of the converged value. Written to
``DIR/sweeps/<name>/sweep.json`` and ``report.html`` (drawn by :mod:`harness.report.sweep_report`).
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Literal, Optional, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field

from harness.atomic import write_json_atomic
from harness.case import EngineName, ObservableName
from harness.caseio import CaseError, Problem, parse_case, parse_yaml, validate_model
from harness.models import SWEEP_SCHEMA, checked
# The page is drawn by the report package with the case reports' templates and stylesheet; the
# names stay importable from here (harness report and callers of run_sweep use them).
from harness.report.sweep_report import STABILITY_FILE, render_sweep_report, write_sweep_report

Scalar = Union[float, int, str, bool]
DEFAULT_TOLERANCES = {
    "solid_fraction": [0.002, 0.005], "coordination": [0.05, 0.1],
    "coordination_nonrattler": [0.05, 0.1], "friction_coefficient": [0.01, 0.02],
    "flatness_short": [0.2, 0.5], "flatness_long": [0.2, 0.5],
    "spectral_exponent": [0.05, 0.1], "diffusion_exponent": [0.02, 0.05],
    "diffusion_exponent_single": [0.02, 0.05],
}


class SweepSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$", description="Sweep name.")
    description: str = Field("", max_length=5000)
    base: str = Field(min_length=1, description="Base case file, relative to the sweep file.")
    engines: list[EngineName] = Field(default_factory=lambda: ["reference"], min_length=1,
                                      description="Engines every point runs on (unless an 'engine' axis).")
    axes: dict[str, list[Scalar]] = Field(min_length=1, description="Dotted case field -> values.")
    combine: Literal["grid", "zip"] = Field("grid", description="All combinations, or axes side by side.")
    observables: list[ObservableName] = Field(
        default_factory=lambda: ["solid_fraction", "coordination", "friction_coefficient",
                                 "flatness_short", "spectral_exponent", "diffusion_exponent"])
    tolerances: dict[ObservableName, list[float]] = Field(
        default_factory=dict, description="Absolute tolerances per observable (defaults per observable).")
    reference: Optional[dict[str, Scalar]] = Field(
        None, description="Axis values of the most accurate point (default: the costliest point).")


# ------------------------------------------------------------------------------------ points
def _set(d: dict, dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    cur = d
    for k in keys[:-1]:
        if k not in cur or not isinstance(cur[k], dict):
            cur[k] = {}
        cur = cur[k]
    cur[keys[-1]] = value


def _get(d: dict, dotted: str, default: Any = None) -> Any:
    cur = d
    for k in dotted.split("."):
        if not isinstance(cur, dict) or k not in cur:
            return default
        cur = cur[k]
    return cur


def point_case(base: dict, settings: dict[str, Scalar], sweep: str, engines: list[str]) -> dict:
    """The case dict of one point (its ``engines`` are the point's engine axis value or ``engines``)."""
    d = copy.deepcopy(base)
    d["engines"] = [settings["engine"]] if "engine" in settings else list(engines)
    for axis, value in settings.items():
        if axis == "engine":
            continue
        elif axis == "stiffness_number":
            # kn of two mean discs is E r_mean: E = (kn/P0) P0 / r_mean
            diam = _get(d, "packing.diameter", {}) or {}
            r_mean = 0.25 * (float(diam.get("d_min", 1.0)) + float(diam.get("d_max", 3.0)))
            _set(d, "material.young", float(value) * float(_get(d, "protocol.pressure")) / r_mean)
        else:
            _set(d, axis, value)
    canon = json.dumps({k: v for k, v in d.items() if k not in ("name", "description")}, sort_keys=True)
    digest = hashlib.sha256(canon.encode()).hexdigest()[:10]
    d["name"] = f"{sweep}-{digest}"
    d["description"] = "sweep point: " + ", ".join(f"{k}={v}" for k, v in settings.items())
    d["tier"] = d.get("tier", "validation")
    d["checks"] = {}
    return d


def grid(spec: SweepSpec) -> list[dict[str, Scalar]]:
    names = list(spec.axes)
    if spec.combine == "zip":
        lengths = {len(v) for v in spec.axes.values()}
        if len(lengths) != 1:
            raise ValueError("combine: zip needs axes of equal length")
        return [dict(zip(names, vals)) for vals in zip(*spec.axes.values())]
    return [dict(zip(names, vals)) for vals in itertools.product(*spec.axes.values())]


def _one_numba_thread() -> None:
    """A worker process runs one point at a time on one core: numba's pool gets one thread. Set
    before numba starts its threads (numba refuses a change once they run), so only in a fresh
    worker process, never in the process that runs points itself (its threads may already run)."""
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")


def _run_point_in_worker(*task) -> dict:
    _one_numba_thread()
    return run_point(*task)


def run_point(case_text: str, fname: str, engine: str, out: str) -> dict:
    """Run (or reuse) one point; returns the slim result (picklable, for pools and dask)."""
    from harness.compare import cached_summary
    from harness.engines import EngineError, run_engine

    loaded = parse_case(case_text, fname)
    t0 = time.perf_counter()
    summary = cached_summary(loaded, engine, Path(out))
    cached = summary is not None
    if summary is None:
        try:
            summary = run_engine(loaded, engine, Path(out))
        except EngineError as exc:
            return {"case": loaded.case.name, "engine": engine, "error": str(exc),
                    "wall_time_s": time.perf_counter() - t0}
    obs = {k: {"value": v.get("value"), "stderr": v.get("stderr")}
           for k, v in summary.get("observables", {}).items() if isinstance(v, dict) and "value" in v}
    return {"case": loaded.case.name, "engine": engine, "cached": cached, "observables": obs,
            "wall_time_s": summary.get("wall_time_s"), "steps": summary.get("steps"),
            "n_particles": summary.get("n_particles"),
            "particle_steps": (summary.get("steps") or 0) * (summary.get("n_particles") or 0),
            "ns_per_particle_step": summary.get("ns_per_particle_step"),
            "engine_version": summary.get("engine_version")}


def _execute(tasks: list[tuple], scheduler: Optional[str], workers: Optional[int], log) -> list[dict]:
    if scheduler:
        from dask.distributed import Client

        with Client(scheduler) as client:
            futures = client.map(lambda t: _run_point_in_worker(*t), tasks, pure=False)
            return client.gather(futures)
    from harness.progress import bar

    n = max(1, min(len(tasks), workers or (os.cpu_count() or 1)))
    points_bar = bar(len(tasks), "runs", "run")
    if n == 1:
        out = []
        for k, t in enumerate(tasks):
            out.append(run_point(*t))
            points_bar.update(1)
            log(f"  point {k + 1}/{len(tasks)}: {out[-1]['case']} ({out[-1]['engine']})")
        points_bar.close()
        return out
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn"),
                             initializer=_one_numba_thread) as pool:
        futs = [pool.submit(run_point, *t) for t in tasks]
        out = []
        for k, f in enumerate(futs):
            out.append(f.result())
            points_bar.update(1)
            log(f"  point {k + 1}/{len(tasks)}: {out[-1]['case']} ({out[-1]['engine']})")
        points_bar.close()
        return out


# ---------------------------------------------------------------------------------- analysis
def _pareto(costs: list[float], errors: list[float]) -> list[bool]:
    """Points not dominated (no other point is both cheaper-or-equal and more accurate)."""
    out = []
    for i, (c, e) in enumerate(zip(costs, errors)):
        dominated = any((c2 <= c and e2 <= e) and (c2 < c or e2 < e)
                        for j, (c2, e2) in enumerate(zip(costs, errors)) if j != i)
        out.append(not dominated)
    return out


def analyse(spec: SweepSpec, points: list[dict]) -> dict:
    ok = [p for p in points if "error" not in p]
    if not ok:
        return {"reference_point": None, "fronts": {}, "recommendations": []}
    if spec.reference:
        ref = next((p for p in ok if all(p["settings"].get(k) == v for k, v in spec.reference.items())), None)
        if ref is None:
            raise ValueError(f"sweep {spec.name}: no point has the reference settings {spec.reference}")
    else:
        ref = max(ok, key=lambda p: p["particle_steps"])
    fronts: dict[str, list] = {}
    recs = []
    for obs in spec.observables:
        rv = ref["observables"].get(obs, {})
        if rv.get("value") is None:
            continue
        rows = []
        for p in ok:
            v = p["observables"].get(obs, {})
            if v.get("value") is None:
                p.setdefault("errors", {})[obs] = None
                continue
            err = abs(v["value"] - rv["value"])
            p.setdefault("errors", {})[obs] = err
            rows.append((p, err))
        costs = [p["particle_steps"] for p, _ in rows]
        flags = _pareto(costs, [e for _, e in rows])
        fronts[obs] = [{"case": p["case"], "engine": p["engine"], "particle_steps": p["particle_steps"],
                        "wall_time_s": p["wall_time_s"], "error": e, "pareto": f,
                        "settings": p["settings"]} for (p, e), f in zip(rows, flags)]
        for tol in spec.tolerances.get(obs, DEFAULT_TOLERANCES.get(obs, [])):
            good = [(p, e) for p, e in rows if e <= tol]
            best = min(good, key=lambda pe: pe[0]["particle_steps"]) if good else None
            recs.append({"observable": obs, "tolerance": tol, "converged_value": rv["value"],
                         "cheapest": None if best is None else {
                             "case": best[0]["case"], "engine": best[0]["engine"],
                             "settings": best[0]["settings"], "error": best[1],
                             "particle_steps": best[0]["particle_steps"],
                             "wall_time_s": best[0]["wall_time_s"],
                             "cost_relative_to_reference": best[0]["particle_steps"] / ref["particle_steps"]}})
    return {"reference_point": {"case": ref["case"], "engine": ref["engine"], "settings": ref["settings"]},
            "fronts": fronts, "recommendations": recs}


# ------------------------------------------------------------------------------------ output
sweep_report = render_sweep_report   # the page of a sweep result, as text


def scatter_against_stderr(result: dict) -> list[dict]:
    """Per observable and engine: the standard deviation of the point values and the rms of the
    standard errors the points claim. When the points differ only by their seed, the ratio tests
    the error bars (about 1 when they are right; 8 points put its 95 % range near 0.66 to 2,
    16 points near 0.73 to 1.5). ``n_without_stderr`` counts points whose value came without a
    standard error (too short a run for its windows): they are left out of both."""
    engines = sorted({p.get("engine", "") for p in result.get("points", [])})
    out = []
    for obs in result.get("observables", []):
        for engine in engines:
            vals, ses, bare = [], [], 0
            for p in result.get("points", []):
                if p.get("engine", "") != engine:
                    continue
                v = (p.get("observables") or {}).get(obs) or {}
                if v.get("value") is not None and v.get("stderr") is not None:
                    vals.append(float(v["value"]))
                    ses.append(float(v["stderr"]))
                elif v.get("value") is not None:
                    bare += 1
            if len(vals) < 3:
                continue
            mean = sum(vals) / len(vals)
            sd = (sum((x - mean) ** 2 for x in vals) / (len(vals) - 1)) ** 0.5
            rms = (sum(x * x for x in ses) / len(ses)) ** 0.5
            out.append({"observable": obs, "engine": engine, "n": len(vals), "mean": mean, "sd": sd,
                        "rms_stderr": rms, "ratio": sd / rms if rms > 0 else None,
                        "n_without_stderr": bare})
    return out


def load_sweep(path: Union[str, Path]) -> tuple[SweepSpec, dict]:
    """The validated sweep and its base case as a dict; raises CaseError (FILE:LINE messages)."""
    path = Path(path)
    fname = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CaseError([Problem(fname, 1, "(file)", f"cannot read: {exc.strerror}")]) from None
    data, lines = parse_yaml(text, fname)
    spec = validate_model(SweepSpec, data, lines, fname)
    base_path = (path.parent / spec.base).resolve()
    base_text = base_path.read_text() if base_path.exists() else None
    if base_text is None:
        raise CaseError([Problem(fname, lines.line_of(("base",)), "base", f"no case file at {base_path}")])
    base, _ = parse_yaml(base_text, str(base_path))
    parse_case(base_text, str(base_path))  # the base itself must be valid
    problems = []
    for k, settings in enumerate(grid(spec)):
        d = point_case(base, settings, spec.name, spec.engines)
        try:
            parse_case(yaml.safe_dump(d, sort_keys=False), f"{fname}#point{k}")
        except CaseError as exc:
            for p in exc.problems:
                axis = p.path if p.path in spec.axes else None
                where = ("axes", axis) if axis else ("axes",)
                problems.append(Problem(fname, lines.line_of(where), f"axes.{axis}" if axis else "axes",
                                        f"point {k} {settings}: {p.path}: {p.message}"))
    if problems:
        raise CaseError(problems)
    return spec, base


def run_sweep(path: Union[str, Path], out: Path, *, scheduler: Optional[str] = None,
              workers: Optional[int] = None, log=print) -> dict:
    spec, base = load_sweep(path)
    sweep_dir = Path(out) / "sweeps" / spec.name
    tasks, meta = [], []
    for settings in grid(spec):
        d = point_case(base, settings, spec.name, spec.engines)
        text = yaml.safe_dump(d, sort_keys=False)
        for engine in d["engines"]:
            tasks.append((text, f"{d['name']}.yaml", engine, str(sweep_dir)))
            meta.append(settings)
    log(f"sweep {spec.name}: {len(tasks)} runs into {sweep_dir}")
    t0 = time.perf_counter()
    results = _execute(tasks, scheduler, workers, log)
    for r, settings in zip(results, meta):
        r["settings"] = settings
    result = {"schema": SWEEP_SCHEMA, "name": spec.name, "description": spec.description,
              "base": spec.base, "axes": spec.axes, "observables": list(spec.observables),
              "points": results, "wall_time_s": time.perf_counter() - t0,
              "scheduler": scheduler or f"local pool ({workers or os.cpu_count()} workers)"}
    result["analysis"] = analyse(spec, results)
    write_json_atomic(sweep_dir / "sweep.json", checked(result, "sweep", sweep_dir / "sweep.json"))
    from harness.tables import sweep_table, write_csv

    write_csv(sweep_dir / "sweep.csv", sweep_table(result))
    write_sweep_report(sweep_dir, Path(out) / STABILITY_FILE)
    return result


def sweep_cli(args) -> int:
    try:
        result = run_sweep(args.sweep, Path(args.out), scheduler=args.scheduler, workers=args.workers)
    except CaseError as exc:
        for p in exc.problems:
            print(p, file=sys.stderr)
        return 2
    failed = [p for p in result["points"] if "error" in p]
    for r in result["analysis"]["recommendations"]:
        c = r["cheapest"]
        where = "none within tolerance" if c is None else (
            f"{json.dumps(c['settings'])} (error {c['error']:.3g}, cost x{c['cost_relative_to_reference']:.3g})")
        print(f"{r['observable']:>24s} within {r['tolerance']:<6g}: {where}")
    print(f"sweep {result['name']}: {len(result['points'])} runs, {len(failed)} failed, "
          f"{result['wall_time_s']:.0f} s -> {Path(args.out) / 'sweeps' / result['name']}")
    return 1 if failed else 0
