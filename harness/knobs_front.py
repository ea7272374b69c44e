"""One Pareto front per observable over all the knobs: the sweeps that vary different knobs about
the same setting, combined.

Each knob sweep (``cases/sweeps/time_step_slow.yaml``, ``system_size.yaml``, ``physics.yaml``, ...)
varies one knob, or two, about a *context*: the base case with the sweep's one-valued axes
applied (``sweep.json``'s ``context``, :func:`harness.sweep.sweep_context`). Sweeps whose contexts
hash alike form a *family*; a sweep of the family whose grid holds its context point (the setting
equal to the context on every axis) is a *member*. Then for a setting ``s`` of member A, which
differs from the context on A's knobs only, and the *overall reference* R (every member's knob at
that member's reference: the finest step, the largest N, the full physics):

    |f(s) - f(R)| <= e_A(s) + sum over the other members B of e_B(context)

where ``e_X(y)`` is the error bound ``|d| + t se`` of setting y in sweep X (its paired difference
from X's reference over X's packings, :mod:`harness.sweep_analysis`). The inequality is the
triangle inequality along a path that changes one knob at a time; it assumes the knobs do not
interact: that B's knob moves f as much at A's reference as at the context (a setting that
changes two knobs at once was not run, and is not predicted). ``combined_error`` is the same sum
of the ``|d|`` alone.

The front per observable: every eligible setting of every member (a setting that changes the
physics only where its difference is not resolved, as within one sweep), not dominated in (cost,
combined bound); cost is the setting's own seconds of stepping per packing, timed in its sweep.
The context point is in every member; it is listed once (from the first member by name). Per
tolerance the cheapest setting within it. A member whose context point has no error bound for
an observable is left out of that observable's front, and says so.

Drawn on ``DIR/sweeps/knobs.html`` (:mod:`harness.report.knobs_report`) and summarized in the
README table (:mod:`harness.knobs_table`). Derived from the sweeps' ``sweep.json`` only: no file of
its own.
"""
from __future__ import annotations

import statistics
from typing import Optional

from harness.sweep_analysis import DEFAULT_TOLERANCES, _pareto

ASSUMPTION = ("error bound = the setting's own bound in its sweep + the context point's bound in "
              "each other sweep of the family (the triangle inequality along one knob at a time; "
              "it assumes the knobs do not interact)")


def _matches(settings: dict, wanted: dict) -> bool:
    """Whether ``settings`` equal ``wanted`` on every axis of ``wanted`` (floats to 1e-12
    relative: a derived axis such as stiffness_number is recomputed, not read back)."""
    for k, v in wanted.items():
        got = settings.get(k)
        if isinstance(v, float) and isinstance(got, (int, float)) and not isinstance(got, bool):
            if abs(got - v) > 1e-12 * max(abs(v), 1.0):
                return False
        elif got != v:
            return False
    return True


def context_group(sweep: dict) -> Optional[dict]:
    """The setting of ``sweep`` that is its context (an entry of ``analysis.groups``), or None
    (no context recorded, a version-1 file without groups, a sweep that turns no knob, or a grid
    without that point)."""
    ctx = sweep.get("context")
    groups = (sweep.get("analysis") or {}).get("groups")
    if not ctx or not ctx["settings"] or not groups:
        return None     # no context, a version-1 file, or a sweep of no knob (over seeds only)
    return next((g for g in groups if _matches(g["settings"], ctx["settings"])), None)


def families(sweeps: list[dict]) -> list[dict]:
    """The families of two or more members among ``sweeps`` (validated ``sweep.json`` dicts), in
    the order of their first member by name; each ``{"case_hash", "members": [sweep...],
    "contexts": {name: context group}}`` (each member's :func:`context_group`, found once)."""
    by_hash: dict[str, list[tuple[dict, dict]]] = {}
    for s in sorted(sweeps, key=lambda s: s["name"]):
        g = context_group(s)
        if g is not None:
            by_hash.setdefault(s["context"]["case_hash"], []).append((s, g))
    return [{"case_hash": h, "members": [s for s, _ in m], "contexts": {s["name"]: g for s, g in m}}
            for h, m in by_hash.items() if len(m) >= 2]


def _knob_settings(sweep: dict, settings: dict) -> dict:
    """The axes of ``settings`` that vary in ``sweep`` (the knobs it turns)."""
    return {k: v for k, v in settings.items() if len(set(sweep["axes"].get(k, []))) > 1}


def observable_front(members: list[dict], contexts: dict[str, dict], obs: str) -> dict:
    """The combined front of one observable over the members that have it (module docstring);
    ``contexts``: each member's context group, by name (:func:`families`)."""
    base: dict[str, dict] = {}
    left_out: list[str] = []
    for s in members:
        if obs not in s["observables"]:
            continue
        d = contexts[s["name"]]["observables"].get(obs) or {}
        if d.get("error_bound") is None:
            left_out.append(f"{s['name']}: its context point has no error bound for {obs} "
                            f"({d.get('status', 'no value')})")
            continue
        base[s["name"]] = {"error": d["error"], "error_bound": d["error_bound"]}
    used = [s for s in members if s["name"] in base]
    rows: list[dict] = []
    for k, s in enumerate(used):
        others_bound = sum(b["error_bound"] for n, b in base.items() if n != s["name"])
        others_error = sum(b["error"] for n, b in base.items() if n != s["name"])
        ctx = contexts[s["name"]]
        for r in s["analysis"]["fronts"].get(obs, []):
            if not r.get("eligible", True) or r.get("error_bound") is None or r.get("cost_s") is None:
                continue
            is_context = r["case"] == ctx["case"] and r["engine"] == ctx["engine"]
            if is_context and k > 0:
                continue    # listed once, from the first member
            rows.append({"sweep": s["name"], "case": r["case"], "engine": r["engine"],
                         "settings": r["settings"], "knobs": _knob_settings(s, r["settings"]),
                         "context": is_context, "cost_s": r["cost_s"],
                         "particle_steps": r["particle_steps"],
                         "own_error_bound": r["error_bound"],
                         "error": r["error"] + others_error,
                         "error_bound": r["error_bound"] + others_bound,
                         "physics_changed": bool(r.get("physics_changed")),
                         "status": r.get("status")})
    flags = _pareto([r["cost_s"] for r in rows], [r["error_bound"] for r in rows])
    for r, f in zip(rows, flags):
        r["pareto"] = f
    context_cost = next((r["cost_s"] for r in rows if r["context"]), None)
    tols: list[float] = []
    for s in used:
        tols += [r["tolerance"] for r in s["analysis"]["recommendations"]
                 if r["observable"] == obs and r["tolerance"] not in tols]
    recs = []
    for tol in sorted(tols or DEFAULT_TOLERANCES.get(obs, [])):
        good = [r for r in rows if r["error_bound"] <= tol]
        best = min(good, key=lambda r: r["cost_s"]) if good else None
        recs.append({"tolerance": tol, "cheapest": best,
                     "cost_relative_to_context": (best["cost_s"] / context_cost
                                                  if best and context_cost else None)})
    return {"observable": obs, "members": [s["name"] for s in used],
            "context_error_bound": {n: b["error_bound"] for n, b in base.items()},
            "rows": rows, "recommendations": recs, "left_out": left_out,
            "context_cost_s": context_cost}


def family_fronts(family: dict) -> dict:
    """Everything the knobs page and the README table say of one family: its members, the
    context and overall-reference settings, and per observable the combined front."""
    members = family["members"]
    context: dict = {}
    reference: dict = {}
    for s in members:
        context.update(s["context"]["settings"])
        reference.update(_knob_settings(s, (s["analysis"]["reference_point"] or {}).get("settings") or {}))
    observables: list[str] = []
    for s in members:
        observables += [o for o in s["observables"] if o not in observables]
    fronts = {}
    for obs in observables:
        if sum(obs in s["observables"] for s in members) >= 2:
            f = observable_front(members, family["contexts"], obs)
            if len(f["members"]) >= 2:
                fronts[obs] = f
    costs = [r["cost_s"] for f in fronts.values() for r in f["rows"] if r["context"]]
    return {"case_hash": family["case_hash"], "sweeps": [s["name"] for s in members],
            "context": context, "reference": reference, "assumption": ASSUMPTION,
            "context_cost_s": statistics.median(costs) if costs else None, "fronts": fronts}
