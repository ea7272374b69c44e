"""Tracer velocities, their pdfs and flatness (paper eq. 1, Figs. 2-3; docs/observables.md §3.5).

``v_i(t, t+tau) = [ds_i(t+tau) - ds_i(t)]/tau`` with ``ds`` the accumulated non-affine
displacement in D and ``tau`` in strain, i.e. in units of ``gdot D``. One curve from one time
step to ``tau_max``, from two kinds of windows of the same quantity:

* shorter than one frame: the bursts (harness.observables.bursts; lags 1, 2, 3, 4, 6, 10, ...
  steps, five per decade); a trajectory without bursts has only the one-step window here
  (harness.observables.step_flatness);
* one frame and longer: whole frame lags, log spaced from ``tau_min`` (default one frame
  interval) to ``tau_max`` (``n_tau`` values, rounded to lags, unique), plus the windows of the
  checks (``extra_taus``).

Samples are pooled over particles and over every time origin of the steady state (the burst
origins for the short windows). Per component (x, y): the pdf of ``v/v_rms`` and the flatness
``F = <v^4>/<v^2>^2 - 3`` (0 for a Gaussian, 3 for a Laplace distribution). Error
(``errors='auto'``, the default): the sums are kept per fine block of time origins (at most
FINE_BLOCKS, the same blocks for the burst and the frame windows) and the error of each window
comes from the integrated autocorrelation time of its jackknife influence series
(harness.stats.auto_jackknife), with independent blocks of at least twice the window; with fewer
than MIN_BLOCKS such blocks in the steady state the window has no error (``stderr_reason`` says
why). ``errors='fixed'``: the block jackknife over ``n_blocks`` contiguous blocks of origins (for
windows longer than a block the blocks overlap in time and the error is an underestimate).
``block_strain`` says how long a block is. The values do not depend on the blocks. The headline of a window (``flatness_at``) is F of v_y, as in the paper, with x beside.
"""
from __future__ import annotations

import math
from typing import Any, Optional, Sequence

import numpy as np

from harness.observables._base import (NotComputedError, Observable, SummaryPart, draw_note,
                                       result, settings_or_default)
from harness.observables._moments import choose_lags, displacement_moments, flatness_from_sums
from harness.observables.bursts import BurstWindows
from harness.observables.frames import mean_diameter
from harness.observables.step_flatness import StepFlatness
from harness.observables.nonaffine import resolve_nonaffine
from harness.stats import (AUTO_BLOCKS, FINE_BLOCKS, Estimate, auto_jackknife,
                           estimate_from_choice, estimate_from_jackknife, fine_unit_strain,
                           finite_or_none, jackknife, merge_blocks)
from harness.trajectory import Trajectory


def nonempty_blocks(sums: np.ndarray, count_col: int) -> np.ndarray:
    return sums[sums[:, count_col] > 0]


def merge_block_axis(sums: np.ndarray, n_blocks: int) -> np.ndarray:
    """``sums`` [T, nb, ...] with its contiguous blocks (axis 1) merged into ``n_blocks``."""
    if sums.shape[1] == n_blocks:
        return sums
    return np.moveaxis(merge_blocks(np.moveaxis(sums, 1, 0), n_blocks), 0, 1)


def usable_bursts(traj: Trajectory, st: Any) -> int:
    """Bursts whose whole window lies in the steady state (those BurstWindows uses; 0: none)."""
    if not traj.has_bursts or st.reason or st.frames.size == 0:
        return 0
    lags = traj.burst_lags
    if len(lags) == 0:
        return 0
    lo, hi = int(traj.step[st.frames[0]]), int(traj.step[st.frames[-1]])
    ostep = traj.burst_origin_step
    return int(np.count_nonzero((ostep >= lo) & (ostep + int(lags[-1]) <= hi)))


class TracerVelocities(Observable):
    """Pdfs and flatness of tracer velocities from one time step to ``tau_max``.

    Parameters: ``tau_min`` (smallest frame window; None: one frame interval), ``tau_max``,
    ``n_tau``, ``extra_taus`` (windows always included, e.g. those of the checks), ``n_blocks``,
    ``pdf_range`` and ``pdf_bins`` (histogram of ``v/v_rms`` on ``[-pdf_range, pdf_range]``),
    ``steady``, ``nonaffine`` (a :class:`NonAffineDisplacement` to reuse, computed or not),
    ``bursts`` (a :class:`BurstWindows` to reuse), ``short`` (False: frame windows only),
    ``errors`` ('auto': from the measured correlation time; 'fixed': ``n_blocks`` blocks).
    Results: ``tau`` [T], ``lags`` [T] (in frames; fractional below one frame), ``source`` [T]
    ('bursts', 'step' or 'frames'), ``flatness`` {'x','y','mean'} [T], ``flatness_stderr``
    (same keys), ``v_rms`` [T,2] (gdot D), ``pdf_centers`` [B], ``pdf`` [T,B,2] (density of
    v/v_rms; NaN for the 'step' window), ``n_origins`` [T], ``block_strain`` [T],
    ``block_sums`` [T, nb, 5], ``n_independent_blocks`` [T], ``tau_int_strain`` [T], ``notes``,
    ``reason``; ``flatness_at(tau)``, ``index_of(tau)``, ``window_frames(tau)``.
    In summary.json (``to_dict``): ``flatness`` (the curve), ``flatness_short``,
    ``flatness_long`` and ``flatness_step`` at the windows of ``settings``
    (:class:`harness.case.Analysis`: ``flatness_short_tau``, ``flatness_long_tau``; the curves
    ``pdf.short`` / ``pdf.long`` at ``pdf_taus``); None: the schema's defaults.
    """

    #: a requested window below one frame is matched to the nearest short window within this
    #: many decades (the bursts are 0.2 decade apart)
    SHORT_MATCH_DECADES = 0.11

    def __init__(self, tau_min: Optional[float] = None, tau_max: float = 1.0, n_tau: int = 20,
                 extra_taus: Sequence[Optional[float]] = (), n_blocks: int = 8,
                 pdf_range: float = 8.0, pdf_bins: int = 81, steady: Any = None,
                 nonaffine: Any = None, bursts: Any = None, short: bool = True,
                 errors: str = "auto"):
        self.tau_min, self.tau_max, self.n_tau = tau_min, float(tau_max), int(n_tau)
        self.extra_taus = tuple(t for t in extra_taus if t is not None)
        self.n_blocks = int(n_blocks)
        self.errors = errors        # 'auto': from the correlation time; 'fixed': n_blocks blocks
        self.pdf_range, self.pdf_bins = float(pdf_range), int(pdf_bins)
        self.steady, self.nonaffine, self.bursts, self.short = steady, nonaffine, bursts, bool(short)
        self.settings: Any = None       # the case's analysis settings the summary entries use

    @classmethod
    def from_settings(cls, settings: Any = None, steady: Any = None, nonaffine: Any = None,
                      bursts: Any = None) -> "TracerVelocities":
        """The windows of the settings (``tau_min``..``tau_max``, ``n_tau``) and those of the
        checks and pdfs (``flatness_short_tau``, ``flatness_long_tau``, ``pdf_taus``)."""
        a = settings_or_default(settings)
        obj = cls(a.tau_min, a.tau_max, a.n_tau,
                  extra_taus=(a.flatness_short_tau, a.flatness_long_tau, *a.pdf_taus),
                  n_blocks=a.n_blocks, steady=steady, nonaffine=nonaffine, bursts=bursts)
        obj.settings = a
        return obj

    def compute(self, traj: Trajectory) -> "TracerVelocities":
        na = resolve_nonaffine(self.nonaffine, traj, self.steady)
        self.nonaffine = na
        st = na.steady_state
        ds = na.displacement
        nf = ds.shape[0]
        self._interval = st.interval
        self._reason = st.reason
        edges = np.linspace(-self.pdf_range, self.pdf_range, self.pdf_bins + 1)
        self._pdf_edges = edges
        width = edges[1] - edges[0]
        lags, notes = choose_lags(st.interval, nf, lambda m: nf - m, tau_min=self.tau_min,
                                  tau_max=self.tau_max, n_tau=self.n_tau,
                                  extra_taus=[t for t in self.extra_taus if t >= 0.5 * st.interval],
                                  n_blocks=self.n_blocks)
        self._notes = notes
        auto = self.errors != "fixed"
        self._n_sum = self.n_blocks
        if auto:
            # fine blocks of origins, as many for every window (frames, bursts or the one step)
            # so that block b spans about the same strain in all of them
            cands = [FINE_BLOCKS, nf]
            if lags.size:
                cands.append(int(nf - lags.max()))
            n_bursts = usable_bursts(traj, st) if self.short and self._reason is None else 0
            if n_bursts >= self.n_blocks:
                cands.append(n_bursts)
            self._n_sum = max(self.n_blocks, min(cands))
        mom = displacement_moments(ds, lags, self._n_sum, fourth=True, pdf_edges=edges)
        tau = [lags * st.interval if lags.size else np.zeros(0)]
        lag_frames = [lags.astype(np.float64)]
        sums = [mom["sums"]]
        hist = [mom["hist"]]
        n_orig = [mom["n_origins"]]
        source = ["frames"] * lags.size
        self._short_reason: Optional[str] = None
        self._short_block_strain = 0.0
        if self.short and self._reason is None:
            t_s, s_s, h_s, o_s, src = self._short_windows(traj, st, edges)
            if t_s.size:
                tau.insert(0, t_s)
                lag_frames.insert(0, t_s / st.interval)
                sums.insert(0, s_s)
                hist.insert(0, h_s)
                n_orig.insert(0, o_s)
                source = [src] * t_s.size + source
        self._tau = np.concatenate(tau)
        self._lags = np.concatenate(lag_frames)
        nb_common = min(p.shape[1] for p in sums)     # a reused BurstWindows may have other blocks
        self._sums = np.concatenate([merge_block_axis(p, nb_common) for p in sums], axis=0)
        hist = np.concatenate(hist, axis=0)
        self._n_orig = np.concatenate(n_orig).astype(np.int64)
        self._source = np.array(source, dtype=object)
        self._n_frame_windows = int(lags.size)
        if self._reason is None and self._tau.size == 0:
            self._reason = "no window fits in the steady state with enough time origins"
        nl = self._tau.size
        F = np.full((nl, 3), np.nan)
        se = np.full((nl, 3), np.nan)
        self._nblk = np.zeros(nl, np.int64)
        self._choice: list = [None] * nl        # 'auto': BlockChoice of x, y, mean per window
        strain = traj.strain[st.frames] if st.frames.size else np.zeros(1)
        span = float(strain[-1] - strain[0]) if strain.size > 1 else 0.0
        for li in range(nl):
            s = nonempty_blocks(self._sums[li], 4)
            self._nblk[li] = s.shape[0]
            if auto and s.shape[0] >= 1:
                if self._source[li] == "frames":
                    unit = fine_unit_strain(int(self._n_orig[li]), s.shape[0], st.interval)
                else:                               # burst or step origins span the steady state
                    unit = span / s.shape[0] if span > 0 else None
                F[li], se[li], ch = auto_jackknife(
                    s, flatness_from_sums, unit_strain=unit,
                    min_block=2.0 * float(self._tau[li]) / unit if unit else 0.0)
                self._choice[li] = ch
                self._nblk[li] = ch[1].n_blocks
            else:
                F[li], se[li], _ = jackknife(s, flatness_from_sums)
        self._F, self._se = F, se
        tot = self._sums.sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            self._msd = tot[:, 0:2] / tot[:, 4:5]
            self._vrms = np.sqrt(self._msd) / self._tau[:, None] if nl else np.zeros((0, 2))
            self._pdf = hist / (tot[:, 4][:, None, None] * width) if nl else np.zeros((0, self.pdf_bins, 2))
        self._block_strain = np.where(self._source == "frames",
                                      (self._n_orig / np.maximum(1, self._nblk)) * st.interval,
                                      self._short_block_strain if nl else 0.0)
        for li, ch in enumerate(self._choice):
            if ch is not None and ch[1].unit_strain is not None:
                self._block_strain[li] = ch[1].block * ch[1].unit_strain
        return self._done()

    def _short_windows(self, traj: Trajectory, st, edges: np.ndarray):
        """Windows below one frame: the bursts, else the one-step window."""
        nb = self._n_sum
        bw = self.bursts if isinstance(self.bursts, BurstWindows) else BurstWindows(nb, edges, st)
        if not bw.computed:
            bw.compute(traj)
        self.bursts = bw
        strain = traj.strain[st.frames]
        span = float(strain[-1] - strain[0]) if strain.size > 1 else 0.0
        self._short_block_strain = span / nb
        if bw.available:
            keep = bw.tau < st.interval * (1 - 1e-9)
            n = int(np.count_nonzero(keep))
            hist = bw.hist[keep]
            if hist.shape[1] != edges.size - 1:     # a BurstWindows computed on other pdf bins
                hist = np.full((n, edges.size - 1, 2), np.nan)
            return (bw.tau[keep], bw.sums[keep], hist, np.full(n, bw.n_origins), "bursts")
        auto = self.errors != "fixed"
        step = StepFlatness(self.n_blocks, st, errors=self.errors).compute(traj)
        if step.tau is None or step.block_sums.shape[0] < self.n_blocks or (
                auto and step.frame_sums.shape[0] < nb):
            self._short_reason = f"no window below one frame: {bw.reason}; one step: {step.flatness.reason}"
            self._notes.append(self._short_reason)
            return np.zeros(0), np.zeros((0, nb, 5)), np.zeros((0, edges.size - 1, 2)), np.zeros(0), "step"
        self._notes.append(f"windows between one step and one frame not measured: {bw.reason}")
        hist = np.full((1, edges.size - 1, 2), np.nan)
        # velocity sums to those of the one-step displacement v dt / D (F does not change)
        c = traj.dt / mean_diameter(traj)
        sums = merge_blocks(step.frame_sums, nb) if auto else step.block_sums.copy()
        sums[:, 0:2] *= c * c
        sums[:, 2:4] *= c ** 4
        return (np.array([step.tau]), sums[None], hist, np.array([step.n_frames]), "step")

    # -- results ---------------------------------------------------------------------------------
    @result
    def tau(self) -> np.ndarray:
        return self._tau

    @result
    def lags(self) -> np.ndarray:
        return self._lags

    @result
    def source(self) -> np.ndarray:
        return self._source

    @result
    def flatness(self) -> dict:
        return {"x": self._F[:, 0], "y": self._F[:, 1], "mean": self._F[:, 2]}

    @result
    def flatness_stderr(self) -> dict:
        return {"x": self._se[:, 0], "y": self._se[:, 1], "mean": self._se[:, 2]}

    @result
    def v_rms(self) -> np.ndarray:
        return self._vrms

    @result
    def mean_square_displacement(self) -> np.ndarray:
        """<(ds(t+tau)-ds(t))^2> per component [T,2] (D^2), from the same pass."""
        return self._msd

    @result
    def block_sums(self) -> np.ndarray:
        """[T, n_blocks, 5] sums (d_x^2, d_y^2, d_x^4, d_y^4, count) for reuse."""
        return self._sums

    @result
    def pdf_centers(self) -> np.ndarray:
        e = self._pdf_edges
        return 0.5 * (e[1:] + e[:-1])

    @result
    def pdf(self) -> np.ndarray:
        return self._pdf

    @result
    def n_origins(self) -> np.ndarray:
        return self._n_orig

    @result
    def block_strain(self) -> np.ndarray:
        return self._block_strain

    @result
    def n_independent_blocks(self) -> np.ndarray:
        """Independent blocks behind each window's error of F_y [T] ('fixed': the blocks)."""
        return self._nblk

    @result
    def tau_int_strain(self) -> list:
        """Integrated autocorrelation time of each window's F_y [strain] (None: 'fixed')."""
        return [None if c is None else c[1].to_extra()["tau_int_strain"] for c in self._choice]

    @result
    def notes(self) -> list:
        return list(self._notes)

    @result
    def reason(self) -> Optional[str]:
        return self._reason

    def index_of(self, tau: Optional[float]) -> Optional[int]:
        """Index of the computed window for ``tau`` (None: the smallest, one step); None if no
        window matches: below half a frame the nearest short window within
        ``SHORT_MATCH_DECADES``, above it the frame lag ``round(tau/interval)``."""
        if self._tau.size == 0:
            return None
        if tau is None:
            return 0
        tau = float(tau)
        if tau < 0.5 * self._interval:
            short = np.flatnonzero(self._source != "frames")
            if short.size == 0:
                return None
            dist = np.abs(np.log10(self._tau[short] / tau))
            i = int(np.argmin(dist))
            return int(short[i]) if dist[i] <= self.SHORT_MATCH_DECADES else None
        m = max(1, int(round(tau / self._interval)))
        hit = np.flatnonzero((self._source == "frames") & (self._lags == m))
        return int(hit[0]) if hit.size else None

    def flatness_at(self, tau: Optional[float]) -> Estimate:
        """F of v_y at the window ``tau`` (None: one step), with F of v_x and the x/y mean beside."""
        if not self._computed:
            raise NotComputedError("TracerVelocities.flatness_at is not available: call "
                                   "TracerVelocities(...).compute(traj) first")
        if self._reason:
            return Estimate.missing(f"not computed: {self._reason}", tau=tau)
        i = self.index_of(tau)
        if i is None:
            if tau is None or tau < 0.5 * self._interval:
                why = self._short_reason or (f"no measured window within {self.SHORT_MATCH_DECADES} "
                                             f"decade of {tau} strain")
            else:
                why = (f"steady state of {(self.nonaffine.displacement.shape[0] - 1) * self._interval:.4g} "
                       f"strain, at least {self.n_blocks} time origins needed")
            return Estimate.missing(f"not computed: window tau = {tau} strain is not available "
                                    f"({why})", tau=tau)
        extra = {"tau": float(self._tau[i]), "component": "y", "source": str(self._source[i]),
                 "x": finite_or_none(self._F[i, 0]), "y": finite_or_none(self._F[i, 1]),
                 "x_stderr": finite_or_none(self._se[i, 0]),
                 "y_stderr": finite_or_none(self._se[i, 1]),
                 "mean": finite_or_none(self._F[i, 2]),
                 "mean_stderr": finite_or_none(self._se[i, 2])}
        if tau is not None:
            extra["tau_requested"] = float(tau)
        if self._choice[i] is not None:
            return estimate_from_choice(self._F[i, 1], self._se[i, 1], self._choice[i][1],
                                        n_samples=int(self._sums[i, :, 4].sum()), extra=extra)
        return estimate_from_jackknife(self._F[i, 1], self._se[i, 1], n_blocks=int(self._nblk[i]),
                                       n_samples=int(self._sums[i, :, 4].sum()),
                                       block_strain=float(self._block_strain[i]), extra=extra)

    def window_frames(self, tau: Optional[float]) -> int:
        """Frames spanned by the window of ``tau`` (at least 1; 1 when it is not measured)."""
        i = self.index_of(tau)
        return max(1, int(round(self._lags[i]))) if i is not None else 1

    def flatness_curve(self) -> dict:
        """The ``flatness`` entry of summary.json: F(tau) of x, y and their mean."""
        fl, fse = self.flatness, self.flatness_stderr
        d = {"tau": self._tau, "x": fl["x"], "y": fl["y"], "x_stderr": fse["x"],
             "y_stderr": fse["y"], "mean": fl["mean"], "mean_stderr": fse["mean"],
             "source": [str(x) for x in self._source], "n_origins": self._n_orig,
             "block_strain": self._block_strain, "error_method": AUTO_BLOCKS,
             "n_blocks": self._nblk, "tau_int_strain": self.tau_int_strain}
        if self._reason:
            d["reason"] = self._reason
        return d

    def to_dict(self) -> dict:
        """The ``flatness``, ``flatness_short``, ``flatness_long`` and ``flatness_step`` entries
        of summary.json (the windows of ``settings``)."""
        a = settings_or_default(self.settings)
        step = self.flatness_at(None).to_dict()
        step["window"] = "one time step"
        out = {"flatness": self.flatness_curve(),
               "flatness_short": self.flatness_at(a.flatness_short_tau).to_dict(),
               "flatness_long": self.flatness_at(a.flatness_long_tau).to_dict(),
               "flatness_step": step}
        if a.flatness_short_tau is None:
            # the paper's finest resolution is one time step (tau = 1e-7): so is ours by default
            out["flatness_short"] = dict(step)
        for key in ("flatness_short", "flatness_long"):
            out[key].setdefault("tau", None)
        return out

    def pdf_at(self, tau: Optional[float]) -> dict:
        """A ``pdf`` curve of summary.json: the pdfs of ``v/v_rms`` at the window ``tau``."""
        i = self.index_of(tau)
        if i is None or not np.all(np.isfinite(self._pdf[i])):
            why = (self.flatness_at(tau).reason if i is None else
                   "not computed: no histogram of the one-step window without bursts")
            return {"reason": why, "tau": tau}
        return {"tau": float(self._tau[i]), "v_over_rms": self.pdf_centers,
                "x": self._pdf[i, :, 0], "y": self._pdf[i, :, 1], "v_rms": self._vrms[i],
                "flatness_y": float(self._F[i, 1]), "flatness_y_stderr": float(self._se[i, 1])}

    def summary_part(self) -> SummaryPart:
        a = settings_or_default(self.settings)
        return SummaryPart(observables=self.to_dict(),
                           curves={"pdf": {"short": self.pdf_at(a.pdf_taus[0]),
                                           "long": self.pdf_at(a.pdf_taus[1])}},
                           notes=[f"tracer velocities: {n}" for n in self._notes])

    def _nothing_to_plot(self) -> Optional[str]:
        return self._reason or (None if self._tau.size else "no window measured")

    def _plot(self, ax: Any) -> Any:
        for c, name in enumerate("xy"):
            ax.errorbar(self._tau, self._F[:, c], yerr=self._se[:, c], marker="o", ms=3,
                        lw=0.8, label=f"$F_{name}$")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xscale("log")
        ax.set_xlabel(r"$\tau$ (strain)")
        ax.set_ylabel("flatness F")
        ax.legend(fontsize="small")
        return ax

    def plot_pdf(self, ax: Any = None, taus: Sequence[Optional[float]] = (None,), component: int = 1) -> Any:
        """pdf of ``v/v_rms`` at the given windows (paper Fig. 2), log scale; a note when
        there is nothing to draw."""
        ax = self._axes(ax)
        why = self.missing_reason()
        if why is not None:
            return draw_note(ax, why)
        for t in taus:
            i = self.index_of(t)
            if i is None or not np.all(np.isfinite(self._pdf[i])):
                continue
            p = self._pdf[i, :, component]
            ax.semilogy(self.pdf_centers[p > 0], p[p > 0], marker=".", lw=0.7,
                        label=rf"$\tau$ = {self._tau[i]:.3g}")
        g = self.pdf_centers
        ax.semilogy(g, np.exp(-0.5 * g * g) / math.sqrt(2 * math.pi), "k--", lw=0.6, label="Gaussian")
        ax.set_xlabel(r"$v/v_{rms}$")
        ax.set_ylabel("pdf")
        ax.legend(fontsize="small")
        return ax
