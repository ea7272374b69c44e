"""Spatial power spectrum ``E(k)`` of the one-step fluctuating velocity field (paper Fig. 4).

Per analysed frame:

1. The fluctuating velocity of each disc: ``fluctuating_velocity`` when stored, else
   ``v - L x`` from the frame (absolute half-step velocity, unwrapped centre, ``L`` in force), in
   units of ``gdot D`` (``gdot = L_01`` of the frame).
2. A grid in fractional coordinates ``s = H^{-1} x mod 1`` of the frame's cell, ``n0 x n1``
   nodes with ``n0 = round(|h0| / g)`` and ``n1 = round(cell height / g)`` (``g`` =
   ``spectrum_grid`` D; even; fixed at the first frame), so that it respects the sheared
   periodicity: rows are ``g`` apart in y, nodes ``g`` apart along the flow and at most
   ``1.12 g`` along ``h1`` (the engines keep ``|H01/H00| <= 1/2``). Each node takes the velocity of the disc
   that covers it, or, in a void, of the disc nearest in power distance ``|x - x_i|^2 - r_i^2``
   (the Laguerre cell it lies in; periodic images included).
3. 1D sections along the flow (lines of constant ``s1``, i.e. of constant y, length ``|h0|``)
   and across it (along the second cell vector ``h1``, length ``|h1|``); per line the one-sided
   spectrum ``E(k_m) = 2 |u_m|^2 l / n^2`` for ``0 < m < n/2`` with ``k_m = m D/l`` (so
   ``sum E dk`` is the variance; ``E`` in ``(gdot D)^2 D``). Lines and frames are averaged by
   mode number (the physical ``k`` of a mode changes a little with the tilt of ``h1``; averaging a
   power law over that keeps its exponent), for each component.

The exponent ``beta`` of ``E ~ k^-beta``: least squares of ``log E`` on ``log k`` after
averaging both logs in bins of 1/``bins_per_decade`` decade (each low-k mode is its own bin), on
``[k_min, k_max]`` (``k_min`` default ``D/l``: the longest wavelength). Headline: the along-flow
spectrum averaged over x and y (the paper's Fig. 4); the across-flow and per-component exponents
are reported too. Error: block jackknife over frames in strain.

Frames: every steady-state frame, thinned evenly to at most ``max_frames``.
Resolution: the field only exists at the discs (~1 per D^2), so ``k = 0.5`` (wavelength 2 D) is
close to its Nyquist limit; the nearest-disc field is exact for velocities sampled at the nodes,
but smooths and aliases a continuous field at the largest ``k`` (measured in
``tests/test_observables.py``).
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np
from scipy.spatial import cKDTree

from harness.observables._base import Analysis, result
from harness.observables.frames import mean_diameter, resolve_steady
from harness.stats import (Estimate, auto_jackknife, block_edges, estimate_from_choice,
                           estimate_from_jackknife, jackknife)
from harness.trajectory import Trajectory

MIN_FIT_BINS = 3


def _even(x: float) -> int:
    return max(8, 2 * int(round(x / 2.0)))


def grid_field(x: np.ndarray, radius: np.ndarray, u: np.ndarray, cell: np.ndarray, n0: int,
               n1: int, neighbours: int = 12) -> np.ndarray:
    """Nearest-disc (power distance) field on the ``n0 x n1`` fractional grid: ``[n0,n1,C]``.

    ``x``, ``radius`` and ``cell`` in the same length unit; ``u`` [N,C].
    """
    hi = np.linalg.inv(cell)
    s = np.mod(x @ hi.T, 1.0)
    area = abs(float(np.linalg.det(cell)))
    l0, l1 = np.linalg.norm(cell[:, 0]), np.linalg.norm(cell[:, 1])
    reach = 4.0 * float(np.max(radius)) + 2.0 * max(l0 / n0, l1 / n1)
    m0, m1 = reach * l1 / area, reach * l0 / area     # margins in fractional units
    parts_s, parts_i = [], []
    for a0 in (-1, 0, 1):
        for a1 in (-1, 0, 1):
            t = s + (a0, a1)
            keep = (t[:, 0] > -m0) & (t[:, 0] < 1 + m0) & (t[:, 1] > -m1) & (t[:, 1] < 1 + m1)
            parts_s.append(t[keep])
            parts_i.append(np.flatnonzero(keep))
    S = np.concatenate(parts_s)
    idx = np.concatenate(parts_i)
    tree = cKDTree(S @ cell.T)
    g0, g1 = np.meshgrid(np.arange(n0) / n0, np.arange(n1) / n1, indexing="ij")
    nodes = np.stack([g0.ravel(), g1.ravel()], axis=1) @ cell.T
    k = int(min(neighbours, S.shape[0]))
    d, j = tree.query(nodes, k=k)
    if k == 1:
        d, j = d[:, None], j[:, None]
    owner = idx[j]
    power = d * d - radius[owner] ** 2
    best = owner[np.arange(owner.shape[0]), np.argmin(power, axis=1)]
    return u[best].reshape(n0, n1, -1)


def line_spectra(field: np.ndarray, l0: float, l1: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided spectra along axis 0 and axis 1, averaged over lines: ``[M0,C]``, ``[M1,C]``."""
    n0, n1 = field.shape[0], field.shape[1]
    f0 = np.fft.rfft(field, axis=0)
    e0 = 2.0 * l0 / n0 ** 2 * np.mean(np.abs(f0) ** 2, axis=1)
    f1 = np.fft.rfft(field, axis=1)
    e1 = 2.0 * l1 / n1 ** 2 * np.mean(np.abs(f1) ** 2, axis=0)
    m0 = (n0 - 1) // 2
    m1 = (n1 - 1) // 2
    return e0[1:m0 + 1], e1[1:m1 + 1]


def binned_loglog_slope(k: np.ndarray, e: np.ndarray, k_min: float, k_max: float,
                        bins_per_decade: float) -> tuple[float, int]:
    """-slope of log E on log k over ``[k_min, k_max]``, logs averaged in log-k bins.

    Returns (beta, number of bins); NaN with fewer than MIN_FIT_BINS bins.
    """
    sel = (k >= k_min * (1 - 1e-9)) & (k <= k_max * (1 + 1e-9)) & (e > 0)
    if np.count_nonzero(sel) < MIN_FIT_BINS:
        return float("nan"), int(np.count_nonzero(sel))
    lk, le = np.log10(k[sel]), np.log10(e[sel])
    b = np.floor((lk - lk[0]) * bins_per_decade + 1e-9).astype(np.int64)
    _, inv, cnt = np.unique(b, return_inverse=True, return_counts=True)
    mk = np.bincount(inv, lk) / cnt
    me = np.bincount(inv, le) / cnt
    if mk.size < MIN_FIT_BINS:
        return float("nan"), int(mk.size)
    x = mk - mk.mean()
    return float(-np.dot(x, me - me.mean()) / np.dot(x, x)), int(mk.size)


class VelocitySpectrum(Analysis):
    """``E(k)`` along and across the flow and the exponent ``beta`` (see the module docstring).

    Parameters: ``grid`` (spacing in D), ``k_min`` (None: D/l), ``k_max``, ``max_frames``,
    ``n_blocks``, ``bins_per_decade``, ``source`` ('auto': ``fluctuating_velocity`` when stored,
    'frames': ``v - L x``), ``steady``.
    Results: ``k_along`` [M0], ``k_across`` [M1] (1/D), ``E`` {'along_x', 'along_y', 'along',
    'across_x', 'across_y', 'across'} ((gdot D)^2 D), ``beta`` (headline Estimate),
    ``betas`` (dict of Estimates for along/across and x/y/mean), ``grid_shape``, ``n_frames``.
    """

    def __init__(self, grid: float = 0.5, k_min: Optional[float] = None, k_max: float = 0.5,
                 max_frames: int = 200, n_blocks: int = 8, bins_per_decade: float = 10.0,
                 source: str = "auto", steady: Any = None, neighbours: int = 12,
                 errors: str = "auto"):
        if source not in ("auto", "stored", "frames"):
            raise ValueError("source must be 'auto', 'stored' or 'frames'")
        self.grid, self.k_min, self.k_max = float(grid), k_min, float(k_max)
        self.max_frames, self.n_blocks = int(max_frames), int(n_blocks)
        self.bins_per_decade = float(bins_per_decade)
        self.source, self.steady, self.neighbours = source, steady, int(neighbours)
        self.errors = errors        # 'auto': from the correlation time; 'fixed': n_blocks blocks

    def compute(self, traj: Trajectory) -> "VelocitySpectrum":
        st = resolve_steady(self.steady, traj)
        self._steady = st
        self._reason = st.reason
        d = mean_diameter(traj)
        frames = st.frames
        if frames.size > self.max_frames:
            frames = frames[np.unique(np.round(np.linspace(0, frames.size - 1, self.max_frames)).astype(np.int64))]
        self._frames = frames
        stored = traj.has("fluctuating_velocity")
        if self.source == "stored" and not stored:
            raise ValueError(f"{traj.path}: no stored fluctuating_velocity; use source='frames'")
        self._used = "stored" if (stored and self.source != "frames") else "frames"
        r = traj.radius / d
        e0s, e1s, l0s, l1s = [], [], [], []
        self._shape = (0, 0)
        for k in frames if self._reason is None else []:
            cell = traj.box[k] / d
            L = traj.velocity_gradient[k]
            gdot = float(L[0, 1])
            if gdot == 0.0:
                continue
            x = np.asarray(traj.position(int(k)), dtype=np.float64)
            if self._used == "stored":
                u = np.asarray(traj.fluctuating_velocity(int(k)), dtype=np.float64)
            else:
                u = np.asarray(traj.velocity(int(k)), dtype=np.float64) - x @ L.T
            u = u / (gdot * d)
            x = x / d
            l0, l1 = float(np.linalg.norm(cell[:, 0])), float(np.linalg.norm(cell[:, 1]))
            if self._shape == (0, 0):
                height = abs(float(np.linalg.det(cell))) / l0      # row spacing = grid in y
                self._shape = (_even(l0 / self.grid), _even(height / self.grid))
            fld = grid_field(x, r, u, cell, *self._shape, neighbours=self.neighbours)
            e0, e1 = line_spectra(fld, l0, l1)
            e0s.append(e0)
            e1s.append(e1)
            l0s.append(l0)
            l1s.append(l1)
        nfu = len(e0s)
        self._nf = nfu
        if self._reason is None and nfu == 0:
            self._reason = "no steady-state frame with a non-zero shear rate"
        if nfu:
            E0, E1 = np.stack(e0s), np.stack(e1s)           # [F, M, 2]
            self._k0 = np.arange(1, E0.shape[1] + 1) / float(np.mean(l0s))
            self._k1 = np.arange(1, E1.shape[1] + 1) / float(np.mean(l1s))
        else:
            E0 = np.zeros((0, 0, 2))
            E1 = np.zeros((0, 0, 2))
            self._k0 = self._k1 = np.zeros(0)
        self._E0m = E0.mean(axis=0) if nfu else np.zeros((0, 2))
        self._E1m = E1.mean(axis=0) if nfu else np.zeros((0, 2))
        self._fit(E0, E1, traj, frames)
        return self._done()

    def _fit(self, E0: np.ndarray, E1: np.ndarray, traj: Trajectory, frames: np.ndarray) -> None:
        self._betas: dict[str, Estimate] = {}
        kmin0 = self.k_min if self.k_min is not None else (self._k0[0] if self._k0.size else 0.0)
        kmin1 = self.k_min if self.k_min is not None else (self._k1[0] if self._k1.size else 0.0)
        self._kmin = (float(kmin0), float(kmin1))
        if self._reason is not None:
            return
        nf = E0.shape[0]
        # 'auto': one sample per frame, the error from their correlation time
        edges = block_edges(nf, nf if self.errors != "fixed" else self.n_blocks)
        nb = edges.size - 1
        M0, M1 = E0.shape[1], E1.shape[1]
        flat = np.concatenate([E0.reshape(nf, -1), E1.reshape(nf, -1), np.ones((nf, 1))], axis=1)
        sums = np.add.reduceat(flat, edges[:-1], axis=0)
        k0, k1, bpd, kmax = self._k0, self._k1, self.bins_per_decade, self.k_max

        def betas(t: np.ndarray) -> np.ndarray:
            n = t[-1]
            a = (t[: 2 * M0] / n).reshape(M0, 2)
            c = (t[2 * M0: 2 * M0 + 2 * M1] / n).reshape(M1, 2)
            out = []
            for spec, k, kmin in ((a, k0, kmin0), (c, k1, kmin1)):
                for col in (spec[:, 0], spec[:, 1], spec.mean(axis=1)):
                    out.append(binned_loglog_slope(k, col, kmin, kmax, bpd)[0])
            return np.array(out)

        strain = traj.strain[frames]
        bstrain = float((strain[-1] - strain[0]) * nf / max(1, nf - 1) / nb) if nf > 1 else None
        choices = None
        if self.errors != "fixed":
            unit = float((strain[-1] - strain[0]) / (nf - 1)) if nf > 1 else None
            theta, se, choices = auto_jackknife(sums, betas, unit_strain=unit)
        else:
            theta, se, _ = jackknife(sums, betas)
        names = ["along_x", "along_y", "along", "across_x", "across_y", "across"]
        nbins0 = binned_loglog_slope(k0, self._E0m.mean(axis=1), kmin0, kmax, bpd)[1]
        nbins1 = binned_loglog_slope(k1, self._E1m.mean(axis=1), kmin1, kmax, bpd)[1]
        for i, name in enumerate(names):
            kmin, nbins = (kmin0, nbins0) if i < 3 else (kmin1, nbins1)
            extra = {"k_min": float(kmin), "k_max": kmax, "n_bins": int(nbins)}
            if not np.isfinite(theta[i]):
                self._betas[name] = Estimate.missing(
                    f"fewer than {MIN_FIT_BINS} log-k bins with E > 0 in the fit range "
                    f"[{kmin:.4g}, {kmax:.4g}] (cell too small for the grid spacing "
                    f"{self.grid:g} D, or no velocity fluctuations)", **extra)
            elif choices is not None:
                self._betas[name] = estimate_from_choice(theta[i], se[i], choices[i],
                                                         n_samples=nf, extra=extra)
            else:
                self._betas[name] = estimate_from_jackknife(theta[i], se[i], n_blocks=nb,
                                                            n_samples=nf, block_strain=bstrain,
                                                            extra=extra)

    # -- results ---------------------------------------------------------------------------------
    @result
    def k_along(self) -> np.ndarray:
        return self._k0

    @result
    def k_across(self) -> np.ndarray:
        return self._k1

    @result
    def E(self) -> dict:
        a, c = self._E0m, self._E1m
        return {"along_x": a[:, 0], "along_y": a[:, 1], "along": a.mean(axis=1) if a.size else a[:, 0],
                "across_x": c[:, 0], "across_y": c[:, 1], "across": c.mean(axis=1) if c.size else c[:, 0]}

    @result
    def beta(self) -> Estimate:
        if self._reason is not None:
            return Estimate.missing(self._reason, k_min=self._kmin[0], k_max=self.k_max)
        return self._betas["along"]

    @result
    def betas(self) -> dict:
        if self._reason is not None:
            return {}
        return dict(self._betas)

    @result
    def grid_shape(self) -> tuple[int, int]:
        return self._shape

    @result
    def n_frames(self) -> int:
        return self._nf

    @result
    def source_used(self) -> str:
        return self._used

    @result
    def reason(self) -> Optional[str]:
        return self._reason

    def plot(self, ax: Any = None) -> Any:
        ax = self._axes(ax)
        E = self.E
        for key, k, ls in (("along_x", self._k0, "-"), ("along_y", self._k0, "-"),
                           ("across_x", self._k1, "--"), ("across_y", self._k1, "--")):
            if k.size:
                ax.loglog(k, E[key], ls, lw=0.8, label=key.replace("_", " "))
        b = self.beta
        if b.ok and self._k0.size:
            sel = (self._k0 >= self._kmin[0]) & (self._k0 <= self.k_max)
            kk = self._k0[sel]
            ee = E["along"][sel]
            c = math.exp(float(np.mean(np.log(ee) + b.value * np.log(kk))))
            ax.loglog(kk, c * kk ** -b.value, "k-", lw=1.0, label=rf"$\beta$ = {b.value:.3f}")
        ax.axvline(self.k_max, color="grey", lw=0.5)
        ax.set_xlabel(r"$k$ (1/D)")
        ax.set_ylabel(r"$E(k)$ $((\dot\gamma D)^2 D)$")
        ax.legend(fontsize="small")
        return ax
