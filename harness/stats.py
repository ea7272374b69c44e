"""Statistics shared by the observables: block jackknife errors, MSER, lags, power-law fits.

Error model (every scalar of ``summary.json``). The steady-state samples (frames, contact frames,
time origins of a window) are cut into ``n_blocks`` contiguous blocks of equal count, i.e. blocks
over strain. Each block contributes *sums* (sufficient statistics: sum of x, of x^2, counts,
...); the estimate is a function of the pooled sums, and its standard error is the delete-one-
block jackknife::

    theta_-b = f(T - S_b),   se^2 = (n_b - 1)/n_b * sum_b (theta_-b - mean(theta_-b))^2

For a plain mean with blocks of equal size this is exactly the classical block-averaging error
``std(block means)/sqrt(n_b)``; for ratios (flatness) and fits (exponents) it is the standard
generalisation. The estimate itself is ``f(T)`` (not bias-corrected). The error has
``n_b - 1`` degrees of freedom: a 95 % interval is ``value +- t_{0.975, n_b-1} * stderr``
(:func:`ci95`), wider than ``1.96 stderr`` when there are few blocks. The error is honest when a
block is much longer than the correlation time of the series; ``tests/test_stats.py`` measures
the coverage on AR(1) replicas.

Steady state (:func:`mser`): MSER-5 (White 1997; Franklin & White 2008) — batch the series in
means of 5 and truncate the first ``d`` batches where ``d`` minimises
``sum_{j>d} (Z_j - mean_{j>d} Z)^2 / (n - d)^2`` over ``d <= n/2``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import numpy as np

JACKKNIFE = "delete-one-block jackknife over contiguous blocks in strain"


@dataclass(frozen=True)
class Estimate:
    """A scalar with its block-jackknife standard error.

    ``value``/``stderr`` are None when the scalar cannot be computed; ``reason`` then says why.
    ``block_strain`` is the strain spanned by one block (None when unknown).
    """

    value: Optional[float]
    stderr: Optional[float]
    n_blocks: int = 0
    n_samples: int = 0
    block_strain: Optional[float] = None
    method: str = JACKKNIFE
    reason: Optional[str] = None
    extra: dict = field(default_factory=dict)

    @property
    def dof(self) -> int:
        return max(0, self.n_blocks - 1)

    @property
    def ok(self) -> bool:
        return self.value is not None

    @staticmethod
    def missing(reason: str, **extra) -> "Estimate":
        return Estimate(None, None, reason=reason, extra=dict(extra))

    def ci95(self) -> Optional[tuple[float, float]]:
        return ci95(self)

    def to_dict(self) -> dict:
        """JSON form: value, stderr, and how the error was obtained (or a reason)."""
        d: dict = {"value": _finite_or_none(self.value), "stderr": _finite_or_none(self.stderr)}
        if self.value is None or d["value"] is None:
            d["value"] = None
            d["stderr"] = None
            d["reason"] = self.reason or "not computable"
        else:
            if d["stderr"] is None:
                d["stderr_reason"] = self.reason or "standard error not computable"
            d["error_method"] = self.method
            d["n_blocks"] = int(self.n_blocks)
            d["dof"] = int(self.dof)
            d["n_samples"] = int(self.n_samples)
            d["block_strain"] = _finite_or_none(self.block_strain)
            ci = ci95(self)
            d["ci95"] = None if ci is None else [float(ci[0]), float(ci[1])]
        for k, v in self.extra.items():
            d[k] = v
        return d


def _finite_or_none(x) -> Optional[float]:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def t_quantile(p: float, dof: int) -> float:
    """Student t quantile (scipy)."""
    from scipy.stats import t

    return float(t.ppf(p, dof))


def ci95(est: Estimate) -> Optional[tuple[float, float]]:
    """95 % interval ``value +- t_{0.975, dof} stderr``; None without a value or error."""
    if est.value is None or est.stderr is None or est.dof < 1:
        return None
    h = t_quantile(0.975, est.dof) * est.stderr
    return est.value - h, est.value + h


# ------------------------------------------------------------------------------------- blocks
def block_edges(n: int, n_blocks: int) -> np.ndarray:
    """Offsets ``[n_blocks+1]`` of contiguous blocks of (nearly) equal count over ``n`` samples."""
    n_blocks = int(max(1, min(n_blocks, n))) if n > 0 else 1
    return np.round(np.linspace(0, n, n_blocks + 1)).astype(np.int64)


def block_index(n: int, n_blocks: int) -> np.ndarray:
    """Block number of each of ``n`` samples (contiguous, equal count)."""
    edges = block_edges(n, n_blocks)
    out = np.empty(n, np.int64)
    for b in range(edges.size - 1):
        out[edges[b]:edges[b + 1]] = b
    return out


def block_sums(values: np.ndarray, n_blocks: int) -> np.ndarray:
    """Sums over contiguous blocks along axis 0: ``[n_blocks, ...]``."""
    values = np.asarray(values, dtype=np.float64)
    edges = block_edges(values.shape[0], n_blocks)
    return np.add.reduceat(values, edges[:-1], axis=0) if values.shape[0] else values[:0]


def jackknife(sums: np.ndarray, func: Callable[[np.ndarray], np.ndarray]
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Delete-one-block jackknife of ``func(pooled sums)``.

    ``sums``: ``[n_blocks, ...]`` per-block sufficient statistics. ``func`` maps pooled sums (same
    trailing shape) to an array of estimates (any shape). Returns (estimate, stderr, replicates);
    stderr is NaN with fewer than 2 blocks; replicates that are not finite make the stderr NaN.
    """
    sums = np.asarray(sums, dtype=np.float64)
    total = sums.sum(axis=0)
    theta = np.asarray(func(total), dtype=np.float64)
    nb = sums.shape[0]
    if nb < 2:
        return theta, np.full_like(theta, np.nan), np.empty((0,) + theta.shape)
    reps = np.stack([np.asarray(func(total - sums[b]), dtype=np.float64) for b in range(nb)])
    mean = reps.mean(axis=0)
    with np.errstate(invalid="ignore"):
        se = np.sqrt((nb - 1) / nb * np.sum((reps - mean) ** 2, axis=0))
    return theta, se, reps


def block_mean(x: Sequence[float], n_blocks: int, *, strain: Optional[np.ndarray] = None
               ) -> Estimate:
    """Mean of a steady-state series with its block-jackknife error.

    ``strain`` (same length) only serves to report the strain spanned by one block.
    """
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)] if strain is None else x
    if strain is not None:
        good = np.isfinite(x)
        x, strain = x[good], np.asarray(strain, dtype=np.float64)[good]
    n = x.size
    if n == 0:
        return Estimate.missing("no samples")
    nb = int(min(n_blocks, n))
    edges = block_edges(n, nb)
    sums = np.stack([np.add.reduceat(x, edges[:-1]), np.diff(edges).astype(np.float64)], axis=1)
    theta, se, _ = jackknife(sums, lambda t: t[0] / t[1])
    return Estimate(float(theta), None if not np.isfinite(se) else float(se), n_blocks=nb,
                    n_samples=n, block_strain=_block_strain(strain, nb),
                    reason=None if nb >= 2 else "fewer than 2 blocks: no standard error")


def _block_strain(strain: Optional[np.ndarray], nb: int) -> Optional[float]:
    if strain is None or len(strain) < 2 or nb < 1:
        return None
    return float((strain[-1] - strain[0]) * len(strain) / (len(strain) - 1) / nb)


def estimate_from_jackknife(theta: float, se: float, *, n_blocks: int, n_samples: int,
                            block_strain: Optional[float], extra: Optional[dict] = None,
                            method: str = JACKKNIFE) -> Estimate:
    """An :class:`Estimate` from jackknife output (non-finite values become missing)."""
    if not np.isfinite(theta):
        return Estimate.missing("estimate is not finite", **(extra or {}))
    return Estimate(float(theta), float(se) if np.isfinite(se) else None, n_blocks=n_blocks,
                    n_samples=n_samples, block_strain=block_strain, method=method,
                    reason=None if np.isfinite(se) else "standard error not computable",
                    extra=dict(extra or {}))


# --------------------------------------------------------------------------------------- MSER
@dataclass(frozen=True)
class MSERResult:
    """MSER truncation: drop the first ``index`` samples (``index = batch * d``)."""

    index: int
    batch: int
    statistic: np.ndarray      # MSER statistic for d = 0..len-1 (batches)
    at_limit: bool             # the minimum sits at the largest truncation allowed


def mser(series: Sequence[float], batch: int = 5, max_fraction: float = 0.5) -> MSERResult:
    """MSER-``batch`` truncation point of ``series`` (see the module docstring)."""
    y = np.asarray(series, dtype=np.float64)
    nbat = y.size // batch
    if nbat < 2:
        return MSERResult(0, batch, np.zeros(0), False)
    z = y[: nbat * batch].reshape(nbat, batch).mean(axis=1)
    scale = max(float(np.max(np.abs(z))), np.finfo(float).tiny)
    if float(np.ptp(z)) <= 1e-12 * scale:       # constant up to round-off: nothing to truncate
        return MSERResult(0, batch, np.zeros(nbat), False)
    dmax = max(0, int(math.floor(max_fraction * nbat)))
    # suffix sums give every truncation in O(n)
    rz = z[::-1]
    cnt = np.arange(1, nbat + 1, dtype=np.float64)
    s1 = np.cumsum(rz)[::-1]
    s2 = np.cumsum(rz * rz)[::-1]
    n_left = cnt[::-1]
    ss = s2 - s1 * s1 / n_left
    stat = ss / n_left ** 2
    d = int(np.argmin(stat[: dmax + 1]))
    return MSERResult(d * batch, batch, stat, at_limit=(d == dmax and dmax > 0))


# --------------------------------------------------------------------------------------- lags
def log_spaced_lags(tau_min: float, tau_max: float, n: int, interval: float,
                    max_lag: Optional[int] = None) -> np.ndarray:
    """Whole-frame lags ``m >= 1`` near ``n`` log-spaced windows in [tau_min, tau_max] (unique)."""
    if interval <= 0 or tau_max <= 0:
        return np.zeros(0, np.int64)
    lo = max(tau_min, interval)
    hi = max(tau_max, lo)
    taus = np.geomspace(lo, hi, max(int(n), 1)) if n > 1 else np.array([lo])
    lags = np.unique(np.maximum(1, np.round(taus / interval)).astype(np.int64))
    if max_lag is not None:
        lags = lags[lags <= max_lag]
    return lags


def nearest_lag(tau: float, lags: np.ndarray, interval: float) -> Optional[int]:
    """The lag in ``lags`` nearest to ``tau`` in log scale (None if ``lags`` is empty)."""
    if len(lags) == 0:
        return None
    lt = np.log(np.asarray(lags) * interval)
    return int(lags[int(np.argmin(np.abs(lt - math.log(tau))))])


# ---------------------------------------------------------------------------------------- fits
def loglog_slope(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares slope of log y against log x (NaN with fewer than 2 usable points)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    good = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if np.count_nonzero(good) < 2:
        return float("nan")
    lx, ly = np.log(x[good]), np.log(y[good])
    lx = lx - lx.mean()
    den = float(np.dot(lx, lx))
    if den == 0.0:
        return float("nan")
    return float(np.dot(lx, ly - ly.mean()) / den)
