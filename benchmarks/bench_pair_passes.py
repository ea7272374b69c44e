"""Where the pair pass's time goes: its three passes timed apart on the kernel benchmark's state.

    .venv/bin/python benchmarks/bench_pair_passes.py [--n 4000] [--variant exact] [--reps 2000]
        [--repeats 7] [--law-parts]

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

``--law-parts`` (exact only) then times, on the same state and interleaved, copies of the law
each without one part (:data:`LAW_PARTS`: a gather replaced by a read of a row the law has
written, a root or a division by a multiplication): a diagnostic of what the law's time is
made of, whose results are not physics (the bits change). The parts do not add up: removing
one frees registers and ports for the rest.
"""
from __future__ import annotations

import argparse
import inspect
import os
import sys
import textwrap
import time
from pathlib import Path

os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_engine_kernels as B  # noqa: E402


#: Copies of contact.contact_law without one part each: (label, [(source text, replacement)]).
LAW_PARTS = (
    ("nothing (the copy, compiled alike: the control)", []),
    ("the gathers of the velocities and spins", [
        ("vel[2 * j]", "r_bx[e]"), ("vel[2 * i]", "r_by[e]"), ("vel[2 * j + 1]", "r_bx[e]"),
        ("vel[2 * i + 1]", "r_by[e]"), ("omega[j]", "r_tj[e]"), ("omega[i]", "r_tj[e]")]),
    ("the gathers of the history (n_old, F_s, ks)", [
        ("f0 = fs[2 * s]", "f0 = r_bx[e]"), ("f1 = fs[2 * s + 1]", "f1 = r_by[e]"),
        ("nold[2 * s] * ny - nold[2 * s + 1] * nx", "r_bx[e] * ny - r_by[e] * nx"),
        ("ks = knks[2 * s + 1]", "ks = r_bx[e]")]),
    ("the gathers of the positions and image, and d", [
        ("hcx, hcy, dx, dy = separation(s, i, j, cimg, pos, h00, h01, h10, h11)",
         "hcx, hcy, dx, dy = r_tx[e], r_ty[e], r_bx[e] + 1.0, r_by[e] + 1.0"),
        ("(pos[2 * i] - pos[2 * j]) - hcx", "dx - hcx"),
        ("(pos[2 * i + 1] - pos[2 * j + 1]) - hcy", "dy - hcy")]),
    ("the root of |d|^2", [("dist = math.sqrt(d2)", "dist = d2 * 0.5")]),
    ("the divisions of n", [("nx = dx / dist", "nx = dx * dist"), ("ny = dy / dist", "ny = dy * dist")]),
    ("the division of alpha", [("alpha = rsum / (rsum - u)", "alpha = rsum * (rsum - u)")]),
    ("Coulomb's roots and ratio", [("ratio = math.sqrt(maxfs) / math.sqrt(fs2)",
                                    "ratio = maxfs * fs2")]),
)


def law_source_without(subs, contact) -> str:
    """The source of contact.contact_law with the replacements ``subs`` (each must be there)."""
    src = textwrap.dedent(inspect.getsource(contact.contact_law))
    for old, new in subs:
        if old not in src:
            raise SystemExit(f"bench_pair_passes.py: LAW_PARTS: '{old}' is no longer in "
                             "reference_engine/contact.py's contact_law; update LAW_PARTS")
        src = src.replace(old, new)
    return src


def law_without(subs, kernels, contact):
    """contact.contact_law with the replacements ``subs``, compiled as the exact flavour's law
    (kernels._compile, uncached: the copy has no source file)."""
    glb = dict(contact.contact_law.__globals__)
    exec(compile(law_source_without(subs, contact), "<contact_law, a part removed>", "exec"), glb)
    return kernels._compile(glb["contact_law"], "contact_law_part_removed", noalias=True,
                            cache=False)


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
    ap.add_argument("--law-parts", action="store_true",
                    help="also time copies of the law without one part each (LAW_PARTS)")
    args = ap.parse_args(argv)
    if args.law_parts and args.variant != "exact":
        ap.error("--law-parts compiles the exact flavour's law; use --variant exact")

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
    if args.law_parts:
        law_parts(args, passes, pair_forces, K, C, arrays)
    return 0


def law_parts(args, passes, pair_forces, K, C, arrays) -> None:
    """The law and its copies without one part each, timed interleaved (the fastest of
    ``--repeats``): ns per particle of the law pass (test and law, minus the test)."""
    laws = [("the law as it is", passes["CONTACT_LAW"])]
    laws += [(label, law_without(subs, K, C)) for label, subs in LAW_PARTS]
    loops = []
    for label, law in laws:
        _, tp = compiled_loops(pair_forces, passes["CONTACT_TEST"], law, passes["CONTACT_SUM"])
        for upto in (0, 1):
            tp(upto, C.BLOCK, 1, *arrays)           # compile, warm the caches
        loops.append((label, tp))
    best = {label: [float("inf"), float("inf")] for label, _ in loops}
    restore = loops[0][1]
    for _ in range(args.repeats):
        for label, tp in loops:
            # the law's own rows first: a copy reads rows it has not written in that call
            restore(1, C.BLOCK, 1, *arrays)
            for upto in (0, 1):
                t = time.perf_counter()
                tp(upto, C.BLOCK, args.reps, *arrays)
                best[label][upto] = min(best[label][upto],
                                        (time.perf_counter() - t) / args.reps / args.n * 1e9)
    base = best[laws[0][0]][1] - best[laws[0][0]][0]
    print("the law's parts (a diagnostic: each copy's results are not physics); ns per particle")
    for label, (t_test, t_both) in best.items():
        t = t_both - t_test
        saved = "" if label == laws[0][0] else f"  (removing it saves {base - t:5.1f})"
        print(f"  {label:48s} {t:6.1f}{saved}")


if __name__ == "__main__":
    sys.exit(main())
