"""``python -m harness.observables reconstruction-error TRAJ [--all-frames]``

Prints (JSON) the error of the frame reconstruction of the non-affine displacement against the
stored per-step sum of a trajectory that has ``nonaffine_displacement`` (reference engine), by
default over the shear-phase frames (:func:`harness.observables.reconstruction_error`).
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Optional

import numpy as np


def main(argv: Optional[list] = None) -> int:
    from harness.observables import reconstruction_error
    from harness.observables.frames import SHEAR
    from harness.trajectory import Trajectory

    ap = argparse.ArgumentParser(prog="python -m harness.observables",
                                 description=__doc__.strip().splitlines()[2])
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("reconstruction-error", help="frame reconstruction against the stored sum")
    p.add_argument("trajectory")
    p.add_argument("--all-frames", action="store_true", help="every frame, not only the shear phase")
    args = ap.parse_args(argv)
    with Trajectory(args.trajectory) as traj:
        if not traj.has("nonaffine_displacement"):
            print(f"{args.trajectory}: no stored nonaffine_displacement", file=sys.stderr)
            return 2
        frames = None if args.all_frames else np.flatnonzero(traj.phase == SHEAR)
        rep = reconstruction_error(traj, frames)
    rep["rms_error_per_interval"] = [float(v) for v in rep["rms_error_per_interval"]]
    print(json.dumps(rep, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
