"""Spatial power spectrum ``E(k)`` of the fluctuating velocity field (paper Fig. 4).

The paper: "the Fourier transform was performed over the fluctuating velocity field defined on a
fine grid by interpolating the velocities from particle centers"; 1D cross sections along the
flow (and perpendicular to it), x and y components averaged, ``E ~ k^-beta`` "from the smallest
wavenumber k = D/L up to a cut-off around k = 0.5", beta = 1.24, "quite similar ... at different
times".

Estimator: a direct Fourier sum over the disc centres, no grid
----------------------------------------------------------------
Any grid interpolation filters the field with its own kernel: the nearest-disc (Laguerre cell)
field used before gave beta = 0.24 on spatially uncorrelated disc velocities (a white field),
from the roll-off of the cell form factor. Here the Fourier coefficients of the field are summed
over the discs themselves, on the reciprocal lattice of the frame's cell ``H = [h0 h1]``::

    c(n0, n1) = (1/N) sum_i (u_i - <u>) exp(-2 pi i (n0 s0_i + n1 s1_i)),   s = H^-1 x,

with ``x`` the *unwrapped* centre: ``exp(2 pi i n.s)`` is periodic under every lattice
translation, so the Lees-Edwards-like image shift of the sheared cell (the image above a disc is
shifted by ``h1``, not by ``(0, c)``) is built in and unwrapping needs no care. The physical wave
vector of ``(n0, n1)`` is ``k = H^-T n``: ``k_x = n0 / l0`` and
``k_y = (n1 - n0 b / l0) / c`` (``l0 = H00``, ``b = H01``, ``c = H11``, all in D; ``k`` in 1/D).

* Along the flow (lines of constant y, Cartesian x; period ``l0`` exactly):
  ``E_along(k_x = n0/l0) = 2 l0 sum_j |c(n0, r + j)|^2``, ``|j| <= My``, ``r = round(n0 b/l0)``:
  the mean 1D spectrum of all such lines after a low-pass ``|k_y| <= My/c`` (about ``k_max``)
  across them; the window is centred on ``k_y = 0`` for every ``n0`` (within ``1/(2c)``).
* Across the flow (Cartesian y, *not* along ``h1``): a y line is not periodic over ``c`` in a
  sheared cell (its continuation is the line shifted by ``b``), so its spectrum is taken from the
  same 2D coefficients: the power of mode ``(n0, n1)`` sits at ``|k_y| = |n1 - n0 b/l0| / c``,
  summed over ``|n0| <= Mx`` (the low-pass along x) and shared linearly between the two nearest
  bins ``m/c`` (which keeps the total power and a flat spectrum flat). This is the spectrum of
  infinitely long Cartesian-y lines, binned at ``1/c``; at zero tilt it is the usual periodic one.
* ``Mx = floor(k_max l0)``, ``My = floor(k_max c)`` (first frame): the 2D window of modes ``R``.

Bias, measured and removed (``benchmarks/bench_observables.py`` prints it):
* Uncorrelated disc velocities: every ``|c|^2`` has the expectation ``var(u)/N``, so both line
  spectra are flat for any disc positions: beta = 0 without any correction (the grid's 0.24 is
  gone).
* A smooth field ``u(x)`` sampled at the discs: ``<|c(G)|^2> = sum_q P(q) S(G - q)``, ``P`` the
  field's spectrum and ``S(p) = |(1/N) sum_i exp(-i p x_i)|^2`` the structure factor of the disc
  centres (``S(0) = 1``). The ``q != G`` terms leak power from the strong low-k modes into every
  ``G``, a floor ``~ var S(G)`` that rises with ``k`` (``S`` of a dense packing grows towards
  its peak at ``k ~ 1/D``) and flattens the spectrum: beta = 1.24 was measured as 1.00 on a
  jittered dense packing and 0.62 on Poisson points without correction. The leakage is removed
  by solving the linear model on the window::

      <|c(G)|^2> = sum_{q in R} P(q) S(G - q) + (V - sum_R P) / N,     G in R,

  ``V`` the variance of the disc velocities (so the last term is the flat floor of what is not
  in ``R``: uncorrelated disc noise, power beyond the window), ``S`` the mean structure factor
  of ``STRUCTURE_FRAMES`` frames on the doubled window (its expectation; exact for the pooled
  spectrum when the field is independent of the positions). The real field gives
  ``P(-G) = P(G)``: half the window is solved, one LU factorisation (~2000 unknowns at
  N = 4000) for all fields and jackknife blocks. The spectrum reported is the measured one
  less the leakage, ``P(G) + (V - sum_R P) / N``: uncorrelated velocities stay flat (beta = 0),
  a field band-limited to ``R`` gives its own spectrum. Measured (tests/test_spectrum.py,
  ``--spectrum-bias`` of the benchmark): |beta - beta_true| <= 0.03 for beta = 0, 1.0, 1.24 on
  the paper's range ``[D/L, 0.5]``; without the lowest mode along x as good, across y up to
  +0.09 (the linear k_y binning of the sheared modes).
  The ``k_y`` of a mode is taken as ``j / c`` in the leakage model (the tilt offset of at most
  half a mode, ``phi``, is kept only in the across-flow binning).
* Not removable: power beyond ``R`` (wavelengths below ~2 D, shorter than the disc spacing) folds
  into a flat floor that no estimator can tell from uncorrelated disc noise with ~1 disc per D^2
  (the Nyquist limit of the discs); it is counted as such and lowers beta of a field whose power
  law goes on past ``k = 0.5`` (measured in the benchmark).
The estimator assumes ``u`` independent of the local disc density.

Velocity fields analysed
------------------------
* ``step``: the one-step fluctuating velocities of the frames (``fluctuating_velocity`` when
  stored, else ``v - L x``), in ``gdot D``: the paper's Fig. 4.
* ``tau = ...`` (``taus``, strain): tracer-window velocities ``(s(t+tau) - s(t)) / tau`` from the
  non-affine displacement ``s`` (:class:`NonAffineDisplacement`), at the discs' positions at
  ``t``; needs a window of at least one frame interval, else "not computed: ...".

Fit: least squares of ``log E`` on ``log k`` after averaging both logs in bins of
1/``bins_per_decade`` decade on ``[k_min, k_max]``, ``k_min`` = ``D/l`` (the paper's range,
with the single lowest mode) and, as a variant, the second mode (without it). Headline
``beta``: one-step field, along the flow, x and y spectra averaged, ``[D/L, k_max]``: the
paper's definition. Error (``errors='auto'``, the default): the delete-one-frame jackknife
influence series and its integrated autocorrelation time (harness.stats.auto_jackknife), with
independent blocks of at least twice the field's window; fewer than MIN_BLOCKS such blocks: no
error, and a reason. ``errors='fixed'``: block jackknife over ``n_blocks`` contiguous blocks of
frames (time origins) in strain. Either way the leakage is removed from the pooled sums, inside
the jackknife, and the value is that of the pooled sums.
Cost: one ``(Mx+1) x N x (2My+5)`` product per frame and field, ``max_frames`` (32) time origins
per field, plus the structure factor of 4 frames and one LU factorisation.
"""
from __future__ import annotations

import math
from typing import Any, Optional, Sequence

import numpy as np

from harness.observables._base import Analysis, result
from harness.observables.frames import mean_diameter, resolve_steady
from harness.stats import (Estimate, auto_jackknife, block_edges, estimate_from_choice,
                           estimate_from_jackknife, jackknife)
from harness.trajectory import Trajectory

MIN_FIT_BINS = 3
STRUCTURE_FRAMES = 4        # frames whose disc positions give the mean structure factor
NAMES = ("along_x", "along_y", "along", "across_x", "across_y", "across")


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


def _frame_power(s: np.ndarray, u: np.ndarray, tilt: float, mx: int, jy: int) -> tuple:
    """|c|^2 on the window ``n0 = 0..mx``, ``j = -jy..jy`` ([mx+1, 2jy+1, 2]) and the variance
    [2] of one frame's disc velocities ``u`` [N,2] (mean removed)."""
    u = u - u.mean(axis=0)
    p = np.abs(fourier_window(s, u, mx, jy, tilt)) ** 2
    return p, np.mean(u * u, axis=0)


def structure_factor(s: np.ndarray, tilt: float, mx: int, jy: int) -> np.ndarray:
    """``S(n0, j) = |(1/N) sum_i exp(-2 pi i (n0 s0 + (r + j) s1))|^2`` for ``n0 = 0..mx``,
    ``j = -jy..jy`` (``r = round(n0 tilt)``: ``j ~ k_y c``): [mx+1, 2jy+1]."""
    return np.abs(fourier_window(s, np.ones((s.shape[0], 1)), mx, jy, tilt)[:, :, 0]) ** 2


def _across_weights(tilt: float, mx: int, jy: int, nbins: int) -> np.ndarray:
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


class _Deconvolution:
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


class _FieldSet:
    """Per-frame power of one velocity field (one-step or one tracer window), then the fit."""

    def __init__(self, label: str, shared: dict):
        self.label = label
        self.shared = shared                  # the structure factor, common to all fields
        self.power: list[np.ndarray] = []
        self.var: list[np.ndarray] = []
        self.strain: list[float] = []
        self.l0: list[float] = []
        self.c: list[float] = []
        self.wsum: Optional[np.ndarray] = None
        self.reason: Optional[str] = None

    def add(self, x: np.ndarray, u: np.ndarray, cell: np.ndarray, strain: float, mx: int,
            my: int, structure: bool = False) -> None:
        s = x @ np.linalg.inv(cell).T
        l0 = float(cell[0, 0])
        tilt = float(cell[0, 1]) / l0
        jy = my + 2
        p, v = _frame_power(s, u, tilt, mx, jy)
        self.power.append(p)
        self.var.append(v)
        w = _across_weights(tilt, mx, jy, my + 1)
        self.wsum = w if self.wsum is None else self.wsum + w
        sh = self.shared
        if structure or not sh.get("count"):     # at least one frame, whatever was asked
            sf = structure_factor(s, tilt, 2 * mx, 2 * jy)
            sh["sum"] = sf if "sum" not in sh else sh["sum"] + sf
            sh["count"] = sh.get("count", 0) + 1
            sh["n"] = s.shape[0]
        self.strain.append(strain)
        self.l0.append(l0)
        self.c.append(abs(float(np.linalg.det(cell))) / l0)

    def finish(self, n_blocks: int, k_min: Optional[float], k_max: float, bpd: float,
               errors: str = "auto", window: float = 0.0) -> None:
        """The spectra and the fits. ``errors='auto'``: one sample per frame, the error from
        their correlation time with independent blocks of at least ``2 window`` [strain];
        'fixed': ``n_blocks`` contiguous blocks of frames. The values are the same."""
        nf = len(self.power)
        self.n_frames = nf
        self.estimates: dict[str, dict[str, Estimate]] = {}
        if nf == 0:
            self.reason = self.reason or "no frame to analyse"
            self.k0 = self.k1 = np.zeros(0)
            self.E = {k: np.zeros(0) for k in NAMES}
            return
        sh = self.shared
        if "deconv" not in sh:
            mx, jy = self.power[0].shape[0] - 1, (self.power[0].shape[1] - 1) // 2
            sh["deconv"] = _Deconvolution(sh["sum"] / sh["count"], mx, jy, sh["n"])
        dec: _Deconvolution = sh["deconv"]
        l0, c = float(np.mean(self.l0)), float(np.mean(self.c))
        ma1, nj = self.power[0].shape[0], self.power[0].shape[1]
        jy = (nj - 1) // 2
        my = jy - 2
        wacross = (self.wsum / nf)[1:]                    # bins 1..my: [my, mx+1, 2jy+1]
        mid = np.abs(np.arange(-jy, jy + 1)) <= my
        self.k0 = np.arange(1, ma1) / l0
        self.k1 = np.arange(1, my + 1) / c
        flat = np.stack([np.concatenate([p.ravel(), v, [1.0]]) for p, v in zip(self.power, self.var)])
        edges = block_edges(nf, n_blocks)
        nb = edges.size - 1
        sums = np.add.reduceat(flat, edges[:-1], axis=0)
        npw = ma1 * nj * 2
        k0, k1 = self.k0, self.k1
        kmins = {"with_lowest_mode": (k_min if k_min is not None else k0[0],
                                      k_min if k_min is not None else k1[0]),
                 "without_lowest_mode": (k0[1] if k0.size > 1 else np.inf,
                                         k1[1] if k1.size > 1 else np.inf)}

        def spectra(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            n = t[-1]
            pbar = t[:npw].reshape(ma1, nj, 2) / n
            var = t[npw:npw + 2] / n
            ea = np.empty((ma1 - 1, 2))
            ec = np.empty((my, 2))
            for comp in range(2):
                ps = dec.solve(pbar[:, :, comp], var[comp])
                ps[0] *= 2.0                              # n0 = 0: j and -j, only j > 0 solved
                ea[:, comp] = 2.0 * l0 * ps[1:, mid].sum(axis=1)
                ec[:, comp] = c * np.einsum("mab,ab->m", wacross, ps)
            return ea, ec

        def betas(t: np.ndarray) -> np.ndarray:
            ea, ec = spectra(t)
            out = []
            for kmin0, kmin1 in kmins.values():
                for spec, k, kmin in ((ea, k0, kmin0), (ec, k1, kmin1)):
                    for col in (spec[:, 0], spec[:, 1], spec.mean(axis=1)):
                        out.append(binned_loglog_slope(k, col, kmin, k_max, bpd)[0])
            return np.array(out)

        tot = sums.sum(axis=0)
        ea, ec = spectra(tot)
        self.E = {"along_x": ea[:, 0], "along_y": ea[:, 1], "along": ea.mean(axis=1),
                  "across_x": ec[:, 0], "across_y": ec[:, 1], "across": ec.mean(axis=1)}
        st = np.asarray(self.strain)
        bstrain = float((st[-1] - st[0]) * nf / max(1, nf - 1) / nb) if nf > 1 else None
        choices = None
        if errors != "fixed":
            # frames are not evenly spaced after thinning only at the ends: the mean spacing
            unit = float((st[-1] - st[0]) / (nf - 1)) if nf > 1 and st[-1] > st[0] else None
            _, se, choices = auto_jackknife(flat, betas, unit_strain=unit,
                                            min_block=2.0 * window / unit if unit else 0.0)
            theta = betas(tot)          # the value from the same pooled sums as 'fixed'
        else:
            theta, se, _ = jackknife(sums, betas)
        i = 0
        for variant, (kmin0, kmin1) in kmins.items():
            self.estimates[variant] = {}
            for name in NAMES:
                kmin = kmin0 if name.startswith("along") else kmin1
                k = k0 if name.startswith("along") else k1
                nbins = binned_loglog_slope(k, self.E[name], kmin, k_max, bpd)[1]
                extra = {"k_min": float(kmin), "k_max": float(k_max), "n_bins": int(nbins),
                         "field": self.label}
                if not np.isfinite(theta[i]):
                    self.estimates[variant][name] = Estimate.missing(
                        f"not computed: fewer than {MIN_FIT_BINS} log-k bins, or a spectrum value "
                        f"<= 0 after the floor correction, in [{kmin:.4g}, {k_max:.4g}] 1/D "
                        f"({nf} frames; cell {l0:.3g} x {c:.3g} D)", **extra)
                elif choices is not None:
                    self.estimates[variant][name] = estimate_from_choice(
                        theta[i], se[i], choices[i], n_samples=nf, extra=extra)
                else:
                    self.estimates[variant][name] = estimate_from_jackknife(
                        theta[i], se[i], n_blocks=nb, n_samples=nf, block_strain=bstrain,
                        extra=extra)
                i += 1


def _thin(idx: np.ndarray, n: int) -> np.ndarray:
    if idx.size <= n:
        return idx
    return idx[np.unique(np.round(np.linspace(0, idx.size - 1, n)).astype(np.int64))]


class VelocitySpectrum(Analysis):
    """``E(k)`` along and across the flow and the exponent ``beta`` (see the module docstring).

    Parameters: ``k_min`` (None: D/l), ``k_max`` (1/D), ``taus`` (tracer windows [strain] also
    analysed; needs ``nonaffine``), ``max_frames`` (time origins per field, evenly thinned),
    ``n_blocks``, ``bins_per_decade``, ``source`` ('auto': ``fluctuating_velocity`` when stored,
    'frames': ``v - L x``), ``steady``, ``nonaffine`` (a :class:`NonAffineDisplacement`).
    Results: ``k_along`` [M0], ``k_across`` [M1] (1/D), ``E`` {'along_x', ..., 'across'}
    ((gdot D)^2 D, one-step field, floor-corrected), ``beta`` (headline Estimate), ``betas``
    (one-step, with the lowest mode, by name), ``variants`` ({field: {'with_lowest_mode' |
    'without_lowest_mode': {name: Estimate}}}, fields 'step' and 'tau=...'), ``spectra``
    ({field: {'k_along', 'k_across', 'E': {...}}}), ``field_reasons``, ``n_frames``.
    """

    def __init__(self, k_min: Optional[float] = None, k_max: float = 0.5,
                 taus: Sequence[float] = (), max_frames: int = 32, n_blocks: int = 8,
                 bins_per_decade: float = 10.0, source: str = "auto", steady: Any = None,
                 nonaffine: Any = None, errors: str = "auto"):
        if source not in ("auto", "stored", "frames"):
            raise ValueError("source must be 'auto', 'stored' or 'frames'")
        self.k_min, self.k_max = k_min, float(k_max)
        self.taus = tuple(float(t) for t in taus)
        self.max_frames, self.n_blocks = int(max_frames), int(n_blocks)
        self.bins_per_decade = float(bins_per_decade)
        self.source, self.steady, self.nonaffine = source, steady, nonaffine
        self.errors = errors        # 'auto': from the correlation time; 'fixed': n_blocks blocks

    @staticmethod
    def label(tau: Optional[float]) -> str:
        return "step" if tau is None else f"tau={tau:g}"

    def compute(self, traj: Trajectory) -> "VelocitySpectrum":
        st = resolve_steady(self.steady, traj)
        self._steady = st
        self._reason = st.reason
        d = mean_diameter(traj)
        stored = traj.has("fluctuating_velocity")
        if self.source == "stored" and not stored:
            raise ValueError(f"{traj.path}: no stored fluctuating_velocity; use source='frames'")
        self._used = "stored" if (stored and self.source != "frames") else "frames"
        shared: dict = {}
        sets = {"step": _FieldSet("step", shared)}
        frames = st.frames
        self._mxy: Optional[tuple[int, int]] = None

        def window(cell: np.ndarray) -> tuple[int, int]:
            if self._mxy is None:
                l0 = float(cell[0, 0])
                c = abs(float(np.linalg.det(cell))) / l0
                self._mxy = (int(math.floor(self.k_max * l0 + 1e-9)),
                             int(math.floor(self.k_max * c + 1e-9)))
            return self._mxy

        if self._reason is None:
            sel = _thin(frames, self.max_frames)
            sfr = set(_thin(sel, STRUCTURE_FRAMES).tolist())
            for k in sel:
                L = traj.velocity_gradient[k]
                gdot = float(L[0, 1])
                if gdot == 0.0:
                    continue
                x = np.asarray(traj.position(int(k)), dtype=np.float64)
                if self._used == "stored":
                    u = np.asarray(traj.fluctuating_velocity(int(k)), dtype=np.float64)
                else:
                    u = np.asarray(traj.velocity(int(k)), dtype=np.float64) - x @ L.T
                cell = traj.box[k] / d
                sets["step"].add(x / d, u / (gdot * d), cell, float(traj.strain[k]), *window(cell),
                                 structure=int(k) in sfr)
            if not sets["step"].power:
                sets["step"].reason = "no steady-state frame with a non-zero shear rate"
        for tau in self.taus:
            fs = sets.setdefault(self.label(tau), _FieldSet(self.label(tau), shared))
            if self._reason is not None:
                fs.reason = self._reason
                continue
            self._tau_field(traj, fs, tau, d, window)
        for fs in sets.values():
            if fs.reason is None or not fs.power:
                fs.finish(self.n_blocks, self.k_min, self.k_max, self.bins_per_decade,
                          errors=self.errors, window=float(getattr(fs, "tau_actual", 0.0)))
        self._sets = sets
        step = sets["step"]
        self._k0, self._k1, self._E = step.k0, step.k1, step.E
        if self._reason is None and step.reason:
            self._reason = step.reason
        return self._done()

    def _tau_field(self, traj: Trajectory, fs: _FieldSet, tau: float, d: float, window) -> None:
        na = self.nonaffine
        if na is None:
            fs.reason = "not computed: no non-affine displacement given for tracer windows"
            return
        if not na.computed:
            na.compute(traj)
        frames, strain = na.frames, na.strain
        if frames.size < 2:
            fs.reason = "not computed: fewer than 2 steady-state frames"
            return
        interval = float(np.median(np.diff(strain)))
        lag = int(round(tau / interval))
        if lag < 1 or abs(lag * interval - tau) > 0.5 * interval or lag >= frames.size:
            fs.reason = (f"not computed: window tau = {tau:g} is not a whole number of frame "
                         f"intervals ({interval:.4g} strain) within the {frames.size} steady "
                         f"frames")
            return
        ds = na.displacement
        sel = _thin(np.arange(frames.size - lag), self.max_frames)
        sfr = set(_thin(sel, STRUCTURE_FRAMES).tolist()) if not fs.shared.get("count") else set()
        for i in sel:
            t = float(strain[i + lag] - strain[i])
            u = (ds[i + lag] - ds[i]) / t                 # D per strain = gdot D
            k = int(frames[i])
            cell = traj.box[k] / d
            fs.add(np.asarray(traj.position(k), dtype=np.float64) / d, u, cell, float(strain[i]),
                   *window(cell), structure=int(i) in sfr)
        fs.tau_actual = float(lag * interval)

    # -- results ---------------------------------------------------------------------------------
    @result
    def k_along(self) -> np.ndarray:
        return self._k0

    @result
    def k_across(self) -> np.ndarray:
        return self._k1

    @result
    def E(self) -> dict:
        return dict(self._E)

    @result
    def beta(self) -> Estimate:
        if self._reason is not None:
            return Estimate.missing(self._reason, k_min=self.k_min, k_max=self.k_max)
        return self._sets["step"].estimates["with_lowest_mode"]["along"]

    @result
    def betas(self) -> dict:
        if self._reason is not None:
            return {}
        return dict(self._sets["step"].estimates["with_lowest_mode"])

    @result
    def variants(self) -> dict:
        return {lab: dict(fs.estimates) for lab, fs in self._sets.items()
                if getattr(fs, "estimates", None)}

    @result
    def field_reasons(self) -> dict:
        return {lab: fs.reason for lab, fs in self._sets.items() if fs.reason}

    @result
    def spectra(self) -> dict:
        return {lab: {"k_along": fs.k0, "k_across": fs.k1, "E": dict(fs.E),
                      "n_frames": fs.n_frames, "tau": getattr(fs, "tau_actual", None)}
                for lab, fs in self._sets.items() if hasattr(fs, "k0")}

    @result
    def window_modes(self) -> tuple[int, int]:
        """(Mx, My): the 2D window of modes (along x, across y)."""
        return self._mxy or (0, 0)

    @result
    def n_frames(self) -> int:
        return getattr(self._sets["step"], "n_frames", 0)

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
            if k.size and np.any(E[key] > 0):
                ax.loglog(k, np.where(E[key] > 0, E[key], np.nan), ls, lw=0.8,
                          label=key.replace("_", " "))
        b = self.beta
        if b.ok and self._k0.size:
            kmin = b.extra.get("k_min") or self._k0[0]
            sel = (self._k0 >= kmin * (1 - 1e-9)) & (self._k0 <= self.k_max)
            kk = self._k0[sel]
            ee = E["along"][sel]
            cst = math.exp(float(np.mean(np.log(ee) + b.value * np.log(kk))))
            ax.loglog(kk, cst * kk ** -b.value, "k-", lw=1.0, label=rf"$\beta$ = {b.value:.3f}")
        ax.axvline(self.k_max, color="grey", lw=0.5)
        ax.set_xlabel(r"$k$ (1/D)")
        ax.set_ylabel(r"$E(k)$ $((\dot\gamma D)^2 D)$")
        ax.legend(fontsize="small")
        return ax
