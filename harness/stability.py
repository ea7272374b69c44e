"""Numerical stability at the extremes: what a user should expect when pushing a setting.

* :func:`critical_dt_factor`: the largest ``dt/sqrt(m_min/kn_max)`` at which leapfrog stays
  stable on a dense packing, found by bisection, with and without rotation (friction) and
  damping, set beside the linear-stability bounds of :func:`harness.case.dt_factor_bound`.
* :func:`extreme_run`: one short run (preparation, then shear) at an extreme setting; its
  outcome is either a run whose observables are all finite (or null with a reason) or the
  blow-up guard's one-line error — never a NaN in a result.

``python -m harness.stability [--quick] [--out FILE]`` measures the whole map (the benchmark;
its table goes into the report), the quick subset is in ``tests/test_stability.py``.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from harness.atomic import write_json_atomic

BASE_CASE = {
    "name": "extreme", "tier": "validation", "engines": ["reference"],
    "packing": {"kind": "generated", "n_particles": 200, "diameter": {"d_min": 1.0, "d_max": 3.0}, "seed": 3},
    "material": {"density": 1.0, "young": 1.0e4, "poisson": 0.5, "friction_coefficient": 0.5},
    "protocol": {"pressure": 10.0, "preparation": {"strain_rate_max": 0.05, "damping": 0.2, "max_steps": 400000},
                 "shear": {"inertial_number": 1.0e-2, "strain": 0.05, "strain_rate_max": 0.02, "damping": 0.0}},
    "numerics": {"dt_factor": 0.1, "output": {"frame_strain": 0.001}},
}


# ------------------------------------------------------------------------------- critical dt
def _is_stable(state, factor: float, frictional: bool, damping: float, steps: int) -> bool:
    from harness.bench import engine_params
    from reference_engine.simulate import MODE_FIXED, BlowUp, Simulation

    base = engine_params()
    p = engine_params(dt=base.dt / 0.1 * factor, friction_angle=base.friction_angle if frictional else 0.0)
    sim = Simulation(state, p, track_nonaffine=False)
    try:
        for _ in range(max(1, steps // 200)):
            sim.run(200, mode=MODE_FIXED, damping=damping)
    except BlowUp:
        return False
    return bool(np.all(np.isfinite(sim.pos)))


def critical_dt_factor(n: int = 200, *, frictional: bool, damping: float, lo: float = 0.2,
                       hi: float = 6.0, rel_tol: float = 0.02, steps: int = 4000) -> dict:
    """Bisection for the stability limit on a dense, agitated packing in a fixed cell."""
    from harness.bench import dense_packing
    from reference_engine.state import InitialState

    packing = dense_packing(n)
    rng = np.random.default_rng(0)
    v = rng.normal(0.0, 0.05, packing.position.shape)
    v -= v.mean(axis=0)
    state = InitialState(packing.radius, packing.mass, packing.inertia, packing.position, v,
                         rng.normal(0.0, 0.05, packing.n), packing.cell)
    if not _is_stable(state, lo, frictional, damping, steps):
        return {"critical": None, "reason": f"unstable already at {lo}"}
    if _is_stable(state, hi, frictional, damping, steps):
        return {"critical": None, "reason": f"stable up to {hi}"}
    while hi / lo > 1 + rel_tol:
        mid = math.sqrt(lo * hi)
        if _is_stable(state, mid, frictional, damping, steps):
            lo = mid
        else:
            hi = mid
    return {"critical": math.sqrt(lo * hi), "bracket": [lo, hi], "steps": steps, "n": n}


def dt_map(n: int = 200, steps: int = 4000) -> list[dict]:
    from harness.case import Material, dt_factor_bound

    rows = []
    for frictional in (False, True):
        mat = Material(density=1.0, young=1e4, poisson=0.5, friction_coefficient=0.5 if frictional else 0.0)
        for damping in (0.0, 0.2, 0.7):
            r = critical_dt_factor(n, frictional=frictional, damping=damping, steps=steps)
            r.update({"rotation_and_friction": frictional, "damping": damping,
                      "linear_bound": dt_factor_bound(mat)})
            rows.append(r)
    return rows


# ---------------------------------------------------------------------------- extreme settings
EXTREMES = [
    ("stiffness number kn/P0 = 1e2", {"material.young": 1.0e3}),
    ("stiffness number kn/P0 = 1e6", {"material.young": 1.0e7, "protocol.shear.strain": 0.01,
                                      "protocol.preparation.max_steps": 4_000_000}),
    ("friction coefficient 0", {"material.friction_coefficient": 0.0}),
    ("friction coefficient 10", {"material.friction_coefficient": 10.0}),
    ("damping 0.9 (shear)", {"protocol.shear.damping": 0.9}),
    ("monodisperse", {"packing.diameter.d_max": 1.0}),
    ("size ratio 10", {"packing.diameter.d_max": 10.0, "packing.n_particles": 600}),
    ("16 discs", {"packing.n_particles": 16, "packing.diameter.d_max": 2.0}),
    ("64000 discs", {"packing.n_particles": 64000, "protocol.shear.strain": 0.002}),
    ("inertial number 1e-5", {"protocol.shear.inertial_number": 1.0e-5, "protocol.shear.strain": 0.0005,
                              "numerics.output.frame_strain": 0.00005}),
    ("inertial number 0.3", {"protocol.shear.inertial_number": 0.3}),
]
QUICK = ("friction coefficient 0", "friction coefficient 10", "damping 0.9 (shear)", "monodisperse",
         "16 discs", "inertial number 0.3", "stiffness number kn/P0 = 1e2")


def _set(d: dict, dotted: str, value) -> None:
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    d[keys[-1]] = value


def extreme_case_text(label: str, overrides: dict) -> str:
    d = copy.deepcopy(BASE_CASE)
    for k, v in overrides.items():
        _set(d, k, v)
    d["description"] = f"stability at the extremes: {label}"
    return yaml.safe_dump(d, sort_keys=False)


def _nan_free(obj) -> bool:
    if isinstance(obj, dict):
        return all(_nan_free(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_nan_free(v) for v in obj)
    if isinstance(obj, float):
        return math.isfinite(obj)
    return True


def extreme_run(label: str, overrides: dict, out: Path) -> dict:
    """Run one extreme setting; returns its outcome (status ok or blow-up, never NaN)."""
    from harness.caseio import CaseError, parse_case
    from harness.engines import EngineError, run_engine

    text = extreme_case_text(label, overrides)
    t0 = time.perf_counter()
    try:
        loaded = parse_case(text, f"extreme:{label}")
    except CaseError as exc:
        return {"label": label, "status": "refused by the schema", "message": str(exc.problems[0])}
    try:
        summary = run_engine(loaded, "reference", Path(out))
    except EngineError as exc:
        status = "stopped by the blow-up guard" if exc.blow_up else "stopped by the engine"
        return {"label": label, "status": status, "message": str(exc),
                "wall_time_s": time.perf_counter() - t0}
    obs = summary["observables"]
    scalars = {k: v.get("value") for k, v in obs.items() if isinstance(v, dict) and "value" in v}
    return {"label": label, "status": "ran", "nan_free": _nan_free(summary), "steps": summary["steps"],
            "wall_time_s": time.perf_counter() - t0, "ns_per_particle_step": summary["ns_per_particle_step"],
            "observables": scalars}


def stability_map(out: Path, quick: bool = False, log=print) -> dict:
    from harness.progress import bar

    result = {"schema": "harness.stability/1", "extremes": []}
    todo = [(label, o) for label, o in EXTREMES if not quick or label in QUICK]
    runs_bar = bar(len(todo), "extreme settings", "run")
    for label, overrides in todo:
        r = extreme_run(label, overrides, out)
        runs_bar.update(1)
        result["extremes"].append(r)
        log(f"{label:35s} {r['status']}" + (f" ({r.get('message', '')[:120]})" if r["status"] != "ran" else
                                            f", {r['steps']} steps, {r['wall_time_s']:.1f} s"))
    runs_bar.close()
    result["critical_dt"] = dt_map(steps=2000 if quick else 4000)
    for r in result["critical_dt"]:
        log(f"critical dt factor, rotation={r['rotation_and_friction']}, damping={r['damping']}: "
            f"{r['critical']} (linear bound {r['linear_bound']:.3f})")
    return result


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m harness.stability", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="reports/stability.json")
    args = ap.parse_args(argv)
    out = Path(args.out)
    res = stability_map(out.parent / "stability_runs", quick=args.quick)
    write_json_atomic(out, res)
    print(json.dumps({"written": str(out)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
