"""Two threads against one, on an idle machine and with a busy loop on the other cores.

    .venv/bin/python benchmarks/bench_thread_policy.py [--n 4000] [--steps 1000] [--repeats 5]

For each condition (idle; then one busy-loop process per core beyond the first, started by
this script and killed at the end) it times (``--repeats`` rounds, medians) the reference
engine's exact flavour in steady shear (as ``harness.bench.time_reference``) on one thread and
on two threads with the adaptive policy interleaved chunk by chunk, then on two threads always
threaded (``thread_policy='fixed'``). The adaptive policy is the engine's default
(``reference_engine/threads.py``: each chunk on the flavour measured faster).
It prints ns per particle-step, the ratio to one thread in the same condition (below 1: two
threads faster) and the share of steps the adaptive policy ran threaded. The machine must be
otherwise idle for the numbers to mean what they say.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

BUSY = "while True:\n    pass\n"


CONFIGS = (("1 thread", {"threads": 1}),
           ("2 threads, fixed", {"threads": 2, "thread_policy": "fixed"}),
           ("2 threads, adaptive", {"threads": 2, "thread_policy": "adaptive"}))


def _rows(n: int, steps: int, repeats: int) -> list[dict]:
    """The three runs interleaved: one chunk of each in turn, ``repeats`` rounds, medians."""
    import statistics

    from harness.bench import P0, RATE_MAX, SHEAR_RATE, engine_params, sheared_packing
    from reference_engine.simulate import MODE_SHEAR, Simulation

    state = sheared_packing(n)
    sims = [Simulation(state, engine_params(**kw), track_nonaffine=True) for _, kw in CONFIGS]

    def chunk(sim, k):
        sim.run(k, mode=MODE_SHEAR, p0=P0, gain=1.0, rate_max=RATE_MAX, shear_rate=SHEAR_RATE)

    for sim in sims:
        chunk(sim, 2 * steps)                  # compile or load, warm up, first timings
    before = [dict(s.thread_chooser.steps_run) if s.thread_chooser else None for s in sims]
    times: list[list[float]] = [[] for _ in sims]
    # one thread and adaptive interleaved; the fixed two threads after them, on their own: its
    # OpenMP workers keep spinning for a while after each parallel region, which would slow
    # whichever run came next
    for group in ((0, 2), (1,)):
        for _ in range(repeats):
            for k in group:
                t0 = time.perf_counter()
                chunk(sims[k], steps)
                times[k].append(time.perf_counter() - t0)
    out = []
    for (label, kw), sim, t, b in zip(CONFIGS, sims, times, before):
        if sim.thread_chooser is None:
            share = 1.0 if kw["threads"] > 1 else 0.0
        else:
            ran = {f: sim.thread_chooser.steps_run[f] - b[f] for f in (True, False)}
            share = ran[True] / max(1, ran[True] + ran[False])
        out.append({"label": label, "threads": kw["threads"], "threaded_fraction": share,
                    "ns_per_particle_step": 1e9 * statistics.median(t) / (steps * n)})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")
    cores = os.cpu_count() or 2
    print(f"N = {args.n}, {args.steps} steps x {args.repeats} (median), {cores} cores")
    print("| condition | run | ns per particle-step | ratio to 1 thread | steps threaded |")
    print("|---|---|---|---|---|")
    for condition in ("idle", f"busy loop on {cores - 1} other core(s)"):
        busy = []
        if condition != "idle":
            busy = [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(cores - 1)]
            time.sleep(1.0)
        try:
            rows = _rows(args.n, args.steps, args.repeats)
        finally:
            for p in busy:
                p.kill()
                p.wait()
        one = rows[0]["ns_per_particle_step"]
        for r in rows:
            share = "-" if r["threads"] == 1 else f"{100 * r['threaded_fraction']:.0f} %"
            print(f"| {condition} | {r['label']} | {r['ns_per_particle_step']:.1f} | "
                  f"{r['ns_per_particle_step'] / one:.2f} | {share} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
