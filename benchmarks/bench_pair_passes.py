"""Where the pair pass's time goes: its three passes timed apart on the kernel benchmark's state.

    .venv/bin/python benchmarks/bench_pair_passes.py [--n 4000] [--variant exact] [--reps 2000]
        [--repeats 7]

On the sheared packing of ``benchmarks/bench_engine_kernels.py`` (its protocol, serial
flavour of ``--variant``), compiled loops call, ``--reps`` times over the whole list block by
block as ``contact.pair_forces`` does: the contact test alone; the test and the law; all three
passes; and ``pair_forces`` itself (which also zeroes the forces and forms the stress). The four
loops run interleaved, so that a slow spell of a shared machine hits them alike, and the fastest
of ``--repeats`` of each counts. Then the whole step (``Simulation.run``, the fastest of
``--repeats`` chunks of 500 undamped steps). ns per particle. The differences are each pass's
cost; the step minus ``pair_forces`` is the rest (Newton, list check, servo). The positions do
not move between calls, so the test and the law see the same contacts every time (the shear
force keeps growing: the Coulomb cap is active as in a run).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_engine_kernels as B  # noqa: E402


def compiled_loops(pair_forces, test, law, total):
    """Timing loops over the given compiled pair function and passes (flavour-specific)."""

    @njit
    def time_pair_forces(reps, m, pi, pj, cimg, pos, vel, omega, radius, h, k, fv, act, nold, fs,
                         knks, out_f, out_t, out_fn, force, torque, stress, out_s, touch, codes,
                         rows):
        nbad = 0
        for _ in range(reps):
            nbad += pair_forces(m, pi, pj, cimg, pos, vel, omega, radius, h[0, 0], h[0, 1],
                                h[1, 0], h[1, 1], k[0, 0], k[0, 1], k[1, 0], k[1, 1], fv[0], fv[1],
                                fv[2], fv[3], act, nold, fs, knks, out_f, out_t, out_fn, fv[4],
                                force, torque, True, True, stress, out_s, fv[5], 1, touch, codes,
                                rows)
        return nbad

    @njit
    def time_passes(upto, block, reps, m, pi, pj, cimg, pos, vel, omega, radius, h, k, fv, act,
                    nold, fs, knks, out_f, out_t, out_fn, force, torque, stress, out_s, touch,
                    codes, rows):
        pi = pi.view(np.uint32)
        pj = pj.view(np.uint32)
        cimg = cimg.reshape(-1)
        pos = pos.reshape(-1)
        vel = vel.reshape(-1)
        nold = nold.reshape(-1)
        fs = fs.reshape(-1)
        knks = knks.reshape(-1)
        out_fn = out_fn.reshape(-1)
        out_f = out_f.reshape(-1)
        out_t = out_t.reshape(-1)
        force = force.reshape(-1)
        out_s = out_s.reshape(-1)
        tch = touch[0]
        cod = codes[0]
        rw = rows[0]
        count = 0
        for _ in range(reps):
            for b0 in range(0, m, block):
                b1 = min(b0 + block, m)
                nt = test(b0, b1, pi, pj, cimg, pos, radius, h[0, 0], h[0, 1], h[1, 0], h[1, 1],
                          fv[1], fv[2], act, nold, fs, knks, out_fn, out_f, out_t, tch, cod)
                count += nt
                if upto >= 1:
                    count += law(nt, tch, pi, pj, cimg, pos, vel, omega, radius, h[0, 0], h[0, 1],
                                 h[1, 0], h[1, 1], k[0, 0], k[0, 1], k[1, 0], k[1, 1], fv[0],
                                 fv[3], nold, fs, knks, rw[0], rw[1], rw[2], rw[3], rw[4], rw[5],
                                 rw[6], rw[7], rw[8], rw[9], fv[4], True)
                if upto >= 2:
                    total(nt, tch, pi, pj, rw[0], rw[1], rw[2], rw[3], rw[4], rw[5], rw[6], rw[7],
                          rw[8], rw[9], nold, fs, out_fn, out_f, out_t, force, torque, out_s, 0,
                          0.0, 0.0, 0.0, 0.0, True, True)
        return count

    return time_pair_forces, time_passes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--variant", choices=("exact", "fast"), default="exact")
    ap.add_argument("--reps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)

    eng = B.load_engine("reference_engine")
    K = eng.kernels
    from reference_engine import contact as C
    sim = B.protocol(eng, B.packing(eng, args.n), args.variant + "1")
    flavour = K.FLAVOURS[(args.variant, False)].py_func.__globals__
    pair_forces = flavour["PAIR_FORCES"]
    passes = pair_forces.py_func.__globals__
    time_pf, time_passes = compiled_loops(pair_forces, passes["CONTACT_TEST"],
                                          passes["CONTACT_LAW"], passes["CONTACT_SUM"])
    m = int(sim.iv[K.I_M])
    fv = np.array([sim.fv[K.F_DT], sim.fv[K.F_YOUNG], sim.fv[K.F_POISSON], sim.fv[K.F_TAN2],
                   sim.fv[K.F_OVERLAP], sim.fv[K.F_LZ]])
    arrays = (m, sim.lst_i, sim.lst_j, sim.lst_c, sim.pos, sim.vel, sim.omega, sim.radius,
              sim.cell[K.C_H].copy(), sim.cell[K.C_K].copy(), fv, sim.act, sim.nold, sim.fs,
              sim.knks, sim.out_f, sim.out_t, sim.out_fn, sim.force, sim.torque, np.zeros((2, 2)),
              sim.out_s, *C.scratch(1))

    time_pf(1, *arrays)                     # compile, warm the caches
    for upto in range(3):
        time_passes(upto, C.BLOCK, 1, *arrays)
    best = [float("inf")] * 4
    for _ in range(args.repeats):
        for k in range(4):
            t = time.perf_counter()
            if k < 3:
                time_passes(k, C.BLOCK, args.reps, *arrays)
            else:
                time_pf(args.reps, *arrays)
            best[k] = min(best[k], (time.perf_counter() - t) / args.reps / args.n * 1e9)
    t_cum, t_pf = best[:3], best[3]
    t_step = float("inf")
    for _ in range(args.repeats):
        w0, s0 = sim.wall_loop_s, sim.step
        sim.run(500, mode=B.sim_mode(sim), damping=0.0, **B.SHEAR)
        t_step = min(t_step, (sim.wall_loop_s - w0) / (sim.step - s0) / args.n * 1e9)
    print(f"N = {args.n}, {args.variant}, one thread: {m / args.n:.2f} candidate slots and "
          f"{sim.n_contacts / args.n:.2f} contacts per particle; ns per particle")
    print(f"  contact_test            {t_cum[0]:6.1f}")
    print(f"  contact_law             {t_cum[1] - t_cum[0]:6.1f}")
    print(f"  contact_sum             {t_cum[2] - t_cum[1]:6.1f}")
    print(f"  pair_forces (all)       {t_pf:6.1f}")
    print(f"  whole step              {t_step:6.1f}  (the rest: {t_step - t_pf:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
