"""View models: what a case page and the index say, as plain dataclasses the templates render.

Everything a page states is decided here (which rows, which texts, which verdict class), and the
templates only lay it out; so a test checks what a report says on these objects, without parsing
HTML, and a change of layout cannot change a verdict.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Optional

from harness.engines import registry
from harness.report.figkit import Fig, _label, _obs
from harness.report.formatting import fmt, fmt_pm
from harness.report.loading import CaseFiles
from harness.report.provenance import CaseText, read_case_text, seeds_text, software_provenance
from harness.report.tables import Table, cell, row
from harness.report.verdicts import NOT_COMPUTED, Status, check_status, overall_status, verdict_counts


@dataclass
class CaseMeta:
    """The header of a case page (and its row in the index)."""

    name: str
    tier: str
    engines: str           # comma-separated, in the comparison's order
    description: str


@dataclass
class BenchBlock:
    source: str            # the bench.json shown
    note: str
    table: Table


@dataclass
class CaseProvenance:
    case: list[tuple[str, str]]          # name, tier, hashes, seeds, where the case text is from
    case_text: Optional[str]
    case_text_reason: str
    software: list[tuple[str, str]]


@dataclass
class CaseView:
    """Everything ``case_report.html`` shows for one case."""

    case: CaseMeta
    overall: Status
    counts: dict
    checks: Table
    figures: list[Fig]
    paper_statements: list[dict]
    legend: str
    bench: Optional[BenchBlock]
    runs: Table
    analysis: Table
    notes: list[str]
    localization_warnings: list[str]
    problems: list[str]
    failed_attempts: list[str]
    prov: CaseProvenance
    index_href: str = "../index.html"
    case_text: Optional[CaseText] = field(default=None, repr=False)


@dataclass
class IndexRow:
    name: str
    href: str
    tier: str
    engines: str
    overall: Status
    counts: dict
    description: str
    failed_attempts: list[str]
    n_figures: str         # "drawn of all"


@dataclass
class IndexView:
    """Everything ``index.html`` shows."""

    cases: list[IndexRow]
    totals: dict
    out_dir: str
    bench: Optional[BenchBlock]
    software: list[tuple[str, str]]


def context(view: Any) -> dict:
    """A view's fields as template variables (shallow: nested views stay objects)."""
    return {f.name: getattr(view, f.name) for f in fields(view)}


# ------------------------------------------------------------------------------------ tables
def checks_table(comparison: Optional[dict]) -> Table:
    """One row per check of ``comparison.json``, its verdict as text and as class."""
    if comparison is None:
        return Table([], empty="No comparison.json for this case (run harness compare).")
    cols = ["#", "observable", "engine", "against", "value ± se", "expected", "tolerance",
            "verdict", "note"]
    rows = []
    for i, c in enumerate(comparison.get("checks") or [], 1):
        if not isinstance(c, dict):
            continue
        st = check_status(c)
        expected = fmt_pm(c.get("expected"), c.get("expected_stderr"))
        tol = str(c.get("tolerance", ""))
        if c.get("tolerance_value") is not None:
            tol += f" (= {fmt(c['tolerance_value'], 3)})"
        notes = []
        if st is NOT_COMPUTED:
            notes.append("not computed: " + str(c.get("reason") or "no value"))
        elif c.get("reason"):
            notes.append(str(c["reason"]))
        if c.get("difference") is not None:
            notes.append(f"difference {fmt(c['difference'], 3)}")
        if c.get("relative_error") is not None:
            notes.append(f"relative error {fmt(c['relative_error'], 3)}")
        if c.get("source"):
            notes.append(("paper: " if c.get("against") == "paper" else "") + str(c["source"]))
        value = "not computed" if st is NOT_COMPUTED and c.get("value") is None else \
            fmt_pm(c.get("value"), c.get("stderr"))
        rows.append(row(cell(str(i), "num"), cell(str(c.get("observable", ""))),
                        cell(registry.label(str(c.get("engine", "")))),
                        cell(str(c.get("against", ""))), cell(value, "num"), cell(expected, "num"),
                        cell(tol, "note"), cell(f"{st.symbol} {st.text}", f"verdict {st.css}"),
                        cell("; ".join(notes), "note")))
    return Table(cols, rows, "checks-table", "comparison.json lists no checks.")


def runs_table(cf: CaseFiles) -> Table:
    """One row per engine run: version, size, cost, threads, reuse, trajectory."""
    cols = ["engine", "version", "discs", "steps", "strain", "wall time (s)", "ns per particle-step",
            "threads", "reused", "trajectory on disk", "run details"]
    reused = (cf.comparison or {}).get("reused") or {}
    rows = []
    for e, s in cf.summaries.items():
        ex = s.get("run_extra") or {}
        rows.append(row(cell(_label(e)), cell(str(s.get("engine_version", "—"))),
                        cell(s.get("n_particles"), "num"), cell(s.get("steps"), "num"),
                        cell(s.get("strain"), "num"), cell(s.get("wall_time_s"), "num"),
                        cell(s.get("ns_per_particle_step"), "num"), cell(ex.get("threads"), "num"),
                        cell(reused.get(e) if e in reused else None),
                        cell("yes" if e in cf.trajectories else "no"),
                        cell(", ".join(f"{k} = {fmt(v)}" for k, v in sorted(ex.items())), "note")))
    return Table(cols, rows, "runs-table", "no engine summary.json")


def analysis_table(cf: CaseFiles) -> Table:
    """One row per engine: the steady state and error method the observables were taken with."""
    cols = ["engine", "steady state from (strain)", "method", "steady frames", "frame interval",
            "non-affine source", "errors"]
    rows = []
    for e, s in cf.summaries.items():
        a = s.get("analysis") or {}
        ss = a.get("steady_state") or {}
        er = a.get("errors") or {}
        rows.append(row(cell(_label(e)), cell(ss.get("start_strain"), "num"),
                        cell(str(ss.get("method", "—"))),
                        cell(ss.get("n_frames"), "num"), cell(ss.get("frame_interval_strain"), "num"),
                        cell(str(a.get("nonaffine_source", "—"))),
                        cell(f"{er.get('method', '—')}, {er.get('n_blocks', '—')} blocks", "note")))
    return Table(cols, rows, empty="no engine summary.json")


def bench_block(bench: Optional[dict]) -> Optional[BenchBlock]:
    """The speed/cost table of :func:`harness.report.loading.read_bench` (None: not shown)."""
    if not bench:
        return None
    rows = [row(*(cell(v, "num" if isinstance(v, (int, float)) and not isinstance(v, bool) else "")
                  for v in r))
            for r in bench["rows"]]
    return BenchBlock(bench["source"], bench.get("note", ""),
                      Table(bench["columns"], rows, "bench-table", "bench.json holds no rows"))


# ---------------------------------------------------------------------------- case page parts
def case_meta(cf: CaseFiles, case_data: Any) -> CaseMeta:
    comp = cf.comparison or {}
    first = next(iter(cf.summaries.values()), {})
    cd = case_data if isinstance(case_data, dict) else {}
    name = str(comp.get("case") or first.get("case") or cf.name)
    desc = cd.get("description")
    return CaseMeta(name=name, tier=str(comp.get("tier") or cd.get("tier") or "—"),
                    engines=", ".join(cf.engines) or "—",
                    description=str(desc).strip() if desc else "(no description: case text not available)")


def localization_warnings(summaries: dict) -> list[str]:
    """One line per engine whose run the homogeneity check flagged (``observables.homogeneity``)."""
    out = []
    for e, s in summaries.items():
        h = _obs(s, "homogeneity")
        if h.get("flagged"):
            ranges = ", ".join(f"{fmt(a, 3)}–{fmt(b, 3)}" for a, b in h.get("flagged_strain_ranges") or [])
            out.append(f"{_label(e)}: the flow is localized (a mean u_x(y) profile, a shear band) over "
                       f"strain {ranges}: the localization index exceeds the homogeneous-flow "
                       f"threshold {fmt(h.get('threshold'), 3)}"
                       + (" and the lowest mode keeps its place over the window (phase test)"
                          if "flag" in h else
                          " (analysed before the phase test: a mode that wanders is flagged too)")
                       + "; observables over these strains are not those of a homogeneous flow "
                         "(see the homogeneity figure).")
    return out


def paper_statements(cf: CaseFiles) -> tuple[list[dict], Optional[str]]:
    """Plain statements against the paper, explained by ``findings.yaml`` beside the case folder;
    and the one-line problem of a findings file that does not read (statements still shown)."""
    from harness.paper_results import FINDINGS_FILE, FindingsError, load_findings, statements

    try:
        findings = load_findings(cf.dir.parent / FINDINGS_FILE)
    except FindingsError as exc:
        return statements(cf.comparison, {}), str(exc)
    return statements(cf.comparison, findings), None


def failed_attempt_lines(cf: CaseFiles) -> list[str]:
    """Per engine whose last attempt failed: what the page shows is from an earlier run."""
    return [f"{_label(e)} ({e}/last_attempt.json): {msg}; the {_label(e)} numbers "
            f"and checks shown are from an earlier run, not from the last attempt"
            for e, msg in cf.failed_attempts.items()]


def case_view(cf: CaseFiles, index_href: str = "../index.html",
              figures: Optional[list[Fig]] = None) -> CaseView:
    """What the report of ``cf`` says. ``figures`` (default: drawn by
    :func:`harness.report.figures.case_figures`) may be given, e.g. ``[]`` to skip drawing."""
    ct = read_case_text(cf)
    meta = case_meta(cf, ct.data)
    if figures is None:
        from harness.report.figures import case_figures

        figures = case_figures(cf)   # may add to cf.problems (a damaged trajectory): before them
    hashes = [(f"case hash ({_label(e)} summary)", str(s.get("case_hash")))
              for e, s in cf.summaries.items()
              if s.get("case_hash") and s.get("case_hash") != ct.expected_hash]
    prov_case = [("name", meta.name), ("tier", meta.tier),
                 ("case hash", str(ct.expected_hash or "not recorded"))] + hashes + \
                [("seeds", seeds_text(ct.data)), ("case text from", ct.source if ct.text else "—")]
    notes = [f"{_label(e)}: {n}" for e, s in cf.summaries.items() for n in s.get("notes") or []]
    legend = ", ".join(registry.legend_text(e) for e in cf.summaries) or "no engine results"
    statements, findings_problem = paper_statements(cf)
    comp = cf.comparison
    return CaseView(
        case=meta, overall=overall_status(comp), counts=verdict_counts(comp),
        checks=checks_table(comp), figures=figures, paper_statements=statements, legend=legend,
        bench=bench_block(cf.bench), runs=runs_table(cf), analysis=analysis_table(cf), notes=notes,
        localization_warnings=localization_warnings(cf.summaries),
        problems=cf.problems + ([findings_problem] if findings_problem else []),
        failed_attempts=failed_attempt_lines(cf),
        prov=CaseProvenance(prov_case, ct.text, ct.source, software_provenance()),
        index_href=index_href, case_text=ct)


# ------------------------------------------------------------------------------------- index
def index_row(cf: CaseFiles, view: CaseView, href: str) -> IndexRow:
    return IndexRow(name=view.case.name, href=href, tier=view.case.tier, engines=view.case.engines,
                    overall=view.overall, counts=view.counts, description=view.case.description,
                    failed_attempts=sorted(cf.failed_attempts),
                    n_figures=f"{sum(1 for f in view.figures if f.src)} of {len(view.figures)}")


def index_view(rows: list[IndexRow], out_dir: str, bench: Optional[dict]) -> IndexView:
    """The index: every case with its verdict, the totals, ``DIR/bench.json`` when it reads."""
    totals = {"pass": 0, "fail": 0, "nc": 0, "total": 0}
    for r in rows:
        for k in totals:
            totals[k] += r.counts[k]
    return IndexView(cases=rows, totals=totals, out_dir=out_dir,
                     bench=bench_block(bench if bench and "error" not in bench else None),
                     software=software_provenance())
