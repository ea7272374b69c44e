"""Does the box-scale u_x(y) mode that the homogeneity check flags persist? A phase test.

    .venv/bin/python benchmarks/band_persistence.py TRAJECTORY.h5 [--window 0.5] [--parts 10]

The homogeneity check (harness.observables.homogeneity) flags a window when the lowest
across-flow mode ``a_1`` of the mean non-affine velocity u_x(y) holds more of the profile's
energy than a flow with velocities independent of height would give. A correlated homogeneous
flow also has energetic low modes, but their phase (where the fast layer sits) wanders; a band
keeps it. For each window of the steady state this prints the index, the band amplitude
2|a_1| (gdot D), and the Rayleigh test of the phases of ``a_1`` over ``--parts`` equal parts of
the window (R = |mean exp(i phi)|, p the probability of an R this large for random phases, Zar's
approximation); and over the whole steady state, parts of window / parts strain each.
"""
from __future__ import annotations

import argparse
import math

import numpy as np


def rayleigh_p(n: int, r: float) -> float:
    """P(R >= r) for n uniform random phases (Zar 1999, eq. 27.4)."""
    nr = n * r
    return float(min(1.0, math.exp(math.sqrt(1 + 4 * n + 4 * (n * n - nr * nr)) - (1 + 2 * n))))


def main(argv=None) -> int:
    from harness.observables.frames import mean_diameter
    from harness.observables.homogeneity import profile_modes
    from harness.observables.nonaffine import resolve_nonaffine
    from harness.trajectory import Trajectory

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trajectory")
    ap.add_argument("--window", type=float, default=0.5, help="strain per window")
    ap.add_argument("--parts", type=int, default=10, help="parts per window for the phase test")
    args = ap.parse_args(argv)
    with Trajectory(args.trajectory) as traj:
        na = resolve_nonaffine(None, traj, None)
        frames, strain, ds = na.frames, na.strain, na.displacement
        d = mean_diameter(traj)

        def mode(t0: float, t1: float) -> tuple[complex, float]:
            i0 = int(np.argmin(np.abs(strain - t0)))
            i1 = int(np.argmin(np.abs(strain - t1)))
            u = (ds[i1] - ds[i0]) / (strain[i1] - strain[i0])
            k = int(frames[i0])
            s = (np.asarray(traj.position(k)) / d) @ np.linalg.inv(traj.box[k] / d).T
            a = profile_modes(np.mod(s[:, 1], 1.0), u[:, 0], 8)
            p = np.abs(a) ** 2
            return complex(a[0]), float(p[0] / p.sum())

        part = args.window / args.parts
        phases = []
        t = float(strain[0])
        print(f"{args.trajectory}: steady state from strain {t:.3g} to {float(strain[-1]):.3g}")
        while t + args.window <= float(strain[-1]) + 1e-9:
            a, index = mode(t, t + args.window)
            ph = np.array([np.angle(mode(t + j * part, t + (j + 1) * part)[0])
                           for j in range(args.parts)])
            phases.extend(ph.tolist())
            r = float(np.abs(np.mean(np.exp(1j * ph))))
            print(f"  window {t:.2f}-{t + args.window:.2f}: index {index:.2f}, amplitude "
                  f"{2 * abs(a):.2f} gdot D, phase coherence R = {r:.2f} (p = "
                  f"{rayleigh_p(args.parts, r):.2g})")
            t += args.window
        if phases:
            r = float(np.abs(np.mean(np.exp(1j * np.asarray(phases)))))
            print(f"  whole steady state: {len(phases)} parts of {part:g} strain, R = {r:.2f} "
                  f"(p = {rayleigh_p(len(phases), r):.2g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
