"""The Fourier sums behind :mod:`harness.observables.spectrum` (its docstring derives them).

* :func:`fourier_window`: the coefficients ``c(n0, n1)`` of a disc field on the reciprocal
  lattice of the sheared cell, on the window of modes around ``k_y = 0``;
* :func:`structure_factor`: ``S`` of the disc centres on the same window;
* :class:`Deconvolution`: the linear model that removes the sampling leakage;
* :func:`binned_loglog_slope`: the fit of ``E ~ k^-beta`` over log-k bins.
"""
from __future__ import annotations

import numpy as np

MIN_FIT_BINS = 3
#: Rows of k_y modes kept beyond the fit window ``|j| <= My`` on each side (``jy = My +
#: EXTRA_ROWS``): the sheared modes sit up to half a row off ``k_y = 0``, and the across-flow
#: bins up to ``My`` take a share of the modes next to them.
EXTRA_ROWS = 2


def fourier_window(s: np.ndarray, u: np.ndarray, mx: int, jy: int, tilt: float) -> np.ndarray:
    """``c[n0, j, C] = (1/N) sum_i u_iC exp(-2 pi i (n0 s0 + (r(n0) + j) s1))``.

    ``s`` [N,2] fractional coordinates (any integer offsets), ``u`` [N,C] (mean already
    removed), ``n0 = 0..mx``, ``j = -jy..jy``, ``r(n0) = round(n0 tilt)`` (``tilt = b/l0``).
    Returns complex [mx+1, 2 jy+1, C].
    """
    n0 = np.arange(mx + 1)
    r = np.round(n0 * tilt).astype(np.int64)
    n, nc, ma = s.shape[0], u.shape[1], mx + 1
    # powers of exp(-2 pi i s) by cumulative products (cheaper than cos/sin of every phase)
    kk = int(max(jy, np.max(np.abs(r)) if r.size else 0))
    z0 = np.exp(-2j * np.pi * s[:, 0])
    z1 = np.exp(-2j * np.pi * s[:, 1])
    p0 = np.cumprod(np.concatenate([np.ones((n, 1)), np.repeat(z0[:, None], mx, 1)], axis=1), axis=1)
    up = np.cumprod(np.concatenate([np.ones((n, 1)), np.repeat(z1[:, None], kk, 1)], axis=1), axis=1)
    p1 = np.concatenate([np.conj(up[:, :0:-1]), up], axis=1)          # z1^k, k = -kk..kk
    a = (p0 * p1[:, kk + r]).T                                          # [mx+1, N]
    bj = p1[:, kk - jy:kk + jy + 1]                                     # [N, 2jy+1]
    # one real product for every component (complex BLAS products of this size are slow when
    # threads are oversubscribed), in float32 (the sums are of N terms of size 1/N: ~1e-6
    # relative error, far below the statistical one): rows [re; im] x component, cols [re, im]
    ar = np.concatenate([a.real, a.imag]).astype(np.float32)
    left = np.concatenate([ar * (u[:, k] / n).astype(np.float32) for k in range(nc)])
    right = np.concatenate([bj.real, bj.imag], axis=1).astype(np.float32)
    prod = (left @ right).astype(np.float64).reshape(nc, 2, ma, 2, -1)
    # (ar + i ai)(br + i bi) = (ar br - ai bi) + i (ar bi + ai br)
    re = prod[:, 0, :, 0] - prod[:, 1, :, 1]
    im = prod[:, 0, :, 1] + prod[:, 1, :, 0]
    return np.moveaxis(re + 1j * im, 0, -1)


def frame_power(s: np.ndarray, u: np.ndarray, tilt: float, mx: int, jy: int) -> tuple:
    """|c|^2 on the window ``n0 = 0..mx``, ``j = -jy..jy`` ([mx+1, 2jy+1, 2]) and the variance
    [2] of one frame's disc velocities ``u`` [N,2] (mean removed)."""
    u = u - u.mean(axis=0)
    p = np.abs(fourier_window(s, u, mx, jy, tilt)) ** 2
    return p, np.mean(u * u, axis=0)


def structure_factor(s: np.ndarray, tilt: float, mx: int, jy: int) -> np.ndarray:
    """``S(n0, j) = |(1/N) sum_i exp(-2 pi i (n0 s0 + (r + j) s1))|^2`` for ``n0 = 0..mx``,
    ``j = -jy..jy`` (``r = round(n0 tilt)``: ``j ~ k_y c``): [mx+1, 2jy+1]."""
    return np.abs(fourier_window(s, np.ones((s.shape[0], 1)), mx, jy, tilt)[:, :, 0]) ** 2


def across_weights(tilt: float, mx: int, jy: int, nbins: int) -> np.ndarray:
    """Linear share of mode (n0, j) in the |k_y| bins 0..nbins-1 (bin m at m/c) of one frame,
    rows n0 > 0 counted twice (the modes -n0): [nbins, mx+1, 2jy+1]."""
    n0 = np.arange(mx + 1)
    j = np.arange(-jy, jy + 1)
    phi = n0 * tilt - np.round(n0 * tilt)
    q = np.abs(j[None, :] - phi[:, None])                 # |k_y| c of the mode
    lo = np.floor(q).astype(np.int64)
    f = q - lo
    rw = np.where(n0 > 0, 2.0, 1.0)[:, None]
    w = np.zeros((nbins, mx + 1, 2 * jy + 1))
    ia, ib = np.meshgrid(n0, np.arange(2 * jy + 1), indexing="ij")
    for shift, frac in ((0, 1.0 - f), (1, f)):
        bb = lo + shift
        ok = bb < nbins
        np.add.at(w, (bb[ok], ia[ok], ib[ok]), (rw * frac)[ok])
    return w


class Deconvolution:
    """Removes the sampling floor: ``<|c(G)|^2> = sum_q P(q) S(G - q) + (V - sum_R P) / N``.

    Unknowns ``P`` on the half window ``H`` (``n0 > 0``, or ``n0 = 0`` and ``j > 0``; the field
    is real so ``P(-G) = P(G)``), ``S`` the frame-mean structure factor on the doubled window,
    ``V`` the disc-velocity variance, ``N`` the number of discs. ``solve`` returns ``P`` on the
    whole ``[mx+1, 2jy+1]`` array (zero outside ``H``)."""

    def __init__(self, s_mean: np.ndarray, mx: int, jy: int, n: int):
        n0 = np.arange(mx + 1)
        j = np.arange(-jy, jy + 1)
        ga, gj = np.meshgrid(n0, j, indexing="ij")
        half = (ga > 0) | (gj > 0)
        self.shape = (mx + 1, 2 * jy + 1)
        self.half = half
        a, b = ga[half], gj[half]
        JY = (s_mean.shape[1] - 1) // 2

        def kern(dn: np.ndarray, dj: np.ndarray) -> np.ndarray:
            neg = dn < 0
            dn, dj = np.where(neg, -dn, dn), np.where(neg, -dj, dj)
            out = s_mean[dn, np.clip(dj + JY, 0, 2 * JY)]
            return np.where((dn == 0) & (dj == 0), 1.0, out)

        A = kern(a[:, None] - a[None, :], b[:, None] - b[None, :]) \
            + kern(a[:, None] + a[None, :], b[:, None] + b[None, :]) - 2.0 / n
        from scipy.linalg import lu_factor

        self.lu = lu_factor(A)
        self.n = n

    def solve(self, pbar: np.ndarray, var: float) -> np.ndarray:
        from scipy.linalg import lu_solve

        x = lu_solve(self.lu, pbar[self.half] - var / self.n)
        out = np.zeros(self.shape)
        # the smooth part plus the flat floor of what it does not explain (uncorrelated disc
        # velocities, power beyond the window): the measured power less the leakage only
        out[self.half] = x + (var - 2.0 * x.sum()) / self.n
        return out


def binned_loglog_slope(k: np.ndarray, e: np.ndarray, k_min: float, k_max: float,
                        bins_per_decade: float) -> tuple[float, int]:
    """-slope of log E on log k over ``[k_min, k_max]``, logs averaged in log-k bins.

    Returns (beta, number of bins); NaN with fewer than MIN_FIT_BINS bins or any E <= 0 there
    (a floor-corrected spectrum that is not positive has no exponent).
    """
    sel = (k >= k_min * (1 - 1e-9)) & (k <= k_max * (1 + 1e-9))
    if np.count_nonzero(sel) < MIN_FIT_BINS or np.any(~(e[sel] > 0)):
        return float("nan"), int(np.count_nonzero(sel & (e > 0)))
    lk, le = np.log10(k[sel]), np.log10(e[sel])
    b = np.floor((lk - lk[0]) * bins_per_decade + 1e-9).astype(np.int64)
    _, inv, cnt = np.unique(b, return_inverse=True, return_counts=True)
    mk = np.bincount(inv, lk) / cnt
    me = np.bincount(inv, le) / cnt
    if mk.size < MIN_FIT_BINS:
        return float("nan"), int(mk.size)
    x = mk - mk.mean()
    return float(-np.dot(x, me - me.mean()) / np.dot(x, x)), int(mk.size)
