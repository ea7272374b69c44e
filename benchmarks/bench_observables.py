"""Speed and memory of the whole observable analysis on a paper-sized synthetic trajectory.

    .venv/bin/python benchmarks/bench_observables.py [--n 4000] [--frames 2000]
        [--contacts-every 10] [--file /tmp/bench_observables_4000x2000.h5] [--stored]
    .venv/bin/python benchmarks/bench_observables.py --spectrum-bias [--n 4000]

The trajectory (generated once, in a child process, and kept at ``--file``) is a dense jittered
hexagonal packing of polydisperse discs (D in [0.5, 1.5] mean diameters) sheared to strain 2
through four cell flips, with Laplace non-affine increments, random one-step fluctuating
velocities and, every ``--contacts-every`` frames, the ~2N contacts of the initial neighbour
list. Positions and velocities are in every frame. Contacts every 10th frame is what a case
would ask for: pair dispersion uses contact frames only as window starts (200 of them give
~1.6 million pair windows per lag), and Z converges with a few hundred snapshots; storing them
in every frame would multiply the file size by ~2 for no statistical gain.
``--stored`` also writes the optional per-step fields (reference-engine trajectories); without it
the file is like a YADE one and the non-affine displacement is reconstructed from the frames.

Reported: wall time of ``harness.summary.analyse_trajectory`` (the whole analysis a summary
runs), per stage, and the peak resident memory (``ru_maxrss``) of the analysing process; beta of
every spectrum field (the one-step velocities are uncorrelated: 0 expected).
``--spectrum-bias``: beta of ``harness.observables.spectrum`` on known fields at the discs of the
same packing (uncorrelated: 0; band-limited power laws: 1.0 and 1.24; a k^-1.24 that goes on
past the disc spacing), with and without the lowest mode.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def generate(path: Path, n: int, frames: int, contacts_every: int, stored: bool) -> None:
    from scipy.spatial import cKDTree

    from harness.observables.synthetic import contacts_from_pairs, write_synthetic

    rng = np.random.default_rng(2002)
    a = 1.08                                            # lattice spacing in D: phi ~ 0.8
    nx = int(round(math.sqrt(n / (math.sqrt(3) / 2))))
    ny = int(math.ceil(n / nx))
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    s0 = np.stack([(i + 0.5 * (j % 2)).ravel() / nx, j.ravel() / ny], axis=1)[:n]
    s0 = np.mod(s0 + rng.uniform(-0.2, 0.2, s0.shape) * [1 / nx, 1 / ny], 1.0)
    radius = rng.uniform(0.25, 0.75, n)
    radius *= 0.5 / radius.mean()
    l0, h0 = nx * a, ny * a * math.sqrt(3) / 2
    x0 = s0 * [l0, h0]
    tree = cKDTree(x0, boxsize=[l0, h0])
    pairs = np.array(sorted(tree.query_pairs(1.15 * a)))
    interval = 2.0 / (frames - 1)

    def increments(k):
        return 0.02 * rng.laplace(size=(n, 2))

    def fluct(k, x, cell):
        return rng.normal(size=(n, 2))

    def contacts(k, x, cell):
        return contacts_from_pairs(pairs) if k % contacts_every == 0 else None

    t0 = time.perf_counter()
    write_synthetic(path, radius=radius, s0=s0, l0=l0, h0=h0, n_frames=frames, interval=interval,
                    increments=increments, fluctuation=fluct, contacts=contacts,
                    store_optional=stored, steps_per_frame=1000)
    print(f"generated {path} ({path.stat().st_size / 2**20:.0f} MiB, {pairs.shape[0]} contacts "
          f"per contact frame) in {time.perf_counter() - t0:.1f} s", flush=True)


def spectrum_bias(n: int = 4000, frames: int = 24, seed: int = 7) -> dict:
    """beta measured on known fields, the disc velocities of a jittered dense packing (the one of
    ``generate``) in a cell sheared through a flip: uncorrelated velocities (beta = 0), Gaussian
    power-law fields band-limited to the fit window (beta = 1.0, 1.24) and a field whose k^-1.24
    goes on past the window to k = 1 (power below the disc spacing: not removable)."""
    import tempfile

    from harness.observables import VelocitySpectrum
    from harness.observables.synthetic import jittered_packing, power_law_field, write_synthetic
    from harness.trajectory import Trajectory

    rng = np.random.default_rng(seed)
    radius, s0, l0, h0 = jittered_packing(rng, n)
    fields = {"white (beta 0)": lambda k, x, c: rng.normal(size=x.shape),
              "beta 1.0": lambda k, x, c: power_law_field(rng, x, c, 1.0),
              "beta 1.24": lambda k, x, c: power_law_field(rng, x, c, 1.24),
              "beta 1.24 to k = 1": lambda k, x, c: power_law_field(rng, x, c, 1.24, k_max=1.0)}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, fl in fields.items():
            path = write_synthetic(Path(tmp) / "f.h5", radius=radius, s0=s0, l0=l0, h0=h0,
                                   n_frames=frames, interval=0.05, tilt0=0.2, fluctuation=fl)
            t0 = time.perf_counter()
            with Trajectory(path) as traj:
                vs = VelocitySpectrum(steady=0.0).compute(traj)
            dt = time.perf_counter() - t0
            row = {"seconds": round(dt, 2), "frames": frames}
            for var, d in vs.variants["step"].items():
                for key in ("along", "across", "along_x", "along_y", "across_x", "across_y"):
                    e = d[key]
                    row[f"{var}/{key}"] = (None if e.value is None else round(e.value, 4),
                                           None if e.stderr is None else round(e.stderr, 4))
            out[name] = row
            path.unlink()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--contacts-every", type=int, default=10)
    ap.add_argument("--stored", action="store_true", help="also store the optional per-step fields")
    ap.add_argument("--file", type=Path, default=None)
    ap.add_argument("--generate-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--spectrum-bias", action="store_true",
                    help="only the spectrum's bias on known fields (N = --n discs, 24 frames)")
    args = ap.parse_args()
    if args.spectrum_bias:
        for name, row in spectrum_bias(args.n).items():
            print(f"{name:20s} {row['seconds']:6.2f} s for {row['frames']} frames")
            for var in ("with_lowest_mode", "without_lowest_mode"):
                print("   " + var + ": " + ", ".join(
                    f"{k.split('/')[1]} {v[0]} +- {v[1]}" for k, v in row.items() if k.startswith(var)))
        return 0
    path = args.file or Path(f"/tmp/bench_observables_{args.n}x{args.frames}"
                             f"{'_stored' if args.stored else ''}.h5")
    if args.generate_only:
        generate(path, args.n, args.frames, args.contacts_every, args.stored)
        return 0
    if not path.exists():
        cmd = [sys.executable, __file__, "--generate-only", "--n", str(args.n), "--frames",
               str(args.frames), "--contacts-every", str(args.contacts_every), "--file", str(path)]
        if args.stored:
            cmd.append("--stored")
        subprocess.run(cmd, check=True)

    from harness.case import Analysis
    from harness.summary import _clean, analyse_trajectory
    from harness.trajectory import Trajectory

    settings = Analysis(steady_state_strain=0.2, tau_max=1.0, n_tau=20, n_blocks=8)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    timings: dict = {}
    t0 = time.perf_counter()
    with Trajectory(path) as traj:
        out = analyse_trajectory(traj, settings, timings=timings)
        nf, n = traj.n_frames, traj.n_particles
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    o = out["observables"]
    print(f"trajectory: {n} discs, {nf} frames, {path.stat().st_size / 2**20:.0f} MiB, "
          f"non-affine source {out['analysis']['nonaffine_source']}")
    print(f"whole analysis: {wall:.1f} s wall; peak RSS {rss / 1024:.0f} MiB "
          f"(before the analysis: {rss0 / 1024:.0f} MiB)")
    for k, v in timings.items():
        print(f"  {k:24s} {v:7.2f} s")
    for k in ("solid_fraction", "coordination", "flatness_short", "flatness_long",
              "spectral_exponent", "diffusion_exponent", "diffusion_exponent_single", "homogeneity"):
        print(f"  {k:26s} {o[k]['value']} +- {o[k]['stderr']}")
    # the benchmark's one-step velocities are uncorrelated: beta = 0 of every field and variant
    for lab, per in o["spectral_exponent"]["variants"].items():
        if "reason" in per:
            print(f"  spectrum {lab}: {per['reason']}")
            continue
        for var, d in per.items():
            print(f"  spectrum {lab:9s} {var:20s} along {d['along']['value']} +- "
                  f"{d['along']['stderr']}, across {d['across']['value']} +- {d['across']['stderr']}")
    json.dumps(_clean(out), allow_nan=False)
    print(json.dumps({"wall_s": round(wall, 2), "peak_rss_mib": round(rss / 1024, 1),
                      "n": n, "frames": nf, "cpu_count": os.cpu_count()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
