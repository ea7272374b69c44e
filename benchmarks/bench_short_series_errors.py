"""How long must a steady state be for one run to measure the error of its own mean?

    .venv/bin/python benchmarks/bench_short_series_errors.py [--replicas 600] [--seed 1]

The standard error of a steady-state mean (``harness.stats.block_mean_auto``: the jackknife
influence series, its integrated autocorrelation time tau_int from Sokal's window over
Flyvbjerg-Petersen blockings, independent blocks of 2 tau_int, no error with fewer than 4) is
checked on Gaussian series with a known correlation: AR(1) with tau_int = tau, and a mixture of
a fast (tau 15 samples, 60 % of the variance) and a slow AR(1) (80 samples) like the solid
fraction of the demo case (its 290 steady frames give tau_int ~ 42 frames). For series lengths
n from 5 to 50 tau_int it prints, over ``--replicas`` fresh series, the share that get an error
and sd(mean over replicas) / rms(claimed se) of those: 1 when the error is right.
"""
from __future__ import annotations

import argparse

import numpy as np


def ar1(rng: np.random.Generator, n: int, tau: float) -> np.ndarray:
    """Unit-variance AR(1) with exp(-1/tau) per sample (tau_int ~ tau for tau >> 1), stationary
    from its first sample."""
    a = np.exp(-1.0 / tau)
    e = rng.normal(size=n) * np.sqrt(1 - a * a)
    x = np.empty(n)
    x[0] = rng.normal()
    for i in range(1, n):
        x[i] = a * x[i - 1] + e[i]
    return x


def main(argv=None) -> int:
    from harness.stats import block_mean_auto

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replicas", type=int, default=600)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    models = {"AR(1), tau 40": ((1.0, 40.0),),
              "mixture 0.6 x tau 15 + 0.4 x tau 80 (tau_int 41)": ((0.6, 15.0), (0.4, 80.0))}
    print("model | n / tau_int | runs with an error | sd of the mean / rms claimed se")
    for name, parts in models.items():
        tau_int = sum(w * t for w, t in parts)
        for ratio in (5, 7, 10, 15, 25, 50):
            n = int(round(ratio * tau_int))
            means, ses = [], []
            all_means = []
            for _ in range(args.replicas):
                x = sum(np.sqrt(w) * ar1(rng, n, t) for w, t in parts)
                est = block_mean_auto(x, strain=np.arange(n, dtype=float))
                all_means.append(float(x.mean()))
                if est.stderr is not None:
                    means.append(float(x.mean()))
                    ses.append(est.stderr)
            sd = float(np.std(all_means, ddof=1))
            r = sd / float(np.sqrt(np.mean(np.square(ses)))) if ses else float("nan")
            print(f"{name} | {ratio} | {len(ses)}/{args.replicas} | {r:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
