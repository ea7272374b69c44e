"""What every figure shares: the :class:`Fig` a page shows, the deterministic encoding, and the
small readers of summary curves.

Figures are drawn with matplotlib without pyplot (no global state, no display) and embedded in
the page as ``data:`` URIs: SVG with glyphs as paths (no font is fetched), PNG for the dense
snapshot or any SVG over ``MAX_SVG_BYTES``. The encoding is deterministic, so a report rendered
twice from the same files is the same bytes and a committed report changes only when what it
shows changes: the SVG ids come from a fixed salt (``svg.hashsalt``; matplotlib uses a random
one otherwise) and no date or software string is written (``metadata``).
"""
from __future__ import annotations

import base64
import io
import math
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from harness.engines import registry
from harness.report.tables import Table

# Engine names, labels and plot styles (line style, marker, colours of the x (or short) and y
# (or long) series) come from the engine registry: harness.engines.registry.
PAPER_COLOUR = "black"
#: an inline SVG larger than this is replaced by a PNG of the same figure
MAX_SVG_BYTES = 700_000
#: the SVG id salt of the case figures (each is its own data: document, so ids cannot clash)
SVG_SALT = "granulence-harness"


@dataclass
class Fig:
    """One figure of a page: drawn (``src`` a data: URI) or not, and then ``missing`` says why in
    its place; ``notes`` go under it (fitted values, what one engine lacked)."""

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
    table: Optional[Table] = None


def _new_figure(w: float = 6.4, h: float = 4.3, ncols: int = 1):
    """A pyplot-free figure (no global state: reports may be drawn from any thread)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100, layout="constrained")
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, list(axes)


def _svg_context(salt: str):
    import matplotlib

    return matplotlib.rc_context({"svg.hashsalt": salt, "svg.fonttype": "path"})


def _encode(fig, kind: str = "svg") -> tuple[str, int, int]:
    """A ``data:`` URI of the figure and its size in CSS pixels (same figure, same bytes)."""
    w, h = (int(round(v * 100)) for v in fig.get_size_inches())
    with _svg_context(SVG_SALT):
        if kind == "svg":
            buf = io.BytesIO()
            fig.savefig(buf, format="svg", metadata={"Date": None})
            data = buf.getvalue()
            if len(data) <= MAX_SVG_BYTES:
                return "data:image/svg+xml;base64," + base64.b64encode(data).decode("ascii"), w, h
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=130, metadata={"Software": None})
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii"), w, h


def svg_inline(fig, salt: str) -> str:
    """The figure as an ``<svg>`` element to place in a page (no XML prolog, no date). Several
    inline SVGs share one document's id space: each figure needs its own ``salt``."""
    with _svg_context(salt):
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None})
    text = buf.getvalue()
    return text[text.index("<svg"):]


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
