"""HTML reports: ``DIR/<case>/report.html`` per case, ``DIR/index.html``, and each sweep's
``report.html`` (docs/architecture.md §4.3).

Everything is read from files, never from a live run, and the same files give the same bytes
(no date on a page, figures encoded with a fixed id salt and no metadata), so a committed report
changes only when what it shows changes. One concern per module:

* :mod:`~harness.report.loading`     what is on disk for a case (:class:`CaseFiles`, :func:`read_case`,
  :func:`read_bench`, :func:`case_names`), through :func:`harness.models.load_result`;
* :mod:`~harness.report.verdicts`    the verdict of a check and of a case (text, symbol, class);
* :mod:`~harness.report.views`       view models: what a page says, as dataclasses the templates
  render (checks, runs, analysis and bench tables, case header, index rows);
* :mod:`~harness.report.tables`      the one table shape (:class:`Table` of :class:`Row` of :class:`Cell`);
* :mod:`~harness.report.figkit`      :class:`Fig`, deterministic encoding, curve readers;
* :mod:`~harness.report.figures`     the paper's six figures and the figure list of a case page;
* :mod:`~harness.report.figures_extra`  per-seed values, homogeneity, divergence, sweep fronts;
* :mod:`~harness.report.provenance`  case text and its hash check, seeds, software and git commit;
* :mod:`~harness.report.render`      the jinja environment, :func:`write_case_report`, :func:`write_reports`;
* :mod:`~harness.report.sweep_report`  the sweep page with the stability map (:func:`write_sweep_report`).

The pages are self-contained (inline CSS, figures as ``data:`` images or inline SVG; no script,
no font or image fetched: a Content-Security-Policy forbids it), open from disk, and every string
from a case file or a JSON file goes through jinja2's autoescaping (templates in
``harness/templates/``). Pass, fail and not computed are told by text (``PASS``/``FAIL``/``NOT
COMPUTED``) and by colour; not computed is never shown as a pass.
"""
from __future__ import annotations

from harness.report.figkit import MAX_SVG_BYTES, PAPER_COLOUR, Fig
from harness.report.figures import (FIGURE_IDS, case_figures, fig_dispersion, fig_flatness,
                                    fig_path, fig_pdfs, fig_snapshot, fig_spectrum)
from harness.report.figures_extra import (DIVERGENCE_POINTS, fig_divergence, fig_homogeneity,
                                          fig_pareto_front, fig_seeds)
from harness.report.formatting import fmt, fmt_pm
from harness.report.loading import CaseFiles, case_names, read_bench, read_case
from harness.report.provenance import REPO_ROOT, git_commit, software_provenance
from harness.report.render import (TEMPLATES, render_case_report, write_case_report,
                                   write_reports)
from harness.report.sweep_report import STABILITY_FILE, sweep_view, write_sweep_report
from harness.report.tables import Cell, Row, Table
from harness.report.verdicts import (FAIL, NOT_COMPUTED, PASS, Status, check_status, overall_status,
                                     verdict_counts)
from harness.report.views import (analysis_table, bench_block, case_view, checks_table,
                                  localization_warnings, runs_table)

__all__ = [
    "CaseFiles", "Cell", "DIVERGENCE_POINTS", "FAIL", "FIGURE_IDS", "Fig", "MAX_SVG_BYTES",
    "NOT_COMPUTED", "PAPER_COLOUR", "PASS", "REPO_ROOT", "Row", "STABILITY_FILE", "Status",
    "TEMPLATES", "Table", "analysis_table", "bench_block", "case_figures", "case_names",
    "case_view", "check_status", "checks_table", "fig_divergence", "fig_dispersion",
    "fig_flatness", "fig_homogeneity", "fig_pareto_front", "fig_path", "fig_pdfs", "fig_seeds",
    "fig_snapshot", "fig_spectrum", "fmt", "fmt_pm", "git_commit", "localization_warnings",
    "overall_status", "read_bench", "read_case", "render_case_report", "runs_table",
    "software_provenance", "sweep_view", "verdict_counts", "write_case_report", "write_reports",
    "write_sweep_report",
]
