"""Where the reference engine's time goes: flops and bytes per particle-step against this
machine's measured arithmetic and memory bounds (``harness bench --roofline``).

Counts per step, from the source (read the lines named, the counts are of the operations
written there, for the path each slot or body takes):

* every candidate slot of the neighbour list (``contact.contact_test``):
  :data:`FLOPS_PER_SLOT` floating-point adds and multiplies, no square root (the test compares
  squares; the root is taken only in a band of 1e-12 around contact, which no slot of a
  benchmark enters often enough to count);
* every slot in contact (``contact.contact_law`` and ``contact.contact_sum``, frictional, with
  rotation and the stress): :data:`FLOPS_PER_CONTACT`, :data:`SQRTS_PER_CONTACT` square roots
  and :data:`DIVS_PER_CONTACT` divisions (the law is branch-free, so the Coulomb cap's two roots
  and division are computed for every contact);
* every body (``integrate.newton_update``, undamped, rotating, tracking the non-affine
  displacement, with the fused list check): :data:`FLOPS_PER_BODY` and
  :data:`DIVS_PER_BODY` divisions (f/m, tau/I).

Bytes: each array the step reads or writes, at its item size, once per slot, per contact or per
body (:data:`SLOT_ARRAYS`, :data:`CONTACT_ARRAYS`, :data:`BODY_ARRAYS`: read 1, write 1, read
and write 2); a block's slot data and the law's scratch rows, read again by the later passes,
stay in cache and are not counted twice. Gathers of a
body's position, velocity, spin and radius from the slots are counted once per body (a slot's
partners were near in the list when it was built). This is the traffic a step must move at
least; the real one is higher where a gather misses the cache.

Indirect accesses per step (loads, stores and read-modify-write adds through an index, which a
vectorised loop makes one element at a time: LLVM emits no gather instructions here), counted
from the same lines: :data:`INDIRECT_LOADS_PER_SLOT` (the test's body data),
:data:`INDIRECT_LOADS_PER_CONTACT`, :data:`INDIRECT_STORES_PER_CONTACT` and
:data:`INDIRECT_ADDS_PER_CONTACT` (the law and the sums reach a contact's slot data through the
contact list and its bodies' data through the slot; the serial sums add into the bodies), and
the threaded flavours' extras (:data:`THREADED_INDIRECT`).

Machine bounds, measured here with small compiled loops (exact arithmetic: no fastmath):

* streaming bandwidth: the triad ``a = b + s c`` over float64 arrays of about the engine's
  footprint at N (cache-resident at N = 4000 here) and of 300 MB (main memory), on 1 and 2
  threads;
* arithmetic: four independent chains of multiply-adds per element of an L1-resident array
  (vectorised by LLVM, no fused multiply-add), in flops per second; and the cost of one square
  root and one division in a vectorised loop;
* indirect access, in loops that make several accesses through each index as the passes do:
  the cost of one load through the engine's own slot list (x and y of two body arrays for each
  slot's body i), of one store through its contact list (three pairs per
  contact), and of one add into a body (force and torque of i and j for each contact, in slot
  order: the serial sums' read-modify-write, with their repeats of a body in consecutive
  contacts).

The bounds in ns per particle-step: memory, bytes / bandwidth at the footprint's size;
arithmetic, flops / flop rate + square roots and divisions at their measured cost (as if the
whole step vectorised as well as these loops: the contact law and the contact test's first loop
do, the rest of the pair pass does not, docs/performance.md §4.3); indirect access, each kind's
count times its measured cost. Each bound counts one kind of work alone, as if the others were
free; the step is slower than the largest, by how much the kinds fail to overlap.
"""
from __future__ import annotations

import math
import time
from typing import Optional

import numpy as np

#: Adds and multiplies per candidate slot (contact.contact_test: the image H c 6, d 4,
#: r_i + r_j 1, |d|^2 3, (r_i + r_j)^2 1, q = r^2 - |d|^2 1, the band's width 1); no square root.
FLOPS_PER_SLOT = 17
SQRTS_PER_SLOT = 0
#: Per slot in contact (contact.contact_law, contact.contact_sum): the geometry again (image,
#: d, r_i + r_j, |d|^2) 14, u 1, Fn 3, n_old x n 3, alpha 1, incident velocity 16, its K c part
#: 10, n.w 3 and the projection 4, the rotated and incremented shear force 10, Coulomb's test 8
#: and its select 2, the force 2 (and 2 again in the sum pass), cross 3, torques 6, stress force
#: 2, the serial sums 6, the overlap test 2, the stress branch and products 12.
FLOPS_PER_CONTACT = 110
SQRTS_PER_CONTACT = 3         # |d|, Coulomb's sqrt(max) and sqrt(|Fs|^2)
DIVS_PER_CONTACT = 4          # n = d/|d| (2), alpha (1), Coulomb's ratio (1)
#: Per body: accelerations with the convective term 8, velocity 4, spin 2, the (L - Lp) x kick
#: 8 (L - Lp is loop-invariant), position 4, the mean spin 1, the fluctuating velocity and
#: non-affine displacement 12, the list check 12, the finite test 3.
FLOPS_PER_BODY = 54
DIVS_PER_BODY = 3             # f/m (2), tau/I (1)

#: (array of reference_engine.simulate.Simulation, accesses per step: 1 read or write, 2 both)
SLOT_ARRAYS = (("lst_i", 1), ("lst_j", 1), ("lst_c", 1), ("act", 1))
#: (the contact's history and output: a slot apart holds zeros and is not touched)
CONTACT_ARRAYS = (("nold", 2), ("fs", 2), ("knks", 1), ("out_fn", 1))
#: (serial: force and torque zeroed, summed into in the pair loop and read by Newton)
BODY_ARRAYS = (("pos", 3), ("vel", 3), ("omega", 3), ("radius", 1), ("force", 4),
               ("torque", 4), ("mass", 1), ("inertia", 1), ("nonaffine", 2), ("vfluct", 1),
               ("xref", 1))
#: extra traffic of the threaded flavours: per-slot forces and torques read by the gather (every
#: slot) and written by the pair loop (contacts), the packed stress terms (contacts), the
#: incidence list; per body its two offsets (force and torque: written by the gather and read
#: by Newton, 2 instead of 4)
THREADED_SLOT_ARRAYS = (("out_f", 1), ("out_t", 1), ("jinc", 1))
THREADED_CONTACT_ARRAYS = (("out_f", 1), ("out_t", 1), ("out_s", 2))
THREADED_BODY_ARRAYS = (("row_ptr", 1), ("jinc_ptr", 1), ("force", -2), ("torque", -2))

#: Adds and multiplies per element of the arithmetic rate's loop (_kernels' muladd: four chains
#: of four multiply-adds, then three adds).
MULADD_FLOPS_PER_ELEMENT = 35

#: Loads through an index per candidate slot: contact_test's first loop, the positions (4) and
#: radii (2) of bodies i and j.
INDIRECT_LOADS_PER_SLOT = 6
#: Per contact: contact_law's first loop, through the contact list i, j, the image (2), kn (5),
#: through i and j the positions (4) and radii (2); its second loop, through the list i, j, the
#: image (2), n_old (2), F_s (2), ks (9), through i and j the velocities (4), spins (2) and radii
#: (2); contact_sum, i and j through the list (2).
INDIRECT_LOADS_PER_CONTACT = 30
#: contact_sum's stores through the contact list: F_s (2), n_old (2), Fn (2).
INDIRECT_STORES_PER_CONTACT = 6
#: contact_sum's serial sums: force (4) and torque (2) of i and j, read, added, written.
INDIRECT_ADDS_PER_CONTACT = 6
#: Threaded flavours instead of the adds: per contact the stores of its force (2) and torques
#: (2) into its slot; per slot the per-body gather's loads through the incidence list of the
#: j side (force 2, torque 1; the i side's slots are contiguous).
THREADED_INDIRECT = {"stores_per_contact": 4, "loads_per_slot": 3, "adds_per_contact": -6}


def _kernels():
    from numba import njit, prange

    @njit(cache=True)
    def triad(a, b, c, s, reps):
        for _ in range(reps):
            for i in range(a.size):
                a[i] = b[i] + s * c[i]
        return a[0]

    @njit(cache=True, parallel=True)
    def triad_threads(a, b, c, s, reps, nchunks):
        for _ in range(reps):
            for k in prange(nchunks):
                lo = k * a.size // nchunks
                hi = (k + 1) * a.size // nchunks
                aa = a[lo:hi]
                bb = b[lo:hi]
                cc = c[lo:hi]
                for i in range(aa.size):
                    aa[i] = bb[i] + s * cc[i]
        return a[0]

    # MULADD_FLOPS_PER_ELEMENT adds and multiplies per element and one store: four independent
    # chains keep the multiply and add units busy. (One multiply-add per element and store,
    # y = y a + b, measured the store rate instead: 19 to 24 Gflop/s against 33 to 37 on one
    # thread here.)
    @njit(cache=True, parallel=True)
    def muladd(x, y, a, b, reps, nchunks):
        for k in prange(nchunks):
            xx = x[k]
            yy = y[k]
            for _ in range(reps):
                for i in range(yy.size):
                    v = xx[i]
                    p = v * a + b
                    q = v * b + a
                    r = v * a - b
                    s = v * b - a
                    p = p * a + b
                    q = q * b + a
                    r = r * a - b
                    s = s * b - a
                    p = p * a + b
                    q = q * b + a
                    r = r * a - b
                    s = s * b - a
                    p = p * a + b
                    q = q * b + a
                    r = r * a - b
                    s = s * b - a
                    yy[i] = (p + q) + (r + s)
        return y[0, 0]

    # error_model="numpy" as the engine's loops (reference_engine.kernels._compile): numba's
    # default checks every division for zero, which keeps the loop scalar (measured 3.8x the
    # cost of a division here)
    @njit(cache=True, error_model="numpy")
    def sqrts(x, out, reps):
        for _ in range(reps):
            for i in range(x.size):
                out[i] = math.sqrt(x[i])
        return out[0]

    @njit(cache=True, error_model="numpy")
    def divs(x, y, out, reps):
        for _ in range(reps):
            for i in range(x.size):
                out[i] = x[i] / y[i]
        return out[0]

    # the access loops: indirect accesses and no arithmetic, several through each index as in
    # the engine's passes (which amortises the loop's own work); unsigned indices and
    # error_model="numpy" as there, so the loads vectorise as theirs do
    @njit(cache=True, error_model="numpy")
    def gather_pairs(idx, x, y, out, reps):
        for _ in range(reps):
            for k in range(np.uint64(idx.size)):
                i = idx[k]
                out[4 * k] = x[2 * i]
                out[4 * k + 1] = x[2 * i + 1]
                out[4 * k + 2] = y[2 * i]
                out[4 * k + 3] = y[2 * i + 1]
        return out[0]

    @njit(cache=True, error_model="numpy")
    def scatter_pairs(idx, v, a, b, c, reps):
        for _ in range(reps):
            for k in range(np.uint64(idx.size)):
                s = idx[k]
                a[2 * s] = v[k]
                a[2 * s + 1] = v[k]
                b[2 * s] = v[k]
                b[2 * s + 1] = v[k]
                c[2 * s] = v[k]
                c[2 * s + 1] = v[k]
        return a[0]

    @njit(cache=True, error_model="numpy")
    def add_pairs(ii, jj, v, f, t, reps):
        for _ in range(reps):
            for k in range(np.uint64(ii.size)):
                i = ii[k]
                j = jj[k]
                f[2 * i] += v[k]
                f[2 * i + 1] += v[k]
                f[2 * j] -= v[k]
                f[2 * j + 1] -= v[k]
                t[i] += v[k]
                t[j] += v[k]
        return f[0]

    return triad, triad_threads, muladd, sqrts, divs, gather_pairs, scatter_pairs, add_pairs


def _best(fn, *args, repeats: int = 5) -> float:
    fn(*args)                                   # compile or load, warm the caches
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best


def machine_bounds(footprint_bytes: float, threads: tuple = (1, 2),
                   slot_bodies: Optional[tuple] = None,
                   contact_slots: Optional[np.ndarray] = None, n_bodies: int = 0) -> dict:
    """Measured bandwidths [GB/s], arithmetic rates and (given the engine's index arrays: each
    slot's bodies i and j, the slots in contact, the number of bodies) the costs [ns] of one
    indirect load, store and add (see the module docstring)."""
    import numba

    triad, triad_threads, muladd, sqrts, divs, gather_pairs, scatter_pairs, add_pairs = _kernels()
    out: dict = {"bandwidth_gb_s": {}, "flops_g_s": {}}
    for label, total in (("footprint", footprint_bytes), ("main memory", 3.0e8)):
        n = max(1024, int(total / 24))
        a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
        reps = max(1, int(2e8 / n))
        for th in threads:
            if th == 1:
                t = _best(triad, a, b, c, 0.5, reps)
            else:
                numba.set_num_threads(min(th, numba.config.NUMBA_NUM_THREADS))
                t = _best(triad_threads, a, b, c, 0.5, reps, th)
            out["bandwidth_gb_s"][f"{label}, {th} thread{'s' if th > 1 else ''}"] = \
                24.0 * n * reps / t / 1e9
    m = 2048
    for th in threads:
        numba.set_num_threads(min(th, numba.config.NUMBA_NUM_THREADS))
        x = np.ones((th, m))
        y = np.ones((th, m))
        reps = 5000
        t = _best(muladd, x, y, 0.999999, 1e-7, reps, th)
        out["flops_g_s"][f"{th} thread{'s' if th > 1 else ''}"] = \
            MULADD_FLOPS_PER_ELEMENT * th * m * reps / t / 1e9
    x = np.linspace(1.0, 2.0, m)
    o = np.zeros(m)
    reps = 20000
    out["sqrt_ns"] = _best(sqrts, x, o, reps) / (m * reps) * 1e9
    out["div_ns"] = _best(divs, x, x[::-1].copy(), o, reps) / (m * reps) * 1e9
    if slot_bodies is not None and contact_slots is not None and slot_bodies[0].size > 0:
        bi = np.ascontiguousarray(slot_bodies[0], dtype=np.uint32)
        bj = np.ascontiguousarray(slot_bodies[1], dtype=np.uint32)
        cs = np.ascontiguousarray(contact_slots, dtype=np.uint32)
        n_slots, n_contacts = bi.size, max(1, cs.size)
        body, body2 = np.ones(2 * n_bodies), np.ones(2 * n_bodies)
        reps = max(1, int(1e7 / n_slots))
        t = _best(gather_pairs, bi, body, body2, np.zeros(4 * n_slots), reps)
        out["indirect_load_ns"] = t / (4 * n_slots * reps) * 1e9
        rows = [np.zeros(2 * n_slots) for _ in range(3)]
        t = _best(scatter_pairs, cs, np.ones(n_contacts), *rows, reps)
        out["indirect_store_ns"] = t / (6 * n_contacts * reps) * 1e9
        # the adds through the contacts' bodies, in slot order as the serial sums
        t = _best(add_pairs, bi[cs], bj[cs], np.ones(n_contacts), np.zeros(2 * n_bodies),
                  np.zeros(n_bodies), reps)
        out["indirect_add_ns"] = t / (6 * n_contacts * reps) * 1e9
    return out


def engine_counts(sim) -> dict:
    """Per particle-step of a running :class:`reference_engine.simulate.Simulation`: slots,
    contacts, flops, square roots, divisions, bytes (serial and threaded)."""
    n = sim.n
    m = max(0, int(sim.iv[0]))
    slots = m / n
    contacts = sim.n_contacts / n
    flops = slots * FLOPS_PER_SLOT + contacts * FLOPS_PER_CONTACT + FLOPS_PER_BODY
    sqrts = slots * SQRTS_PER_SLOT + contacts * SQRTS_PER_CONTACT
    divs = contacts * DIVS_PER_CONTACT + DIVS_PER_BODY

    def per_slot(arrays) -> float:
        return sum(k * getattr(sim, a)[:1].nbytes for a, k in arrays)

    def per_body(arrays) -> float:
        return sum(k * getattr(sim, a).nbytes / n for a, k in arrays)

    serial = (slots * per_slot(SLOT_ARRAYS) + contacts * per_slot(CONTACT_ARRAYS)
              + per_body(BODY_ARRAYS))
    threaded = (serial + slots * per_slot(THREADED_SLOT_ARRAYS)
                + contacts * per_slot(THREADED_CONTACT_ARRAYS) + per_body(THREADED_BODY_ARRAYS))
    loads = slots * INDIRECT_LOADS_PER_SLOT + contacts * INDIRECT_LOADS_PER_CONTACT
    stores = contacts * INDIRECT_STORES_PER_CONTACT
    adds = contacts * INDIRECT_ADDS_PER_CONTACT
    t = THREADED_INDIRECT
    return {"n": n, "slots_per_particle": slots, "contacts_per_particle": contacts,
            "flops": flops, "sqrts": sqrts, "divs": divs, "bytes_serial": serial,
            "bytes_threaded": threaded,
            "indirect_serial": {"loads": loads, "stores": stores, "adds": adds},
            "indirect_threaded": {"loads": loads + slots * t["loads_per_slot"],
                                  "stores": stores + contacts * t["stores_per_contact"],
                                  "adds": adds + contacts * t["adds_per_contact"]}}


def bounds_ns(counts: dict, machine: dict, threads: int) -> dict:
    """Memory, arithmetic and (when the machine's access costs were measured) indirect-access
    bounds [ns per particle-step] on ``threads`` threads (the access costs, measured on one
    thread, divided among the threads)."""
    key = f"{threads} thread{'s' if threads > 1 else ''}"
    bw = machine["bandwidth_gb_s"][f"footprint, {key}"]
    nbytes = counts["bytes_serial" if threads == 1 else "bytes_threaded"]
    arith = (counts["flops"] / machine["flops_g_s"][key]
             + (counts["sqrts"] * machine["sqrt_ns"] + counts["divs"] * machine["div_ns"])
             / threads)
    out = {"memory_ns": nbytes / bw, "arithmetic_ns": arith}
    if "indirect_load_ns" in machine:
        c = counts["indirect_serial" if threads == 1 else "indirect_threaded"]
        out["indirect_ns"] = (c["loads"] * machine["indirect_load_ns"]
                              + c["stores"] * machine["indirect_store_ns"]
                              + c["adds"] * machine["indirect_add_ns"]) / threads
    return out


def roofline(n: int = 4000, rows: Optional[list] = None, log=print) -> dict:
    """Counts at N, the machine's bounds, and (``rows``: ``harness bench`` rows at that N) how
    far each flavour is from the largest bound."""
    from harness.bench import P0, RATE_MAX, SHEAR_RATE, _memory_bytes, engine_params, sheared_packing
    from reference_engine.simulate import MODE_SHEAR, Simulation

    sim = Simulation(sheared_packing(n), engine_params())
    sim.run(200, mode=MODE_SHEAR, p0=P0, gain=1.0, rate_max=RATE_MAX, shear_rate=SHEAR_RATE)
    counts = engine_counts(sim)
    counts["memory_bytes_per_particle"] = _memory_bytes(sim) / n
    m = int(sim.iv[0])
    machine = machine_bounds(_memory_bytes(sim), slot_bodies=(sim.lst_i[:m], sim.lst_j[:m]),
                             contact_slots=np.flatnonzero(sim.act[:m]), n_bodies=n)
    out = {"counts": counts, "machine": machine, "flavours": []}
    for r in rows or []:
        if r.get("engine") != "reference" or r.get("n") != n:
            continue
        b = bounds_ns(counts, machine, int(r["threads"]))
        bound = max(b.values())
        out["flavours"].append({"variant": r["variant"], "threads": r["threads"],
                                "ns_per_particle_step": r["ns_per_particle_step"], **b,
                                "times_the_bound": r["ns_per_particle_step"] / bound})
    return out


def format_roofline(r: dict) -> str:
    """The README's table of :func:`roofline` (markdown)."""
    c, m = r["counts"], r["machine"]
    lines = [f"N = {c['n']}: {c['slots_per_particle']:.2f} candidate slots and "
             f"{c['contacts_per_particle']:.2f} contacts per particle; per particle-step "
             f"{c['flops']:.0f} adds and multiplies, {c['sqrts']:.2f} square roots, "
             f"{c['divs']:.2f} divisions; {c['bytes_serial']:.0f} bytes moved serial, "
             f"{c['bytes_threaded']:.0f} threaded; {c['memory_bytes_per_particle']:.0f} bytes "
             f"of memory per particle.", "",
             "| machine | measured |", "|---|---|"]
    for k, v in m["bandwidth_gb_s"].items():
        lines.append(f"| streaming (triad), {k} | {v:.1f} GB/s |")
    for k, v in m["flops_g_s"].items():
        lines.append(f"| vectorised multiply-add, {k} | {v:.1f} Gflop/s |")
    lines.append(f"| square root, vectorised loop | {m['sqrt_ns']:.2f} ns |")
    lines.append(f"| division, vectorised loop | {m['div_ns']:.2f} ns |")
    indirect = "indirect_load_ns" in m
    if indirect:
        lines.append(f"| load through the slot list | {m['indirect_load_ns']:.2f} ns |")
        lines.append(f"| store through the contact list | {m['indirect_store_ns']:.2f} ns |")
        lines.append(f"| add into a contact's body | {m['indirect_add_ns']:.2f} ns |")
        for key, label in (("indirect_serial", "serial"), ("indirect_threaded", "threaded")):
            if key in c:
                a = c[key]
                lines[0] += (f" Indirect accesses, {label}: {a['loads']:.1f} loads, "
                             f"{a['stores']:.1f} stores, {a['adds']:.1f} adds.")
    if r["flavours"]:
        head = "| flavour | threads | measured ns | memory bound ns | arithmetic bound ns "
        rule = "|---|---|---|---|---|"
        if indirect:
            head += "| indirect-access bound ns "
            rule += "---|"
        lines += ["", head + "| times the largest bound |", rule + "---|"]
        for f in r["flavours"]:
            row = (f"| {f['variant']} | {f['threads']} | {f['ns_per_particle_step']:.1f} | "
                   f"{f['memory_ns']:.1f} | {f['arithmetic_ns']:.1f} | ")
            if indirect:
                row += f"{f['indirect_ns']:.1f} | "
            lines.append(row + f"{f['times_the_bound']:.1f} |")
    return "\n".join(lines)
