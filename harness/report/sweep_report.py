"""The sweep page ``DIR/sweeps/<name>/report.html``: the cheapest settings within each tolerance,
the cost-against-error fronts, every point, the scatter across points against the claimed
standard errors, and the stability map of ``DIR/stability.json`` (:mod:`harness.stability`).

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


def _settings(s) -> str:
    return json.dumps(s)


def recommendations_table(result: dict) -> Table:
    """Per observable and tolerance: the cheapest point within it of the converged value."""
    rows = []
    for r in result["analysis"]["recommendations"]:
        c = r["cheapest"]
        head = [cell(str(r["observable"])), cell(f"{r['tolerance']:g}", "num"),
                cell(f"{r['converged_value']:.4g}", "num")]
        if c is None:
            rows.append(row(*head, cell("none within tolerance", span=3), css="v-fail"))
        else:
            rows.append(row(*head, cell(_settings(c["settings"])), cell(f"{c['error']:.3g}", "num"),
                            cell(f"{c['cost_relative_to_reference']:.3g}", "num"), css="v-pass"))
    return Table(["observable", "tolerance", "converged", "cheapest settings", "error",
                  "cost / reference"], rows, "sweep-recommendations",
                 "no recommendations in sweep.json (no point ran, or no observable of the "
                 "reference point has a value)")


def points_table(result: dict) -> Table:
    """One row per point: settings, engine, cost and each observable ± its standard error."""
    obs = list(result["observables"])
    rows = []
    for p in result["points"]:
        if "error" in p:
            rows.append(row(cell(_settings(p["settings"])), cell(str(p["engine"])),
                            cell(str(p["error"]), span=2 + len(obs)), css="v-fail"))
            continue
        cells = []
        for o in obs:
            v = p["observables"].get(o, {})
            cells.append(cell("-", "num") if v.get("value") is None else cell(
                f"{v['value']:.4g}" + (f" ± {v['stderr']:.2g}" if v.get("stderr") is not None else ""),
                "num"))
        rows.append(row(cell(_settings(p["settings"])), cell(str(p["engine"])),
                        cell(f"{p['particle_steps']:.3g}", "num"),
                        cell(f"{(p['wall_time_s'] or 0):.1f}", "num"), *cells))
    return Table(["settings", "engine", "particle-steps", "wall s"] + [str(o) for o in obs], rows,
                 "sweep-points", "sweep.json lists no points")


def scatter_table(result: dict) -> Optional[Table]:
    """:func:`harness.sweep.scatter_against_stderr` as a table (None when no observable has
    three points with errors)."""
    from harness.sweep import scatter_against_stderr

    out = scatter_against_stderr(result)
    if not out:
        return None
    rows = []
    for r in out:
        n = f"{r['n']}" + (f" (+{r['n_without_stderr']} without se)" if r.get("n_without_stderr") else "")
        rows.append(row(cell(str(r["observable"])), cell(str(r.get("engine", ""))), cell(n, "num"),
                        cell(f"{r['mean']:.4g}", "num"), cell(f"{r['sd']:.3g}", "num"),
                        cell(f"{r['rms_stderr']:.3g}", "num"),
                        cell("-" if r["ratio"] is None else f"{r['ratio']:.2f}", "num")))
    return Table(["observable", "engine", "points", "mean", "sd across points", "rms claimed se",
                  "ratio"], rows, "scatter-table")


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
               stability_source: str = STABILITY_FILE) -> SweepView:
    """What the report of one sweep says (``result``: a validated ``sweep.json``)."""
    from harness.report.figures_extra import fig_pareto_front

    fronts = [Front(f"front-{obs}", obs, fig_pareto_front(front, obs))
              for obs, front in result["analysis"]["fronts"].items()]
    return SweepView(name=str(result["name"]), description=str(result.get("description", "")),
                     base=str(result["base"]), n_points=len(result["points"]),
                     reference_point=json.dumps(result["analysis"]["reference_point"]),
                     recommendations=recommendations_table(result), fronts=fronts,
                     points=points_table(result), scatter=scatter_table(result),
                     stability=stability_view(stability, stability_source))


def render_sweep_report(result: dict, stability: Optional[dict] = None,
                        stability_source: str = STABILITY_FILE) -> str:
    from harness.report.render import render

    return render("sweep_report.html", sweep_view(result, stability, stability_source))


def read_stability(path: Path) -> Optional[dict]:
    """The stability map at ``path``; None when absent or not JSON (the page then says how to
    make one)."""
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
    write_text_atomic(path, render_sweep_report(result, read_stability(stability_path),
                                                str(stability_path)))
    return path
