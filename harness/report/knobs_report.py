"""The knobs page ``DIR/sweeps/knobs.html``: per family of sweeps about one setting
(:mod:`harness.knobs_front`), the cheapest setting within each tolerance over all its knobs and
one cost-against-error front per observable, every member's settings on one axis pair.

Drawn with the templates, macros and stylesheet of the sweep pages (``knobs_report.html``);
derived from the sweeps' ``sweep.json`` alone, so it re-renders byte for byte.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

from harness.atomic import write_text_atomic
from harness.report.sweep_report import Front
from harness.report.tables import Table, cell, row

KNOBS_PAGE = "knobs.html"


@dataclass
class FamilyView:
    id: str                 # family-<case hash>
    sweeps: str             # the members, comma separated
    context: str            # JSON of the setting the knobs depart from
    reference: str          # JSON of every member's knob at its reference
    assumption: str
    cheapest: Table
    added: Table            # per observable, the context's bound in each member
    fronts: list[Front]


@dataclass
class KnobsView:
    families: list[FamilyView]


def _knobs(r: dict) -> str:
    return "the context" if r["context"] else f"{r['sweep']}: {json.dumps(r['knobs'])}"


def cheapest_table(fam: dict) -> Table:
    """Per observable and tolerance: the cheapest setting over all knobs whose combined error
    bound is within it, with its cost against the context's."""
    rows = []
    for obs, f in fam["fronts"].items():
        for rec in f["recommendations"]:
            head = [cell(obs), cell(f"{rec['tolerance']:g}", "num")]
            c = rec["cheapest"]
            if c is None:
                rows.append(row(*head, cell("none within tolerance", span=4), css="v-fail"))
                continue
            rel = rec["cost_relative_to_context"]
            rows.append(row(*head, cell(_knobs(c)), cell(f"{c['error_bound']:.3g}", "num"),
                            cell(f"{c['cost_s']:.3g}", "num"),
                            cell("-" if rel is None else f"{rel:.3g}", "num"),
                            cell("physics changed; agrees within errors" if c["physics_changed"]
                                 else "", "note"), css="v-pass"))
    return Table(["observable", "tolerance", "cheapest setting", "combined error bound",
                  "cost s", "cost / context", "notes"], rows, "knobs-cheapest",
                 "no observable has an error bound in two sweeps of this family")


def added_table(fam: dict) -> Table:
    """Per observable: the context point's error bound in each member sweep (what a setting of
    one sweep has added for every other sweep's knob), and the members left out."""
    rows = []
    for obs, f in fam["fronts"].items():
        bounds = f["context_error_bound"]
        rows.append(row(cell(obs), *[cell(f"{bounds[n]:.3g}" if n in bounds else "-", "num")
                                     for n in fam["sweeps"]],
                        cell("; ".join(f["left_out"]), "note")))
    return Table(["observable"] + [f"context's bound in {n}" for n in fam["sweeps"]] + ["left out"],
                 rows, "knobs-added", "no observable has an error bound in two sweeps of this family")


def knobs_view(families: list[dict]) -> KnobsView:
    """What the page says of ``families`` (each from :func:`harness.knobs_front.family_fronts`)."""
    from harness.report.figures_extra import fig_pareto_front

    out = []
    for fam in families:
        salt = f"{fam['case_hash']}-"
        out.append(FamilyView(
            id=f"family-{fam['case_hash']}", sweeps=", ".join(fam["sweeps"]),
            context=json.dumps(fam["context"]), reference=json.dumps(fam["reference"]),
            assumption=fam["assumption"], cheapest=cheapest_table(fam), added=added_table(fam),
            fronts=[Front(f"knobs-front-{fam['case_hash']}-{obs}", obs,
                          fig_pareto_front(f["rows"], obs, salt))
                    for obs, f in fam["fronts"].items() if f["rows"]]))
    return KnobsView(out)


def write_knobs_report(sweeps_dir: Union[str, Path], sweeps: list[dict]) -> Optional[Path]:
    """(Re)write ``sweeps_dir/knobs.html`` from ``sweeps`` (validated ``sweep.json`` dicts);
    returns its path, or None (and writes nothing) when no two sweeps share a context."""
    from harness.knobs_front import families, family_fronts
    from harness.report.render import render

    fams = [family_fronts(f) for f in families(sweeps)]
    if not fams:
        return None
    path = Path(sweeps_dir) / KNOBS_PAGE
    write_text_atomic(path, render("knobs_report.html", knobs_view(fams)))
    return path
