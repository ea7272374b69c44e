"""Speed and bitwise reproducibility of the reference engine's step loop on dense sheared packings.

    .venv/bin/python benchmarks/bench_engine_kernels.py [--n 1000 4000 16000 64000]
        [--save-ref DIR | --check DIR] [--time] [--baseline DIR] [--repeats 5]
        [--thread-policy adaptive|fixed]

Packings (``reference_engine.prepare.loose_packing`` + ``compact``: diameters uniform in [1, 3],
isotropic servo to P0 = 10, solid fraction ~0.80) are made once and kept in
``~/.cache/granulence-harness/bench/``. The protocol from a packing at rest is simple shear under
the sigma_yy servo (shear rate 0.0158, P0 = 10), frictional (mu = 0.5), non-affine tracking on:
2000 steps with Cundall damping 0.1, then 500 undamped.

``--save-ref DIR`` runs the protocol in every flavour (exact/fast x 1/2 threads) and saves the
final state (positions, velocities, spins, forces, torques, non-affine fields, cell, stress,
contacts with their full history) to ``DIR/ref_<N>_<flavour>.npz``. ``--check DIR`` runs it
again and compares bitwise (``np.array_equal``) with those files; the exact flavours are also
compared with each other (serial must equal threaded) and must match the exact serial reference.
Fast (fastmath) flavours are reported, not required to match: their bits may change with the
code the compiler sees.

``--time`` measures ns per particle-step of the compiled loop (``Simulation.wall_loop_s``) on
the sheared state the protocol ends in: per N and flavour, a warm-up chunk, then ``--repeats``
chunks of ``--work`` particle-steps each, the flavours interleaved so that the load of a shared
machine hits them alike; the median is reported. ``--baseline DIR`` also times a copy of the
engine found in ``DIR/reference_engine_base`` (the package renamed) in the same process and
interleaved with the current one, so before/after ratios are side by side.

The two-thread flavours run with the engine's default policy (``adaptive``: each chunk on the
serial or the threaded loop, whichever measured faster; the same bits). ``--thread-policy
fixed`` always runs them threaded: to time the threaded loop itself, and to check its bits over
every step.
"""
from __future__ import annotations

import argparse
import importlib
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CACHE = Path(os.path.expanduser("~")) / ".cache" / "granulence-harness" / "bench"
FLAVOURS = {"exact1": ("exact", 1), "exact2": ("exact", 2), "fast1": ("fast", 1), "fast2": ("fast", 2)}
SHEAR = dict(p0=10.0, gain=1.0, rate_max=0.02, shear_rate=0.0158)
E = 1e4


def base_params(eng):
    """Parameters of the benchmark (dt = 0.1 sqrt(m_min/(1.5 E)), m_min of the smallest disc)."""
    m_min = math.pi * 0.25
    dt = 0.1 * math.sqrt(m_min / (E * 1.5))
    return eng.simulate.EngineParams(dt=dt, young=E, poisson=0.5, friction_angle=math.atan(0.5),
                                     lz=10.5, skin=0.3)


def load_engine(name: str):
    eng = importlib.import_module(name)
    for sub in ("simulate", "prepare", "state", "kernels"):
        setattr(eng, sub, importlib.import_module(f"{name}.{sub}"))
    return eng


def packing(eng, n: int):
    path = CACHE / f"pack_{n}_seed1.npz"
    if not path.exists():
        from reference_engine.prepare import CompactionSpec, PackingSpec, compact, loose_packing
        t = time.perf_counter()
        params = base_params(eng)
        st = compact(loose_packing(PackingSpec(n=n, d_min=1, d_max=3, seed=1)), params,
                     CompactionSpec(pressure=10, strain_rate_max=0.05))
        eng.state.save_initial_state(path, st)
        print(f"# packing N={n}: {time.perf_counter() - t:.0f} s, {st.meta}", flush=True)
    return eng.state.load_initial_state(path)


#: thread_policy of the two-thread flavours (--thread-policy; engines before the policy ignore it)
THREAD_POLICY = "adaptive"


def with_flavour(params, flavour: str):
    variant, threads = FLAVOURS[flavour]
    kw = {**params.__dict__, "variant": variant, "threads": threads}
    if "thread_policy" in kw:
        kw["thread_policy"] = THREAD_POLICY
    return type(params)(**kw)


def protocol(eng, st, flavour: str):
    sim = eng.simulate.Simulation(st, with_flavour(base_params(eng), flavour), track_nonaffine=True)
    sim.run(2000, mode=eng.simulate.MODE_SHEAR, damping=0.1, **SHEAR)
    sim.run(500, mode=eng.simulate.MODE_SHEAR, damping=0.0, **SHEAR)
    return sim


def final_state(sim) -> dict:
    """Everything a user can see plus the full contact history, in original particle ids."""
    out = {f"frame_{k}": v for k, v in sim.frame().items()}
    out.update(force=np.asarray(sim.force).copy(), torque=np.asarray(sim.torque).copy(), H=sim.H,
               L=sim.L, counters=np.array([sim.step, sim.n_rebuilds, sim.n_flips, sim.n_contacts]),
               time_strain=np.array([sim.time, sim.strain]))
    out.update({f"contact_{k}": v for k, v in sim.contact_arrays().items()})
    hist = getattr(sim, "contact_history", None)
    if hist is not None:
        out.update({f"history_{k}": v for k, v in hist().items()})
    else:  # engine before contact_history(): read the slots directly
        m = max(0, int(sim.iv[0]))
        sel = np.nonzero(sim.act[:m])[0]
        out.update(history_normal_old=sim.nold[sel].copy(), history_knks=sim.knks[sel].copy())
    return out


def compare(a: dict, b: dict) -> list[str]:
    bad = [k for k in sorted(set(a) | set(b))
           if k not in a or k not in b or a[k].shape != b[k].shape or not np.array_equal(a[k], b[k])]
    return bad


def run_check(eng, ns, ref_dir: Path, save: bool, flavours) -> bool:
    ok = True
    ref_dir.mkdir(parents=True, exist_ok=True)
    for n in ns:
        st = packing(eng, n)
        states = {}
        for fl in flavours:
            t = time.perf_counter()
            sim = protocol(eng, st, fl)
            states[fl] = final_state(sim)
            path = ref_dir / f"ref_{n}_{fl}.npz"
            msg = f"N={n:6d} {fl:7s} {time.perf_counter() - t:6.1f} s  contacts/N {sim.n_contacts / n:.3f}"
            if save:
                np.savez(path, **states[fl])
                print(msg, "saved", path, flush=True)
                continue
            with np.load(path) as z:
                ref = {k: z[k] for k in z.files}
            bad = compare(states[fl], ref)
            required = fl.startswith("exact")
            verdict = "PASS" if not bad else ("FAIL" if required else "differs (fastmath: report only)")
            if bad and required:
                ok = False
            print(msg, "vs reference:", verdict, "" if not bad else bad, flush=True)
        for a, b in (("exact1", "exact2"), ("fast1", "fast2")):
            if a in states and b in states:
                bad = compare(states[a], states[b])
                required = a.startswith("exact")
                ok = ok and not (bad and required)
                verdict = "PASS" if not bad else ("FAIL" if required else "differs (fastmath: report only)")
                print(f"N={n:6d} {a} == {b} bitwise:", verdict, flush=True)
    return ok


def run_time(engines: dict, ns, flavours, repeats: int, work: float):
    """Median ns per particle-step for each (engine, N, flavour); flavours and engines interleaved."""
    results = {}
    for n in ns:
        steps = max(200, int(work / n))
        sims = {}
        for label, eng in engines.items():
            st = packing(eng, n)
            sim0 = protocol(eng, st, "exact1")
            with tempfile.TemporaryDirectory() as tmp:
                ck = Path(tmp) / "ck.npz"
                sim0.save_checkpoint(ck)
                for fl in flavours:
                    sim, _ = eng.simulate.Simulation.load_checkpoint(ck)
                    sim.params = with_flavour(sim.params, fl)
                    sims[(label, fl)] = sim
        for sim in sims.values():  # warm-up: load/compile, fill caches
            sim.run(steps // 4 + 1, mode=sim_mode(sim), damping=0.0, **SHEAR)
        times = {key: [] for key in sims}
        reb = {key: [] for key in sims}
        for _ in range(repeats):
            for key, sim in sims.items():
                w0, r0 = sim.wall_loop_s, sim.n_rebuilds
                sim.run(steps, mode=sim_mode(sim), damping=0.0, **SHEAR)
                times[key].append((sim.wall_loop_s - w0) / steps / n * 1e9)
                reb[key].append(sim.n_rebuilds - r0)
        for key, sim in sims.items():
            med = statistics.median(times[key])
            results[(key[0], n, key[1])] = med
            print(f"N={n:6d} {key[0]:8s} {key[1]:7s} {med:6.1f} ns/particle-step  "
                  f"(min {min(times[key]):5.1f} max {max(times[key]):5.1f}; {steps} steps x {repeats}; "
                  f"contacts/N {sim.n_contacts / n:.2f} slots/N {max(0, int(sim.iv[0])) / n:.2f} "
                  f"rebuilds/chunk {statistics.median(reb[key]):.0f})", flush=True)
    return results


def sim_mode(sim):
    return 2  # MODE_SHEAR in every engine version


def table(results, engines, ns, flavours):
    labels = list(engines)
    head = "| N | " + " | ".join(f"{lab} {fl}" for fl in flavours for lab in labels) + " |"
    print("\n" + head)
    print("|" + "---|" * (1 + len(labels) * len(flavours)))
    for n in ns:
        row = [f"{results[(lab, n, fl)]:.1f}" for fl in flavours for lab in labels]
        print(f"| {n} | " + " | ".join(row) + " |")
    if len(labels) == 2:
        print("\nspeed-up (baseline time / current time):")
        for n in ns:
            print(f"  N={n:6d} " + "  ".join(
                f"{fl} {results[(labels[0], n, fl)] / results[(labels[1], n, fl)]:.2f}x" for fl in flavours))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[1000, 4000, 16000, 64000])
    ap.add_argument("--flavours", nargs="+", default=list(FLAVOURS), choices=list(FLAVOURS))
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--save-ref", type=Path, help="save the protocol's final states here")
    g.add_argument("--check", type=Path, help="compare the protocol's final states with these")
    ap.add_argument("--time", action="store_true", help="measure ns per particle-step")
    ap.add_argument("--baseline", type=Path, help="folder holding reference_engine_base (old copy)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--work", type=float, default=8e6, help="particle-steps per timed chunk")
    ap.add_argument("--thread-policy", choices=("adaptive", "fixed"), default="adaptive",
                    help="the two-thread flavours' policy: 'fixed' always runs them threaded")
    args = ap.parse_args(argv)
    global THREAD_POLICY
    THREAD_POLICY = args.thread_policy

    eng = load_engine("reference_engine")
    ok = True
    if args.save_ref or args.check:
        ok = run_check(eng, args.n, args.save_ref or args.check, bool(args.save_ref), args.flavours)
        print("bitwise check:", "PASS" if ok else "FAIL", flush=True)
    if args.time:
        engines = {}
        if args.baseline:
            sys.path.insert(0, str(args.baseline))
            engines["baseline"] = load_engine("reference_engine_base")
        engines["current"] = eng
        res = run_time(engines, args.n, args.flavours, args.repeats, args.work)
        table(res, engines, args.n, args.flavours)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
