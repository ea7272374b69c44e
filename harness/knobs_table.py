"""The README table "cheapest setting for each tolerance", from committed sweep results.

    python -m harness.knobs_table [DIR]                      # prints the table (DIR: reports/sweeps)
    python -m harness.knobs_table [DIR] --readme README.md   # writes it between the markers
    python -m harness.knobs_table [DIR] --sweeps time_step physics   # these sweeps only

One row per observable and tolerance, one column per sweep of the knobs (:data:`KNOB_SWEEPS`:
the time step and flavour at two shear rates, the system size, the physics switches): in each
cell the cheapest setting of that sweep whose error bound is within the tolerance
(``analysis.recommendations`` of its ``sweep.json``), its cost relative to the sweep's reference
and the bound; a setting that changes the physics says so. For a size sweep the cell is the
smallest N within the tolerance of the large-N limit (``analysis.finite_size``) when the fit
gives a limit, and says why not otherwise. Then one column per family of those sweeps about one
setting (:mod:`harness.knobs_front`): the cheapest setting over all its knobs within the tolerance
of the overall reference. Under the table, per sweep, its reference, its packings and its
compute, and per family its context and how its error bound is combined.

The README block lies between :data:`TABLE_START` and :data:`TABLE_END`, as the paper table of
:mod:`harness.paper_results` (whose writer this reuses). A missing directory, a named sweep that
was not run, a ``sweep.json`` that does not validate, a README without the markers: one line on
stderr naming the file and the fix, exit 2. Sweeps of the default list that were not run are
left out (with a line on stderr); none at all is an error.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional, Union

KNOB_SWEEPS = ("time_step", "time_step_slow", "system_size", "physics")
TABLE_START = "<!-- knobs-table:start (python -m harness.knobs_table reports/sweeps --readme README.md) -->"
TABLE_END = "<!-- knobs-table:end -->"
PROG = "harness.knobs_table"


class KnobsTableError(ValueError):
    """An input the table cannot be made from; ``str()`` is one line: file and fix."""


def _short(settings: dict) -> str:
    """Settings with short names: ``dt_factor = 0.7, variant = fast`` ('' for none)."""
    return ", ".join(f"{k.rsplit('.', 1)[-1]} = {v:g}" if isinstance(v, float) else
                     f"{k.rsplit('.', 1)[-1]} = {v}" for k, v in settings.items())


def _knobs(settings: dict, axes: dict) -> str:
    """The settings on the axes that vary in the sweep, short names: ``dt_factor = 0.7``."""
    return _short({k: v for k, v in settings.items() if len(set(axes.get(k, []))) > 1}) or "the only setting"


def load_sweeps(directory: Union[str, Path], names: Optional[list[str]] = None) -> list[dict]:
    """The validated ``DIR/<name>/sweep.json`` of each sweep (of ``names``, or the default
    list); raises :class:`KnobsTableError` or :class:`harness.models.ResultFileError`."""
    from harness.models import load_result

    directory = Path(directory)
    if not directory.is_dir():
        raise KnobsTableError(f"{directory}: no such directory; give the folder that holds "
                              "<sweep>/sweep.json (default reports/sweeps)")
    out = []
    for name in names or KNOB_SWEEPS:
        path = directory / name / "sweep.json"
        if not path.is_file():
            fix = f"run `harness sweep cases/sweeps/{name}.yaml --out {directory.parent}`"
            if names:
                raise KnobsTableError(f"{path}: no sweep result; {fix}")
            print(f"{PROG}: {path}: not run yet, left out ({fix})", file=sys.stderr)
            continue
        out.append(load_result(path, "sweep"))
    if not out:
        raise KnobsTableError(f"{directory}: none of the sweeps {', '.join(names or KNOB_SWEEPS)} "
                              "has a sweep.json; run them with `harness sweep cases/sweeps/NAME.yaml`")
    return out


def _cell(sweep: dict, obs: str, tol: float) -> str:
    a = sweep["analysis"]
    for f in a.get("finite_size") or []:
        if f["observable"] != obs:
            continue
        n = next((s["n_particles"] for s in f["smallest_size"] if s["tolerance"] == tol), None)
        if f.get("limit") is None:
            return f"no limit: {f['status']}"
        where = (f"limit {f['limit']:.4g} ± {f['limit_stderr']:.2g}" if f["status"] == "extrapolated"
                 else "no trend in N")
        return (f"none within it ({where})" if n is None else f"N >= {n:g} ({where})")
    rec = next((r for r in a["recommendations"] if r["observable"] == obs and r["tolerance"] == tol), None)
    if rec is None:
        return "—"
    c = rec["cheapest"]
    if c is None:
        return "none within it"
    text = _knobs(c["settings"], sweep["axes"])
    if c.get("status") == "reference" or (a.get("reference_point") or {}).get("case") == c["case"]:
        return "only the reference"
    if a.get("groups") is None:
        # a version-1 file has no physics labels and no error bars: never "cheaper at equal
        # accuracy" across a physics axis there
        from harness.sweep_analysis import PHYSICS_AXES

        ref = (a.get("reference_point") or {}).get("settings") or {}
        if any(c["settings"].get(k) != ref.get(k) for k in PHYSICS_AXES if k in sweep["axes"]):
            return f"{text}: physics changed, no error bar (version-1 sweep): not a recommendation"
    bound = c.get("error_bound")
    text += f": cost x{c['cost_relative_to_reference']:.2g}, " + (
        f"error <= {bound:.2g}" if bound is not None else f"error {c['error']:.2g} (no error bar)")
    if c.get("physics_changed"):
        text += ", physics changed (agrees within errors)"
    return text


def _family_cell(fam: dict, obs: str, tol: float) -> str:
    """The cheapest setting over all the knobs of a family within ``tol`` (combined bound)."""
    f = fam["fronts"].get(obs)
    rec = next((r for r in f["recommendations"] if r["tolerance"] == tol), None) if f else None
    if rec is None:
        return "—"
    c = rec["cheapest"]
    if c is None:
        return "none within it"
    knobs = "the context" if c["context"] else _short(c["knobs"])
    rel = rec["cost_relative_to_context"]
    text = f"{knobs} (`{c['sweep']}`): " + (f"cost x{rel:.2g} of the context, " if rel else "")
    # a bound of 0: the sweep's own reference, with the context the reference of every other
    text += (f"error <= {c['error_bound']:.2g}" if c["error_bound"] > 0 else
             "the overall reference, nothing cheaper within it")
    return text + (", physics changed (agrees within errors)" if c["physics_changed"] else "")


def readme_table(sweeps: list[dict]) -> str:
    """The markdown table and, under it, one line per sweep: reference, packings, compute; a
    column per family of sweeps about one setting (:mod:`harness.knobs_front`): the cheapest
    setting over all its knobs."""
    from harness.knobs_front import families, family_fronts
    from harness.sweep_analysis import DEFAULT_TOLERANCES

    fams = [family_fronts(f) for f in families(sweeps)]
    observables: list[str] = []
    for s in sweeps:
        observables += [o for o in s["observables"] if o not in observables]
    head = (["observable", "tolerance"] + [f"`{s['name']}`" for s in sweeps]
            + [f"all knobs of {' + '.join(fam['sweeps'])}" for fam in fams])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for obs in observables:
        tols: list[float] = []
        for s in sweeps:
            tols += [r["tolerance"] for r in s["analysis"]["recommendations"]
                     if r["observable"] == obs and r["tolerance"] not in tols]
        for tol in sorted(tols or DEFAULT_TOLERANCES.get(obs, [])):
            cells = [_cell(s, obs, tol) if obs in s["observables"] else "—" for s in sweeps]
            cells += [_family_cell(fam, obs, tol) for fam in fams]
            lines.append(f"| `{obs}` | {tol:g} | " + " | ".join(cells) + " |")
    notes = []
    for s in sweeps:
        ref = (s["analysis"].get("reference_point") or {}).get("settings") or {}
        ens = s.get("ensemble") or {}
        packings = (f"{len(ens['seeds'])} packings" if ens.get("seeds") else
                    f"{ens['n_seeds']} packings" if ens.get("n_seeds") else "one packing")
        c = s.get("compute")
        cost = f", {c['core_hours']:.2f} core-hours" if c else ""
        notes.append(f"* `{s['name']}`: reference {_knobs(ref, s['axes'])}, {packings}, "
                     f"{len(s['points'])} runs{cost} (`reports/sweeps/{s['name']}/`).")
    for fam in fams:
        notes.append(f"* all knobs of {' + '.join(fam['sweeps'])}: each setting turns the knobs of "
                     f"one sweep away from the setting they share ({_short(fam['context'])}); "
                     f"{fam['assumption']} (`reports/sweeps/knobs.html`).")
    return "\n".join(lines) + "\n\n" + "\n".join(notes)


def main(argv: Optional[list[str]] = None) -> int:
    import argparse

    from harness.models import ResultFileError
    from harness.paper_results import write_readme_block

    ap = argparse.ArgumentParser(prog=f"python -m {PROG}", description=__doc__.splitlines()[0])
    ap.add_argument("dir", nargs="?", default="reports/sweeps", metavar="DIR",
                    help="folder of <sweep>/sweep.json (default reports/sweeps)")
    ap.add_argument("--readme", default=None, metavar="README.md",
                    help="write the table between the markers of this file")
    ap.add_argument("--sweeps", nargs="+", default=None, metavar="NAME",
                    help=f"these sweeps, each must exist (default: {' '.join(KNOB_SWEEPS)}, "
                         "those run)")
    args = ap.parse_args(argv)
    try:
        table = readme_table(load_sweeps(Path(args.dir), args.sweeps))
    except (KnobsTableError, ResultFileError) as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    if args.readme is None:
        print(table)
        return 0
    return write_readme_block(Path(args.readme), table, start_marker=TABLE_START,
                              end_marker=TABLE_END, prog=PROG)


if __name__ == "__main__":
    raise SystemExit(main())
