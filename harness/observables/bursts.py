"""Tracer windows shorter than one frame, from the bursts of ``trajectory.h5`` (``/bursts``).

A burst holds ``d_k = s(t0 + m_k dt) - s(t0)`` for the step lags ``m_k`` (1, 2, 3, 4, 6, 10, ...
below one frame interval) after a shear frame ``t0`` with stored contacts; both engines write them
(harness.run_plan). The window is ``tau_k = m_k gdot dt`` in strain (``gdot`` the mean shear rate
of the steady frames), and ``d_k / D`` is the same quantity the frame windows difference: the
accumulated non-affine displacement with the particle mean removed (here per lag, the paper's
``<ds> = 0``). Bursts whose origin lies in the steady state are used, cut into ``n_blocks``
contiguous blocks of origins (the frame windows cut their origins the same way, so block ``b``
spans about the same strain in both and the jackknife can run over windows of both kinds).

Per lag: the sums of :func:`harness.observables._moments.displacement_moments` (``d_x^2, d_y^2,
d_x^4, d_y^4, n`` per block), the histogram of ``d/d_rms`` per component, and the squared
relative displacement of the pairs in contact at the origin (``dx^2, dy^2, pairs`` per block).
"""
from __future__ import annotations

from typing import Any, Optional

import numpy as np

from harness.observables._base import Observable, result, settings_or_default
from harness.observables._moments import flatness_from_sums
from harness.observables.frames import SteadyState, mean_diameter, resolve_steady
from harness.stats import block_index
from harness.trajectory import Trajectory


class BurstWindows(Observable):
    """Moments of the burst increments, per lag and block of origins.

    Parameters: ``n_blocks``, ``pdf_edges`` (bins of ``v/v_rms``; None: no histogram),
    ``steady`` (a :class:`SteadyState`, computed or not; None: detect), ``pairs`` (also the
    pair sums). Results: ``available`` (bool), ``reason``, ``lags`` [K] (steps), ``tau`` [K]
    (strain), ``sums`` [K, nb, 5], ``hist`` [K, bins, 2], ``pair_sums`` [K, nb, 3],
    ``n_origins`` (bursts used), ``n_pairs`` (mean pairs per origin). Not in summary.json by
    itself: its sums are the windows below one frame of :class:`TracerVelocities` and of the
    dispersions; ``to_dict`` gives what was measured.
    """

    def __init__(self, n_blocks: int = 8, pdf_edges: Optional[np.ndarray] = None,
                 steady: Any = None, pairs: bool = True):
        self.n_blocks = int(n_blocks)
        self.pdf_edges = None if pdf_edges is None else np.asarray(pdf_edges, np.float64)
        self.steady = steady
        self.pairs = bool(pairs)

    @classmethod
    def from_settings(cls, settings: Any = None, steady: Any = None,
                      pdf_edges: Optional[np.ndarray] = None) -> "BurstWindows":
        return cls(settings_or_default(settings).n_blocks, pdf_edges, steady)

    def compute(self, traj: Trajectory) -> "BurstWindows":
        st = resolve_steady(self.steady, traj)
        self.steady = st
        nb = self.n_blocks
        self._lags = traj.burst_lags.astype(np.int64)
        k = self._lags.size
        nbins = 0 if self.pdf_edges is None else self.pdf_edges.size - 1
        self._sums = np.zeros((k, nb, 5))
        self._hist = np.zeros((k, nbins, 2))
        self._pair_sums = np.zeros((k, nb, 3))
        self._tau = np.zeros(k)
        self._n_orig, self._n_pairs = 0, 0.0
        self._reason = self._find(traj, st)
        if self._reason is None:
            self._accumulate(traj)
        return self._done()

    def _find(self, traj: Trajectory, st: SteadyState) -> Optional[str]:
        if not traj.has_bursts:
            return "the trajectory has no bursts (numerics.output.bursts_every = 0, or an older file)"
        if st.reason:
            return st.reason
        frames = st.frames
        lo, hi = int(traj.step[frames[0]]), int(traj.step[frames[-1]])
        ostep = traj.burst_origin_step
        self._use = np.flatnonzero((ostep >= lo) & (ostep + self._lags[-1] <= hi))
        if self._use.size < self.n_blocks:
            return (f"{self._use.size} bursts in the steady state, fewer than the {self.n_blocks} "
                    f"blocks of the error estimate")
        gdot = float(np.mean(traj.velocity_gradient[frames, 0, 1]))
        self._tau = self._lags * (gdot * traj.dt)
        return None

    def _accumulate(self, traj: Trajectory) -> None:
        use = self._use
        d_unit = mean_diameter(traj)
        blk = block_index(use.size, self.n_blocks)
        ostep = traj.burst_origin_step
        n_pairs = []
        incs = []
        keep_in_memory = use.size * self._lags.size * traj.n_particles * 2 * 8 <= 2**30
        for r, b in enumerate(use):
            d = traj.burst_increment(int(b)) / d_unit            # [K,N,2] in D
            d -= d.mean(axis=1, keepdims=True)
            d2 = d * d
            self._sums[:, blk[r], 0:2] += d2.sum(axis=1)
            self._sums[:, blk[r], 2:4] += (d2 * d2).sum(axis=1)
            self._sums[:, blk[r], 4] += d.shape[1]
            if self.pairs:
                cf = traj.contacts_at_step(int(ostep[b]))
                if cf is not None and cf.n:
                    i, j = cf.pairs[:, 0].astype(np.int64), cf.pairs[:, 1].astype(np.int64)
                    rel = d[:, j] - d[:, i]
                    self._pair_sums[:, blk[r], 0:2] += np.einsum("kpc,kpc->kc", rel, rel)
                    self._pair_sums[:, blk[r], 2] += cf.n
                    n_pairs.append(cf.n)
            if keep_in_memory and self._hist.shape[1]:
                incs.append(d)
        self._n_orig = int(use.size)
        self._n_pairs = float(np.mean(n_pairs)) if n_pairs else 0.0
        if not self._hist.shape[1]:
            return
        tot = self._sums.sum(axis=1)
        rms = np.sqrt(tot[:, 0:2] / tot[:, 4:5])                 # [K,2]
        edges = self.pdf_edges
        lo, nbins = float(edges[0]), edges.size - 1
        w = (float(edges[-1]) - lo) / nbins
        source = incs if keep_in_memory else (
            traj.burst_increment(int(b)) / d_unit for b in use)
        for d in source:
            if not keep_in_memory:
                d = d - d.mean(axis=1, keepdims=True)
            for kk in range(d.shape[0]):
                for c in range(2):
                    if not rms[kk, c] > 0:
                        continue
                    u = (d[kk, :, c] / rms[kk, c] - lo) / w
                    inside = (u >= 0) & (u < nbins)
                    self._hist[kk, :, c] += np.bincount(u[inside].astype(np.int64), minlength=nbins)[:nbins]

    # -- results ---------------------------------------------------------------------------------
    @result
    def available(self) -> bool:
        return self._reason is None

    @result
    def reason(self) -> Optional[str]:
        return self._reason

    @result
    def lags(self) -> np.ndarray:
        return self._lags

    @result
    def tau(self) -> np.ndarray:
        return self._tau

    @result
    def sums(self) -> np.ndarray:
        return self._sums

    @result
    def hist(self) -> np.ndarray:
        return self._hist

    @result
    def pair_sums(self) -> np.ndarray:
        return self._pair_sums

    @result
    def n_origins(self) -> int:
        return self._n_orig

    @result
    def n_pairs(self) -> float:
        return self._n_pairs

    def to_dict(self) -> dict:
        """What was measured: lags (steps), windows (strain), bursts and pairs used, or why not."""
        d = {"available": self._reason is None, "lags": self._lags, "tau": self._tau,
             "n_origins": self._n_orig, "n_pairs": self._n_pairs}
        if self._reason:
            d["reason"] = self._reason
        return d

    def _plot(self, ax: Any) -> Any:
        """Flatness of the burst increments per lag (the tracer curve below one frame)."""
        F = flatness_from_sums(self._sums.sum(axis=1).T)
        for c, name in enumerate("xy"):
            ax.plot(self._tau, F[c], marker="o", ms=3, lw=0.8, label=f"$F_{name}$")
        ax.set_xscale("log")
        ax.set_xlabel(r"$\tau$ (strain)")
        ax.set_ylabel("flatness F (bursts)")
        ax.legend(fontsize="small")
        return ax
