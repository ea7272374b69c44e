"""harness.stats: honest block errors (coverage on correlated replicas), MSER, lags, fits."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from harness.stats import (Estimate, block_edges, block_mean, ci95, jackknife, log_spaced_lags,
                           loglog_slope, mser, nearest_lag, t_quantile)

N_REPLICAS = 200


def ar1(rng, n, phi, size=()):
    """Stationary AR(1) with unit marginal variance (started from the stationary law)."""
    e = rng.normal(size=size + (n,)) * np.sqrt(1 - phi * phi)
    e[..., 0] = rng.normal(size=size)
    return lfilter([1.0], [1.0, -phi], e, axis=-1)


def test_block_mean_coverage_on_ar1_replicas():
    """200 AR(1) replicas (phi = 0.9, integrated correlation time 19 samples), 8 blocks of
    1000 samples: the t-interval value +- t_{0.975,7} stderr covers the true mean 0 in about
    95 % of them. Binomial sd of the coverage for 200 replicas is 1.5 %: band [0.90, 0.99]."""
    rng = np.random.default_rng(20020806)
    x = ar1(rng, 8000, 0.9, (N_REPLICAS,))
    hits = 0
    for r in range(N_REPLICAS):
        est = block_mean(x[r], 8)
        lo, hi = ci95(est)
        hits += lo <= 0.0 <= hi
    coverage = hits / N_REPLICAS
    print(f"block-mean 95% coverage over {N_REPLICAS} AR(1) replicas: {coverage:.3f}")
    assert 0.90 <= coverage <= 0.99


def test_block_mean_coverage_fails_with_too_short_blocks():
    """The same check can fail: with blocks shorter than the correlation time (phi = 0.99,
    2 tau_int = 199 samples, 200 blocks of 40 samples) the interval under-covers badly
    (measured 0.645)."""
    rng = np.random.default_rng(7)
    x = ar1(rng, 8000, 0.99, (N_REPLICAS,))
    hits = 0
    for r in range(N_REPLICAS):
        lo, hi = ci95(block_mean(x[r], 200))
        hits += lo <= 0.0 <= hi
    coverage = hits / N_REPLICAS
    print(f"coverage with too-short blocks: {coverage:.3f}")
    assert coverage < 0.85


def test_jackknife_coverage_of_flatness_on_correlated_gaussian_replicas():
    """A nonlinear statistic: the flatness <x^4>/<x^2>^2 - 3 of a Gaussian AR(1) series is 0.
    Its block-jackknife 95 % interval covers 0 in about 95 % of 200 replicas."""
    rng = np.random.default_rng(11)
    x = ar1(rng, 16000, 0.8, (N_REPLICAS,))
    hits = 0
    for r in range(N_REPLICAS):
        e = block_edges(x.shape[1], 8)
        sums = np.stack([[np.sum(x[r, a:b] ** 2), np.sum(x[r, a:b] ** 4), b - a]
                         for a, b in zip(e[:-1], e[1:])])
        f, se, _ = jackknife(sums, lambda t: t[1] * t[2] / t[0] ** 2 - 3.0)
        h = t_quantile(0.975, 7) * se
        hits += abs(float(f)) <= h
    coverage = hits / N_REPLICAS
    print(f"flatness jackknife 95% coverage: {coverage:.3f}")
    assert 0.90 <= coverage <= 0.99


def test_jackknife_of_a_mean_is_classical_block_averaging():
    rng = np.random.default_rng(3)
    x = rng.normal(size=800)
    est = block_mean(x, 8)
    means = x.reshape(8, 100).mean(axis=1)
    assert est.value == pytest.approx(x.mean(), rel=1e-12)
    assert est.stderr == pytest.approx(means.std(ddof=1) / np.sqrt(8), rel=1e-10)
    assert est.n_blocks == 8 and est.dof == 7 and est.n_samples == 800


def test_estimate_json_form_has_no_nan():
    d = Estimate.missing("run too short").to_dict()
    assert d["value"] is None and d["stderr"] is None and d["reason"] == "run too short"
    d = block_mean([1.0, 2.0, np.nan, 3.0, 4.0], 2).to_dict()
    assert d["value"] == pytest.approx(2.5) and d["ci95"][0] < 2.5 < d["ci95"][1]


def test_mser_finds_the_end_of_a_transient():
    """Mean 3 for 300 samples then 0, unit noise: MSER-5 removes the transient (to one batch)
    and loses at most 5 % of the stationary part (measured: truncation at 325)."""
    rng = np.random.default_rng(5)
    y = rng.normal(size=3000)
    y[:300] += 3.0
    r = mser(y)
    assert 295 <= r.index <= 300 + 135 and not r.at_limit


def test_mser_keeps_a_stationary_series_and_flags_a_trend():
    rng = np.random.default_rng(6)
    assert mser(rng.normal(size=2000)).index < 200
    assert mser(np.full(100, 0.8)).index == 0          # constant: nothing to truncate
    assert mser(np.linspace(0, 1, 1000) + 0.01 * rng.normal(size=1000)).at_limit


def test_log_spaced_lags():
    lags = log_spaced_lags(0.001, 1.0, 20, 0.001)
    assert lags[0] == 1 and lags[-1] == 1000
    assert np.all(np.diff(lags) > 0) and lags.dtype.kind == "i"
    assert 15 <= lags.size <= 20        # rounding to whole frames merges the shortest windows
    assert np.all(log_spaced_lags(0.001, 1.0, 20, 0.001, max_lag=100) <= 100)
    assert nearest_lag(0.2, lags, 0.001) in lags


def test_loglog_slope_exact_for_a_power_law():
    x = np.geomspace(1e-3, 1, 13)
    assert loglog_slope(x, 7.0 * x ** 0.9) == pytest.approx(0.9, abs=1e-12)
    assert np.isnan(loglog_slope(x[:1], x[:1]))
