"""Is the error of a heavy-tailed flatness right? Synthetic bursts with a known law.

    .venv/bin/python benchmarks/bench_flatness_errors.py [--runs 400] [--seed 3]

One synthetic run is 39 bursts (seeds_slow's count) of 1000 particle velocities each: Student's
t with 5 degrees of freedom times a burst amplitude exp(s z), z an AR(1) over the bursts
(correlation 0.5 from one burst to the next). Its flatness is the pooled m4/m2^2 - 3, with the
project's error (``harness.stats.auto_jackknife`` over the bursts, as the one-step flatness of
the observables). For two amplitude spreads s it prints the mean flatness, sd across runs /
rms(claimed se) over all runs (1 when the error is right), and the 5 %, 50 % and 95 % points
of that ratio over independent groups of 16 runs (the size of the committed seed ensembles).
"""
from __future__ import annotations

import argparse

import numpy as np


def one_run(rng: np.random.Generator, spread: float, n_bursts: int = 39, n_particles: int = 1000,
            rho: float = 0.5) -> tuple[float, float]:
    from harness.stats import auto_jackknife

    z = np.empty(n_bursts)
    z[0] = rng.normal()
    for i in range(1, n_bursts):
        z[i] = rho * z[i - 1] + np.sqrt(1 - rho * rho) * rng.normal()
    sums = np.empty((n_bursts, 3))
    for b in range(n_bursts):
        v = np.exp(spread * z[b]) * rng.standard_t(5, size=n_particles)
        sums[b] = (np.sum(v * v), np.sum(v ** 4), n_particles)
    theta, se, _ = auto_jackknife(sums, lambda t: np.array([t[1] / t[2] / (t[0] / t[2]) ** 2 - 3.0]))
    return float(theta[0]), float(se[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=400)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    print("| amplitude spread s | mean flatness | sd / rms se, all runs | 16-run groups: 5 % / 50 % / 95 % |")
    print("|---|---|---|---|")
    for spread in (0.3, 0.8):
        vals, ses = np.array([one_run(rng, spread) for _ in range(args.runs)]).T
        ok = np.isfinite(ses)
        vals, ses = vals[ok], ses[ok]
        ratio = vals.std(ddof=1) / np.sqrt(np.mean(ses ** 2))
        groups = [vals[k:k + 16].std(ddof=1) / np.sqrt(np.mean(ses[k:k + 16] ** 2))
                  for k in range(0, vals.size - 15, 16)]
        q = np.percentile(groups, [5, 50, 95])
        print(f"| {spread} | {vals.mean():.1f} | {ratio:.2f} ({ok.sum()} runs) | "
              f"{q[0]:.2f} / {q[1]:.2f} / {q[2]:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
