"""Tracer velocities, their pdfs and flatness (paper eq. 1, Figs. 2-3; DESIGN 3).

``v_i(t, t+tau) = [ds_i(t+tau) - ds_i(t)]/tau`` with ``ds`` in D and ``tau`` in strain, i.e. in
units of ``gdot D``. Windows are whole frame lags, log spaced from ``tau_min`` (default one frame
interval) to ``tau_max`` (``n_tau`` values, rounded to lags, unique), plus the windows of the
checks (``extra_taus``). Samples are pooled over particles and over every time origin in the
steady state. Per component (x, y): the pdf of ``v/v_rms`` and the flatness
``F = <v^4>/<v^2>^2 - 3`` (0 for a Gaussian, 3 for a Laplace distribution), with the block
jackknife error over contiguous blocks of time origins (for windows longer than a block the
blocks overlap in time and the error is an underestimate; ``block_strain`` says how long a block
is).
"""
from __future__ import annotations

import math
from typing import Any, Optional, Sequence

import numpy as np

from harness.observables._base import Analysis, result
from harness.observables._moments import choose_lags, displacement_moments
from harness.observables.nonaffine import resolve_nonaffine
from harness.stats import (FINE_BLOCKS, Estimate, auto_jackknife, estimate_from_choice,
                           estimate_from_jackknife, fine_unit_strain, jackknife)
from harness.trajectory import Trajectory


def flatness_from_sums(t: np.ndarray) -> np.ndarray:
    """[Fx, Fy, (Fx+Fy)/2] from pooled sums (s2x, s2y, s4x, s4y, n)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        fx = t[2] * t[4] / (t[0] * t[0]) - 3.0
        fy = t[3] * t[4] / (t[1] * t[1]) - 3.0
    return np.array([fx, fy, 0.5 * (fx + fy)])


def nonempty_blocks(sums: np.ndarray, count_col: int) -> np.ndarray:
    return sums[sums[:, count_col] > 0]


class TracerVelocities(Analysis):
    """Pdfs and flatness of tracer velocities for log-spaced windows.

    Parameters: ``tau_min`` (None: one frame interval), ``tau_max``, ``n_tau``, ``extra_taus``
    (windows always included, e.g. those of the checks), ``n_blocks``, ``pdf_range`` and
    ``pdf_bins`` (histogram of ``v/v_rms`` on ``[-pdf_range, pdf_range]``), ``steady``,
    ``nonaffine`` (a :class:`NonAffineDisplacement` to reuse, computed or not).
    Results: ``tau`` [T], ``lags`` [T], ``flatness`` {'x','y','mean'} [T], ``flatness_stderr``
    (same keys), ``v_rms`` [T,2] (gdot D), ``pdf_centers`` [B], ``pdf`` [T,B,2] (density of
    v/v_rms), ``n_origins`` [T], ``block_strain`` [T]; ``flatness_at(tau)``.
    """

    def __init__(self, tau_min: Optional[float] = None, tau_max: float = 1.0, n_tau: int = 20,
                 extra_taus: Sequence[Optional[float]] = (), n_blocks: int = 8,
                 pdf_range: float = 8.0, pdf_bins: int = 81, steady: Any = None,
                 nonaffine: Any = None, errors: str = "auto"):
        self.tau_min, self.tau_max, self.n_tau = tau_min, float(tau_max), int(n_tau)
        self.extra_taus = tuple(t for t in extra_taus if t is not None)
        self.n_blocks = int(n_blocks)
        self.errors = errors        # 'auto': from the correlation time; 'fixed': n_blocks blocks
        self.pdf_range, self.pdf_bins = float(pdf_range), int(pdf_bins)
        self.steady, self.nonaffine = steady, nonaffine

    def compute(self, traj: Trajectory) -> "TracerVelocities":
        na = resolve_nonaffine(self.nonaffine, traj, self.steady)
        self.nonaffine = na
        st = na.steady_state
        ds = na.displacement
        nf = ds.shape[0]
        self._interval = st.interval
        self._reason = st.reason
        lags, notes = choose_lags(st.interval, nf, lambda m: nf - m, tau_min=self.tau_min,
                                  tau_max=self.tau_max, n_tau=self.n_tau,
                                  extra_taus=self.extra_taus, n_blocks=self.n_blocks)
        self._notes = notes
        if self._reason is None and lags.size == 0:
            self._reason = "no window fits in the steady state with enough time origins"
        self._lags = lags
        self._tau = lags * st.interval if lags.size else np.zeros(0)
        edges = np.linspace(-self.pdf_range, self.pdf_range, self.pdf_bins + 1)
        self._pdf_edges = edges
        auto = self.errors != "fixed"
        # 'auto' keeps sums of FINE_BLOCKS fine blocks of origins; the error comes from their
        # correlation time, with independent blocks of at least twice the window
        n_fine = min(FINE_BLOCKS, int(nf - lags.max())) if lags.size else 1
        mom = displacement_moments(ds, lags, max(n_fine, self.n_blocks) if auto else self.n_blocks,
                                   fourth=True, pdf_edges=edges)
        self._sums = mom["sums"]
        self._n_orig = mom["n_origins"]
        nl = lags.size
        F = np.full((nl, 3), np.nan)
        se = np.full((nl, 3), np.nan)
        self._nblk = np.zeros(nl, np.int64)
        self._choice = [None] * nl
        for li in range(nl):
            s = nonempty_blocks(self._sums[li], 4)
            self._nblk[li] = s.shape[0]
            if auto:
                unit = fine_unit_strain(int(self._n_orig[li]), s.shape[0], st.interval)
                F[li], se[li], ch = auto_jackknife(
                    s, flatness_from_sums, unit_strain=unit,
                    min_block=2.0 * float(lags[li]) * st.interval / unit if unit else 0.0)
                self._choice[li] = ch[2]
                self._nblk[li] = ch[2].n_blocks
            else:
                F[li], se[li], _ = jackknife(s, flatness_from_sums)
        self._F, self._se = F, se
        tot = self._sums.sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            self._msd = tot[:, 0:2] / tot[:, 4:5]
            self._vrms = np.sqrt(self._msd) / self._tau[:, None] if nl else np.zeros((0, 2))
            width = edges[1] - edges[0]
            self._pdf = mom["hist"] / (tot[:, 4][:, None, None] * width) if nl else np.zeros((0, self.pdf_bins, 2))
        self._block_strain = (self._n_orig / np.maximum(1, self._nblk)) * st.interval
        for li, ch in enumerate(self._choice):
            if ch is not None and ch.unit_strain is not None:
                self._block_strain[li] = ch.block * ch.unit_strain
        return self._done()

    # -- results ---------------------------------------------------------------------------------
    @result
    def tau(self) -> np.ndarray:
        return self._tau

    @result
    def lags(self) -> np.ndarray:
        return self._lags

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
        """Independent blocks behind each window's error [T] ('fixed': the blocks)."""
        return self._nblk

    @result
    def tau_int_strain(self) -> list:
        """Integrated autocorrelation time of each window's flatness [strain] (None: 'fixed')."""
        return [None if c is None else c.to_extra()["tau_int_strain"] for c in self._choice]

    @result
    def notes(self) -> list:
        return list(self._notes)

    @result
    def reason(self) -> Optional[str]:
        return self._reason

    def index_of(self, tau: Optional[float]) -> Optional[int]:
        """Index of the computed window for ``tau`` (None: the smallest); None if out of range."""
        if self._lags.size == 0:
            return None
        if tau is None:
            return 0
        m = max(1, int(round(float(tau) / self._interval)))
        hit = np.flatnonzero(self._lags == m)
        return int(hit[0]) if hit.size else None

    def flatness_at(self, tau: Optional[float]) -> Estimate:
        """F averaged over x and y at the window ``tau`` (None: the smallest window)."""
        if not self._computed:
            raise RuntimeError("call compute() first")
        if self._reason:
            return Estimate.missing(self._reason, tau=tau)
        i = self.index_of(tau)
        if i is None:
            return Estimate.missing(
                f"window tau = {tau:g} strain is not available (steady state of "
                f"{(self.nonaffine.displacement.shape[0] - 1) * self._interval:.4g} strain, "
                f"at least {self.n_blocks} time origins needed)", tau=tau)
        extra = {"tau": float(self._tau[i]), "x": _f(self._F[i, 0]), "y": _f(self._F[i, 1]),
                 "x_stderr": _f(self._se[i, 0]), "y_stderr": _f(self._se[i, 1])}
        if tau is not None:
            extra["tau_requested"] = float(tau)
        if self._choice[i] is not None:
            return estimate_from_choice(self._F[i, 2], self._se[i, 2], self._choice[i],
                                        n_samples=int(self._sums[i, :, 4].sum()), extra=extra)
        return estimate_from_jackknife(self._F[i, 2], self._se[i, 2], n_blocks=int(self._nblk[i]),
                                       n_samples=int(self._sums[i, :, 4].sum()),
                                       block_strain=float(self._block_strain[i]), extra=extra)

    def plot(self, ax: Any = None) -> Any:
        ax = self._axes(ax)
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
        """pdf of ``v/v_rms`` at the given windows (paper Fig. 2), log scale."""
        ax = self._axes(ax)
        for t in taus:
            i = self.index_of(t)
            if i is None:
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


def _f(x: float) -> Optional[float]:
    return float(x) if np.isfinite(x) else None
