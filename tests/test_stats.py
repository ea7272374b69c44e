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


# ------------------------------------------------- error bars from the measured correlation time
def _ratio(values: np.ndarray, stderrs: np.ndarray) -> float:
    """sd of the values over replicas / rms of the claimed errors (1 when the errors are right)."""
    return float(np.std(values, ddof=1) / np.sqrt(np.nanmean(np.asarray(stderrs, float) ** 2)))


def _se(est: Estimate) -> float:
    return np.nan if est.stderr is None else est.stderr


def test_auto_error_of_a_mean_matches_the_scatter_where_eight_blocks_do_not():
    """AR(1) with tau_int = 200 samples, 2000 samples per replica (10 tau_int, about the
    demo's solid fraction): the fixed eight blocks (250 samples, 1.25 tau_int) claim errors
    1.5x too small (measured sd/rms(se) = 1.53); the error from the measured correlation time
    (Sokal window) is within 0.7-1.4 (measured 1.26; the rest is the bias of tau_int from 10
    correlation times) and is computed for most replicas (87 %)."""
    from harness.stats import block_mean_auto

    rng = np.random.default_rng(17)
    tau = 200.0
    phi = (2 * tau - 1) / (2 * tau + 1)
    x = ar1(rng, 2000, phi, (300,))
    means = x.mean(axis=1)
    new = [block_mean_auto(r) for r in x]
    old = [block_mean(r, 8) for r in x]
    r_new = _ratio(means, [_se(e) for e in new])
    r_old = _ratio(means, [_se(e) for e in old])
    computed = np.mean([e.stderr is not None for e in new])
    print(f"sd/rms(se): automatic {r_new:.3f} ({computed:.0%} computed), 8 blocks {r_old:.3f}")
    assert 0.7 <= r_new <= 1.4
    assert r_old > 1.4
    assert computed >= 0.8
    tau_hat = np.mean([e.extra["tau_int"] for e in new])
    assert 120 <= tau_hat <= 280


def test_auto_error_with_a_slow_component():
    """Fast noise (tau_int = 2) plus a slow AR(1) component (tau_int = 150) with a quarter of the
    variance but most of the integrated variance, 3000 samples: sd/rms(se) within 0.7-1.4
    (measured 0.99; Sokal's window on the raw series alone stops on the fast part: 1.62; eight
    fixed blocks: 1.26)."""
    from harness.stats import block_mean_auto

    rng = np.random.default_rng(5)
    fast = ar1(rng, 3000, 3.0 / 5.0, (300,))
    slow = ar1(rng, 3000, 299.0 / 301.0, (300,))
    x = fast + 0.5 * slow
    means = x.mean(axis=1)
    new = [block_mean_auto(r) for r in x]
    r_new = _ratio(means, [_se(e) for e in new])
    r_old = _ratio(means, [_se(block_mean(r, 8)) for r in x])
    print(f"slow component: automatic {r_new:.3f}, 8 blocks {r_old:.3f}")
    assert 0.7 <= r_new <= 1.4


def test_auto_error_of_a_flatness_at_long_overlapping_windows():
    """Flatness of the increments of 20 Gaussian random walks over windows of 100 samples, 1200
    window origins: windows overlap over 100 origins. True value 0; the automatic error is
    within 0.7-1.4 of the scatter over replicas, and a window too long for 4 independent
    blocks gives no error with a reason."""
    from harness.stats import auto_jackknife, merge_blocks

    rng = np.random.default_rng(3)
    m, n, p = 100, 1200, 20

    def flat(t):
        return np.array([t[1] * t[2] / t[0] ** 2 / 3.0 - 1.0])

    values, errs = [], []
    for _ in range(150):
        w = np.cumsum(rng.normal(size=(n + m, p)), axis=0)
        d = w[m:] - w[:-m]
        rows = merge_blocks(np.stack([(d ** 2).sum(1), (d ** 4).sum(1), np.full(n, p)], 1), 256)
        th, se, ch = auto_jackknife(rows, flat, min_block=2 * m / (n / 256), unit_strain=0.01 * n / 256)
        values.append(th[0])
        errs.append(se[0])
    r = _ratio(np.array(values), np.array(errs))
    print(f"flatness at overlapping windows: sd/rms(se) = {r:.3f}")
    assert 0.7 <= r <= 1.4
    # a window of 400 samples: blocks of 800 > 1200 / 4
    th, se, ch = auto_jackknife(rows, flat, min_block=2 * 400 / (n / 256), unit_strain=0.01 * n / 256)
    assert np.isnan(se[0]) and "blocks < 4" in ch[0].reason and "strain" in ch[0].reason


def test_auto_error_estimate_value_is_the_pooled_value_and_json_names_the_method():
    from harness.stats import AUTO_BLOCKS, block_mean_auto

    rng = np.random.default_rng(1)
    x = ar1(rng, 2000, 0.95)
    strain = np.linspace(0.0, 2.0, 2000)
    est = block_mean_auto(x, strain=strain)
    assert est.value == pytest.approx(x.mean(), rel=1e-12, abs=1e-14)
    d = est.to_dict()
    assert d["error_method"] == AUTO_BLOCKS
    for key in ("n_blocks", "block_strain", "tau_int", "tau_int_strain", "sokal_window"):
        assert d[key] is not None, key
    assert d["block_strain"] == pytest.approx(2 * d["tau_int_strain"], rel=1e-9)


def test_integrated_autocorrelation_time_of_ar1():
    from harness.stats import integrated_autocorrelation_time

    rng = np.random.default_rng(2)
    tau = 50.0
    x = ar1(rng, 200_000, (2 * tau - 1) / (2 * tau + 1))
    t, M = integrated_autocorrelation_time(x)
    assert 0.9 * tau <= t <= 1.1 * tau and M >= 5 * 0.9 * tau
    t0, _ = integrated_autocorrelation_time(rng.normal(size=10_000))
    assert 0.4 <= t0 <= 0.6


def test_pooled_correlation_time_sees_a_slow_tail_one_short_run_cannot():
    """Runs like the demo's solid fraction: 325 samples, a fast part (tau_int 10, 70 % of the
    variance) and a slow one (tau_int 80): tau_int = 31, only 10 per run. One run's own error
    comes out short (sd/rms(se) measured 1.49 over 30 ensembles of 16 runs); with the
    correlation time pooled over each ensemble of 16 about its grand mean it is right (0.92),
    and the pooled tau_int finds the true 31 within 20 % (33.4)."""
    from harness.stats import block_mean_auto, pooled_stderrs

    rng = np.random.default_rng(11)
    n, k, n_ens = 325, 16, 30
    taus = {10.0: 0.7, 80.0: 0.3}
    means, own, pooled, tau_hat = [], [], [], []
    for _ in range(n_ens):
        x = sum(np.sqrt(w) * ar1(rng, n, (2 * t - 1) / (2 * t + 1), (k,)) for t, w in taus.items())
        ses, pt = pooled_stderrs(list(x))
        pooled += ses
        tau_hat.append(pt.tau_int)
        for r in x:
            means.append(r.mean())
            own.append(_se(block_mean_auto(r)))
    r_own, r_pooled = _ratio(means, own), _ratio(means, pooled)
    print(f"one run's own error {r_own:.3f}, pooled {r_pooled:.3f}, tau {np.mean(tau_hat):.1f}")
    assert r_own > 1.25
    assert 0.8 <= r_pooled <= 1.15
    assert 0.8 * 31 <= np.mean(tau_hat) <= 1.2 * 31


def test_pooled_correlation_time_needs_two_runs():
    from harness.stats import pooled_autocorrelation_time

    with pytest.raises(ValueError, match="at least 2 runs"):
        pooled_autocorrelation_time([np.arange(10.0)])
    pt = pooled_autocorrelation_time([np.ones(10), np.ones(12)])
    assert pt.tau_int == 0.5 and pt.variance == 0.0
