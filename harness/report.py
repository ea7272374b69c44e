"""HTML reports: ``DIR/<case>/report.html`` per case and ``DIR/index.html`` (docs/architecture.md §4.3).

Everything is read from files, never from a live run:

* ``DIR/<case>/comparison.json``          the verdict table (``harness compare``);
* ``DIR/<case>/<engine>/summary.json``    observables and the ``curves`` every figure needs, for
  ``engine`` in reference, yade (so a report can be rebuilt from committed JSON files alone);
* ``DIR/<case>/divergence.json``          step-by-step divergence (:mod:`harness.agreement`);
* ``DIR/<case>/bench.json``, else ``DIR/bench.json``   speed/cost table (see :func:`read_bench`);
* ``DIR/<case>/<engine>/trajectory.h5``   optional: the case text, and the Fig. 1/5 data when an
  older summary lacks them. Nothing fails when it is absent.

The pages are self-contained (figures are inline ``data:`` images drawn by matplotlib without
pyplot: SVG with glyphs as paths, PNG for the dense snapshot or any SVG over ``MAX_SVG_BYTES``;
the CSS is inline; the pages hold no script, and no font or image is fetched: a
Content-Security-Policy forbids it), open from disk, and every string from a case file or a JSON
file goes through jinja2's autoescaping (templates in ``harness/templates/``). Pass, fail and not computed are told by text
(``PASS``/``FAIL``/``NOT COMPUTED``) and by colour; not computed is never shown as a pass.

Figures (ids in the page): ``fig-1`` snapshot of non-affine displacements, ``fig-2`` pdfs of
``v_y/v_rms`` at a short and a long window with a Gaussian, ``fig-3`` flatness F(tau),
``fig-4`` E(k) with the fitted and the paper's slopes, ``fig-5`` one particle's non-affine
path, ``fig-6`` lambda(tau) with the fitted slope and the 1/2 and 1 guides, ``fig-divergence``
(when ``divergence.json`` exists). A figure without data says why, in its place.
"""
from __future__ import annotations

import base64
import datetime as _dt
import io
import json
import math
import os
import platform
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from harness.atomic import write_text_atomic
from harness.engines import registry

# Engine names, labels and plot styles (line style, marker, colours of the x (or short) and y
# (or long) series) come from the engine registry: harness.engines.registry.
PAPER_COLOUR = "black"
TEMPLATES = Path(__file__).resolve().parent / "templates"
REPO_ROOT = Path(__file__).resolve().parent.parent
#: an inline SVG larger than this is replaced by a PNG of the same figure
MAX_SVG_BYTES = 700_000
DIVERGENCE_POINTS = 1500

FIGURE_IDS = ("fig-1", "fig-2", "fig-3", "fig-4", "fig-5", "fig-6")


# ----------------------------------------------------------------------------------- reading
@dataclass
class CaseFiles:
    """What is on disk for one case."""

    name: str
    dir: Path
    comparison: Optional[dict] = None
    summaries: dict = field(default_factory=dict)          # engine -> summary dict
    divergence: Optional[dict] = None
    bench: Optional[dict] = None                          # {"rows", "source", "note"}
    trajectories: dict = field(default_factory=dict)      # engine -> Path
    problems: list = field(default_factory=list)
    failed_attempts: dict = field(default_factory=dict)   # engine -> one line (last_attempt.json)

    @property
    def engines(self) -> list[str]:
        listed = list((self.comparison or {}).get("engines") or [])
        for e in registry.names():
            if e in self.summaries and e not in listed:
                listed.append(e)
        for e in self.summaries:
            if e not in listed:
                listed.append(e)
        return listed


def _read_json(path: Path, problems: list, kind: Optional[str] = None) -> Optional[Any]:
    """The JSON at ``path``, or None when absent. With ``kind`` (summary, comparison) it is read
    through :func:`harness.models.load_result`; a file that cannot be read or does not validate
    is left out and its one-line error goes to ``problems`` (shown on the page)."""
    if not path.is_file():
        return None
    try:
        if kind is not None:
            from harness.models import load_result

            return load_result(path, kind)
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:  # ResultFileError is a ValueError, already one line
        problems.append(str(exc) if kind is not None else f"{path}: {exc}")
        return None


def read_bench(path: Path, case: Optional[str] = None) -> Optional[dict]:
    """The speed/cost table of ``harness bench --json``, in any of three shapes:

    * a list of rows, each an object: ``[{"engine": "reference", "n_particles": 1000,
      "ns_per_particle_step": 85.2, ...}, ...]`` (columns: the keys, in first-seen order);
    * an object with such a list under ``"rows"`` (``"note"``, a string, is shown). This is what
      ``harness bench --json`` writes (``"schema": "harness.bench/1"``); its ``"yade"`` and
      ``"reference_same_run"`` objects and its ``"variants"`` list are added as rows, and its
      ``"machine"`` and ``"startup"`` objects go to the note;
    * an object ``{"columns": [..], "rows": [[..], ..]}`` (rows as lists).

    The file is read through :func:`harness.models.load_result` (kind ``bench``): the shapes
    without a schema string are normalised to one ``harness.bench/1`` object there
    (:meth:`harness.models.Bench.migrate`: rows as objects, ``columns`` their order).

    Values are shown as they are (numbers to 4 significant digits; objects as compact JSON).

    When rows carry a ``"case"`` key and some match ``case``, only those are kept.
    Returns ``{"columns", "rows" (lists), "source", "note"}`` or None (absent or unreadable:
    an unreadable or invalid file gives ``{"error": ...}``, one line)."""
    from harness.models import load_result

    if not path.is_file():
        return None
    try:
        data = load_result(path, "bench")
    except (OSError, ValueError) as exc:  # ResultFileError is a ValueError, already one line
        return {"error": str(exc) if not isinstance(exc, OSError) else f"{path}: {exc}",
                "source": str(path)}
    note = data.get("note") or ""
    # harness bench --json: the YADE row, the reference row timed in the same run, and the
    # physics variants join the table; machine and start-up go to the note
    rows = list(data["rows"])
    for key in ("reference_same_run", "yade"):
        if isinstance(data.get(key), dict):
            rows.append(dict(data[key], timed="beside YADE" if key == "reference_same_run"
                             else data[key].get("timed", "")))
    rows += data.get("variants") or []
    extra = []
    m = data.get("machine")
    if isinstance(m, dict):
        extra.append(f"machine {m.get('platform', '?')}, {m.get('cpus', '?')} CPUs")
    s = data.get("startup")
    if isinstance(s, dict):
        extra.append("start-up " + ", ".join(f"{k} = {fmt(v, 3)}" for k, v in s.items()))
    note = "; ".join([note] * bool(note) + extra)
    if case is not None and any("case" in r for r in rows):
        mine = [r for r in rows if r.get("case") == case]
        rows = mine or rows
    cols: list = list(data.get("columns") or [])
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    table = [[r.get(c) for c in cols] for r in rows]
    return {"columns": [str(c) for c in cols], "rows": table, "source": str(path), "note": note}


def read_case(out_dir: Path, case: str) -> CaseFiles:
    """Load every file the report of ``case`` may use (missing files are simply absent)."""
    out_dir = Path(out_dir)
    d = out_dir / case
    cf = CaseFiles(name=case, dir=d)
    cf.comparison = _read_json(d / "comparison.json", cf.problems, "comparison")
    from harness.run_state import attempt_failed

    for sub in sorted(p for p in d.iterdir() if p.is_dir()) if d.is_dir() else []:
        failed = attempt_failed(sub)
        if failed:
            cf.failed_attempts[sub.name] = failed
        s = _read_json(sub / "summary.json", cf.problems, "summary")
        if isinstance(s, dict):
            cf.summaries[str(s.get("engine") or sub.name)] = s
            traj = sub / "trajectory.h5"
            if traj.is_file():
                cf.trajectories[str(s.get("engine") or sub.name)] = traj
    ens = cf.comparison.get("ensemble") if isinstance(cf.comparison, dict) else None
    if not cf.summaries and isinstance(ens, dict):
        # an ensemble: the curve figures show the first seed's runs (the strip plot all seeds)
        for engine, runs in (ens.get("runs") or {}).items():
            if runs:
                sub = Path(runs[0].get("dir", ""))
                s = _read_json(sub / "summary.json", cf.problems, "summary")
                if isinstance(s, dict):
                    cf.summaries[engine] = s
                    if (sub / "trajectory.h5").is_file():
                        cf.trajectories[engine] = sub / "trajectory.h5"
    cf.summaries = dict(sorted(cf.summaries.items(), key=lambda kv: registry.order_key(kv[0])))
    cf.divergence = _read_json(d / "divergence.json", cf.problems)
    cf.bench = read_bench(d / "bench.json", case) or read_bench(out_dir / "bench.json", case)
    if cf.bench and "error" in cf.bench:
        cf.problems.append(cf.bench["error"])
        cf.bench = None
    return cf


def case_names(out_dir: Path) -> list[str]:
    """Folders of ``out_dir`` holding a comparison, an engine summary or a divergence file."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return []
    names = []
    for d in sorted(p for p in out_dir.iterdir() if p.is_dir()):
        if (d / "comparison.json").is_file() or (d / "divergence.json").is_file() or \
                any((s / "summary.json").is_file() for s in d.iterdir() if s.is_dir()):
            names.append(d.name)
    return names


# --------------------------------------------------------------------------------- formatting
def fmt(v: Any, digits: int = 4) -> str:
    """A number with ``digits`` significant digits; None as an em dash; other values as text."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if not math.isfinite(x):
            return str(x)
        return f"{x:.{digits}g}"
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, sort_keys=True, default=str)
    return str(v)


def fmt_pm(v: Any, se: Any) -> str:
    if v is None:
        return "—"
    return fmt(v) + (f" ± {fmt(se, 2)}" if isinstance(se, (int, float)) and se is not None else "")


@dataclass(frozen=True)
class Status:
    key: str      # pass | fail | nc | none
    text: str
    symbol: str
    css: str


PASS = Status("pass", "PASS", "✔", "v-pass")
FAIL = Status("fail", "FAIL", "✘", "v-fail")
NOT_COMPUTED = Status("nc", "NOT COMPUTED", "–", "v-nc")


def check_status(c: dict) -> Status:
    """The verdict of one check; a check without a value is never a pass."""
    s = str(c.get("status") or "").lower()
    if s == "not computed" or (not s and c.get("value") is None):
        return NOT_COMPUTED
    if s == "pass" or (not s and c.get("passed") is True):
        return PASS if c.get("passed", True) is not False else FAIL
    return FAIL


def verdict_counts(comparison: Optional[dict]) -> dict:
    checks = (comparison or {}).get("checks") or []
    st = [check_status(c).key for c in checks if isinstance(c, dict)]
    return {"pass": st.count("pass"), "fail": st.count("fail"), "nc": st.count("nc"), "total": len(st)}


def overall_status(comparison: Optional[dict]) -> Status:
    if comparison is None:
        return Status("none", "NO COMPARISON", "–", "v-none")
    c = verdict_counts(comparison)
    if c["fail"]:
        return FAIL
    if c["total"] == 0:
        return Status("none", "NO CHECKS", "–", "v-none")
    if c["nc"]:
        return Status("nc", "INCOMPLETE (not computed)", "–", "v-nc")
    return PASS if comparison.get("passed", True) else FAIL


def _cell(text: Any, css: str = "") -> dict:
    return {"text": text if isinstance(text, str) else fmt(text), "css": css}


def checks_table(comparison: Optional[dict]) -> dict:
    if comparison is None:
        return {"rows": [], "empty": "No comparison.json for this case (run harness compare)."}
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
        rows.append([_cell(str(i), "num"), _cell(str(c.get("observable", ""))),
                     _cell(registry.label(str(c.get("engine", "")))),
                     _cell(str(c.get("against", ""))), _cell(value, "num"), _cell(expected, "num"),
                     _cell(tol, "note"), _cell(f"{st.symbol} {st.text}", f"verdict {st.css}"),
                     _cell("; ".join(notes), "note")])
    return {"columns": cols, "rows": rows, "id": "checks-table",
            "empty": "comparison.json lists no checks."}


# ---------------------------------------------------------------------------------- figures
@dataclass
class Fig:
    id: str
    short: str
    title: str
    caption: str = ""
    src: Optional[str] = None
    alt: str = ""
    width: Optional[int] = None
    height: Optional[int] = None
    missing: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    table: Optional[dict] = None


def _new_figure(w: float = 6.4, h: float = 4.3, ncols: int = 1):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100, layout="constrained")
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, list(axes)


def _encode(fig, kind: str = "svg") -> tuple[str, int, int]:
    """A ``data:`` URI of the figure and its size in CSS pixels."""
    import matplotlib

    w, h = (int(round(v * 100)) for v in fig.get_size_inches())
    with matplotlib.rc_context({"svg.hashsalt": "granulence-harness", "svg.fonttype": "path"}):
        if kind == "svg":
            buf = io.BytesIO()
            fig.savefig(buf, format="svg", metadata={"Date": None})
            data = buf.getvalue()
            if len(data) <= MAX_SVG_BYTES:
                return "data:image/svg+xml;base64," + base64.b64encode(data).decode("ascii"), w, h
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=130, metadata={"Software": None})
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii"), w, h


def _finish(f: Fig, fig, kind: str = "svg") -> Fig:
    """Encode the drawn figure; what one engine lacked becomes a note under it (``missing`` is
    for figures that could not be drawn at all)."""
    f.notes += f.missing
    f.missing = []
    f.src, f.width, f.height = _encode(fig, kind)
    f.alt = f"{f.title}: {f.caption}"[:300]
    return f


def _arr(d: Any, key: str) -> Optional[np.ndarray]:
    """A float array (None entries -> NaN) or None when absent/empty."""
    if not isinstance(d, dict) or not isinstance(d.get(key), list) or not d[key]:
        return None
    return np.array([np.nan if v is None else v for v in d[key]], dtype=np.float64)


def _label(engine: str) -> str:
    return registry.label(engine)


def _reason(engine: str, d: Any, what: str) -> str:
    r = d.get("reason") if isinstance(d, dict) else None
    return f"{_label(engine)}: {r or what}"


def _obs(summary: dict, key: str) -> dict:
    o = (summary.get("observables") or {}).get(key)
    return o if isinstance(o, dict) else {}


def _curve(summary: dict, *keys: str) -> Any:
    d: Any = summary.get("curves") or {}
    for k in keys:
        d = d.get(k) if isinstance(d, dict) else None
    return d


def _pos(a: np.ndarray) -> np.ndarray:
    return np.isfinite(a) & (a > 0)


def _anchor(x: np.ndarray, y: np.ndarray, slope: float, lo: Optional[float], hi: Optional[float]):
    """(xs, c): the points in [lo, hi] with y > 0 and the prefactor of ``c x^slope`` through them."""
    sel = _pos(x) & _pos(y)
    if lo is not None:
        sel &= x >= lo * (1 - 1e-9)
    if hi is not None:
        sel &= x <= hi * (1 + 1e-9)
    if not sel.any():
        return None, None
    xs = x[sel]
    c = math.exp(float(np.mean(np.log(y[sel]) - slope * np.log(xs))))
    return xs, c


def fig_snapshot(summaries: dict, extra: dict) -> Fig:
    f = Fig("fig-1", "Fig. 1", "Figure 1 — snapshot of non-affine displacements",
            "Each arrow is one disc's displacement δs relative to the mean flow over a short "
            "window τ starting at one steady-state frame (arrows magnified; the factor is in "
            "each panel's title), discs drawn to scale in the cell at that frame.")
    have = {}
    for e, s in summaries.items():
        d = _curve(s, "snapshot") or extra.get((e, "snapshot"))
        if isinstance(d, dict) and _arr(d, "x") is not None:
            have[e] = d
        else:
            f.missing.append(_reason(e, d, "summary.json has no 'snapshot' curve (made by an older "
                                           "harness; harness compare --rerun adds it)"))
    if not summaries:
        f.missing.append("no engine summary.json for this case")
    if not have:
        return f
    from matplotlib.collections import EllipseCollection

    fig, axes = _new_figure(5.6 * len(have), 5.4, len(have))
    for ax, (e, d) in zip(axes, have.items()):
        x, y, r = _arr(d, "x"), _arr(d, "y"), _arr(d, "radius")
        dx, dy = _arr(d, "dx"), _arr(d, "dy")
        H = np.asarray(d.get("cell") or [[1, 0], [0, 1]], dtype=np.float64)
        corners = np.array([[0, 0], H[:, 0], H[:, 0] + H[:, 1], H[:, 1], [0, 0]])
        ax.plot(corners[:, 0], corners[:, 1], color="0.3", lw=0.8)
        if r is not None:
            ax.add_collection(EllipseCollection(2 * r, 2 * r, np.zeros_like(r), units="xy",
                                                offsets=np.column_stack([x, y]),
                                                offset_transform=ax.transData,
                                                facecolors="0.9", edgecolors="0.6", linewidths=0.3))
        mag = np.hypot(dx, dy)
        rms = float(np.sqrt(np.nanmean(mag ** 2))) if mag.size else 0.0
        scale = rms / 0.8 if rms > 0 else 1.0
        ax.quiver(x, y, dx, dy, angles="xy", scale_units="xy", scale=scale, width=0.0028,
                  color=registry.style(e)["c"][0])
        ax.set_aspect("equal")
        ax.set_xlim(corners[:, 0].min() - 1.0, corners[:, 0].max() + 1.0)
        ax.set_ylim(corners[:, 1].min() - 1.0, corners[:, 1].max() + 1.0)
        ax.set_xlabel("x / D")
        ax.set_ylabel("y / D")
        shown = "" if d.get("n_shown") == d.get("n_particles") else \
            f", {d.get('n_shown')} of {d.get('n_particles')} discs"
        ax.set_title(f"{_label(e)}: γ = {fmt(d.get('strain'), 3)}, τ = {fmt(d.get('tau'), 2)}, "
                     f"arrows ×{fmt(1 / scale, 2)}{shown}", fontsize=9)
        f.notes.append(f"{_label(e)}: rms |δs| over the window = {fmt(d.get('rms_displacement'), 3)} D "
                       f"({d.get('nonaffine_source', '?')} non-affine displacements)")
    return _finish(f, fig, "png")


def fig_pdfs(summaries: dict) -> Fig:
    f = Fig("fig-2", "Fig. 2", "Figure 2 — pdfs of the tracer velocity v_y",
            "Probability density of v_y/v_rms for the windows τ of analysis.pdf_taus (the paper's "
            "10⁻³ and 10⁻¹ by default; below one frame from the bursts) on a log scale, pooled "
            "over particles and time origins, with the unit Gaussian (and, for comparison, the "
            "unit-variance exponential). Paper: for τ = 10⁻³ the pdf is broad with exponential-like "
            "tails; for τ = 10⁻¹ it is fitted by a Gaussian.")
    fig, (ax,) = _new_figure(6.4, 4.5)
    drawn = False
    for e, s in summaries.items():
        st = registry.style(e)
        for j, key in enumerate(("short", "long")):
            d = _curve(s, "pdf", key)
            u, p = _arr(d, "v_over_rms"), _arr(d, "y")
            if u is None or p is None:
                f.missing.append(_reason(e, d, f"no {key}-window pdf") + f" ({key} window)")
                continue
            ok = _pos(p)
            fy = d.get("flatness_y")
            fl = f", F = {fmt_pm(fy, d.get('flatness_y_stderr'))}" if fy is not None else ""
            ax.semilogy(u[ok], p[ok], ls=st["ls"], marker=st["marker"], ms=3, lw=1.0, color=st["c"][j],
                        label=f"{_label(e)}, τ = {fmt(d.get('tau'), 2)}{fl}")
            drawn = True
    if not drawn:
        if not summaries:
            f.missing.append("no engine summary.json for this case")
        return f
    g = np.linspace(-8, 8, 400)
    ax.semilogy(g, np.exp(-0.5 * g * g) / math.sqrt(2 * math.pi), ":", color=PAPER_COLOUR, lw=1.2,
                label="Gaussian (paper: long τ)")
    ax.semilogy(g, np.exp(-math.sqrt(2) * np.abs(g)) / math.sqrt(2), "-.", color="0.5", lw=0.8,
                label="exponential, F = 3")
    lo = ax.get_ylim()
    ax.set_ylim(max(lo[0], 1e-6), 1.5)
    ax.set_xlim(-8, 8)
    ax.set_xlabel(r"$v_y / v_{rms}$")
    ax.set_ylabel("pdf")
    ax.legend(fontsize=7, loc="lower center")
    return _finish(f, fig)


def fig_flatness(summaries: dict) -> Fig:
    f = Fig("fig-3", "Fig. 3", "Figure 3 — flatness F(τ)",
            "F = <v⁴>/<v²>² − 3 of the tracer velocities against the window τ (strain), x and y "
            "components, with block-jackknife standard errors, one curve from one time step to "
            "τ = 1: below one frame the bursts (the non-affine displacement at 1, 2, 3, 4, 6, 10, "
            "… steps after sparse frames), from one frame on the frames; 0 for a Gaussian, 3 for "
            "an exponential; diamonds: the one-step window (the curve's first point, the paper's "
            "finest resolution). Black: the paper's values (F ≈ 5 at τ = 10⁻⁷, F ≈ 0 for "
            "τ > 0.2; the paper's F is of v_y).")
    fig, (ax,) = _new_figure(6.4, 4.3)
    drawn = False
    tmax = 1.0
    for e, s in summaries.items():
        st = registry.style(e)
        d = _obs(s, "flatness")
        tau = _arr(d, "tau")
        if tau is None:
            f.missing.append(_reason(e, d, "no flatness values"))
            continue
        for j, comp in enumerate("xy"):
            v = _arr(d, comp)
            if v is None:
                continue
            se = _arr(d, f"{comp}_stderr")
            ok = np.isfinite(v) & (tau > 0)
            ax.errorbar(tau[ok], v[ok], yerr=None if se is None else np.nan_to_num(se[ok]),
                        ls=st["ls"], marker=st["marker"], ms=3, lw=1.0, capsize=2, color=st["c"][j],
                        label=f"{_label(e)}, $F_{comp}$")
            drawn = True
        step = _obs(s, "flatness_step")
        if step.get("tau") and step.get("x") is not None:
            for j, comp in enumerate("xy"):
                ax.errorbar([step["tau"]], [step[comp]], yerr=[step.get(f"{comp}_stderr") or 0.0],
                            marker="D", ms=5, ls="none", capsize=2, color=st["c"][j],
                            label=f"{_label(e)}, $F_{comp}$, one time step")
        tmax = max(tmax, float(np.nanmax(tau)))
        src = d.get("source")
        if isinstance(src, list) and src and "bursts" not in src:
            f.notes.append(f"{_label(e)}: no bursts in the trajectory: windows between one step and "
                           f"one frame ({fmt(float(tau[1]) if tau.size > 1 else None, 3)}) not measured")
    if not drawn:
        if not summaries:
            f.missing.append("no engine summary.json for this case")
        return f
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.plot([1e-7], [5.0], marker="*", ms=12, color=PAPER_COLOUR, ls="none", label="paper: F ≈ 5 at τ = 10⁻⁷")
    ax.plot([0.2, tmax], [0.0, 0.0], color=PAPER_COLOUR, lw=3, alpha=0.7, label="paper: F ≈ 0 for τ > 0.2")
    ax.set_xscale("log")
    ax.set_xlabel(r"$\tau$ (strain)")
    ax.set_ylabel("flatness F")
    ax.legend(fontsize=7)
    return _finish(f, fig)


def _spectrum_variant_lines(engine: str, beta: dict) -> list[str]:
    """β of every analysed field (one step, tracer windows), with and without the lowest mode."""
    out = []
    for lab, per in (beta.get("variants") or {}).items():
        if per.get("reason"):
            out.append(f"{_label(engine)}, {lab}: {per['reason']}")
            continue
        parts = []
        for var, name in (("with_lowest_mode", "with k = D/L"), ("without_lowest_mode", "without")):
            d = (per.get(var) or {}).get("along") or {}
            c = (per.get(var) or {}).get("across") or {}
            parts.append(f"{name}: along {fmt_pm(d.get('value'), d.get('stderr'))}, across "
                         f"{fmt_pm(c.get('value'), c.get('stderr'))}")
        out.append(f"{_label(engine)}, {lab}: β " + "; ".join(parts))
    return out


def fig_spectrum(summaries: dict) -> Fig:
    f = Fig("fig-4", "Fig. 4", "Figure 4 — power spectrum E(k) of the fluctuating velocity",
            "One-step fluctuating velocities of the discs, 1D spectra of their x and y components "
            "along the flow (a direct Fourier sum over the discs, the sampling leakage removed), "
            "averaged over steady-state frames (k in 1/D). Thick lines: "
            "the fitted k^(−β) over the shaded fit range; black dashed: the paper's β = 1.24 (its "
            "slope, shifted up to stay legible).")
    fig, (ax,) = _new_figure(6.4, 4.5)
    drawn = False
    anchor = None
    lines = []
    for e, s in summaries.items():
        st = registry.style(e)
        d = _curve(s, "spectrum")
        k = _arr(d, "k_along")
        if k is None:
            f.missing.append(_reason(e, d, "no spectrum"))
            continue
        for j, comp in enumerate(("along_x", "along_y")):
            E = _arr(d, comp)
            if E is None:
                continue
            ok = _pos(E) & _pos(k)
            ax.loglog(k[ok], E[ok], ls=st["ls"], lw=1.0, color=st["c"][j],
                      label=f"{_label(e)}, $E_{comp[-1]}$ along the flow")
            drawn = True
        beta = _obs(s, "spectral_exponent")
        Em = _arr(d, "along")
        if Em is None:
            ex, ey = _arr(d, "along_x"), _arr(d, "along_y")
            Em = None if ex is None or ey is None else 0.5 * (ex + ey)
        kmin, kmax = beta.get("k_min"), beta.get("k_max")
        if kmin is not None and kmax is not None:
            ax.axvspan(kmin, kmax, color=st["c"][1], alpha=0.08)
        if beta.get("value") is not None and Em is not None:
            xs, c = _anchor(k, Em, -float(beta["value"]), kmin, kmax)
            if xs is not None:
                ax.loglog(xs, c * xs ** -float(beta["value"]), color=st["c"][0], lw=2.6, alpha=0.8,
                          label=f"{_label(e)} fit: β = {fmt_pm(beta['value'], beta.get('stderr'))}")
                anchor = anchor or (k, Em, kmin, kmax)
                comps = beta.get("components") or {}
                across = comps.get("across") or {}
                lines.append(f"{_label(e)}: β along = {fmt_pm(beta['value'], beta.get('stderr'))} over "
                             f"k ∈ [{fmt(kmin, 3)}, {fmt(kmax, 3)}]; across = "
                             f"{fmt_pm(across.get('value'), across.get('stderr'))}")
                lines += _spectrum_variant_lines(e, beta)
        elif beta.get("reason"):
            lines.append(f"{_label(e)}: β not computed: {beta['reason']}")
    if not drawn:
        if not summaries:
            f.missing.append("no engine summary.json for this case")
        return f
    if anchor is not None:
        k, Em, kmin, kmax = anchor
        xs, c = _anchor(k, Em, -1.24, kmin, kmax)
        if xs is not None:
            ax.loglog(xs, 1.6 * c * xs ** -1.24, "--", color=PAPER_COLOUR, lw=1.4, label="paper: β = 1.24 (slope; offset for legibility)")
    ax.set_xlabel(r"$k$ (1/D)")
    ax.set_ylabel(r"$E(k)$  ($(\dot\gamma D)^2 D$)")
    ax.legend(fontsize=7)
    f.notes += lines
    return _finish(f, fig)


def fig_path(summaries: dict, extra: dict) -> Fig:
    f = Fig("fig-5", "Fig. 5", "Figure 5 — non-affine trajectory of one particle",
            "Accumulated displacement δs of one disc relative to the mean flow over the steady "
            "state (the disc nearest the cell centre at the first steady frame); circle: start, "
            "square: end. Paper: a strain of 2.")
    have = {}
    for e, s in summaries.items():
        d = _curve(s, "particle_path") or extra.get((e, "particle_path"))
        if isinstance(d, dict) and _arr(d, "x") is not None:
            have[e] = d
        else:
            f.missing.append(_reason(e, d, "summary.json has no 'particle_path' curve (made by an "
                                           "older harness; harness compare --rerun adds it)"))
    if not summaries:
        f.missing.append("no engine summary.json for this case")
    if not have:
        return f
    fig, (ax,) = _new_figure(5.6, 5.0)
    for e, d in have.items():
        st = registry.style(e)
        x, y, g = _arr(d, "x"), _arr(d, "y"), _arr(d, "strain")
        span = float(g[-1] - g[0]) if g is not None and g.size else float("nan")
        ax.plot(x, y, ls=st["ls"], lw=0.9, color=st["c"][0],
                label=f"{_label(e)}: disc #{d.get('particle')}, strain {fmt(span, 3)}")
        ax.plot(x[:1], y[:1], "o", color="black", ms=5)
        ax.plot(x[-1:], y[-1:], "s", color=st["c"][0], ms=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(r"$\delta s_x / D$")
    ax.set_ylabel(r"$\delta s_y / D$")
    ax.legend(fontsize=7)
    return _finish(f, fig)


def fig_dispersion(summaries: dict) -> Fig:
    f = Fig("fig-6", "Fig. 6", "Figure 6 — relative displacement λ(τ) of pairs in contact",
            "Root-mean-square relative non-affine displacement of pairs in contact at the window "
            "start, x and y components, with standard errors (D against strain). Thick lines: the "
            "fitted power law λ ∝ τ^α over its fit range (fixed in the case before the run); grey "
            "dashed: the guides τ^(1/2) (normal diffusion) and τ; black dotted: the paper's "
            "α = 0.9. Right: the local slope d ln λ / d ln τ of λ = √((λx² + λy²)/2) between "
            "windows about 0.2 decade apart, with jackknife standard errors, pairs (filled) and "
            "single particles (open); shaded: the fit range.")
    fig, (ax, ax2) = _new_figure(10.0, 4.5, ncols=2)
    drawn = False
    guide = None
    lines = []
    for e, s in summaries.items():
        st = registry.style(e)
        d = _curve(s, "pair_dispersion")
        tau = _arr(d, "tau")
        if tau is None:
            f.missing.append(_reason(e, d, "no pair dispersion"))
            continue
        comps = {}
        for j, comp in enumerate("xy"):
            v = _arr(d, comp)
            if v is None:
                continue
            comps[comp] = v
            se = _arr(d, f"{comp}_stderr")
            ok = _pos(v) & _pos(tau)
            ax.errorbar(tau[ok], v[ok], yerr=None if se is None else np.nan_to_num(se[ok]),
                        ls=st["ls"], marker=st["marker"], ms=3, lw=1.0, capsize=2, color=st["c"][j],
                        label=f"{_label(e)}, $\\lambda_{comp}$")
            drawn = True
        if len(comps) == 2:
            lam = np.sqrt(comps["x"] * comps["y"])
            guide = guide or (tau, lam)
            a = _obs(s, "diffusion_exponent")
            if a.get("value") is not None:
                xs, c = _anchor(tau, lam, float(a["value"]), a.get("tau_min"), a.get("tau_max"))
                if xs is not None:
                    ax.loglog(xs, c * xs ** float(a["value"]), color=st["c"][0], lw=2.6, alpha=0.8,
                              label=f"{_label(e)} fit: α = {fmt_pm(a['value'], a.get('stderr'))}")
                sgl = _obs(s, "diffusion_exponent_single")
                lines.append(f"{_label(e)}: α = {fmt_pm(a['value'], a.get('stderr'))} over τ ∈ "
                             f"[{fmt(a.get('tau_min'), 3)}, {fmt(a.get('tau_max'), 3)}]; single-particle "
                             f"α = {fmt_pm(sgl.get('value'), sgl.get('stderr'))}")
            elif a.get("reason"):
                lines.append(f"{_label(e)}: α {a['reason'] if str(a['reason']).startswith('not computed') else 'not computed: ' + a['reason']}")
            if a.get("tau_min") and a.get("tau_max"):
                ax2.axvspan(float(a["tau_min"]), float(a["tau_max"]), color=st["c"][0], alpha=0.08)
            decades = [r for r in (a.get("per_decade") or []) if isinstance(r, dict)]
            if decades:
                lines.append(f"{_label(e)}: α per decade (pairs): " + "; ".join(
                    f"[{fmt(r.get('tau_min'), 1)}, {fmt(r.get('tau_max'), 1)}] "
                    + (fmt_pm(r["value"], r.get("stderr")) if r.get("value") is not None
                       else str(r.get("reason", "not computed")))
                    for r in decades))
        for key, fill in (("pair_dispersion", True), ("single_dispersion", False)):
            sl = _curve(s, key, "local_slope")
            t_s, v_s = _arr(sl, "tau"), _arr(sl, "slope")
            if t_s is None or v_s is None:
                continue
            se_s = _arr(sl, "stderr")
            ok = np.isfinite(v_s) & _pos(t_s)
            ax2.errorbar(t_s[ok], v_s[ok], yerr=None if se_s is None else np.nan_to_num(se_s[ok]),
                         ls=st["ls"], marker=st["marker"], ms=4, lw=0.9, capsize=2,
                         color=st["c"][0 if fill else 1], mfc=None if fill else "none",
                         label=f"{_label(e)}, {'pairs' if fill else 'single'}")
    if not drawn:
        if not summaries:
            f.missing.append("no engine summary.json for this case")
        return f
    if guide is not None:
        tau, lam = guide
        ok = _pos(tau) & _pos(lam)
        if ok.any():
            t0, l0 = float(tau[ok][0]), float(lam[ok][0])
            ts = np.array([float(tau[ok][0]), float(tau[ok][-1])])
            ax.loglog(ts, 0.7 * l0 * (ts / t0) ** 0.5, "--", color="0.45", lw=1.0, label="guide: τ^(1/2)")
            ax.loglog(ts, 1.4 * l0 * (ts / t0) ** 1.0, "--", color="0.7", lw=1.0, label="guide: τ")
            ax.loglog(ts, l0 * (ts / t0) ** 0.9, ":", color=PAPER_COLOUR, lw=1.4, label="paper: α = 0.9")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\tau$ (strain)")
    ax.set_ylabel(r"$\lambda$ (D)")
    ax.legend(fontsize=7)
    ax2.axhline(0.9, ls=":", color=PAPER_COLOUR, lw=1.4, label="paper: α = 0.9")
    ax2.axhline(0.5, ls="--", color="0.45", lw=0.8)
    ax2.axhline(1.0, ls="--", color="0.7", lw=0.8)
    ax2.set_xscale("log")
    ax2.set_xlabel(r"$\tau$ (strain)")
    ax2.set_ylabel(r"local slope $d\ln\lambda / d\ln\tau$")
    ax2.legend(fontsize=7)
    f.notes += lines
    return _finish(f, fig)


def _envelope(y: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(index, max over each of ~n blocks): a log plot of a long curve keeps its upper envelope."""
    idx = np.arange(y.size)
    if y.size <= n:
        return idx, y
    edges = np.unique(np.linspace(0, y.size, n + 1).astype(np.int64))
    out_i, out_y = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        seg = y[a:b]
        if not np.isfinite(seg).any():
            continue
        j = int(np.nanargmax(seg))
        out_i.append(a + j)
        out_y.append(seg[j])
    return np.array(out_i), np.array(out_y)


def fig_divergence(divergence: Optional[dict]) -> Optional[Fig]:
    if divergence is None:
        return None
    f = Fig("fig-divergence", "divergence", "Step-by-step divergence of the engines",
            "Largest position difference (in units of the smallest diameter) between two runs of "
            "the same plan from the same sheared packing at rest, against the step: reference "
            "engine against YADE (solid) and YADE against itself with another verletDist, i.e. "
            "another contact order (dashed, the floor of round-off chaos), for each damping. "
            "Dotted verticals: cell flips.")
    runs = [r for r in divergence.get("runs") or [] if isinstance(r, dict)]
    if not runs:
        f.missing.append("divergence.json holds no runs")
        return f
    colours = ["#1f4e9c", "#b8321f", "#2c8c3c", "#7b3fa0"]
    fig, (ax,) = _new_figure(7.2, 4.4)
    drawn = False
    rows = []
    for i, r in enumerate(runs):
        col = colours[i % len(colours)]
        lam = r.get("damping")
        for key, ls, lab in (("reference_vs_yade", "-", "reference vs YADE"),
                             ("yade_vs_yade_verlet0", "--", "YADE vs YADE′")):
            dd = r.get(key) or {}
            y = _arr(dd, "dx_over_dmin")
            if y is None:
                continue
            y = np.where(_pos(y), y, np.nan)
            xi, yy = _envelope(y, DIVERGENCE_POINTS)
            ok = np.isfinite(yy)
            if ok.any():
                ax.semilogy(xi[ok], yy[ok], ls=ls, lw=1.0, color=col, label=f"{lab}, damping {fmt(lam)}")
                drawn = True
        for s in r.get("flips_reference") or []:
            ax.axvline(s, color=col, ls=":", lw=0.8)
        rv, yv = r.get("reference_vs_yade") or {}, r.get("yade_vs_yade_verlet0") or {}
        wt = r.get("wall_time_s") or {}

        def last(d):
            a = _arr(d, "dx_over_dmin")
            return None if a is None else float(a[-1])

        rows.append([_cell(lam, "num"), _cell(rv.get("steps"), "num"),
                     _cell(last(rv), "num"), _cell(last(yv), "num"),
                     _cell(rv.get("first_contact_mismatch_step"), "num"),
                     _cell(yv.get("first_contact_mismatch_step"), "num"),
                     _cell(", ".join(str(s) for s in r.get("flips_reference") or []) or "—"),
                     _cell(wt.get("reference"), "num"), _cell(wt.get("yade"), "num")])
    if not drawn:
        f.missing.append("no divergence curves in divergence.json")
        return f
    ax.set_xlabel("step")
    ax.set_ylabel(r"max $|\Delta x| / D_{min}$")
    ax.legend(fontsize=7)
    f.table = {"columns": ["damping", "steps", "ref vs YADE at the end", "YADE vs YADE′ at the end",
                           "first contact-set difference ref/YADE (step)",
                           "first contact-set difference YADE/YADE′ (step)", "flips (step)",
                           "wall time reference (s)", "wall time YADE (s)"],
               "rows": rows, "id": "divergence-table"}
    return _finish(f, fig)


def _trajectory_extras(cf: CaseFiles) -> dict:
    """Fig. 1/5 data computed from trajectory.h5 for summaries that lack them (older runs)."""
    extra: dict = {}
    need = [e for e, s in cf.summaries.items() if e in cf.trajectories and
            not (isinstance(_curve(s, "snapshot"), dict) and isinstance(_curve(s, "particle_path"), dict))]
    if not need:
        return extra
    from harness.observables import NonAffineDisplacement, SteadyState
    from harness.observables import figure_data
    from harness.trajectory import Trajectory

    for e in need:
        s = cf.summaries[e]
        start = ((s.get("analysis") or {}).get("steady_state") or {}).get("start_strain")
        try:
            with Trajectory(cf.trajectories[e]) as traj:
                na = NonAffineDisplacement("auto", SteadyState(start)).compute(traj)
                extra[(e, "snapshot")] = figure_data.snapshot(traj, na)
                extra[(e, "particle_path")] = figure_data.particle_path(traj, na)
        except Exception as exc:  # a damaged trajectory must not stop the report
            cf.problems.append(f"{cf.trajectories[e]}: {type(exc).__name__}: {exc}")
    return extra


def localization_warnings(summaries: dict) -> list[str]:
    """One line per engine whose run the homogeneity check flagged (``observables.homogeneity``)."""
    out = []
    for e, s in summaries.items():
        h = _obs(s, "homogeneity")
        if h.get("flagged"):
            ranges = ", ".join(f"{fmt(a, 3)}–{fmt(b, 3)}" for a, b in h.get("flagged_strain_ranges") or [])
            out.append(f"{_label(e)}: the flow is localized (a mean u_x(y) profile, a shear band) over "
                       f"strain {ranges}: the localization index exceeds the homogeneous-flow "
                       f"threshold {fmt(h.get('threshold'), 3)}; observables over these strains are "
                       f"not those of a homogeneous flow (see the homogeneity figure).")
    return out


def fig_homogeneity(summaries: dict) -> Fig:
    f = Fig("fig-homogeneity", "Homogeneity", "Homogeneity — mean non-affine velocity profiles u_x(y)",
            "Per strain window: the mean non-affine velocity u_x of the discs (gdot D) in bins across "
            "the flow (y as a fraction of the cell height); solid: windows flagged as localized (the "
            "share of the profile's energy in its lowest mode above the threshold of a homogeneous "
            "flow with the same N), dotted: not flagged. A homogeneous flow gives flat profiles at "
            "the noise level; a shear band a sinusoid-like profile.")
    engines = [e for e in summaries if _arr(_curve(summaries[e], "homogeneity"), "y") is not None]
    for e, s in summaries.items():
        if e not in engines:
            f.missing.append(_reason(e, _curve(s, "homogeneity") or _obs(s, "homogeneity"),
                                     "no homogeneity profiles"))
    if not engines:
        if not summaries:
            f.missing.append("no engine summary.json for this case")
        return f
    fig, axes = _new_figure(3.4 * len(engines), 4.0, ncols=len(engines))
    for ax, e in zip(axes, engines):
        d = _curve(summaries[e], "homogeneity")
        h = _obs(summaries[e], "homogeneity")
        y = _arr(d, "y")
        prof = d.get("u_x_of_y") or []
        flags = d.get("flagged") or [False] * len(prof)
        wins = d.get("windows") or [[None, None]] * len(prof)
        for j, (p, fl, w) in enumerate(zip(prof, flags, wins)):
            col = matplotlib_colour(j, len(prof))
            ax.plot(np.array([np.nan if v is None else v for v in p], float), y, "-" if fl else ":",
                    lw=1.6 if fl else 0.9, color=col, label=f"{fmt(w[0], 3)}–{fmt(w[1], 3)}")
        ax.axvline(0.0, color="0.6", lw=0.6)
        ax.set_xlabel(r"$\langle u_x \rangle$ $(\dot\gamma D)$")
        ax.set_ylabel("y / cell height")
        ax.set_title(f"{_label(e)}: index {fmt_pm(h.get('value'), h.get('stderr'))}", fontsize=8)
        if len(prof) <= 12:
            ax.legend(fontsize=6, title="strain", title_fontsize=6)
        if h.get("value") is None and h.get("reason"):
            f.notes.append(f"{_label(e)}: {h['reason']}")
    return _finish(f, fig)


def matplotlib_colour(j: int, n: int) -> tuple:
    from matplotlib import colormaps

    return colormaps["viridis"](j / max(1, n - 1) * 0.9)


def fig_seeds(comparison: Optional[dict]) -> Optional[Fig]:
    """Per-seed values of every observable of the ensemble, one small strip plot each, both
    engines side by side with their ensemble mean and between-seed standard error (None
    without an ensemble)."""
    ens = comparison.get("ensemble") if isinstance(comparison, dict) else None
    if not isinstance(ens, dict) or not ens.get("per_seed"):
        return None
    rows = ens["per_seed"]
    engines = [e for e in registry.names() if any(e in r.get("observables", {}) for r in rows)]
    wanted = []
    for c in comparison.get("checks", []):
        if c.get("observable") not in wanted and isinstance(c.get("per_seed"), dict):
            wanted.append(c["observable"])
    if not wanted:
        return None
    f = Fig("fig-seeds", "Seeds", f"Per-seed values ({len(ens.get('seeds', []))} packings)",
            "Each point is one packing (packing.seed); per engine the bar is the ensemble mean with "
            "its between-seed standard error sd/√K, the thin bar ± the sd across seeds. The "
            "engine-against-engine checks are Welch t-tests on these values.")
    ncols = min(4, len(wanted))
    nrows = int(math.ceil(len(wanted) / ncols))
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2.1 * ncols, 2.0 * nrows), dpi=100, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, obs in zip(axes, wanted):
        for i, e in enumerate(engines):
            st = registry.style(e)
            v = np.array([r["observables"].get(e, {}).get(obs, {}).get("value") for r in rows],
                         dtype=float)
            v = v[np.isfinite(v)]
            if v.size == 0:
                f.notes.append(f"{_label(e)}: no computed {obs}")
                continue
            jitter = (np.arange(v.size) - (v.size - 1) / 2) * (0.3 / max(1, v.size))
            ax.plot(i + jitter, v, ls="none", marker=st["marker"], ms=3.5, color=st["c"][0],
                    alpha=0.8)
            if v.size >= 2:
                sd = float(np.std(v, ddof=1))
                ax.errorbar([i + 0.3], [v.mean()], yerr=[sd / math.sqrt(v.size)], color="k",
                            marker="_", ms=10, capsize=3, lw=1.4)
                ax.errorbar([i + 0.3], [v.mean()], yerr=[sd], color="0.5", lw=0.6)
        ax.set_xticks(range(len(engines)), [_label(e) for e in engines], fontsize=7)
        ax.set_xlim(-0.5, len(engines) - 0.2)
        ax.set_title(obs, fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
    for ax in axes[len(wanted):]:
        ax.set_visible(False)
    return _finish(f, fig)


def case_figures(cf: CaseFiles) -> list[Fig]:
    """The report's figures for one case, in page order."""
    import matplotlib

    extra = _trajectory_extras(cf)
    with matplotlib.rc_context({"font.size": 9, "axes.titlesize": 9, "legend.framealpha": 0.85}):
        figs = [fig_snapshot(cf.summaries, extra), fig_pdfs(cf.summaries), fig_flatness(cf.summaries),
                fig_spectrum(cf.summaries), fig_path(cf.summaries, extra), fig_dispersion(cf.summaries),
                fig_homogeneity(cf.summaries)]
        div = fig_divergence(cf.divergence)
        seeds = fig_seeds(cf.comparison)
    if seeds is not None:
        figs.insert(0, seeds)
    if div is not None:
        figs.append(div)
    return figs


# ------------------------------------------------------------------------------- provenance
def _git_commit() -> str:
    try:
        head = subprocess.run(["git", "-C", str(REPO_ROOT), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=10)
        if head.returncode != 0:
            return "not available (not a git checkout)"
        dirty = subprocess.run(["git", "-C", str(REPO_ROOT), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True, timeout=10)
        flag = " (with uncommitted changes)" if dirty.returncode == 0 and dirty.stdout.strip() else ""
        return head.stdout.strip() + flag
    except (OSError, subprocess.SubprocessError):
        return "not available (git not found)"


def software_provenance() -> list[tuple[str, str]]:
    import matplotlib

    try:
        from importlib.metadata import version

        hv = version("granulence-harness")
    except Exception:
        hv = "unknown"
    return [
        ("harness", hv),
        ("git commit (at report time)", _git_commit()),
        ("report written on", platform.platform()),
        ("machine", f"{platform.machine()}, {os.cpu_count()} CPUs"),
        ("Python", sys.version.split()[0]),
        ("numpy / matplotlib", f"{np.__version__} / {matplotlib.__version__}"),
    ]


def _case_text(cf: CaseFiles, expected_hash: Optional[str]) -> tuple[Optional[str], str]:
    """(text, where it came from) of the case file: trajectory.h5, else a copy beside the results
    (``case.yaml``), else the repository's ``cases/*.yaml`` with the same name and hash."""
    from harness.caseio import CaseError, load_case, parse_case

    def verified(text: str) -> str:
        if not expected_hash:
            return ""
        try:
            h = parse_case(text).hash
        except CaseError:
            return " (does not parse with this harness)"
        return " (hash verified)" if h == expected_hash else f" (its hash {h[:12]} differs from the results')"

    for e, p in cf.trajectories.items():
        try:
            import h5py

            with h5py.File(p, "r") as fh:
                raw = fh["parameters/case_text"][()]
            text = raw.decode() if isinstance(raw, bytes) else str(raw)
            return text, f"{p.relative_to(cf.dir.parent)} (parameters/case_text){verified(text)}"
        except Exception:
            continue
    copy = cf.dir / "case.yaml"
    if copy.is_file():
        text = copy.read_text(encoding="utf-8")
        return text, f"{cf.name}/case.yaml{verified(text)}"
    cases = REPO_ROOT / "cases"
    if cases.is_dir():
        for p in sorted(cases.glob("*.yaml")):
            try:
                loaded = load_case(p)
            except CaseError:
                continue
            if loaded.case.name != cf.name:
                continue
            if expected_hash and loaded.hash == expected_hash:
                return loaded.text, f"{p} (same name and hash)"
            if not expected_hash:
                return loaded.text, f"{p} (matched by name only: the results record no case hash)"
    return None, "no trajectory.h5, no case.yaml beside the results, and no file in cases/ with this hash"


def _seeds(case_data: Any) -> str:
    if not isinstance(case_data, dict):
        return "unknown (no case text)"
    p = case_data.get("packing") or {}
    if isinstance(p, dict) and p.get("seed") is not None:
        return f"packing.seed = {p['seed']}"
    if isinstance(p, dict) and p.get("kind") == "explicit":
        return "none (explicit bodies, no random placement)"
    return "none recorded"


def runs_table(cf: CaseFiles) -> dict:
    cols = ["engine", "version", "discs", "steps", "strain", "wall time (s)", "ns per particle-step",
            "threads", "reused", "trajectory on disk", "run details"]
    reused = (cf.comparison or {}).get("reused") or {}
    rows = []
    for e, s in cf.summaries.items():
        ex = s.get("run_extra") or {}
        rows.append([_cell(_label(e)), _cell(str(s.get("engine_version", "—"))),
                     _cell(s.get("n_particles"), "num"), _cell(s.get("steps"), "num"),
                     _cell(s.get("strain"), "num"), _cell(s.get("wall_time_s"), "num"),
                     _cell(s.get("ns_per_particle_step"), "num"), _cell(ex.get("threads"), "num"),
                     _cell(reused.get(e) if e in reused else None),
                     _cell("yes" if e in cf.trajectories else "no"),
                     _cell(", ".join(f"{k} = {fmt(v)}" for k, v in sorted(ex.items())), "note")])
    return {"columns": cols, "rows": rows, "id": "runs-table", "empty": "no engine summary.json"}


def analysis_table(cf: CaseFiles) -> dict:
    cols = ["engine", "steady state from (strain)", "method", "steady frames", "frame interval",
            "non-affine source", "errors"]
    rows = []
    for e, s in cf.summaries.items():
        a = s.get("analysis") or {}
        ss = a.get("steady_state") or {}
        er = a.get("errors") or {}
        rows.append([_cell(_label(e)), _cell(ss.get("start_strain"), "num"), _cell(str(ss.get("method", "—"))),
                     _cell(ss.get("n_frames"), "num"), _cell(ss.get("frame_interval_strain"), "num"),
                     _cell(str(a.get("nonaffine_source", "—"))),
                     _cell(f"{er.get('method', '—')}, {er.get('n_blocks', '—')} blocks", "note")])
    return {"columns": cols, "rows": rows, "empty": "no engine summary.json"}


def bench_block(bench: Optional[dict]) -> Optional[dict]:
    if not bench:
        return None
    rows = [[_cell(v, "num" if isinstance(v, (int, float)) and not isinstance(v, bool) else "") for v in r]
            for r in bench["rows"]]
    return {"source": bench["source"], "note": bench.get("note", ""),
            "table": {"columns": bench["columns"], "rows": rows, "id": "bench-table",
                      "empty": "bench.json holds no rows"}}


# ---------------------------------------------------------------------------------- writing
def _env():
    from jinja2 import Environment, FileSystemLoader

    return Environment(loader=FileSystemLoader(str(TEMPLATES)), autoescape=True,
                       trim_blocks=False, lstrip_blocks=False)


def _css() -> str:
    return (TEMPLATES / "report.css").read_text(encoding="utf-8")


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def _case_meta(cf: CaseFiles, case_data: Any) -> dict:
    comp = cf.comparison or {}
    first = next(iter(cf.summaries.values()), {})
    cd = case_data if isinstance(case_data, dict) else {}
    name = str(comp.get("case") or first.get("case") or cf.name)
    desc = cd.get("description")
    return {"name": name, "tier": str(comp.get("tier") or cd.get("tier") or "—"),
            "engines": ", ".join(cf.engines) or "—",
            "description": str(desc).strip() if desc else "(no description: case text not available)"}


def _paper_statements(cf: CaseFiles) -> tuple[list[dict], Optional[str]]:
    """Plain statements against the paper, explained by ``findings.yaml`` beside the case folder."""
    from harness.paper_results import FINDINGS_FILE, FindingsError, load_findings, statements

    try:
        findings = load_findings(cf.dir.parent / FINDINGS_FILE)
    except FindingsError as exc:
        return statements(cf.comparison, {}), str(exc)
    return statements(cf.comparison, findings), None


def render_case_report(cf: CaseFiles, index_href: str = "../index.html") -> tuple[str, list[Fig], dict]:
    """The HTML of one case's report, its figures and its header (name, tier, engines,
    description)."""
    import yaml

    comp = cf.comparison
    expected_hash = (comp or {}).get("case_hash") or next(
        (s.get("case_hash") for s in cf.summaries.values() if s.get("case_hash")), None)
    text, source = _case_text(cf, expected_hash)
    try:
        case_data = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        case_data = None
    meta = _case_meta(cf, case_data)
    meta["case_text"] = text
    meta["case_text_from_trajectory"] = bool(text) and "parameters/case_text" in source
    figures = case_figures(cf)
    hashes = [(f"case hash ({_label(e)} summary)", str(s.get("case_hash")))
              for e, s in cf.summaries.items() if s.get("case_hash") and s.get("case_hash") != expected_hash]
    prov_case = [("name", meta["name"]), ("tier", meta["tier"]),
                 ("case hash", str(expected_hash or "not recorded"))] + hashes + \
                [("seeds", _seeds(case_data)), ("case text from", source if text else "—")]
    notes = [f"{_label(e)}: {n}" for e, s in cf.summaries.items() for n in s.get("notes") or []]
    legend = ", ".join(registry.legend_text(e) for e in cf.summaries) or "no engine results"
    paper_statements, findings_problem = _paper_statements(cf)
    ctx = {
        "css": _css(), "index_href": index_href, "case": meta, "overall": overall_status(comp),
        "counts": verdict_counts(comp), "checks": checks_table(comp), "figures": figures,
        "paper_statements": paper_statements,
        "legend": legend, "bench": bench_block(cf.bench), "runs": runs_table(cf),
        "analysis": analysis_table(cf), "notes": notes,
        "localization_warnings": localization_warnings(cf.summaries),
        "problems": cf.problems + ([findings_problem] if findings_problem else []),
        "failed_attempts": [f"{_label(e)} ({e}/last_attempt.json): {msg}; the {_label(e)} numbers "
                            f"and checks shown are from an earlier run, not from the last attempt"
                            for e, msg in cf.failed_attempts.items()],
        "prov": {"generated": _now(), "case": prov_case, "case_text": text,
                 "case_text_reason": source, "software": software_provenance()},
    }
    return _env().get_template("case_report.html").render(**ctx), figures, meta


def _keep_case_copy(cf: CaseFiles, meta: dict) -> None:
    """Save the case text read from a trajectory as ``<case>/case.yaml``, so that the report can
    still show it when only the JSON files are kept (committed reduced results)."""
    copy = cf.dir / "case.yaml"
    if meta.get("case_text_from_trajectory") and not copy.exists():
        write_text_atomic(copy, meta["case_text"])


def write_case_report(out_dir: Union[str, Path], case: str) -> Path:
    """Write ``out_dir/<case>/report.html`` from the files on disk; returns its path.

    Also writes ``out_dir/<case>/case.yaml`` (the case text) when it is read from a trajectory
    and no copy exists yet."""
    out_dir = Path(out_dir)
    cf = read_case(out_dir, case)
    page, _, meta = render_case_report(cf)
    path = out_dir / case / "report.html"
    write_text_atomic(path, page)
    _keep_case_copy(cf, meta)
    return path


def write_reports(out_dir: Union[str, Path]) -> Path:
    """(Re)write every case's ``report.html`` under ``out_dir`` and ``out_dir/index.html``
    linking them with their verdicts; returns the index path."""
    from urllib.parse import quote

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cases = []
    totals = {"pass": 0, "fail": 0, "nc": 0, "total": 0}
    for name in case_names(out_dir):
        cf = read_case(out_dir, name)
        page, figs, meta = render_case_report(cf)
        write_text_atomic(out_dir / name / "report.html", page)
        _keep_case_copy(cf, meta)
        counts = verdict_counts(cf.comparison)
        for k in totals:
            totals[k] += counts[k]
        cases.append({"name": meta["name"], "href": f"{quote(name)}/report.html",
                      "tier": meta["tier"], "engines": meta["engines"],
                      "overall": overall_status(cf.comparison), "counts": counts,
                      "description": meta["description"],
                      "failed_attempts": sorted(cf.failed_attempts),
                      "n_figures": f"{sum(1 for f in figs if f.src)} of {len(figs)}"})
    bench = read_bench(out_dir / "bench.json")
    ctx = {"css": _css(), "cases": cases, "totals": totals, "out_dir": str(out_dir),
           "bench": bench_block(bench if bench and "error" not in bench else None),
           "prov": {"generated": _now(), "software": software_provenance()}}
    index = out_dir / "index.html"
    write_text_atomic(index, _env().get_template("index.html").render(**ctx))
    return index
