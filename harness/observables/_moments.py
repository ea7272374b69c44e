"""Windowed moments of the non-affine displacement, per block of time origins.

For a lag of ``m`` frames the windows start at every origin ``k`` with ``k + m`` inside the
steady state; the origins are cut into ``n_blocks`` contiguous blocks of equal count and each
block keeps sums (of squares, fourth powers, counts) for the jackknife. One direct pass per lag
over ``[F-m, N, 2]`` differences gives every moment at once: the FFT route (freud's windowed
MSD) would give only the second moment and no per-block sums, so it does not pay here.
"""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from harness.stats import block_edges, log_spaced_lags

CHUNK_VALUES = 4_000_000     # values per temporary difference array (~32 MB of float64)


def flatness_from_sums(t: np.ndarray) -> np.ndarray:
    """[Fx, Fy, (Fx+Fy)/2] from pooled sums (s2x, s2y, s4x, s4y, n)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        fx = t[2] * t[4] / (t[0] * t[0]) - 3.0
        fy = t[3] * t[4] / (t[1] * t[1]) - 3.0
    return np.array([fx, fy, 0.5 * (fx + fy)])


def choose_lags(interval: float, n_frames: int, n_origins_of_lag, *, tau_min: Optional[float],
                tau_max: float, n_tau: int, extra_taus: Sequence[float] = (), n_blocks: int = 8
                ) -> tuple[np.ndarray, list[str]]:
    """Log-spaced whole-frame lags in [tau_min, tau_max] plus ``extra_taus``, keeping the lags
    with at least ``n_blocks`` time origins. Returns (lags, notes)."""
    notes: list[str] = []
    if not (interval > 0) or n_frames < 2:
        return np.zeros(0, np.int64), ["fewer than two steady-state frames"]
    lo = interval if tau_min is None else float(tau_min)
    lags = set(log_spaced_lags(lo, float(tau_max), int(n_tau), interval).tolist())
    for t in extra_taus:
        if t is not None and t > 0:
            lags.add(max(1, int(round(float(t) / interval))))
    keep = sorted(m for m in lags if m <= n_frames - 1 and n_origins_of_lag(m) >= max(1, n_blocks))
    dropped = sorted(set(lags) - set(keep))
    if dropped:
        notes.append(f"windows of {', '.join(f'{m * interval:.4g}' for m in dropped)} strain dropped: "
                     f"fewer than {n_blocks} time origins in the steady state")
    return np.asarray(keep, np.int64), notes


def displacement_moments(ds: np.ndarray, lags: np.ndarray, n_blocks: int, *,
                         fourth: bool = True, pdf_edges: Optional[np.ndarray] = None) -> dict:
    """Per-block sums over particles and origins of ``d = ds[k+m] - ds[k]`` for each lag ``m``.

    Returns ``sums`` [n_lag, n_blocks, 5] (sum d_x^2, d_y^2, d_x^4, d_y^4, count per component),
    ``n_origins`` [n_lag], and with ``pdf_edges`` (in units of the rms of each component)
    ``hist`` [n_lag, n_bins, 2] counts and ``outside`` [n_lag, 2] counts beyond the edges.
    """
    nf, n = ds.shape[0], ds.shape[1]
    nl = len(lags)
    sums = np.zeros((nl, n_blocks, 5))
    n_orig = np.zeros(nl, np.int64)
    nbins = 0 if pdf_edges is None else len(pdf_edges) - 1
    hist = np.zeros((nl, nbins, 2)) if nbins else None
    outside = np.zeros((nl, 2)) if nbins else None
    per_chunk = max(1, CHUNK_VALUES // max(1, 2 * n))
    for li, m in enumerate(lags):
        m = int(m)
        no = nf - m
        n_orig[li] = no
        if no <= 0:
            continue
        edges = block_edges(no, n_blocks)
        for b in range(len(edges) - 1):
            for a in range(int(edges[b]), int(edges[b + 1]), per_chunk):
                e = min(a + per_chunk, int(edges[b + 1]))
                d = ds[a + m:e + m] - ds[a:e]
                d2 = d * d
                sums[li, b, 0:2] += d2.sum(axis=(0, 1))
                if fourth:
                    sums[li, b, 2:4] += (d2 * d2).sum(axis=(0, 1))
                sums[li, b, 4] += (e - a) * n
        if nbins:
            tot = sums[li].sum(axis=0)
            rms = np.sqrt(tot[0:2] / tot[4])
            lo, hi = float(pdf_edges[0]), float(pdf_edges[-1])
            w = (hi - lo) / nbins
            for a in range(0, no, per_chunk):
                e = min(a + per_chunk, no)
                d = ds[a + m:e + m] - ds[a:e]
                for c in range(2):
                    if not rms[c] > 0:
                        continue
                    u = (d[..., c].ravel() / rms[c] - lo) / w
                    inside = (u >= 0) & (u < nbins)
                    outside[li, c] += u.size - np.count_nonzero(inside)
                    hist[li, :, c] += np.bincount(u[inside].astype(np.int64), minlength=nbins)[:nbins]
    out = {"sums": sums, "n_origins": n_orig}
    if nbins:
        out["hist"] = hist
        out["outside"] = outside
    return out


def pair_moments(ds: np.ndarray, origins: np.ndarray, pairs: Sequence[np.ndarray],
                 lags: np.ndarray, n_blocks: int) -> dict:
    """Per-block sums of the squared relative displacement of pairs in contact at the origin.

    ``origins``: indices into ``ds`` of the frames with contacts; ``pairs[o]``: [M,2] pairs of
    origin ``o``. Returns ``sums`` [n_lag, n_blocks, 3] (sum dx^2, dy^2, pair count) and
    ``n_origins`` [n_lag].
    """
    nf = ds.shape[0]
    origins = np.asarray(origins, dtype=np.int64)
    nl = len(lags)
    sums = np.zeros((nl, n_blocks, 3))
    n_orig = np.zeros(nl, np.int64)
    for li, m in enumerate(lags):
        m = int(m)
        usable = np.flatnonzero(origins + m <= nf - 1)
        n_orig[li] = usable.size
        if usable.size == 0:
            continue
        edges = block_edges(usable.size, n_blocks)
        for b in range(len(edges) - 1):
            for o in usable[edges[b]:edges[b + 1]]:
                p = pairs[o]
                if p.shape[0] == 0:
                    continue
                k = origins[o]
                i, j = p[:, 0], p[:, 1]
                rel = (ds[k + m, j] - ds[k, j]) - (ds[k + m, i] - ds[k, i])
                sums[li, b, 0:2] += np.einsum("ij,ij->j", rel, rel)
                sums[li, b, 2] += p.shape[0]
    return {"sums": sums, "n_origins": n_orig}
