"""The paper reproduction's reduced results: one plain statement per observable, and the README table.

The committed results live in ``reports/paper/`` (``<case>/comparison.json``, ``<case>/<engine>/
summary.json``, the report HTML). Beside them, ``findings.yaml`` says for each observable checked
against the paper *why* it is (not) reproduced, citing the measurement that shows it (a sweep, a
run): the verdict and the numbers come from ``comparison.json``, only the explanation is prose.

    python -m harness.paper_results [DIR]     # prints the README table of DIR (default reports/paper)
    python -m harness.paper_results [DIR] --readme README.md   # writes it between the markers
    python -m harness.paper_results --write-prefix [DIR]   # reruns the shortened paper_4000

The shortened paper_4000 (shear strain 0.5 instead of 2.2, steady state taken from 0.1) is the
first part of the committed run, step for step; its steady means are committed as
``DIR/paper_4000/prefix.json`` so that ``pytest --validate`` can rerun it with the current code and
ask for agreement within the standard errors.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Optional, Union

from harness.paper import PAPER_VALUES

FINDINGS_FILE = "findings.yaml"
PREFIX_CASE = "paper_4000"
PREFIX_FILE = "prefix.json"
PREFIX_STRAIN = 0.5          # shear strain of the shortened run [-]
PREFIX_STEADY = 0.1          # its steady-state start [-]
PREFIX_OBSERVABLES = ("solid_fraction", "coordination", "coordination_nonrattler",
                      "friction_coefficient")
# (case, engine) columns of the README table, in order; a missing one is left out.
TABLE_COLUMNS = (("paper_4000", "reference"), ("paper_yade_2000", "reference"),
                 ("paper_yade_2000", "yade"), ("paper_dt_k1e4", "reference"),
                 ("paper_dt_k1e5", "reference"), ("paper_dt_k1e5_s2003", "reference"),
                 ("paper_dt_best", "reference"),
                 ("paper_dt_yade_1000", "reference"), ("paper_dt_yade_1000", "yade"))
ENGINE_NAME = {"reference": "reference", "yade": "YADE"}
#: the engine-against-engine tables under the paper table (a missing one is left out)
AGREEMENT_CASES = ("paper_yade_2000", "paper_dt_yade_1000")
TABLE_START = "<!-- paper-table:start (python -m harness.paper_results reports/paper --readme README.md) -->"
TABLE_END = "<!-- paper-table:end -->"


class FindingsError(ValueError):
    """``findings.yaml`` is not a mapping of observable name to one non-empty string."""


def load_findings(path: Union[str, Path]) -> dict[str, str]:
    """Observable -> why it is (not) reproduced; {} when the file does not exist."""
    from harness.caseio import CaseError, parse_yaml

    path = Path(path)
    if not path.is_file():
        return {}
    try:
        data, _lines = parse_yaml(path.read_text(encoding="utf-8"), str(path))
    except CaseError as exc:
        raise FindingsError(str(exc.problems[0])) from None
    if not isinstance(data, dict):
        raise FindingsError(f"{path}: must map observable names to one explanation each")
    out = {}
    for key, text in data.items():
        if key not in PAPER_VALUES:
            raise FindingsError(f"{path}: {key}: the paper states no value for it; known: "
                                f"{', '.join(PAPER_VALUES)}")
        if not isinstance(text, str) or not text.strip():
            raise FindingsError(f"{path}: {key}: must be a non-empty string (found {text!r})")
        out[str(key)] = " ".join(text.split())
    return out


def _pm(value: Optional[float], se: Optional[float]) -> str:
    if value is None:
        return "not computed"
    return f"{value:.3g}" + (f" ± {se:.2g}" if se is not None else "")


def statements(comparison: Optional[dict], findings: dict[str, str]) -> list[dict]:
    """One statement per observable checked against the paper, in the order of the checks.

    Each: ``observable``, ``verdict`` (reproduced | not reproduced | partly reproduced |
    not computed), ``css``, ``text`` (the engines' values against the paper's band) and ``why``
    (from ``findings.yaml``; the band's reason from the case when the findings say nothing)."""
    if not comparison:
        return []
    groups: dict[str, list[dict]] = {}
    for c in comparison.get("checks") or []:
        if isinstance(c, dict) and c.get("against") == "paper":
            groups.setdefault(str(c.get("observable")), []).append(c)
    out = []
    for obs, checks in groups.items():
        status = [c.get("status") for c in checks]
        if all(s == "pass" for s in status):
            verdict, css = "reproduced", "v-pass"
        elif all(s == "not computed" for s in status):
            verdict, css = "not computed", "v-nc"
        elif any(s == "pass" for s in status):
            verdict, css = "partly reproduced", "v-fail"
        else:
            verdict, css = "not reproduced", "v-fail"
        pv = PAPER_VALUES.get(obs)
        band = checks[0].get("tolerance_value")
        values = "; ".join(f"{ENGINE_NAME.get(str(c.get('engine')), c.get('engine'))} "
                           f"{_pm(c.get('value'), c.get('stderr'))} ({c.get('status')})"
                           for c in checks)
        text = f"{obs}: paper {pv.value:g}" if pv else f"{obs}: paper ?"
        text += (f", band ± {band:g}" if band is not None else "") + f"; measured: {values}."
        band_reason = str(checks[0].get("tolerance", "")).split(": ", 1)[-1]
        out.append({"observable": obs, "verdict": verdict, "css": css, "text": text,
                    "why": findings.get(obs) or f"(band) {band_reason}",
                    "from_findings": obs in findings})
    return out


def _read(path: Path, kind: str) -> Optional[dict]:
    """The ``kind`` file (summary, comparison) at ``path`` through
    :func:`harness.models.load_result`, or None when there is none. A committed file that does
    not validate raises :class:`harness.models.ResultFileError` rather than silently dropping a
    column of the README table."""
    from harness.models import load_result

    if not path.is_file():
        return None
    return load_result(path, kind)


def readme_table(out_dir: Union[str, Path]) -> str:
    """Markdown table: per observable the paper's value and each committed run's value ± se
    with its verdict against the paper (✓ within the band, ✗ outside)."""
    out_dir = Path(out_dir)
    columns, summaries, verdicts = [], {}, {}
    for case, engine in TABLE_COLUMNS:
        s = _read(out_dir / case / engine / "summary.json", "summary")
        comp = _read(out_dir / case / "comparison.json", "comparison")
        if s is None or comp is None:
            continue
        columns.append((case, engine))
        summaries[(case, engine)] = s
        for c in comp.get("checks") or []:
            if c.get("against") == "paper" and c.get("engine") == engine:
                verdicts[(case, engine, c.get("observable"))] = c
    observables = []
    for (case, engine, obs) in verdicts:
        if obs not in observables:
            observables.append(obs)
    head = ["observable", "paper"] + [
        f"`{c}`: {ENGINE_NAME[e]}, N = {summaries[(c, e)].get('n_particles')}, strain "
        f"{summaries[(c, e)].get('strain', 0):.2f}" for c, e in columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for obs in observables:
        row = [f"`{obs}`", f"{PAPER_VALUES[obs].value:g}"]
        for c, e in columns:
            chk = verdicts.get((c, e, obs))
            if chk is None:
                row.append("—")
                continue
            mark = {"pass": "✓", "fail": "✗"}.get(chk.get("status"), "?")
            band = chk.get("tolerance_value")
            row.append(f"{_pm(chk.get('value'), chk.get('stderr'))} {mark}"
                       + (f" (± {band:g})" if band is not None else ""))
        lines.append("| " + " | ".join(row) + " |")
    tables = [t for t in (agreement_table(out_dir / case / "comparison.json")
                          for case in AGREEMENT_CASES) if t]
    return "\n\n".join(["\n".join(lines)] + tables)


def agreement_table(comparison_path: Union[str, Path]) -> Optional[str]:
    """Markdown table of the engine-against-engine checks of one comparison: both values ± se,
    the difference in combined standard errors, the verdict."""
    comp = _read(Path(comparison_path), "comparison")
    if comp is None:
        return None
    rows = [c for c in comp.get("checks") or [] if c.get("against") == "yade"]
    if not rows:
        return None
    lines = [f"Reference engine against YADE, `{comp.get('case')}` (pass: |difference| <= k "
             "combined standard errors):", "",
             "| observable | reference | YADE | difference / combined se | verdict |",
             "|---|---|---|---|---|"]
    for c in rows:
        se = [c.get("stderr"), c.get("expected_stderr")]
        ratio = "—"
        if c.get("difference") is not None and None not in se and (se[0] or se[1]):
            ratio = f"{abs(c['difference']) / math.hypot(se[0], se[1]):.1f}"
        lines.append(f"| `{c.get('observable')}` | {_pm(c.get('value'), se[0])} | "
                     f"{_pm(c.get('expected'), se[1])} | {ratio} | {str(c.get('status')).upper()} |")
    return "\n".join(lines)


def readme_block(text: str) -> Optional[str]:
    """The table between the markers of README.md, or None when the markers are missing."""
    try:
        start = text.index(TABLE_START) + len(TABLE_START)
        end = text.index(TABLE_END, start)
    except ValueError:
        return None
    return text[start:end].strip()


def write_readme_block(readme: Path, table: str, *, start_marker: str = TABLE_START,
                       end_marker: str = TABLE_END, prog: str = "harness.paper_results") -> int:
    """Replace the table between the markers of ``readme`` (exit 2, one line on stderr, when the
    file or the markers are missing). The same table written twice leaves the same bytes."""
    from harness.atomic import write_text_atomic

    try:
        text = readme.read_text(encoding="utf-8")
    except OSError as exc:
        print(f"{prog}: {readme}: cannot read ({exc.strerror}); give the README that holds the "
              f"'{start_marker}' ... '{end_marker}' markers", file=sys.stderr)
        return 2
    try:
        start = text.index(start_marker) + len(start_marker)
        end = text.index(end_marker, start)
    except ValueError:
        print(f"{prog}: {readme}: no '{start_marker}' ... '{end_marker}' markers; "
              "add them where the table goes", file=sys.stderr)
        return 2
    write_text_atomic(readme, text[:start] + "\n" + table + "\n" + text[end:])
    print(f"written: {readme}")
    return 0


def shortened_case_text(case_text: str) -> str:
    """The paper case cut at ``PREFIX_STRAIN``, its steady state from ``PREFIX_STEADY``, no checks
    (the packing, material, protocol and numerics are those of the full case)."""
    import yaml

    data = yaml.safe_load(case_text)
    data["name"] = f"{data['name']}_prefix"
    data["description"] = (f"{data['name']}: the first {PREFIX_STRAIN:g} of shear strain of the "
                           "paper case (harness.paper_results)")
    data["protocol"]["shear"]["strain"] = PREFIX_STRAIN
    data.setdefault("analysis", {})["steady_state_strain"] = PREFIX_STEADY
    data["checks"] = {}
    return yaml.safe_dump(data, sort_keys=False)


def run_prefix(case_path: Union[str, Path], work_dir: Union[str, Path]) -> dict:
    """Run the shortened case on the reference engine in ``work_dir``; returns its fingerprint:
    case hash, engine version, strain and the steady means ± standard errors of
    ``PREFIX_OBSERVABLES``."""
    from harness.caseio import parse_case
    from harness.engines import run_engine

    loaded = parse_case(shortened_case_text(Path(case_path).read_text(encoding="utf-8")),
                        f"{case_path} (shortened)")
    summary = run_engine(loaded, "reference", Path(work_dir))
    return {"schema": "harness.paper_prefix/1", "case": loaded.case.name, "case_hash": loaded.hash,
            "engine_version": summary["engine_version"], "strain": summary["strain"],
            "steps": summary["steps"], "steady_state_strain": PREFIX_STEADY,
            "observables": {k: {"value": summary["observables"][k]["value"],
                                "stderr": summary["observables"][k]["stderr"]}
                            for k in PREFIX_OBSERVABLES}}


def main(argv: Optional[list[str]] = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    write_prefix = "--write-prefix" in args
    readme = None
    if "--readme" in args:
        k = args.index("--readme")
        if k + 1 >= len(args):
            print("harness.paper_results: --readme needs the README file", file=sys.stderr)
            return 2
        readme = Path(args[k + 1])
        del args[k:k + 2]
    args = [a for a in args if a != "--write-prefix"]
    out_dir = Path(args[0]) if args else Path("reports/paper")
    if not write_prefix:
        from harness.models import ResultFileError

        try:
            table = readme_table(out_dir)
        except ResultFileError as exc:
            print(f"harness.paper_results: {exc}", file=sys.stderr)
            return 2
        if readme is None:
            print(table)
            return 0
        return write_readme_block(readme, table)
    import tempfile

    from harness.atomic import write_json_atomic

    root = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory() as tmp:
        fp = run_prefix(root / "cases" / f"{PREFIX_CASE}.yaml", tmp)
    write_json_atomic(out_dir / PREFIX_CASE / PREFIX_FILE, fp)
    print(json.dumps(fp, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
