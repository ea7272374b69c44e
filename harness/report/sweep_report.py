"""The sweep page ``DIR/sweeps/<name>/report.html``: the cheapest settings within each tolerance,
the cost-against-error fronts, every setting with its differences from the reference (error,
status, physics label), the large-N limits of a size axis, every run, the total compute, the
scatter across points against the claimed standard errors, and the stability map of
``DIR/stability.json`` (:mod:`harness.stability`).

Drawn from ``sweep.json`` (and the stability map when it exists) with the templates, macros and
stylesheet of the case reports (``sweep_report.html``), so the two kinds of page look and escape
alike and re-render byte for byte. Numbers keep the precision the sweep page always had (e.g.
4 digits for a value, 3 for an error); they are formatted here, not in the template.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

from harness.atomic import write_text_atomic
from harness.ensemble_errors import POOLED_FILE
from harness.report.tables import Table, cell, row

STABILITY_FILE = "stability.json"   # DIR/stability.json: python -m harness.stability --out ...


@dataclass
class Front:
    id: str                 # front-<observable>
    observable: str
    svg: str                # inline <svg> (figures_extra.fig_pareto_front)


@dataclass
class StabilityView:
    source: str             # the stability.json shown, or looked for
    extremes: Optional[Table] = None      # None: no map at ``source``
    critical_dt: Optional[Table] = None


@dataclass
class SweepView:
    """Everything ``sweep_report.html`` shows."""

    name: str
    description: str
    base: str
    n_points: int
    reference_point: str    # JSON of the most accurate point (case, engine, settings)
    recommendations: Table
    fronts: list[Front]
    points: Table
    scatter: Optional[Table]
    stability: StabilityView
    settings: Optional[Table] = None      # None: a version-1 file (no groups)
    finite_size: Optional[Table] = None   # None: no size axis of 3 values
    compute: str = ""                     # one line: runs, particle-steps, core-hours
    method: str = ""                      # how cost and differences are measured


def _settings(s) -> str:
    return json.dumps(s)


def _g(x, spec: str = ".3g") -> str:
    return "-" if x is None else format(x, spec)


def physics_label(c: dict) -> str:
    """'physics changed' (and on what it differs) for a setting that changes the physics."""
    if not c.get("physics_changed"):
        return ""
    differs = c.get("differs_on") or []
    return "physics changed" + (f"; differs on {', '.join(differs)}" if differs else
                                "; agrees within errors")


def recommendations_table(result: dict) -> Table:
    """Per observable and tolerance: the cheapest point within it of the converged value."""
    rows = []
    for r in result["analysis"]["recommendations"]:
        c = r["cheapest"]
        head = [cell(str(r["observable"])), cell(f"{r['tolerance']:g}", "num"),
                cell(f"{r['converged_value']:.4g}", "num")]
        if c is None:
            rows.append(row(*head, cell("none within tolerance", span=4),
                            cell(str(r.get("note") or ""), "note"), css="v-fail"))
        else:
            notes = "; ".join(x for x in (c.get("status"), physics_label(c), r.get("note")) if x)
            rows.append(row(*head, cell(_settings(c["settings"])), cell(f"{c['error']:.3g}", "num"),
                            cell(_g(c.get("error_bound")), "num"),
                            cell(f"{c['cost_relative_to_reference']:.3g}", "num"),
                            cell(notes, "note"), css="v-pass"))
    return Table(["observable", "tolerance", "converged", "cheapest settings", "error",
                  "error bound", "cost / reference", "notes"], rows, "sweep-recommendations",
                 "no recommendations in sweep.json (no point ran, or no observable of the "
                 "reference point has a value)")


def settings_table(result: dict) -> Optional[Table]:
    """One row per setting (its runs over the ensemble): seeds, cost, the physics label, and per
    observable the mean ± error and the difference from the reference ± its error with its
    status. None for a version-1 file."""
    groups = (result.get("analysis") or {}).get("groups")
    if groups is None:
        return None
    obs = list(result["observables"])
    rows = []
    for g in groups:
        cells = []
        for o in obs:
            d = g["observables"].get(o) or {}
            if d.get("mean") is None:
                cells.append(cell("-", "num"))
                continue
            text = f"{d['mean']:.4g}" + (f" ± {d['stderr']:.2g}" if d.get("stderr") is not None else "")
            if d.get("status") != "reference" and d.get("difference") is not None:
                text += f"; Δ {d['difference']:+.3g}" + (
                    f" ± {d['stderr_difference']:.2g}" if d.get("stderr_difference") is not None else "")
            text += f" ({d.get('status')})"
            cells.append(cell(text, "num"))
        rows.append(row(cell(_settings(g["settings"])), cell(str(g["engine"])),
                        cell(str(len(g["seeds"]) or g["n_runs"]), "num"),
                        cell(_g(g.get("cost_s")), "num"), cell(_g(g.get("ns_per_particle_step")), "num"),
                        cell(physics_label(g), "note"), *cells,
                        css="v-fail" if g.get("physics_changed") else ""))
    return Table(["settings", "engine", "packings", "cost s", "ns per particle-step", "physics"]
                 + [str(o) for o in obs], rows, "sweep-settings", "sweep.json lists no settings")


def finite_size_table(result: dict) -> Optional[Table]:
    """The large-N fit of each observable: status, limit ± error, goodness of fit and the
    smallest N within each tolerance (None without fits)."""
    fits = (result.get("analysis") or {}).get("finite_size")
    if not fits:
        return None
    rows = []
    for f in fits:
        limit = "-" if f.get("limit") is None else (
            f"{f['limit']:.4g} ± {f['limit_stderr']:.2g}" if f.get("limit_stderr") is not None
            else f"{f['limit']:.4g}")
        smallest = ", ".join(f"{s['tolerance']:g}: " + ("none" if s["n_particles"] is None
                                                        else f"{s['n_particles']:g}")
                             for s in f.get("smallest_size") or [])
        fit = "-" if f.get("chi2") is None else f"{f['chi2']:.3g} / {f['dof']} (p = {f['p_value']:.2g})"
        rows.append(row(cell(str(f["observable"])), cell(_settings(f["settings"]) if f["settings"] else ""),
                        cell(str(f["status"])), cell(limit, "num"), cell(fit, "num"),
                        cell(smallest or "-"), cell(str(f.get("reason") or ""), "note"),
                        css="v-pass" if f["status"] in ("extrapolated", "no trend") else "v-fail"))
    return Table(["observable", "other settings", "status", "large-N limit", "chi^2 / dof",
                  "smallest N within tolerance", "why"], rows, "sweep-finite-size")


def compute_line(result: dict) -> str:
    """The total compute of the sweep's results, in one line ('' for a version-1 file)."""
    c = result.get("compute")
    if not c:
        return ""
    return (f"{c['runs']} runs ({c['reused']} reused, {c['failed']} failed), "
            f"{c['particle_steps']:.3g} particle-steps, {c['stepping_s']:.0f} s of stepping, "
            f"{c['run_wall_time_s']:.0f} s of run wall time = {c['core_hours']:.2f} core-hours "
            f"({c['note']}); this call {c['this_call_wall_s']:.0f} s")


def method_line(result: dict) -> str:
    """How costs and differences are measured ('' for a version-1 file)."""
    a = result.get("analysis") or {}
    if a.get("groups") is None:
        return ""
    ens = result.get("ensemble")
    seeds = "one run per setting" if not ens else (
        f"every setting on the packings {ens['seeds']}" if ens.get("seeds") else
        f"every setting on {ens.get('n_seeds')} packings")
    methods = sorted({d["method"] for g in a["groups"] for d in g["observables"].values()
                      if d.get("method") and d.get("status") not in ("reference", "not computed")})
    return (f"{seeds}; cost measure {a.get('cost_measure')}: {a.get('cost')}; differences "
            f"(level {a.get('level')}): {'; '.join(methods) or '-'}; physics axes: "
            f"{', '.join(a.get('physics_axes') or []) or 'none'}")


def points_table(result: dict) -> Table:
    """One row per point: settings, engine, cost and each observable ± its standard error."""
    obs = list(result["observables"])
    rows = []
    for p in result["points"]:
        where = _settings(p["settings"]) + (f" seed {p['seed']}" if p.get("seed") is not None else "")
        if "error" in p:
            rows.append(row(cell(where), cell(str(p["engine"])),
                            cell(str(p["error"]), span=2 + len(obs)), css="v-fail"))
            continue
        cells = []
        for o in obs:
            v = p["observables"].get(o, {})
            cells.append(cell("-", "num") if v.get("value") is None else cell(
                f"{v['value']:.4g}" + (f" ± {v['stderr']:.2g}" if v.get("stderr") is not None else ""),
                "num"))
        rows.append(row(cell(where), cell(str(p["engine"])),
                        cell(f"{p['particle_steps']:.3g}", "num"),
                        cell(f"{(p['wall_time_s'] or 0):.1f}", "num"), *cells))
    return Table(["settings", "engine", "particle-steps", "wall s"] + [str(o) for o in obs], rows,
                 "sweep-points", "sweep.json lists no points")


def scatter_table(result: dict, pooled: Optional[dict] = None) -> Optional[Table]:
    """:func:`harness.sweep.scatter_against_stderr` as a table (None when no observable has
    three points with errors). With ``pooled`` (a ``pooled_errors.json``,
    :mod:`harness.ensemble_errors`), a last column gives the ratio with the correlation time
    pooled over the points ("-" for observables it does not cover)."""
    from harness.sweep import scatter_against_stderr

    out = scatter_against_stderr(result)
    if not out:
        return None
    pooled_ratio = {(r["observable"], r["engine"]): r.get("sd_over_rms_pooled")
                    for r in (pooled or {}).get("rows", [])}
    rows = []
    for r in out:
        n = f"{r['n']}" + (f" (+{r['n_without_stderr']} without se)" if r.get("n_without_stderr") else "")
        cells = [cell(str(r["observable"])), cell(str(r.get("engine", ""))), cell(n, "num"),
                 cell(f"{r['mean']:.4g}", "num"), cell(f"{r['sd']:.3g}", "num"),
                 cell(f"{r['rms_stderr']:.3g}", "num"),
                 cell("-" if r["ratio"] is None else f"{r['ratio']:.2f}", "num")]
        if pooled is not None:
            pr = pooled_ratio.get((r["observable"], r.get("engine", "")))
            cells.append(cell("-" if pr is None else f"{pr:.2f}", "num"))
        rows.append(row(*cells))
    head = ["observable", "engine", "points", "mean", "sd across points", "rms claimed se",
            "ratio"]
    if pooled is not None:
        head.append("ratio, tau_int pooled over the points")
    return Table(head, rows, "scatter-table")


def stability_view(stability: Optional[dict], source: str) -> StabilityView:
    """The stability map as two tables: the extreme settings, and the critical dt factors beside
    the linear bounds (both None without a map: the page says how to make one)."""
    if not stability:
        return StabilityView(source)
    ext = []
    for r in stability.get("extremes", []):
        phi = (r.get("observables") or {}).get("solid_fraction")
        ext.append(row(cell(str(r.get("label"))), cell(str(r.get("status"))),
                       cell(str(r.get("steps", "-")), "num"),
                       cell(f"{(r.get('wall_time_s') or 0):.1f}", "num"),
                       cell("-" if phi is None else f"{phi:.4f}", "num"),
                       cell(str(r.get("message", "")), "note"),
                       css="v-pass" if r.get("status") == "ran" else "v-fail"))
    crit = []
    for r in stability.get("critical_dt", []):
        c = r.get("critical")
        crit.append(row(cell("yes" if r.get("rotation_and_friction") else "no"),
                        cell(str(r.get("damping")), "num"),
                        cell(str(r.get("reason", "-")) if c is None else f"{c:.3f}", "num"),
                        cell(f"{r.get('linear_bound', 0):.3f}", "num"),
                        cell(str(r.get("n", "-")), "num"), cell(str(r.get("steps", "-")), "num")))
    return StabilityView(
        source,
        Table(["setting", "outcome", "steps", "wall s", "solid fraction", "message"], ext,
              "stability-extremes", "stability.json lists no extreme settings"),
        Table(["friction and rotation", "damping", "critical dt / sqrt(m_min/kn_max)",
               "linear bound", "N", "steps"], crit, "stability-dt",
              "stability.json lists no critical dt"))


def sweep_view(result: dict, stability: Optional[dict] = None,
               stability_source: str = STABILITY_FILE, pooled: Optional[dict] = None
               ) -> SweepView:
    """What the report of one sweep says (``result``: a validated ``sweep.json``)."""
    from harness.report.figures_extra import fig_pareto_front

    fronts = [Front(f"front-{obs}", obs, fig_pareto_front(front, obs))
              for obs, front in result["analysis"]["fronts"].items()]
    return SweepView(name=str(result["name"]), description=str(result.get("description", "")),
                     base=str(result["base"]), n_points=len(result["points"]),
                     reference_point=json.dumps(result["analysis"]["reference_point"]),
                     recommendations=recommendations_table(result), fronts=fronts,
                     points=points_table(result), scatter=scatter_table(result, pooled),
                     stability=stability_view(stability, stability_source),
                     settings=settings_table(result), finite_size=finite_size_table(result),
                     compute=compute_line(result), method=method_line(result))


def render_sweep_report(result: dict, stability: Optional[dict] = None,
                        stability_source: str = STABILITY_FILE,
                        pooled: Optional[dict] = None) -> str:
    from harness.report.render import render

    return render("sweep_report.html", sweep_view(result, stability, stability_source, pooled))


def read_optional_json(path: Path) -> Optional[dict]:
    """The JSON at ``path`` (the stability map, or a sweep's ``pooled_errors.json``); None when
    absent or not JSON (the page then says how to make one, or leaves the column out)."""
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except ValueError:
        return None


def write_sweep_report(sweep_dir: Union[str, Path], stability_path: Union[str, Path]) -> Path:
    """(Re)write ``sweep_dir/report.html`` from its ``sweep.json`` and the stability map (if the
    file exists); returns the report path. A ``sweep.json`` that does not validate raises
    :class:`harness.models.ResultFileError` (one line: file, field, fix)."""
    from harness.models import load_result

    sweep_dir = Path(sweep_dir)
    result = load_result(sweep_dir / "sweep.json", "sweep")
    stability_path = Path(stability_path)
    path = sweep_dir / "report.html"
    write_text_atomic(path, render_sweep_report(result, read_optional_json(stability_path),
                                                str(stability_path),
                                                read_optional_json(sweep_dir / POOLED_FILE)))
    return path
