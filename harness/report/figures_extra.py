"""The figures of a case page beyond the paper's six, and the sweep report's fronts.

``fig-seeds`` (per-seed values of an ensemble, first on the page), ``fig-homogeneity`` (mean
non-affine velocity profiles: is the flow a shear band?), ``fig-divergence`` (step-by-step
divergence of the engines, with its table, when ``divergence.json`` exists) and
:func:`fig_pareto_front` (cost against error of a sweep, an inline SVG).
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from harness.engines import registry
from harness.report.figkit import (Fig, _arr, _curve, _finish, _label, _new_figure, _obs, _pos,
                                   _reason, svg_inline)
from harness.report.formatting import fmt, fmt_pm
from harness.report.tables import Table, cell, row

#: a divergence curve of millions of steps is drawn as the upper envelope of this many blocks
DIVERGENCE_POINTS = 1500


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

        rows.append(row(cell(lam, "num"), cell(rv.get("steps"), "num"),
                        cell(last(rv), "num"), cell(last(yv), "num"),
                        cell(rv.get("first_contact_mismatch_step"), "num"),
                        cell(yv.get("first_contact_mismatch_step"), "num"),
                        cell(", ".join(str(s) for s in r.get("flips_reference") or []) or "—"),
                        cell(wt.get("reference"), "num"), cell(wt.get("yade"), "num")))
    if not drawn:
        f.missing.append("no divergence curves in divergence.json")
        return f
    ax.set_xlabel("step")
    ax.set_ylabel(r"max $|\Delta x| / D_{min}$")
    ax.legend(fontsize=7)
    f.table = Table(["damping", "steps", "ref vs YADE at the end", "YADE vs YADE′ at the end",
                     "first contact-set difference ref/YADE (step)",
                     "first contact-set difference YADE/YADE′ (step)", "flips (step)",
                     "wall time reference (s)", "wall time YADE (s)"], rows, "divergence-table")
    return _finish(f, fig)


def fig_homogeneity(summaries: dict) -> Fig:
    f = Fig("fig-homogeneity", "Homogeneity", "Homogeneity — mean non-affine velocity profiles u_x(y)",
            "Per strain window: the mean non-affine velocity u_x of the discs (gdot D) in bins across "
            "the flow (y as a fraction of the cell height); solid: windows flagged as localized (the "
            "share of the profile's energy in its lowest mode above the threshold of a homogeneous "
            "flow with the same N, and the mode's phase persistent over the window: Rayleigh test "
            "over its parts), dashed: a strong lowest mode whose phase wanders (not a band), "
            "dotted: neither. A homogeneous flow gives flat profiles at the noise level; a shear "
            "band a sinusoid-like profile that keeps its place. The title gives R, the phase "
            "coherence of the lowest mode over all parts of the steady state (1: fixed, ~0: "
            "wandering).")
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
        # summaries before the phase test have no "energetic": their flag was the index alone
        strong = d.get("energetic") or flags
        wins = d.get("windows") or [[None, None]] * len(prof)
        for j, (p, fl, en, w) in enumerate(zip(prof, flags, strong, wins)):
            col = matplotlib_colour(j, len(prof))
            ax.plot(np.array([np.nan if v is None else v for v in p], float), y,
                    "-" if fl else ("--" if en else ":"), lw=1.6 if fl else 0.9, color=col,
                    label=f"{fmt(w[0], 3)}–{fmt(w[1], 3)}")
        ax.axvline(0.0, color="0.6", lw=0.6)
        ax.set_xlabel(r"$\langle u_x \rangle$ $(\dot\gamma D)$")
        ax.set_ylabel("y / cell height")
        r_all = (h.get("phase_coherence_all") or {}).get("R")
        ax.set_title(f"{_label(e)}: index {fmt_pm(h.get('value'), h.get('stderr'))}"
                     + (f", R = {fmt(r_all, 2)}" if r_all is not None else ""), fontsize=8)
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


def fig_pareto_front(front: list[dict], obs: str, salt: str = "") -> str:
    """Cost against the error of ``obs`` for every setting of a sweep, the Pareto front in red,
    as an inline ``<svg>`` (its id salt is ``salt`` and the observable's, so the fronts of one
    page keep apart ids). Cost: seconds of stepping (particle-steps x ns per particle-step) when
    every row has it, else particle-steps. Error: the error bound |d| + t se when the row has one (a bar down
    to |d|), else |d|; a zero error is drawn at the bottom of the axis. Hollow markers: settings
    that change the physics (never on the front unless within errors). Rows that name a
    ``sweep`` (the combined fronts of :mod:`harness.knobs_front`) get one marker shape per sweep."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0, 3.4))
    ax = fig.add_subplot()
    timed = all(r.get("cost_s") is not None for r in front)
    xs = [r["cost_s"] if timed else r["particle_steps"] for r in front]
    tops = [r["error_bound"] if r.get("error_bound") is not None else r["error"] for r in front]
    # a zero error (the reference itself) sits a factor 3 below the smallest error drawn, not
    # at 1e-16: the axis keeps the decades the errors span
    positive = [e for e in tops + [r["error"] for r in front] if e > 0]
    floor = min(positive) / 3.0 if positive else 1e-16
    tops = [max(e, floor) for e in tops]
    lows = [max(r["error"], floor) for r in front]
    # rows of several sweeps (the knobs page): one marker shape per sweep
    sweeps = list(dict.fromkeys(r["sweep"] for r in front if r.get("sweep")))
    shape = dict(zip(sweeps, "osD^vP*X"))
    for x, lo, hi, r in zip(xs, lows, tops, front):
        colour = "C3" if r["pareto"] else "C0"
        if hi > lo:
            ax.plot([x, x], [lo, hi], color=colour, lw=0.8, alpha=0.6)
        ax.scatter([x], [hi], s=18, c="white" if r.get("physics_changed") else colour,
                   edgecolors=colour, linewidths=1.0, zorder=3, marker=shape.get(r.get("sweep"), "o"))
    for name in sweeps if len(sweeps) > 1 else []:
        ax.scatter([], [], s=18, c="grey", marker=shape[name], label=name)
    fr = sorted(((x, hi) for x, hi, r in zip(xs, tops, front) if r["pareto"]), key=lambda t: t[0])
    ax.plot([x for x, _ in fr], [y for _, y in fr], "C3-", lw=1, label="Pareto front")
    if any(r.get("physics_changed") for r in front):
        ax.scatter([], [], s=18, c="white", edgecolors="C0", label="physics changed")
    ax.set_xscale("log")
    ax.set_yscale("log")
    # a span of about a decade labels some minor ticks too: small enough not to collide
    ax.tick_params(axis="x", which="both", labelsize=6)
    ax.set_xlabel("cost (s of stepping per packing)" if timed else "cost (particle-steps)")
    bounded = any(r.get("error_bound") is not None for r in front)
    ax.set_ylabel(f"|{obs} - converged|" + (" + t se" if bounded else ""))
    ax.legend(fontsize=8)
    fig.tight_layout()
    return svg_inline(fig, f"granulence-harness:front-{salt}{obs}")
