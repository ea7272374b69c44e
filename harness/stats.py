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

Block length from the data (:func:`auto_jackknife`, what the summaries use). A fixed number of
blocks is wrong whenever a block is not much longer than the series' correlation time (or than
the window of a windowed statistic, whose time origins overlap). So every estimate keeps its
sums per frame, or per fine block of window origins (FINE_BLOCKS), and:

1. the delete-one-sample replicates ``theta_-j`` give the influence series of the estimate
   (its linearisation: ratios and fits included);
2. its integrated autocorrelation time ``tau_int`` is Sokal's automatic-window estimate (stop at
   the first ``M >= 5 tau(M)``, Wolff's 2004 correction of the mean-subtraction bias), taken as
   the largest over copies averaged in blocks of 1, 2, 4, ... samples (Flyvbjerg-Petersen
   blocking; a slow component with a small share of the variance but most of the integrated
   variance is otherwise cut off by the window);
3. ``se^2 = 2 tau_int x`` (the jackknife variance of uncorrelated samples), the Gamma method
   of Wolff applied to the jackknife linearisation;
4. an independent block spans ``max(2 tau_int, 2 x longest window)``; with fewer than
   MIN_BLOCKS such blocks in the steady state there is no standard error: ``stderr`` is None and
   ``stderr_reason`` says why (the value is still given).

The JSON of such an estimate names the method (``error_method``) and carries ``n_blocks``
(independent blocks), ``block_strain``, ``tau_int`` (samples), ``tau_int_strain``,
``sokal_window``, ``min_block_strain``. Coverage on AR(1) with tau_int = 200 samples over 10
tau_int, on a slow component and on overlapping windows: ``tests/test_stats.py``; on fractional
Brownian motion: ``benchmarks/bench_fbm_errors.py``.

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
        d: dict = {"value": finite_or_none(self.value), "stderr": finite_or_none(self.stderr)}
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
            d["block_strain"] = finite_or_none(self.block_strain)
            ci = ci95(self)
            d["ci95"] = None if ci is None else [float(ci[0]), float(ci[1])]
        for k, v in self.extra.items():
            d[k] = v
        return d

    def brief(self) -> dict:
        """value and stderr only (and the reason when there is no value): a component beside
        a headline in summary.json (e.g. alpha of x and y beside the x/y mean)."""
        d: dict = {"value": self.value, "stderr": self.stderr}
        if self.value is None:
            d["reason"] = self.reason
        return d


def finite_or_none(x) -> Optional[float]:
    """``float(x)``, or None for None, NaN and infinities (JSON has no NaN)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def scatter_over_claimed(values: Sequence[float], stderrs: Sequence[Optional[float]]
                         ) -> tuple[Optional[float], Optional[float], Optional[float]]:
    """(sd of ``values`` (ddof 1), rms of the claimed ``stderrs`` that are not None, sd / rms):
    the test of error bars over independent repetitions (about 1 when they are right). Each is
    None where undefined (fewer than 2 values, no standard error, a zero rms); callers set their
    own minimum count."""
    good = [x for x in stderrs if x is not None]
    sd = float(np.std(values, ddof=1)) if len(values) >= 2 else None
    rms = float(np.sqrt(np.mean(np.square(good)))) if good else None
    return sd, rms, (sd / rms if sd is not None and rms else None)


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


# ------------------------------------------------------------------- block length from the data
#: Error method of the estimates whose block length is chosen from the data.
AUTO_BLOCKS = ("jackknife influence of contiguous samples (frames or fine blocks of window "
               "origins) with their integrated autocorrelation time tau_int (Sokal's automatic "
               "window with Wolff's bias correction, the largest over blockings by 1, 2, 4, ...): se^2 = 2 tau_int var_jackknife; independent "
               "blocks of max(2 tau_int, 2 x longest window)")
#: Fewer independent blocks than this give no standard error (``stderr_reason`` says why).
MIN_BLOCKS = 4
#: Sokal's window constant: the sum of the autocorrelation stops at the first M >= c tau(M).
SOKAL_C = 5.0
#: Fine blocks the observables keep sums for (window origins), so that the correlation time of
#: each estimate can be measured after the pass.
FINE_BLOCKS = 256


def integrated_autocorrelation_time(x: Sequence[float], c: float = SOKAL_C
                                    ) -> tuple[float, int]:
    """Integrated autocorrelation time ``tau_int = 1/2 + sum_{t=1}^{M} rho(t)`` [samples].

    ``M``: Sokal's automatic window, the smallest ``M`` with ``M >= c tau_int(M)``; the mean-
    subtraction bias is corrected as in Wolff (2004), ``tau (1 + (2M + 1)/n)``. A constant or
    too short series gives (0.5, 0). Returns (tau_int, M). With ``tau_int = 1/2`` the samples are
    uncorrelated; the variance of the mean is ``2 tau_int var(x) / n``.
    """
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    n = x.size
    if n < 4:
        return 0.5, 0
    y = x - x.mean()
    var = float(np.dot(y, y)) / n
    if not var > 0:
        return 0.5, 0
    f = np.fft.rfft(y, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n] / n / var
    taus = 0.5 + np.cumsum(acf[1:])               # tau(M) for M = 1..n-1
    m = np.arange(1, n)
    hit = np.flatnonzero(m >= c * taus)
    M = int(m[hit[0]]) if hit.size else n - 1
    tau = float(taus[M - 1]) * (1.0 + (2 * M + 1) / n)
    return max(0.5, tau), M


#: Coarse-grained levels keep at least this many samples.
MIN_COARSE_SAMPLES = 32


def blocked_autocorrelation_time(x: Sequence[float]) -> tuple[float, int]:
    """``tau_int`` [samples of ``x``]: the largest Sokal estimate over coarse-grained copies.

    Sokal's window stops at the first ``M >= 5 tau(M)``: a slow component with a small share of
    the variance but most of the integrated variance is cut off there. Averaging ``x`` over
    ``b = 2, 4, 8, ...`` samples (Flyvbjerg-Petersen blocking, down to MIN_COARSE_SAMPLES
    samples) suppresses the fast part; the variance of the mean is the same at every level, so
    each level gives ``tau_x = b tau_y var(y) / var(x)``. Returns (tau_int, M in samples of x).
    """
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    best, best_m = integrated_autocorrelation_time(x)
    var = float(np.var(x))
    if not var > 0:
        return best, best_m
    b = 2
    while x.size // b >= MIN_COARSE_SAMPLES:
        k = x.size // b
        y = x[: k * b].reshape(k, b).mean(axis=1)
        ty, my = integrated_autocorrelation_time(y)
        t = b * ty * float(np.var(y)) / var
        if t > best:
            best, best_m = t, my * b
        b *= 2
    return max(0.5, best), best_m


@dataclass(frozen=True)
class BlockChoice:
    """How the error of one estimate was obtained (units: samples of the series given, i.e.
    frames or fine blocks; ``unit_strain`` converts to strain).

    ``n_blocks``: independent blocks of ``block = max(2 tau_int, min_block)`` samples in the
    series (at most ``max_blocks`` is *not* imposed: it is a count, not a choice)."""

    n_blocks: int
    block: float               # samples per independent block
    tau_int: float             # integrated autocorrelation time of the influence series
    window: int                # Sokal window M
    min_block: float           # lower bound from the longest window (2 x window)
    n_units: int               # samples of the series
    unit_strain: Optional[float]
    reason: Optional[str] = None

    def to_extra(self) -> dict:
        """The keys an estimate's JSON carries about its blocks."""
        s = self.unit_strain

        def strain(v: float) -> Optional[float]:
            return None if s is None else float(v * s)

        return {"tau_int": float(self.tau_int), "tau_int_strain": strain(self.tau_int),
                "sokal_window": int(self.window), "min_block_strain": strain(self.min_block),
                "sample_strain": s, "n_units": int(self.n_units),
                "block_rule": (f"independent block = max(2 tau_int, 2 x longest window); "
                               f"no error with fewer than {MIN_BLOCKS} blocks")}


def choose_blocks(influence: Sequence[float], *, min_block: float = 0.0,
                  unit_strain: Optional[float] = None, min_blocks: int = MIN_BLOCKS
                  ) -> BlockChoice:
    """Independent blocks of the series ``influence`` (one value per sample): block length
    ``L = max(2 tau_int, min_block, 1)`` samples, ``n_blocks = floor(n / L)``; fewer than
    ``min_blocks``: ``reason`` says why (no error then)."""
    u = np.asarray(influence, dtype=np.float64)
    n = int(u.size)
    tau, M = blocked_autocorrelation_time(u)
    L = max(2.0 * tau, float(min_block), 1.0)
    nb = int(math.floor(n / L)) if n else 0
    reason = None
    if nb < min_blocks:
        what = (f"2 tau_int, tau_int = {tau:.3g} samples" if 2 * tau >= min_block
                else "2 x the longest window")
        if unit_strain is None:
            span = f"{L:.3g} samples ({what}); the series has {n}"
        else:
            span = (f"{L * unit_strain:.3g} strain ({what}); the steady state spans "
                    f"{n * unit_strain:.3g} strain")
        reason = (f"standard error not computed: an independent block spans {span}: "
                  f"{nb} blocks < {min_blocks}")
    return BlockChoice(n_blocks=nb, block=L, tau_int=tau, window=M, min_block=float(min_block),
                       n_units=n, unit_strain=unit_strain, reason=reason)


def merge_blocks(sums: np.ndarray, n_blocks: int) -> np.ndarray:
    """``sums`` [n, ...] of contiguous samples merged into ``n_blocks`` contiguous groups."""
    sums = np.asarray(sums, dtype=np.float64)
    edges = block_edges(sums.shape[0], n_blocks)
    return np.add.reduceat(sums, edges[:-1], axis=0)


def influence_series(sums: np.ndarray, func: Callable[[np.ndarray], np.ndarray]
                     ) -> tuple[np.ndarray, np.ndarray]:
    """``theta(T - S_j)`` for every sample ``j`` of ``sums`` [n, ...]: (theta [K], reps [n, K]).

    ``theta(T) - theta(T - S_j)`` is the linearised contribution of sample ``j`` to the
    estimate; its correlation time sets the error."""
    sums = np.asarray(sums, dtype=np.float64)
    total = sums.sum(axis=0)
    theta = np.atleast_1d(np.asarray(func(total), dtype=np.float64)).ravel()
    reps = np.empty((sums.shape[0], theta.size))
    for j in range(sums.shape[0]):
        reps[j] = np.atleast_1d(np.asarray(func(total - sums[j]), dtype=np.float64)).ravel()
    return theta, reps


def auto_jackknife(sums: np.ndarray, func: Callable[[np.ndarray], np.ndarray], *,
                   min_block: float = 0.0, unit_strain: Optional[float] = None
                   ) -> tuple[np.ndarray, np.ndarray, list[BlockChoice]]:
    """Standard error of ``func(pooled sums)`` with the correlation time measured per component.

    ``sums`` [n, ...]: sufficient statistics of ``n`` contiguous, equally long samples (frames
    or fine blocks; zero-count rows removed by the caller); ``func`` as in :func:`jackknife`.
    The delete-one-sample jackknife replicates give the influence series ``u_j``; with its
    integrated autocorrelation time ``tau_int`` (Sokal window) the error is the jackknife
    variance of uncorrelated samples times ``2 tau_int`` (the Gamma method of Wolff 2004 applied
    to the jackknife linearisation, valid for ratios and fits). ``min_block`` [samples], e.g.
    twice the longest window, only decides whether enough independent blocks remain. The
    estimate is ``func(pooled sums)``, the same as with any blocking. Returns (theta [K],
    stderr [K] (NaN without MIN_BLOCKS independent blocks), choices [K])."""
    sums = np.asarray(sums, dtype=np.float64)
    n = sums.shape[0]
    if n < 2:
        theta = np.atleast_1d(np.asarray(func(sums.sum(axis=0)), dtype=np.float64)).ravel()
        ch = choose_blocks(np.zeros(n), min_block=min_block, unit_strain=unit_strain)
        return theta, np.full(theta.size, np.nan), [ch] * theta.size
    theta, reps = influence_series(sums, func)
    K = theta.size
    se = np.full(K, np.nan)
    choices: list[BlockChoice] = []
    for k in range(K):
        r = reps[:, k]
        if not np.all(np.isfinite(r)):
            ch = choose_blocks(np.zeros(n), min_block=min_block, unit_strain=unit_strain)
            choices.append(BlockChoice(**{**ch.__dict__, "reason": "standard error not computable: "
                                          "a jackknife replicate is not finite"}))
            continue
        if float(np.ptp(r)) <= 1e-10 * max(abs(float(theta[k])), np.finfo(float).tiny):
            # constant up to round-off (e.g. the solid fraction at fixed volume): the rounding
            # pattern has no meaningful correlation time; the error is round-off sized anyway
            ch = choose_blocks(np.zeros(n), min_block=min_block, unit_strain=unit_strain)
        else:
            ch = choose_blocks(r, min_block=min_block, unit_strain=unit_strain)
        choices.append(ch)
        if ch.reason is None:
            var_jk = (n - 1) / n * float(np.sum((r - r.mean()) ** 2))
            se[k] = math.sqrt(2.0 * ch.tau_int * var_jk)
    return theta, se, choices


def estimate_from_choice(theta: float, se: float, choice: BlockChoice, *, n_samples: int,
                         extra: Optional[dict] = None) -> Estimate:
    """An :class:`Estimate` from :func:`auto_jackknife` output (block keys in its JSON)."""
    ex = dict(extra or {})
    ex.update(choice.to_extra())
    if not np.isfinite(theta):
        return Estimate.missing("estimate is not finite", **(extra or {}))
    bstrain = None if choice.unit_strain is None else choice.block * choice.unit_strain
    ok = bool(np.isfinite(se)) and choice.reason is None
    return Estimate(float(theta), float(se) if ok else None, n_blocks=choice.n_blocks,
                    n_samples=n_samples, block_strain=bstrain, method=AUTO_BLOCKS,
                    reason=None if ok else (choice.reason or "standard error not computable"),
                    extra=ex)


def block_mean_auto(x: Sequence[float], *, strain: Optional[np.ndarray] = None) -> Estimate:
    """Mean of a steady-state series with its error from the measured correlation time."""
    x = np.asarray(x, dtype=np.float64)
    if strain is not None:
        good = np.isfinite(x)
        x, strain = x[good], np.asarray(strain, dtype=np.float64)[good]
    else:
        x = x[np.isfinite(x)]
    n = x.size
    if n == 0:
        return Estimate.missing("no samples")
    unit = None
    if strain is not None and n >= 2:
        unit = float((strain[-1] - strain[0]) / (n - 1))
    sums = np.stack([x, np.ones(n)], axis=1)
    theta, se, ch = auto_jackknife(sums, lambda t: t[0] / t[1], unit_strain=unit)
    return estimate_from_choice(float(theta[0]), float(se[0]), ch[0], n_samples=n)


def fine_unit_strain(n_origins: int, n_fine: int, interval: float) -> Optional[float]:
    """Strain spanned by one fine block of ``n_origins`` window origins one frame apart."""
    if n_fine < 1 or not interval > 0:
        return None
    return float(n_origins) / n_fine * float(interval)


# ------------------------------------------------------------ correlation time over an ensemble
#: Error method of :func:`pooled_stderrs`.
POOLED_TAU = ("integrated autocorrelation time pooled over the ensemble's runs: the "
              "autocovariance of every run about the ensemble's grand mean, summed over runs "
              "lag by lag, Sokal's automatic window and Wolff's bias correction on the total "
              "count; se_i^2 = 2 tau_int var / n_i")


@dataclass(frozen=True)
class PooledTau:
    """Correlation time of one observable from K runs of one case (samples of the series).

    ``tau_int`` [samples]; ``window`` (Sokal's M); ``variance`` about the grand mean; ``n_total``
    samples in all; ``n_runs``; ``autocorrelation`` at lags 0, 1, ... up to the shortest run."""

    tau_int: float
    window: int
    variance: float
    n_total: int
    n_runs: int
    autocorrelation: np.ndarray = field(default_factory=lambda: np.ones(1), repr=False)


def pooled_autocorrelation_time(series: Sequence[Sequence[float]], c: float = SOKAL_C
                                ) -> PooledTau:
    """``tau_int`` of an observable from replicas of one stationary process (runs of one case
    from different packings, sampled at one interval).

    One run's own estimate subtracts the run's own mean, which absorbs every component slower
    than a fraction of the run: a tail of the autocorrelation at lags comparable to the run is
    invisible to it, and its error comes out short. About the ensemble's grand mean the
    autocovariance keeps that tail; summed over runs lag by lag (each lag weighted by its pair
    count) it is as precise as one run K times longer, up to the shortest run. Sokal's window
    (the first ``M >= c tau(M)``) and Wolff's correction ``(1 + (2M + 1)/n_total)`` as in
    :func:`integrated_autocorrelation_time`. A quenched difference between runs (a property of
    each packing) raises the autocovariance at every lag, so it enters the error too, though
    only as far as the window reaches. Raises ValueError with fewer than 2 runs of 4 samples.
    """
    runs = [np.asarray(x, dtype=np.float64) for x in series]
    runs = [x[np.isfinite(x)] for x in runs]
    runs = [x for x in runs if x.size >= 4]
    if len(runs) < 2:
        raise ValueError(f"a pooled correlation time needs at least 2 runs with 4 samples or "
                         f"more (found {len(runs)})")
    n_total = int(sum(x.size for x in runs))
    grand = float(sum(float(x.sum()) for x in runs)) / n_total
    lmax = min(x.size for x in runs)
    cov = np.zeros(lmax)
    pairs = np.zeros(lmax)
    for x in runs:
        y = x - grand
        n = y.size
        f = np.fft.rfft(y, 2 * n)
        cov += np.fft.irfft(f * np.conj(f))[:lmax]
        pairs += n - np.arange(lmax)
    cov /= pairs
    var = float(cov[0])
    if not var > 0:
        return PooledTau(0.5, 0, 0.0, n_total, len(runs), np.ones(1))
    rho = cov / var
    taus = 0.5 + np.cumsum(rho[1:])
    m = np.arange(1, lmax)
    hit = np.flatnonzero(m >= c * taus)
    M = int(m[hit[0]]) if hit.size else lmax - 1
    tau = float(taus[M - 1]) * (1.0 + (2 * M + 1) / n_total)
    return PooledTau(max(0.5, tau), M, var, n_total, len(runs), rho)


def pooled_stderrs(series: Sequence[Sequence[float]], c: float = SOKAL_C
                   ) -> tuple[list[float], PooledTau]:
    """Each run's standard error of its mean with the ensemble's correlation time:
    ``se_i = sqrt(2 tau_int var / n_i)`` (:func:`pooled_autocorrelation_time`)."""
    pt = pooled_autocorrelation_time(series, c)
    ses = []
    for x in series:
        n = int(np.isfinite(np.asarray(x, dtype=np.float64)).sum())
        ses.append(math.sqrt(2.0 * pt.tau_int * pt.variance / n) if n else float("nan"))
    return ses, pt
