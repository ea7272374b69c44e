"""Writing the pages: the jinja environment, ``DIR/<case>/report.html`` and ``DIR/index.html``.

Templates (``harness/templates/``) share one page frame (``_page.html``), one set of macros
(``_macros.html``) and one stylesheet (``report.css``, inlined: a page opens from disk with nothing
fetched, and its Content-Security-Policy forbids fetching). Autoescaping is on: every string from
a case file or a JSON file is text, never markup.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Union

from harness.atomic import write_text_atomic
from harness.report.loading import CaseFiles, case_names, read_bench, read_case
from harness.report.views import CaseView, case_view, context, index_row, index_view

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


@lru_cache(maxsize=1)
def environment():
    from jinja2 import Environment, FileSystemLoader

    return Environment(loader=FileSystemLoader(str(TEMPLATES)), autoescape=True,
                       trim_blocks=False, lstrip_blocks=False)


def css() -> str:
    return (TEMPLATES / "report.css").read_text(encoding="utf-8")


def render(template: str, view) -> str:
    """``template`` filled with the fields of ``view`` and the stylesheet."""
    return environment().get_template(template).render(css=css(), **context(view))


def render_case_report(cf: CaseFiles, index_href: str = "../index.html") -> tuple[str, CaseView]:
    """The HTML of one case's report and the view it shows."""
    view = case_view(cf, index_href)
    return render("case_report.html", view), view


def _keep_case_copy(cf: CaseFiles, view: CaseView) -> None:
    """Save the case text read from a trajectory as ``<case>/case.yaml``, so that the report can
    still show it when only the JSON files are kept (committed reduced results); a copy left
    by an earlier version of the case is replaced."""
    copy = cf.dir / "case.yaml"
    ct = view.case_text
    if ct is not None and ct.from_trajectory and (not copy.exists() or copy.read_text() != ct.text):
        write_text_atomic(copy, ct.text)


def write_case_report(out_dir: Union[str, Path], case: str) -> Path:
    """Write ``out_dir/<case>/report.html`` from the files on disk; returns its path.

    Also writes ``out_dir/<case>/case.yaml`` (the case text) when it is read from a trajectory
    and the copy is missing or differs."""
    out_dir = Path(out_dir)
    cf = read_case(out_dir, case)
    page, view = render_case_report(cf)
    path = out_dir / case / "report.html"
    write_text_atomic(path, page)
    _keep_case_copy(cf, view)
    return path


def write_reports(out_dir: Union[str, Path]) -> Path:
    """(Re)write every case's ``report.html`` under ``out_dir`` and ``out_dir/index.html``
    linking them with their verdicts; returns the index path."""
    from urllib.parse import quote

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in case_names(out_dir):
        cf = read_case(out_dir, name)
        page, view = render_case_report(cf)
        write_text_atomic(out_dir / name / "report.html", page)
        _keep_case_copy(cf, view)
        rows.append(index_row(cf, view, f"{quote(name)}/report.html"))
    index = out_dir / "index.html"
    view = index_view(rows, str(out_dir), read_bench(out_dir / "bench.json"))
    write_text_atomic(index, render("index.html", view))
    return index
