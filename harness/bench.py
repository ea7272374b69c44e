"""``harness bench``: speed of both engines on the same sheared packings, in one run.

Every number is measured side by side in the same process run (these machines are shared and
noisy: ratios measured together mean more than absolute timings). What is timed is the step
loop on a dense packing in steady shear under the sigma_yy servo (frictional, undamped,
non-affine displacement tracked), after a warm-up; the median of ``repeats`` chunks is quoted.

* reference engine: ns per particle-step for N in ``sizes``, exact and fast arithmetic, serial
  and threaded; memory per particle; first-call compile time (fresh cache, in a subprocess) and
  the cached start-up time;
* YADE on the same packing and plan at one N: ns per particle-step inside ``O.run``/``O.step``
  (its Python controller included, as in every run of the protocol), and the ratio: YADE runs
  and reference timings alternate (``yade_repeats`` pairs), each pair's ratio is taken within
  the pair, and the median of those ratios is quoted with their range (on a shared 2-vCPU
  machine one YADE run's time moved by up to 2.1x within an hour, docs/performance.md §5);
* ``--variants``: the cost of each physics option the engine can switch off (friction with
  rotation, damping, the servo, non-affine tracking), on the same packing.

Packings are made once (random loose packing compacted to P0 by the reference engine) and
kept under ``~/.cache/granulence-harness/bench/``.
"""
from __future__ import annotations

import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

import numpy as np

CACHE = Path(os.environ.get("HARNESS_BENCH_CACHE", Path.home() / ".cache" / "granulence-harness" / "bench"))
DENSITY, YOUNG, POISSON, MU, P0 = 1.0, 1.0e4, 0.5, 0.5, 10.0
D_MIN, D_MAX = 1.0, 3.0
SHEAR_RATE = 0.0158  # inertial number 1e-2 at these parameters
RATE_MAX = 0.02


def engine_params(**kw):
    from reference_engine.simulate import EngineParams

    m_min = DENSITY * math.pi * (0.5 * D_MIN) ** 2
    dt = 0.1 * math.sqrt(m_min / (YOUNG * 0.5 * D_MAX))
    base = dict(dt=dt, young=YOUNG, poisson=POISSON, friction_angle=math.atan(MU),
                lz=3.0 * (D_MAX + D_MIN / 2.0), skin=0.3)
    base.update(kw)
    return EngineParams(**base)


def dense_packing(n: int, seed: int = 1):
    """A compacted packing of n discs (cached on disk)."""
    from reference_engine.prepare import CompactionSpec, PackingSpec, compact, loose_packing
    from reference_engine.state import load_initial_state, save_initial_state

    path = CACHE / f"packing_{n}_{seed}.npz"
    if path.exists():
        return load_initial_state(path)
    state = compact(loose_packing(PackingSpec(n=n, d_min=D_MIN, d_max=D_MAX, seed=seed)), engine_params(),
                    CompactionSpec(pressure=P0, strain_rate_max=0.05))
    save_initial_state(path, state)
    return state


def sheared_packing(n: int):
    """The dense packing after a strain of 0.03 of servo shear (steady contacts), at rest."""
    from reference_engine.simulate import MODE_SHEAR, Simulation
    from reference_engine.state import load_initial_state, save_initial_state

    path = CACHE / f"sheared_{n}.npz"
    if path.exists():
        return load_initial_state(path)
    sim = Simulation(dense_packing(n), engine_params(), track_nonaffine=False)
    steps = int(0.03 / (SHEAR_RATE * sim.params.dt))
    sim.run(steps, mode=MODE_SHEAR, p0=P0, gain=1.0, rate_max=RATE_MAX, shear_rate=SHEAR_RATE)
    state = sim.to_initial_state({"presheared": 0.03})
    save_initial_state(path, state)
    return state


def _memory_bytes(sim) -> int:
    names = list(sim._STATE) + list(sim._SLOTS) + ["out_f", "out_t", "out_s", "row_ptr", "jinc_ptr",
                                                   "jinc", "radius", "mass", "inertia", "alt_i", "alt_j",
                                                   "alt_c", "alt_act", "alt_nold", "alt_fs", "alt_knks"]
    return int(sum(getattr(sim, k).nbytes for k in names))


def time_reference(n: int, *, variant: str = "exact", threads: int = 1, steps: int = 2000,
                   repeats: int = 3, mode: str = "servo", frictional: bool = True,
                   damping: float = 0.0, track: bool = True, rotation: bool = True,
                   thread_policy: str = "adaptive") -> dict:
    """Median ns per particle-step of the reference engine in steady shear. ``thread_policy``
    (threads > 1): 'adaptive' (each chunk on the flavour measured faster, the engine's default)
    or 'fixed' (always threaded); the row's ``threaded_fraction`` is the share of the timed
    steps that ran threaded."""
    from reference_engine.simulate import MODE_FIXED, MODE_SHEAR, Simulation

    p = engine_params(variant=variant, threads=threads, friction_angle=math.atan(MU) if frictional else 0.0,
                      rotation=rotation, thread_policy=thread_policy)
    sim = Simulation(sheared_packing(n), p, track_nonaffine=track)

    def chunk(k):
        if mode == "servo":
            sim.run(k, mode=MODE_SHEAR, damping=damping, p0=P0, gain=1.0, rate_max=RATE_MAX,
                    shear_rate=SHEAR_RATE)
        else:
            sim.run(k, mode=MODE_FIXED, damping=damping,
                    fixed_gradient=np.array([[0.0, SHEAR_RATE], [0.0, 0.0]]))

    chunk(max(50, steps // 10))  # compile (or load) and warm up
    chooser = sim.thread_chooser
    threaded_before = dict(chooser.steps_run) if chooser is not None else None
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        chunk(steps)
        times.append(time.perf_counter() - t0)
    if chooser is None:
        threaded_fraction = 1.0 if threads > 1 else 0.0
    else:
        ran = {k: chooser.steps_run[k] - threaded_before[k] for k in (True, False)}
        threaded_fraction = ran[True] / max(1, ran[True] + ran[False])
    ns = 1e9 * statistics.median(times) / (steps * n)
    return {"engine": "reference", "n": n, "variant": variant, "threads": threads,
            "thread_policy": thread_policy if threads > 1 else None,
            "threaded_fraction": threaded_fraction, "mode": mode,
            "frictional": frictional, "rotation": rotation, "damping": damping,
            "track_nonaffine": track, "steps": steps,
            "ns_per_particle_step": ns, "spread": (max(times) - min(times)) / statistics.median(times),
            "contacts_per_particle": sim.n_contacts / n, "memory_bytes_per_particle": _memory_bytes(sim) / n}


def time_yade(n: int, steps: int = 2000) -> dict:
    """YADE's ns per particle-step on the same sheared packing and plan."""
    from harness.caseio import parse_case
    from harness.engines.yade import run_yade
    from harness.run_plan import MaterialPlan, PhasePlan, RunPlan
    from reference_engine.state import save_initial_state

    state = sheared_packing(n)
    work = Path(tempfile.mkdtemp(prefix="harness_bench_yade_"))
    init = work / "initial_state.npz"
    save_initial_state(init, state)
    p = engine_params()
    text = (f"name: bench_{n}\ntier: ci\nengines: [yade]\n"
            f"packing: {{kind: generated, n_particles: {n}, seed: 1}}\n"
            f"material: {{density: {DENSITY}, young: {YOUNG}, poisson: {POISSON}, friction_coefficient: {MU}}}\n"
            f"protocol: {{pressure: {P0}, preparation: {{strain_rate_max: 0.05}}, shear: {{shear_rate: "
            f"{SHEAR_RATE}, strain: 1.0, strain_rate_max: {RATE_MAX}}}}}\n"
            "numerics: {dt_factor: 0.1, output: {frame_steps: 1000000}}\n")
    loaded = parse_case(text, "bench.yaml")
    plan = RunPlan(case=loaded.case.name, case_hash=loaded.hash, dt=p.dt,
                   material=MaterialPlan(DENSITY, 1.0, YOUNG, POISSON, math.atan(MU)),
                   phases=(PhasePlan("shear", steps, steps, 0.0, P0, RATE_MAX, 1.0, SHEAR_RATE, "servo"),),
                   contacts_every=1000000, skin=p.skin, verlet_dist=0.25 * D_MIN, lz=p.lz)
    t0 = time.perf_counter()
    try:
        info = run_yade(loaded, plan, init, work / "run")
        wall = time.perf_counter() - t0
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {"engine": "yade", "n": n, "threads": 1, "mode": "servo", "steps": steps,
            "ns_per_particle_step": info.ns_per_particle_step, "wall_time_s": wall,
            "engine_version": info.engine_version}


def startup_times() -> dict:
    """Cold compile (fresh numba cache) and cached start-up, each in a fresh interpreter."""
    code = ("import time,sys; t=time.perf_counter(); from harness.bench import time_reference; "
            "r=time_reference(200, steps=10, repeats=1); print(time.perf_counter()-t)")
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold_compile_s", "cached_start_s"):
            t = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
            if t.returncode != 0:
                raise RuntimeError(t.stderr.strip().splitlines()[-1])
            out[label] = float(t.stdout.strip().splitlines()[-1])
    return out


VARIANTS = [
    ("full physics (friction, rotation, servo, non-affine tracking)", {}),
    ("no non-affine tracking", {"track": False}),
    ("fixed volume (no servo)", {"mode": "fixed"}),
    ("damping 0.2 (Cundall)", {"damping": 0.2}),
    ("no rotation (friction, torques not integrated)", {"rotation": False}),
    ("frictionless (no tangential history, no rotation)", {"frictional": False}),
]


def paired_ratios(time_slow, time_fast, repeats: int, on_pair=None) -> tuple[list, list, list]:
    """``repeats`` pairs of timings, ``time_slow()`` then ``time_fast()`` (each returning a row
    with ``ns_per_particle_step``), alternating, so that each pair shares the machine's load of
    its moment. ``on_pair(slow_row, fast_row, ratio)`` is called after each pair. Returns (slow
    rows, fast rows, each pair's ratio slow / fast)."""
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, not {repeats}")
    slow, fast, ratios = [], [], []
    for _ in range(repeats):
        slow.append(time_slow())
        fast.append(time_fast())
        ratios.append(slow[-1]["ns_per_particle_step"] / fast[-1]["ns_per_particle_step"])
        if on_pair is not None:
            on_pair(slow[-1], fast[-1], ratios[-1])
    return slow, fast, ratios


def _median_row(rows: list) -> dict:
    """The first row with the median ``ns_per_particle_step`` of ``rows`` and their count."""
    median = statistics.median(r["ns_per_particle_step"] for r in rows)
    return dict(rows[0], ns_per_particle_step=median, runs=len(rows))


def run_bench(sizes=(1000, 4000, 16000, 64000), threads=(1, 2), steps: Optional[int] = None,
              yade: bool = True, variants: bool = False, yade_n: int = 4000,
              yade_repeats: int = 3, log=print) -> dict:
    rows = []
    for n in sizes:
        k = steps or max(200, int(4e6 / n))
        for variant in ("exact", "fast"):
            for th in threads:
                row = time_reference(n, variant=variant, threads=th, steps=k)
                rows.append(row)
                share = (f" ({100 * row['threaded_fraction']:.0f} % of steps threaded)"
                         if th > 1 else "")
                log(f"reference N={n:6d} {variant:5s} threads={th}: "
                    f"{row['ns_per_particle_step']:7.1f} ns/particle-step{share}")
    from harness.models import BENCH_SCHEMA

    result = {"schema": BENCH_SCHEMA, "rows": rows, "machine": machine()}
    if yade:
        k = steps or max(200, int(4e6 / yade_n))

        def pair_line(y_row, ref_row, ratio):
            log(f"YADE      N={yade_n:6d} exact threads=1: {y_row['ns_per_particle_step']:7.1f} "
                f"ns/particle-step (reference {ref_row['ns_per_particle_step']:.1f}: ratio "
                f"{ratio:.1f})")

        ys, refs, ratios = paired_ratios(lambda: time_yade(yade_n, steps=k),
                                         lambda: time_reference(yade_n, steps=k), yade_repeats,
                                         on_pair=pair_line)
        y = _median_row(ys)
        y["ratio_to_reference"] = statistics.median(ratios)
        y["ratio_min"], y["ratio_max"] = min(ratios), max(ratios)
        result["yade"] = y
        result["reference_same_run"] = _median_row(refs)
        log(f"YADE ratio to the reference: median {y['ratio_to_reference']:.1f} of {len(ratios)} "
            f"pairs (range {min(ratios):.1f} to {max(ratios):.1f})")
    if variants:
        n = 4000 if 4000 in sizes else sizes[0]
        base = None
        result["variants"] = []
        for label, kw in VARIANTS:
            row = time_reference(n, steps=steps or 1000, **kw)
            base = base or row["ns_per_particle_step"]
            row["label"] = label
            row["relative_to_full"] = row["ns_per_particle_step"] / base
            result["variants"].append(row)
            log(f"variant N={n}: {label:55s} {row['ns_per_particle_step']:6.1f} ns ({row['relative_to_full']:.2f}x)")
    result["startup"] = startup_times()
    log(f"start-up: cold compile {result['startup']['cold_compile_s']:.1f} s, "
        f"cached {result['startup']['cached_start_s']:.1f} s")
    return result


def machine() -> dict:
    import platform

    return {"platform": platform.platform(), "python": platform.python_version(),
            "cpus": os.cpu_count(), "processor": platform.processor() or platform.machine()}


def format_rows(result: dict) -> str:
    lines = ["engine     N       variant threads  ns/particle-step  contacts/N  bytes/particle"]
    for r in result["rows"]:
        lines.append(f"reference  {r['n']:<7d} {r['variant']:7s} {r['threads']:<7d}  {r['ns_per_particle_step']:16.1f}"
                     f"  {r['contacts_per_particle']:10.2f}  {r['memory_bytes_per_particle']:14.0f}")
    if "yade" in result:
        y = result["yade"]
        lines.append(f"yade       {y['n']:<7d} exact   1        {y['ns_per_particle_step']:16.1f}"
                     f"  (ratio to reference {y['ratio_to_reference']:.1f})")
    return "\n".join(lines)


def bench_cli(args) -> int:
    from harness.atomic import write_json_atomic
    from harness.models import checked

    sizes = tuple(args.sizes) if args.sizes else (1000, 4000, 16000, 64000)
    threads = tuple(args.threads) if args.threads else (1, 2)
    if args.yade_repeats < 1:
        print(f"harness bench: --yade-repeats must be >= 1, not {args.yade_repeats}",
              file=sys.stderr)
        return 2
    result = run_bench(sizes, threads, args.steps, yade=not args.no_yade, variants=args.variants,
                       yade_repeats=args.yade_repeats)
    print(format_rows(result))
    if getattr(args, "roofline", False):
        from harness.roofline import format_roofline, roofline

        n = 4000 if 4000 in sizes else sizes[0]
        result["roofline"] = roofline(n, result["rows"])
        print(format_roofline(result["roofline"]))
    if args.json:
        from harness.tables import bench_table, write_csv

        write_json_atomic(args.json, checked(result, "bench", args.json))
        csv = write_csv(Path(args.json).with_suffix(".csv"), bench_table(result))
        print(f"written: {args.json} (and {csv})")
    return 0
