"""Two threads against one, on an idle machine and with a busy loop on the other cores.

    .venv/bin/python benchmarks/bench_thread_policy.py [--n 4000] [--steps 1000] [--repeats 5]

For each condition (idle; then one busy-loop process per core beyond the first, started by
this script and killed at the end) it times, side by side in one run, the reference engine's
exact flavour in steady shear (``harness.bench.time_reference``) on one thread, on two threads
always threaded (``thread_policy='fixed'``) and on two threads with the engine's default
adaptive policy (``reference_engine/threads.py``: each chunk on the flavour measured faster).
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


def _rows(n: int, steps: int, repeats: int) -> list[dict]:
    from harness.bench import time_reference

    out = []
    for label, kw in (("1 thread", {"threads": 1}),
                      ("2 threads, fixed", {"threads": 2, "thread_policy": "fixed"}),
                      ("2 threads, adaptive", {"threads": 2, "thread_policy": "adaptive"})):
        row = time_reference(n, steps=steps, repeats=repeats, **kw)
        row["label"] = label
        out.append(row)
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
