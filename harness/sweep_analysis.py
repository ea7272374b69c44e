"""The analysis of a sweep (``analysis`` of ``sweep.json``): what each setting costs and how far
each observable moves from the most accurate setting, with an error bar, per observable the
Pareto front of cost against that error, the cheapest setting within each tolerance, and for a
size axis the large-N limit (:mod:`harness.finite_size`).

A *setting* (a group) is one point of the grid on one engine: one run, or one run per packing of
the sweep's ensemble (``ensemble:`` in the sweep file, the seeds of :class:`harness.case.Ensemble`).

* **Cost** of a setting: its particle-steps per packing x its ns per particle-step (the median
  over its runs, timed by the runs of this sweep), in seconds of stepping on one core
  (``cost_s``). Particle-steps alone miss what the arithmetic flavour or dropped physics save.
* **Difference** from the reference setting, per observable: with an ensemble the paired
  difference over the common seeds (:func:`harness.ensemble.paired`); without common seeds but
  with two or more packings each, Welch's difference (:func:`harness.ensemble.welch`); with one
  run each, the difference with the two runs' claimed standard errors in quadrature (the normal
  quantile). ``status``: ``resolved`` when ``|d| > t se``, else ``not resolved`` (a status, not
  an error value), ``no error`` when there is no standard error, ``not computed`` without a
  value, ``reference`` for the reference itself. ``error_bound = |d| + t se`` is the error a
  user must allow for at that setting (``t`` from the ensemble's ``level``, default 0.01).
* **Physics changed**: a setting whose value differs from the reference's on an axis that
  changes the physics (:data:`PHYSICS_AXES`, or the sweep's ``physics_axes``) is labelled so.
  It is on the front and recommended for an observable only when it agrees with the reference
  within the errors there (``not resolved``): never "cheaper at equal accuracy" otherwise.
* **Front**: the eligible settings not dominated in (cost, error bound); **recommendation**: per
  observable and tolerance the cheapest eligible setting whose error bound (or error, when it has
  no error bar) is within the tolerance.
"""
from __future__ import annotations

import json
import math
import statistics
from typing import Optional

from harness.case import ENSEMBLE_LEVEL

#: axes that change the physics rather than approximate it (a limit the reference approaches:
#: the time step, the flavour, N, the inertial and stiffness numbers are not in it)
PHYSICS_AXES = ("material.rotation", "material.friction_coefficient", "material.friction_angle",
                "material.poisson", "material.density", "packing.diameter.d_min",
                "packing.diameter.d_max", "protocol.pressure", "protocol.shear.damping",
                "protocol.shear.volume", "packing.aspect_ratio")
SIZE_AXIS = "packing.n_particles"
COST = ("cost_s: particle-steps per packing x ns per particle-step (median of the setting's runs, "
        "timed in this sweep) [s of stepping on one core]")
STATUSES = ("reference", "resolved", "not resolved", "no error", "not computed")
#: absolute tolerances per observable when the sweep file gives none [observable unit]
DEFAULT_TOLERANCES = {
    "solid_fraction": [0.002, 0.005], "coordination": [0.05, 0.1],
    "coordination_nonrattler": [0.05, 0.1], "friction_coefficient": [0.01, 0.02],
    "flatness_short": [0.2, 0.5], "flatness_long": [0.2, 0.5],
    "spectral_exponent": [0.05, 0.1], "diffusion_exponent": [0.02, 0.05],
    "diffusion_exponent_single": [0.02, 0.05],
}


def _pareto(costs: list[float], errors: list[float]) -> list[bool]:
    """Points not dominated (no other point is both cheaper-or-equal and more accurate)."""
    out = []
    for i, (c, e) in enumerate(zip(costs, errors)):
        dominated = any((c2 <= c and e2 <= e) and (c2 < c or e2 < e)
                        for j, (c2, e2) in enumerate(zip(costs, errors)) if j != i)
        out.append(not dominated)
    return out


# ---------------------------------------------------------------------------------- settings
def settings_groups(points: list[dict]) -> list[dict]:
    """The runs of a sweep grouped by setting (``point`` name, or case, and engine), in order."""
    groups: dict = {}
    for p in points:
        key = (p.get("point") or p["case"], p["engine"])
        g = groups.setdefault(key, {"case": key[0], "engine": key[1],
                                    "settings": p.get("settings") or {}, "runs": [], "failed": []})
        (g["failed"] if "error" in p else g["runs"]).append(p)
    for g in groups.values():
        runs = g["runs"]
        g["seeds"] = [r.get("seed") for r in runs if r.get("seed") is not None]
        g["particle_steps"] = int(round(statistics.mean(r["particle_steps"] for r in runs))) if runs else 0
        ns = [r["ns_per_particle_step"] for r in runs if r.get("ns_per_particle_step")]
        g["ns_per_particle_step"] = statistics.median(ns) if ns else None
        g["cost_s"] = g["particle_steps"] * g["ns_per_particle_step"] * 1e-9 if ns else None
        walls = [r["wall_time_s"] for r in runs if r.get("wall_time_s") is not None]
        g["wall_time_s"] = statistics.mean(walls) if walls else None
    return list(groups.values())


def _per_seed(group: dict, obs: str) -> tuple[dict, dict]:
    """seed -> value and seed -> claimed standard error of one observable (-k for runs
    without a seed: never paired)."""
    vals, ses = {}, {}
    for k, r in enumerate(group["runs"]):
        o = (r.get("observables") or {}).get(obs) or {}
        if o.get("value") is None:
            continue
        s = r.get("seed") if r.get("seed") is not None else -1 - k
        vals[s], ses[s] = float(o["value"]), o.get("stderr")
    return vals, ses


def difference(group: dict, ref: dict, obs: str, level: float) -> dict:
    """One observable of one setting: its mean (± between-seed error, or the single run's) and
    its difference from the reference with the status of the module docstring."""
    from scipy.stats import norm

    from harness.ensemble import PAIRED, _spread, paired, welch

    a, sa = _per_seed(group, obs)
    b, sb = _per_seed(ref, obs)
    sp = _spread(list(a.values()), list(sa.values()))
    single_se = next(iter(sa.values())) if len(a) == 1 else None
    out = {"n": sp["n"], "mean": sp["mean"], "sd_across_seeds": sp["sd_across_seeds"],
           "stderr": sp["stderr_of_mean"] if sp["n"] >= 2 else single_se,
           "difference": None, "stderr_difference": None, "dof": None, "t_crit": None,
           "method": None, "status": "not computed", "error": None, "error_bound": None}
    if not a or not b:
        out["method"] = "no value" if not a else "the reference has no value"
        return out
    if group is ref:
        out.update(difference=0.0, stderr_difference=0.0, method="reference", status="reference",
                   error=0.0, error_bound=0.0)
        return out
    pr = paired(a, b, level)
    if pr is not None:
        d, se, dof, t_crit = pr["difference"], pr["stderr_difference"], pr["dof"], pr["t_crit"]
        method = PAIRED.format(level=level) + f" ({pr['n_pairs']} seeds)"
    elif len(a) >= 2 and len(b) >= 2:
        w = welch(list(a.values()), list(b.values()), level)
        d, se, dof, t_crit = w["difference"], w["stderr_difference"], w["dof"], w["t_crit"]
        method = f"Welch difference of independent packings ({len(a)} and {len(b)})"
    else:
        # one run on at least one side: its claimed error (the other side's between-seed one)
        ref_sp = _spread(list(b.values()), list(sb.values()))
        d = out["mean"] - ref_sp["mean"]
        se_a = out["stderr"]
        se_b = next(iter(sb.values())) if len(b) == 1 else ref_sp["stderr_of_mean"]
        se = math.hypot(se_a, se_b) if se_a is not None and se_b is not None else None
        dof, t_crit = None, float(norm.ppf(1.0 - level / 2.0))
        method = "single runs: claimed standard errors in quadrature, normal quantile"
    out.update(difference=d, stderr_difference=se, dof=dof, t_crit=t_crit, method=method,
               error=abs(d))
    if se is None:
        out["status"] = "no error"
    else:
        out["status"] = "resolved" if abs(d) > t_crit * se else "not resolved"
        out["error_bound"] = abs(d) + t_crit * se
    return out


# ---------------------------------------------------------------------------------- analysis
def _reference(spec, ok: list[dict]) -> dict:
    if spec.reference:
        match = [g for g in ok if all(g["settings"].get(k) == v for k, v in spec.reference.items())]
        if not match:
            raise ValueError(f"sweep {spec.name}: no setting that ran has the reference settings "
                             f"{spec.reference}")
        return next((g for g in match if g["engine"] == spec.engines[0]), match[0])
    return max(ok, key=lambda g: g["particle_steps"])   # the first of equals: grid order


def physics_axes(spec) -> list[str]:
    """The axes of ``spec`` that change the physics (its ``physics_axes``, or the built-in list)."""
    given = getattr(spec, "physics_axes", None)
    return list(given) if given is not None else [a for a in spec.axes if a in PHYSICS_AXES]


def _ref(g: dict) -> dict:
    return {"case": g["case"], "engine": g["engine"], "settings": g["settings"]}


def analyse(spec, points: list[dict]) -> dict:
    """``sweep.json``'s ``analysis`` (see the module docstring)."""
    level = spec.ensemble.level if getattr(spec, "ensemble", None) else ENSEMBLE_LEVEL
    groups = settings_groups(points)
    ok = [g for g in groups if g["runs"]]
    out = {"reference_point": None, "fronts": {}, "recommendations": [], "level": level,
           "cost": COST, "physics_axes": physics_axes(spec), "groups": [], "finite_size": None}
    if not ok:
        return out
    ref = _reference(spec, ok)
    out["reference_point"] = _ref(ref)
    for g in ok:
        g["changed_physics"] = [a for a in out["physics_axes"]
                                if g["settings"].get(a) != ref["settings"].get(a)]
        g["observables"] = {obs: difference(g, ref, obs, level) for obs in spec.observables}
        g["differs_on"] = [o for o, r in g["observables"].items() if r["status"] == "resolved"]
    cost_key = "cost_s" if all(g["cost_s"] is not None for g in ok) else "particle_steps"
    out["cost_measure"] = cost_key
    for obs in spec.observables:
        if ref["observables"][obs]["mean"] is None:
            continue
        rows = [(g, g["observables"][obs]) for g in ok if g["observables"][obs]["error"] is not None]
        eligible = [not g["changed_physics"] or r["status"] == "not resolved" for g, r in rows]
        worst = [r["error_bound"] if r["error_bound"] is not None else r["error"] for _, r in rows]
        picked = [k for k, e in enumerate(eligible) if e]
        flags = dict(zip(picked, _pareto([rows[k][0][cost_key] for k in picked],
                                         [worst[k] for k in picked])))
        out["fronts"][obs] = [
            {**_ref(g), "particle_steps": g["particle_steps"], "wall_time_s": g["wall_time_s"],
             "cost_s": g["cost_s"], "ns_per_particle_step": g["ns_per_particle_step"],
             "error": r["error"], "error_bound": r["error_bound"], "stderr": r["stderr_difference"],
             "status": r["status"], "physics_changed": bool(g["changed_physics"]),
             "eligible": eligible[k], "pareto": flags.get(k, False)}
            for k, (g, r) in enumerate(rows)]
        for tol in spec.tolerances.get(obs, DEFAULT_TOLERANCES.get(obs, [])):
            good = [k for k in picked if worst[k] <= tol]
            left_out = [k for k, e in enumerate(eligible) if not e and rows[k][1]["error"] <= tol
                        and rows[k][0][cost_key] < ref[cost_key]]
            rec = {"observable": obs, "tolerance": tol, "converged_value": ref["observables"][obs]["mean"],
                   "cheapest": None,
                   "note": (f"{len(left_out)} setting(s) that change the physics left out: their "
                            "difference is resolved" if left_out else None)}
            if good:
                g, r = rows[min(good, key=lambda k: rows[k][0][cost_key])]
                rec["cheapest"] = {**_ref(g), "error": r["error"], "error_bound": r["error_bound"],
                                   "status": r["status"], "particle_steps": g["particle_steps"],
                                   "wall_time_s": g["wall_time_s"], "cost_s": g["cost_s"],
                                   "cost_relative_to_reference": g[cost_key] / ref[cost_key],
                                   "physics_changed": bool(g["changed_physics"]),
                                   "differs_on": g["differs_on"]}
            out["recommendations"].append(rec)
    out["groups"] = [{**_ref(g), "seeds": g["seeds"], "n_runs": len(g["runs"]),
                      "n_failed": len(g["failed"]), "particle_steps": g["particle_steps"],
                      "ns_per_particle_step": g["ns_per_particle_step"], "cost_s": g["cost_s"],
                      "wall_time_s": g["wall_time_s"], "physics_changed": bool(g["changed_physics"]),
                      "changed_physics": g["changed_physics"], "differs_on": g["differs_on"],
                      "observables": g["observables"]} for g in ok]
    out["finite_size"] = finite_size(spec, ok, level)
    return out


def finite_size(spec, ok: list[dict], level: float) -> Optional[list[dict]]:
    """Per observable (and per value of the other axes and engine) the fit of
    :func:`harness.finite_size.fit` against ``packing.n_particles`` and the smallest N within
    each tolerance of its limit; None without a size axis of 3 values or more."""
    from harness import finite_size as fs

    if len(spec.axes.get(SIZE_AXIS, [])) < 3:
        return None
    lines: dict = {}
    for g in ok:
        rest = {k: v for k, v in g["settings"].items() if k != SIZE_AXIS}
        lines.setdefault((json.dumps(rest, sort_keys=True), g["engine"]), []).append(g)
    out = []
    exponent = getattr(spec, "finite_size_exponent", 0.5)
    for (rest, engine), gs in lines.items():
        gs = sorted(gs, key=lambda g: g["settings"][SIZE_AXIS])
        sizes = [g["settings"][SIZE_AXIS] for g in gs]
        for obs in spec.observables:
            vals = [g["observables"][obs]["mean"] for g in gs]
            ses = [g["observables"][obs]["stderr"] for g in gs]
            res = fs.fit(sizes, vals, ses, exponent=exponent, level=level)
            tols = spec.tolerances.get(obs, DEFAULT_TOLERANCES.get(obs, []))
            res.update(observable=obs, engine=engine, settings=json.loads(rest), sizes=sizes,
                       values=vals, stderrs=ses, cost_s=[g["cost_s"] for g in gs],
                       smallest_size=[{"tolerance": t, "n_particles": fs.smallest_size(
                           res, sizes, vals, ses, t)} for t in tols])
            out.append(res)
    return out
