"""Cost of the bursts (harness.engines.reference._burst) on the reference engine's run.

    .venv/bin/python benchmarks/bench_bursts.py [--n 4000] [--frame-steps 2778] [--every 20]
        [--repeats 3]

On a sheared packing of the kernel benchmark (benchmarks/bench_engine_kernels.py: N discs,
mu = 0.5, sigma_yy servo) it times, interleaved so that the load of a shared machine hits both
alike, one frame interval of ``--frame-steps`` steps run as the adapter runs a frame without a
burst (one compiled call), and the same interval with a burst in front (the burst lags of
``harness.run_plan.burst_lags``: 18 compiled calls, the increments, the HDF5 append into a real
trajectory writer), and reports the medians and the cost of the bursts as a share of the run when
one frame in ``--every`` is a burst origin (paper_4000: 2778 steps per frame, every 20th frame).
The dynamics are the same steps either way (tests/test_bursts.py checks the frames bitwise).

    .venv/bin/python benchmarks/bench_bursts.py --add-bursts SRC.h5 DST.h5

copies a trajectory (e.g. the one benchmarks/bench_observables.py generates) and adds bursts to
it (:func:`add_bursts`), so that ``bench_observables.py --file DST.h5`` times the analysis with
them.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))


def add_bursts(src: Path, dst: Path, lags: tuple[int, ...] = tuple(range(1, 10)), seed: int = 0) -> None:
    """Copy the trajectory ``src`` to ``dst`` with a /bursts group of Laplace increments after
    every contact frame (lags below the synthetic files' 10 steps per frame), for timing the
    analysis: benchmarks/bench_observables.py's 4000 x 2000 file has 200 contact frames, 200 x 9
    = 1800 records of [N,2], the volume of paper_4000's ~110 bursts x 18 lags."""
    import shutil

    import h5py

    shutil.copyfile(src, dst)
    rng = np.random.default_rng(seed)
    with h5py.File(dst, "r+") as f:
        if "bursts" in f:
            del f["bursts"]
        steps = f["connectivity/contacts/step"][...]
        times = f["connectivity/contacts/time"][...]
        n = f["particles/discs/radius"].shape[0]
        bu = f.create_group("bursts")
        bu.create_dataset("lags", data=np.asarray(lags, np.int64))
        bu.create_dataset("origin_step", data=steps.astype(np.int64))
        bu.create_dataset("origin_time", data=times.astype(np.float64))
        ds = bu.create_dataset("nonaffine_increment", shape=(steps.size, len(lags), n, 2),
                               dtype=np.float32, chunks=(1, len(lags), n, 2))
        for b in range(steps.size):
            ds[b] = (0.003 * np.sqrt(np.asarray(lags))[:, None, None]
                     * rng.laplace(size=(len(lags), n, 2))).astype(np.float32)


def main(argv=None) -> int:
    if argv is None and len(sys.argv) == 4 and sys.argv[1] == "--add-bursts":
        add_bursts(Path(sys.argv[2]), Path(sys.argv[3]))
        return 0
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--frame-steps", type=int, default=2778)
    ap.add_argument("--every", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)

    import bench_engine_kernels as bk
    import reference_engine
    from harness.engines.reference import _burst
    from harness.run_plan import PhasePlan, burst_lags
    from harness.trajectory import TrajectoryWriter

    eng = bk.load_engine("reference_engine")
    st = bk.packing(eng, args.n)
    sim = eng.simulate.Simulation(st, bk.base_params(eng), track_nonaffine=True)
    sim.run(500, mode=eng.simulate.MODE_SHEAR, damping=0.1, **bk.SHEAR)   # compile, start shearing
    lags = burst_lags(args.frame_steps)
    phase = PhasePlan("shear", 10 ** 12, args.frame_steps, 0.0, bk.SHEAR["p0"], bk.SHEAR["rate_max"],
                      bk.SHEAR["gain"], bk.SHEAR["shear_rate"])

    class _Plan:   # what _burst reads from a RunPlan: the lags, and one phase for every step
        burst_lags = lags
        phases = (phase,)

        @staticmethod
        def phase_at(step: int):
            return phase

    with tempfile.TemporaryDirectory() as tmp:
        w = TrajectoryWriter(Path(tmp) / "t.h5", n_particles=sim.n, radius=sim.radius, mass=sim.mass,
                             inertia=sim.inertia, case_text="", case_hash="0", engine="bench",
                             engine_version=reference_engine.__version__, dt=sim.params.dt,
                             burst_lags=lags)
        from harness.engines import reference as ref_adapter

        plain, burst = [], []
        for r in range(args.repeats + 1):
            t0 = time.perf_counter()
            ref_adapter.run_phase_steps(sim, phase, args.frame_steps)
            t1 = time.perf_counter()
            _burst(sim, _Plan, w)
            ref_adapter.run_phase_steps(sim, phase, args.frame_steps - lags[-1])
            t2 = time.perf_counter()
            if r:   # the first pair warms the burst path up (HDF5, small-chunk specialisations)
                plain.append(t1 - t0)
                burst.append(t2 - t1)
        w.close()
    a, b = statistics.median(plain), statistics.median(burst)
    share = (b - a) / (args.every * a)
    print(f"N = {args.n}, {args.frame_steps} steps per frame, {len(lags)} burst lags {lags[:6]}..{lags[-1]}")
    print(f"frame without burst: median {a:.3f} s  {[round(x, 3) for x in plain]}")
    print(f"frame with burst:    median {b:.3f} s  {[round(x, 3) for x in burst]}")
    print(f"burst overhead per origin: {b - a:+.4f} s = {100 * (b - a) / a:+.2f} % of its frame; "
          f"one origin every {args.every} frames: {100 * share:+.3f} % of the run (medians)")
    lo = (min(burst) - min(plain)) / (args.every * min(plain))
    print(f"same from the fastest of each: {min(burst) - min(plain):+.4f} s per origin, "
          f"{100 * lo:+.3f} % of the run")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
