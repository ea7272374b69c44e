"""The paper's six figures (Radjai & Roux, PRL 89, 064302, 2002), redrawn from each engine's
``summary.json``, and the list of figures of a case page.

Ids in the page: ``fig-1`` snapshot of non-affine displacements, ``fig-2`` pdfs of ``v_y/v_rms``
at a short and a long window with a Gaussian, ``fig-3`` flatness F(tau), ``fig-4`` E(k) with the
fitted and the paper's slopes, ``fig-5`` one particle's non-affine path, ``fig-6`` lambda(tau)
with the fitted slope and the 1/2 and 1 guides. The other figures of a page (per-seed values,
homogeneity, divergence) are in :mod:`harness.report.figures_extra`. A figure without data says
why, in its place: each engine's missing curve is a note, never a silent gap.
"""
from __future__ import annotations

import math

import numpy as np

from harness.engines import registry
from harness.report.figkit import (PAPER_COLOUR, Fig, _anchor, _arr, _curve, _finish, _label,
                                   _new_figure, _obs, _pos, _reason)
from harness.report.figures_extra import fig_divergence, fig_homogeneity, fig_seeds
from harness.report.formatting import fmt, fmt_pm
from harness.report.loading import CaseFiles

FIGURE_IDS = ("fig-1", "fig-2", "fig-3", "fig-4", "fig-5", "fig-6")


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
