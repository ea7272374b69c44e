"""``harness sweep SWEEP.yaml``: the speed-accuracy trade, measured.

A sweep is a base case plus axes (dotted case fields such as ``protocol.shear.inertial_number``,
``numerics.dt_factor``, ``packing.n_particles``, ``numerics.variant``, ``material.rotation``, or
the two derived axes ``stiffness_number`` = kn/P0 (sets ``material.young``) and ``engine``). Each
point is a case of its own, named by the content hash of its settings, run with the usual
adapters: a rerun is a cache hit (same case hash and engine version), and an interrupted sweep
resumes where it stopped (its finished runs are reused; a run it was in starts again). With an ``ensemble:`` section (the seeds of :class:`harness.case.Ensemble`) every
point runs on each packing, as ``harness compare --seeds`` does (:func:`harness.ensemble.
seed_case_text`: the case ``<point>-s<seed>``), so that every difference gets a between-seed
error. Points run on a local process pool, or with ``--scheduler ADDRESS`` on a
``dask.distributed`` cluster (one numba thread per point; for SLURM start the cluster with
dask-jobqueue, e.g. ``SLURMCluster(cores=1, processes=1, memory="4GB").scale(jobs=32)`` and pass
its ``scheduler_address``). ``--estimate`` prints the steps and the compute a sweep needs without
running it.

For every run: wall time, particle-steps, ns per particle-step, each observable with its standard
error; then per setting the cost and each observable's difference from the most accurate setting
(given by ``reference`` or, by default, the costliest) with its error and status, per observable
the Pareto front of cost against error and the cheapest settings that keep the observable within
each tolerance of the converged value, and the large-N limit over a size axis
(:mod:`harness.sweep_analysis`). Written to ``DIR/sweeps/<name>/sweep.json`` (with the total
compute) and ``report.html`` (drawn by :mod:`harness.report.sweep_report`).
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
from harness.case import EngineName, Ensemble, ObservableName
from harness.caseio import (VALIDATION_ONLY, CaseError, Problem, canonical_case, drop_paths,
                            parse_case, parse_yaml, validate_model)
from harness.models import SWEEP_SCHEMA, checked
from harness.stats import scatter_over_claimed
# The page is drawn by the report package with the case reports' templates and stylesheet; the
# names stay importable from here (harness report and callers of run_sweep use them).
from harness.report.sweep_report import STABILITY_FILE, render_sweep_report, write_sweep_report
# The analysis has a module of its own; its names stay importable from here.
from harness.sweep_analysis import DEFAULT_TOLERANCES, _pareto, analyse  # noqa: F401

Scalar = Union[float, int, str, bool]
#: ns per particle-step of ``--estimate`` (one core; README "Speed"): reference engine, YADE
ESTIMATE_NS = {"reference": 40.0, "yade": 460.0}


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
    ensemble: Optional[Ensemble] = Field(
        None, description="Run every point on these packings (packing.seed varied, as harness "
                          "compare --seeds): differences get a between-seed error (paired over "
                          "the seeds). None: one run per point.")
    physics_axes: Optional[list[str]] = Field(
        None, description="Axes that change the physics (labelled, never 'cheaper at equal "
                          "accuracy' unless within errors); None: those of "
                          "harness.sweep_analysis.PHYSICS_AXES.")
    finite_size_exponent: float = Field(
        0.5, gt=0, le=2, allow_inf_nan=False,
        description="p of the large-N fit value = a + b N^-p over a packing.n_particles axis [-].")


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


def _mean_radius(diameter: dict) -> float:
    """Mean radius of a uniform diameter distribution (a case's ``packing.diameter``; the
    schema's defaults where a field is absent) [length]."""
    return 0.25 * (float(diameter.get("d_min", 1.0)) + float(diameter.get("d_max", 3.0)))


#: the validation-only fields as dotted axis names (:data:`harness.caseio.VALIDATION_ONLY`)
PERMISSION_AXES = frozenset(".".join(p) for p in VALIDATION_ONLY)


def point_case(base: dict, settings: dict[str, Scalar], sweep: str, engines: list[str]) -> dict:
    """The case dict of one point (its ``engines`` are the point's engine axis value or ``engines``)."""
    d = copy.deepcopy(base)
    d["engines"] = [settings["engine"]] if "engine" in settings else list(engines)
    for axis, value in settings.items():
        if axis == "engine":
            continue
        elif axis == "stiffness_number":
            # kn of two mean discs is E r_mean: E = (kn/P0) P0 / r_mean
            r_mean = _mean_radius(_get(d, "packing.diameter", {}) or {})
            _set(d, "material.young", float(value) * float(_get(d, "protocol.pressure")) / r_mean)
        else:
            _set(d, axis, value)
    # a validation-only field (a permission) does not rename the point: its finished runs stay
    named = drop_paths(copy.deepcopy(d), VALIDATION_ONLY)
    canon = json.dumps({k: v for k, v in named.items() if k not in ("name", "description")}, sort_keys=True)
    digest = hashlib.sha256(canon.encode()).hexdigest()[:10]
    d["name"] = f"{sweep}-{digest}"
    # the description is part of the case (and of its hash): a validation-only axis stays out
    d["description"] = "sweep point: " + ", ".join(f"{k}={v}" for k, v in settings.items()
                                                   if k not in PERMISSION_AXES)
    d["tier"] = d.get("tier", "validation")
    d["checks"] = {}
    return d


def point_runs(d: dict, spec: SweepSpec) -> list[tuple[Optional[int], str, str]]:
    """(seed, case text, case name) of every run of one point: the point itself, or with an
    ensemble one case per packing (:func:`harness.ensemble.seed_case_text`, ``<point>-s<seed>``).
    Raises CaseError (the point with the ensemble section must be a valid case)."""
    text = yaml.safe_dump(d, sort_keys=False)
    if spec.ensemble is None:
        return [(None, text, d["name"])]
    from harness.ensemble import seed_case_text

    with_ens = dict(d, ensemble=spec.ensemble.model_dump(exclude_none=True))
    loaded = parse_case(yaml.safe_dump(with_ens, sort_keys=False), f"{d['name']}.yaml")
    seeds = loaded.case.ensemble.seed_list(loaded.case.packing.seed)
    return [(seed, *seed_case_text(loaded, seed)) for seed in seeds]


def grid(spec: SweepSpec) -> list[dict[str, Scalar]]:
    names = list(spec.axes)
    if spec.combine == "zip":
        lengths = {len(v) for v in spec.axes.values()}
        if len(lengths) != 1:
            raise ValueError("combine: zip needs axes of equal length")
        return [dict(zip(names, vals)) for vals in zip(*spec.axes.values())]
    return [dict(zip(names, vals)) for vals in itertools.product(*spec.axes.values())]


#: fields of a case that do not change what a run measures: left out of a sweep's context hash
#: (the packing seed too: the runs of a setting differ only by it)
CONTEXT_IGNORED = ("name", "description", "tier", "engines", "checks", "ensemble")
CONTEXT_IGNORED_DOTTED = ("packing.seed", "numerics.threads", "numerics.checkpoint_every_s")


def sweep_context(spec: SweepSpec, base: dict) -> dict:
    """The setting a sweep's axes depart from (``sweep.json``'s ``context``): the base case with
    every axis that takes one value at all points applied. ``case_hash`` hashes that case's
    canonical form (:func:`harness.caseio.canonical_case`: as validated, so a default left implicit
    and one written out hash alike) without the fields that do not change what a run measures
    (:data:`CONTEXT_IGNORED`, :data:`CONTEXT_IGNORED_DOTTED`);
    two sweeps of one hash vary different knobs about the same setting
    (:mod:`harness.knobs_front`). ``settings``: the value each varying axis takes in it, which
    names the sweep's point that *is* the context (when the grid has one)."""
    points = grid(spec)
    constant = {a: points[0][a] for a in spec.axes if all(p[a] == points[0][a] for p in points)}
    d = point_case(base, constant, "context", spec.engines)
    case = parse_case(yaml.safe_dump(d, sort_keys=False), "context.yaml").case
    dump = case.model_dump(mode="json", by_alias=True)     # every value, for the settings
    ignored = [(k,) for k in CONTEXT_IGNORED] + [tuple(k.split(".")) for k in CONTEXT_IGNORED_DOTTED]
    # the hash of the case's own canonical form (a field added to the schema later, left at its
    # neutral default, and a validation-only one do not count), less what a run does not measure
    canon = drop_paths(canonical_case(case), ignored)
    settings: dict[str, Scalar] = {}
    for axis in spec.axes:
        if axis in constant or axis == "engine" or axis in CONTEXT_IGNORED_DOTTED:
            continue    # a seed (or thread) axis is no knob: it names no context point
        if axis == "stiffness_number":
            # the inverse of point_case's E = (kn/P0) P0 / r_mean
            r_mean = _mean_radius(dump["packing"]["diameter"])
            settings[axis] = float(dump["material"]["young"]) * r_mean / float(dump["protocol"]["pressure"])
        else:
            settings[axis] = _get(dump, axis)
    digest = hashlib.sha256(json.dumps(canon, sort_keys=True).encode()).hexdigest()[:16]
    return {"case_hash": digest, "settings": settings}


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
            # no resume: the reference adapter resumes from a checkpoint or a published
            # trajectory of the same case hash without comparing the engine version, so one left
            # by older engine code would be taken as current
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
            sd, rms, ratio = scatter_over_claimed(vals, ses)
            out.append({"observable": obs, "engine": engine, "n": len(vals),
                        "mean": sum(vals) / len(vals), "sd": sd, "rms_stderr": rms,
                        "ratio": ratio, "n_without_stderr": bare})
    return out


def _spec_problems(spec: SweepSpec, lines, fname: str) -> list[Problem]:
    """Rules of a sweep file beyond its schema: each a FILE:LINE: field: message with the fix."""
    out = []
    if spec.combine == "zip" and len({len(v) for v in spec.axes.values()}) != 1:
        out.append(Problem(fname, lines.line_of(("combine",)), "combine",
                           "zip needs axes of equal length (found "
                           f"{', '.join(f'{k}: {len(v)}' for k, v in spec.axes.items())}); "
                           "give every axis as many values, or use combine: grid"))
    if spec.ensemble is not None and "packing.seed" in spec.axes:
        out.append(Problem(fname, lines.line_of(("axes", "packing.seed")), "axes.packing.seed",
                           "the ensemble section varies packing.seed; remove this axis or the "
                           "ensemble section"))
    for k, axis in enumerate(spec.physics_axes or []):
        if axis not in spec.axes:
            out.append(Problem(fname, lines.line_of(("physics_axes", k)), f"physics_axes[{k}]",
                               f"'{axis}' is not an axis of this sweep (axes: "
                               f"{', '.join(spec.axes)}); list axes only"))
    if spec.reference:
        bad = [k for k in spec.reference if k not in spec.axes]
        for k in bad:
            out.append(Problem(fname, lines.line_of(("reference", k)), f"reference.{k}",
                               f"not an axis of this sweep (axes: {', '.join(spec.axes)}); name "
                               "the reference point by its axis values"))
        if not bad and not out and not any(all(g.get(k) == v for k, v in spec.reference.items())
                                           for g in grid(spec)):
            out.append(Problem(fname, lines.line_of(("reference",)), "reference",
                               f"no point of the grid has the settings {spec.reference}; use "
                               "values listed under axes"))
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
    problems = _spec_problems(spec, lines, fname)
    if problems:
        raise CaseError(problems)
    for k, settings in enumerate(grid(spec)):
        d = point_case(base, settings, spec.name, spec.engines)
        if spec.ensemble is not None:
            d["ensemble"] = spec.ensemble.model_dump(exclude_none=True)
        try:
            parse_case(yaml.safe_dump(d, sort_keys=False), f"{fname}#point{k}")
        except CaseError as exc:
            for p in exc.problems:
                axis = p.path if p.path in spec.axes else None
                if p.path.startswith("ensemble"):
                    problems.append(Problem(fname, lines.line_of(("ensemble",)), p.path, p.message))
                    continue
                where = ("axes", axis) if axis else ("axes",)
                problems.append(Problem(fname, lines.line_of(where), f"axes.{axis}" if axis else "axes",
                                        f"point {k} {settings}: {p.path}: {p.message}"))
    if problems:
        raise CaseError(sorted(set(problems), key=lambda p: (p.line, p.path, p.message)))
    return spec, base


def planned_runs(spec: SweepSpec, base: dict, sweep_dir: Path) -> list[dict]:
    """Every run of the sweep: its task (for :func:`run_point`), settings, seed and point name."""
    runs = []
    for settings in grid(spec):
        d = point_case(base, settings, spec.name, spec.engines)
        for seed, text, name in point_runs(d, spec):
            for engine in d["engines"]:
                runs.append({"task": (text, f"{name}.yaml", engine, str(sweep_dir)),
                             "settings": settings, "seed": seed, "point": d["name"]})
    return runs


def estimate(spec: SweepSpec, base: dict) -> dict:
    """What the sweep will cost, from its run plans alone: steps and particle-steps per run and
    in all, and the stepping time at :data:`ESTIMATE_NS` (preparation and analysis not
    included: they add a few per cent)."""
    from harness.run_plan import make_plan

    rows, total = [], {}
    for run in planned_runs(spec, base, Path(".")):
        text, fname, engine, _ = run["task"]
        loaded = parse_case(text, fname)
        steps = make_plan(loaded.case, loaded.hash).total_steps
        pk = loaded.case.packing
        n = getattr(pk, "n_particles", None) or len(getattr(pk, "bodies", []))
        ns = ESTIMATE_NS.get(engine, ESTIMATE_NS["reference"])
        rows.append({"settings": run["settings"], "seed": run["seed"], "engine": engine,
                     "steps": steps, "particle_steps": steps * n, "stepping_s": steps * n * ns * 1e-9})
        total[engine] = total.get(engine, 0.0) + rows[-1]["stepping_s"]
    return {"runs": rows, "n_runs": len(rows), "particle_steps": sum(r["particle_steps"] for r in rows),
            "stepping_s": total, "ns_per_particle_step": ESTIMATE_NS}


def compute_record(points: list[dict], wall_s: float) -> dict:
    """The total compute of a sweep's results (``compute`` of sweep.json)."""
    ok = [p for p in points if "error" not in p]
    run_wall = sum(float(p.get("wall_time_s") or 0.0) for p in points)
    return {"runs": len(points), "failed": len(points) - len(ok),
            "reused": sum(1 for p in ok if p.get("cached")),
            "particle_steps": sum(int(p["particle_steps"]) for p in ok),
            "stepping_s": sum(p["particle_steps"] * (p.get("ns_per_particle_step") or 0.0) * 1e-9 for p in ok),
            "run_wall_time_s": run_wall, "core_hours": run_wall / 3600.0, "this_call_wall_s": wall_s,
            "note": "run_wall_time_s sums every run's own wall time on one core (a reused run: "
                    "when it ran), the preparation of the packings not included"}


def run_sweep(path: Union[str, Path], out: Path, *, scheduler: Optional[str] = None,
              workers: Optional[int] = None, log=print) -> dict:
    spec, base = load_sweep(path)
    sweep_dir = Path(out) / "sweeps" / spec.name
    runs = planned_runs(spec, base, sweep_dir)
    log(f"sweep {spec.name}: {len(runs)} runs into {sweep_dir}")
    t0 = time.perf_counter()
    results = _execute([r["task"] for r in runs], scheduler, workers, log)
    for r, run in zip(results, runs):
        r["settings"] = run["settings"]
        if spec.ensemble is not None:
            r["seed"], r["point"] = run["seed"], run["point"]
    wall = time.perf_counter() - t0
    result = {"schema": SWEEP_SCHEMA, "name": spec.name, "description": spec.description,
              "base": spec.base, "axes": spec.axes, "observables": list(spec.observables),
              "ensemble": None if spec.ensemble is None else spec.ensemble.model_dump(exclude_none=True),
              "points": results, "wall_time_s": wall,
              "scheduler": scheduler or f"local pool ({workers or os.cpu_count()} workers)",
              "compute": compute_record(results, wall), "context": sweep_context(spec, base)}
    result["analysis"] = analyse(spec, results)
    write_json_atomic(sweep_dir / "sweep.json", checked(result, "sweep", sweep_dir / "sweep.json"))
    from harness.tables import sweep_table, write_csv

    write_csv(sweep_dir / "sweep.csv", sweep_table(result))
    write_sweep_report(sweep_dir, Path(out) / STABILITY_FILE)
    return result


def _estimate_cli(path: str) -> int:
    spec, base = load_sweep(path)
    e = estimate(spec, base)
    for engine, sec in e["stepping_s"].items():
        print(f"sweep {spec.name}: {e['n_runs']} runs, {e['particle_steps']:.3g} particle-steps; "
              f"{engine} at {e['ns_per_particle_step'].get(engine, 40.0):g} ns per particle-step: "
              f"{sec:.3g} s = {sec / 3600:.3g} core-hours of stepping (preparation not included)")
    return 0


def sweep_cli(args) -> int:
    try:
        if getattr(args, "estimate", False):
            return _estimate_cli(args.sweep)
        result = run_sweep(args.sweep, Path(args.out), scheduler=args.scheduler, workers=args.workers)
    except CaseError as exc:
        for p in exc.problems:
            print(p, file=sys.stderr)
        return 2
    failed = [p for p in result["points"] if "error" in p]
    for r in result["analysis"]["recommendations"]:
        c = r["cheapest"]
        where = "none within tolerance" if c is None else (
            f"{json.dumps(c['settings'])} (error {c['error']:.3g}"
            + (f", bound {c['error_bound']:.3g}" if c.get("error_bound") is not None else "")
            + f", {c['status']}, cost x{c['cost_relative_to_reference']:.3g}"
            + (", physics changed" if c.get("physics_changed") else "") + ")")
        print(f"{r['observable']:>24s} within {r['tolerance']:<6g}: {where}")
    c = result["compute"]
    print(f"sweep {result['name']}: {len(result['points'])} runs, {len(failed)} failed, "
          f"{result['wall_time_s']:.0f} s ({c['core_hours']:.2f} core-hours in the runs) -> "
          f"{Path(args.out) / 'sweeps' / result['name']}")
    return 1 if failed else 0
