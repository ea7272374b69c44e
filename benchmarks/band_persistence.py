"""Does the box-scale u_x(y) mode that the homogeneity check sees persist? Its phase test, printed.

    .venv/bin/python benchmarks/band_persistence.py TRAJECTORY.h5 [--window 0.5] [--parts 10]

The homogeneity check (harness.observables.homogeneity) measures per window of the steady state
the share of the mean u_x(y) profile's energy in its lowest across-flow mode ``a_1`` and tests
whether that mode keeps its place: Rayleigh's test of the phases of ``a_1`` over ``--parts``
equal parts of the window. A correlated homogeneous flow has an energetic lowest mode whose
phase wanders; a band keeps it. This prints, per window, the index, the band amplitude
``2 |a_1|`` (gdot D), R and p, and the verdict; then R and p over all the parts of the steady
state. Other window lengths than the summary's 0.5 strain answer "is it a band over longer or
shorter stretches?".
"""
from __future__ import annotations

import argparse


def main(argv=None) -> int:
    from harness.observables import Homogeneity
    from harness.trajectory import Trajectory

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trajectory")
    ap.add_argument("--window", type=float, default=0.5, help="strain per window")
    ap.add_argument("--parts", type=int, default=10, help="parts per window for the phase test")
    args = ap.parse_args(argv)
    with Trajectory(args.trajectory) as traj:
        # the steady state detected from the run, as the summary does without a case setting
        h = Homogeneity(window=args.window, parts=args.parts).compute(traj)
    if h.reason:
        print(f"{args.trajectory}: {h.reason}")
        return 1
    print(f"{args.trajectory}: {h.index.size} windows of {args.window:g} strain, threshold "
          f"{h.threshold:.3f}")
    for (a, b), i, amp, r, p, en, fl in zip(h.windows, h.index, h.amplitude, h.phase_coherence,
                                            h.phase_p, h.energetic, h.flagged):
        verdict = "localized" if fl else ("moving box-scale mode" if en else "homogeneous")
        print(f"  window {a:.2f}-{b:.2f}: index {i:.2f}, amplitude {amp:.2f} gdot D, phase "
              f"coherence R = {r:.2f} (p = {p:.2g}): {verdict}")
    r, p, n = h.phase_coherence_all
    if n:
        print(f"  whole steady state: {n} parts, R = {r:.2f} (p = {p:.2g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
