"""Contact law of the candidate pairs: YADE's Ig2_Sphere_Sphere_ScGeom + Ip2_FrictMat_FrictMat_FrictPhys
+ Law2_ScGeom_FrictPhys_CundallStrack in 2D (docs/yade_step.md §3–§5, §12.1), and the stress sum
of ``utils.getStress()`` over the same contacts (docs/yade_step.md §7.1).

These are plain Python functions; :mod:`reference_engine.kernels` compiles each in the flavours
it needs (serial or threaded, exact or fastmath). A slot of the neighbour list is a candidate
pair (i < j, image c). Its history: ``active`` (a real contact exists), the previous unit normal,
the shear force (on j), and kn, ks fixed when the contact was created. Per step the kernel adds
the slot's force on i (``-Fn - Fs``) and the torques to the bodies (serial) or stores them per
slot (threaded), and stores the normal force on j (for the stress and the output).

Evaluation order follows YADE's C++ expression by expression (written out in each line), with no
fused multiply-add, so that one step agrees with YADE to round-off (the order of the final force
summation over contacts is the only difference left).

A slot that is not in contact holds zeros in ``fs``, ``out_fn``, ``out_f`` and ``out_t`` (set
when the contact ends, in every flavour, and for every slot at a list build), so a slot that
stays apart costs no stores.

The work of a step runs block by block (:data:`BLOCK` slots), in three passes per block
(docs/performance.md §4.3): :func:`contact_test` finds the slots in contact (a vectorised loop
of per-slot codes, then a scalar one that lists the contacts and takes the rare slots apart),
:func:`contact_law` computes the law over those contacts only (no branches: LLVM vectorises it)
into scratch rows, and :func:`contact_sum` stores the history and sums forces, torques and
stress in slot order. A block's slots and rows stay in cache between the passes.
"""
from __future__ import annotations

import math

import numpy as np
from numba import literally, njit, prange

from reference_engine.control import stress_from_sums

#: Slots per block of the three passes: a block's slot data (~80 B per slot) and the law's rows
#: (80 B per contact) stay in the L2 cache between the passes.
BLOCK = 1024
#: Scratch rows of the law, per contact: shear force (2), unit normal (2), normal force (2),
#: torques (2), stress branch (2).
R_TX, R_TY, R_NX, R_NY, R_FNX, R_FNY, R_TI, R_TJ, R_BX, R_BY = range(10)
N_ROWS = 10
#: |r^2 - |d|^2| below this fraction of r^2: the sign of r - |d| is taken from the square root
#: (outside it the two tests agree: their rounding errors are ~1e-16 r^2).
BAND = 1e-12


def scratch(nchunks: int):
    """The pair pass's scratch for ``nchunks`` chunks, one block per chunk: the contact list,
    the contact test's codes, the law's rows."""
    return (np.zeros((nchunks, BLOCK), np.uint32), np.zeros((nchunks, BLOCK), np.uint8),
            np.zeros((nchunks, N_ROWS, BLOCK)))


@njit(inline="always")
def separation(s, i, j, cimg, pos, h00, h01, h10, h11):
    """Ig2's d = (x_j + H c) - x_i of slot ``s`` (bodies ``i``, ``j``, image c), and H c; flat
    views as in :func:`contact_test`. Returns (hcx, hcy, dx, dy). (Inlined into each pass, in
    its flavour's arithmetic: numba inlines it before compiling, so the loops still vectorise.)"""
    cx = float(cimg[2 * s])
    cy = float(cimg[2 * s + 1])
    hcx = h00 * cx + h01 * cy
    hcy = h10 * cx + h11 * cy
    dx = (pos[2 * j] + hcx) - pos[2 * i]
    dy = (pos[2 * j + 1] + hcy) - pos[2 * i + 1]
    return hcx, hcy, dx, dy


def contact_test(b0, b1, pi, pj, cimg, pos, radius, h00, h01, h10, h11, young, poisson, active,
                 nold, fs, knks, out_fn, out_f, out_t, touch, code):
    """Slots ``b0 .. b1-1``: list the slots in contact this step in ``touch`` (in slot order);
    returns how many. The pair arrays (``cimg``, ``nold``, ``fs``, ``knks``, ``out_*``) and
    ``pos`` come as flat views, x at 2k and y at 2k + 1 (as in the Newton loop: no row stride
    to multiply by on each access).

    A new pair becomes a contact when (r_i+r_j)^2 - |d|^2 >= 0, any contact ends when
    u = r_i + r_j - |d| < 0 (Law2 then erases it: its history is lost and it exerts no force
    this step). Both are read from the first difference q = (r_i+r_j)^2 - |d|^2, with the
    square root only where the two could differ (:data:`BAND`). A contact that starts gets its
    stiffnesses (Ip2), a zero previous normal (its rotation term is then 0, as for YADE's new
    contact: its shear force is already zero); one that ends is cleared.

    Two loops: the first computes each slot's code (1: q >= 0, 2: in the band) into ``code``,
    without branches or stores but that one, so LLVM vectorises it; the second reads the codes
    in slot order, takes the rare slots (in the band, starting, ending) apart and lists the
    contacts.
    """
    nb = b1 - b0
    # unsigned loop indices (here and in the other passes): numba then skips the negative-index
    # wrap-around on each array access; the loop starts at 0 (a loop from a loaded lower bound
    # does not vectorise)
    for k in range(np.uint64(nb)):
        s = np.uint32(k + np.uint64(b0))     # (slot indices fit: the list's arrays are int32)
        i = pi[s]
        j = pj[s]
        _, _, dx, dy = separation(s, i, j, cimg, pos, h00, h01, h10, h11)
        rsum = radius[i] + radius[j]
        d2 = dx * dx + dy * dy
        r2 = rsum * rsum
        q = r2 - d2
        code[k] = np.uint8(1 if q >= 0.0 else 0) | np.uint8(2 if abs(q) <= BAND * r2 else 0)
    n = 0
    for k in range(np.uint64(nb)):
        s = np.uint32(k + np.uint64(b0))
        c = code[k]
        was = active[s] != 0
        touching = (c & 1) != 0
        if c & 2:
            # in the band: the sign of u = r_i + r_j - |d| decides (the same expressions again)
            i = pi[s]
            j = pj[s]
            _, _, dx, dy = separation(s, i, j, cimg, pos, h00, h01, h10, h11)
            rsum = radius[i] + radius[j]
            d2 = dx * dx + dy * dy
            touching = (was or touching) and rsum - math.sqrt(d2) >= 0.0
        if touching != was:
            if touching:
                # Ip2: kn = 2 kna knb/(kna + knb), ks likewise from ks_a = kn_a * poisson
                kna = young * radius[pi[s]]
                knb = young * radius[pj[s]]
                ksa = kna * poisson
                ksb = knb * poisson
                knks[2 * s] = 2.0 * kna * knb / (kna + knb)
                knks[2 * s + 1] = 2.0 * ksa * ksb / (ksa + ksb) if ksa + ksb > 0.0 else 0.0
                nold[2 * s] = 0.0
                nold[2 * s + 1] = 0.0
                active[s] = 1
            else:
                active[s] = 0
                fs[2 * s] = 0.0
                fs[2 * s + 1] = 0.0
                out_fn[2 * s] = 0.0
                out_fn[2 * s + 1] = 0.0
                # (serial flavours too: a threaded chunk after them reads every slot's)
                out_f[2 * s] = 0.0
                out_f[2 * s + 1] = 0.0
                out_t[2 * s] = 0.0
                out_t[2 * s + 1] = 0.0
        touch[n] = s
        n += 1 if touching else 0
    return n


def contact_law(nt, touch, pi, pj, cimg, pos, vel, omega, radius, h00, h01, h10, h11, k00, k01,
                k10, k11, dt, tan2, nold, fs, knks, r_tx, r_ty, r_nx, r_ny, r_fnx, r_fny, r_ti,
                r_tj, r_bx, r_by, overlap_limit, frictional):
    """The law of the ``nt`` contacts listed in ``touch``, into the rows ``r_*`` (one entry per
    contact): the new shear force (frictionless: the stored one), the unit normal, the normal
    force, the torques on i and j (frictional) and the stress branch. Returns how many overlaps
    exceed ``overlap_limit`` x the smaller radius (blow-up). Flat views as in
    :func:`contact_test` (``vel`` too).

    No branches (the Coulomb cap is a select, a new contact needs no special case), so LLVM
    vectorises it (compiled with ``noalias``: the rows are distinct arrays).
    """
    literally(frictional)
    nbad = 0
    # Two loops (fewer values live at once in each: the single loop spilled ~40 registers per
    # contact): the normal part, with u kept in r_ti until the shear part overwrites it.
    for e in range(np.uint64(nt)):
        s = touch[e]
        i = pi[s]
        j = pj[s]
        hcx, hcy, dx, dy = separation(s, i, j, cimg, pos, h00, h01, h10, h11)
        ri = radius[i]
        rj = radius[j]
        rsum = ri + rj
        d2 = dx * dx + dy * dy
        dist = math.sqrt(d2)
        u = rsum - dist
        nx = dx / dist
        ny = dy / dist
        # Law2: Fn = (kn max(u,0)) n
        fnm = knks[2 * s] * u
        r_nx[e] = nx
        r_ny[e] = ny
        r_fnx[e] = fnm * nx
        r_fny[e] = fnm * ny
        r_ti[e] = u
        # getStress: branch x_i - x_j - H c (not -d: YADE evaluates it in this order)
        r_bx[e] = (pos[2 * i] - pos[2 * j]) - hcx
        r_by[e] = (pos[2 * i + 1] - pos[2 * j + 1]) - hcy
        nbad += 1 if u > overlap_limit * min(ri, rj) else 0
    if not frictional:
        for e in range(np.uint64(nt)):
            s = touch[e]
            r_tx[e] = fs[2 * s]
            r_ty[e] = fs[2 * s + 1]
        return nbad
    for e in range(np.uint64(nt)):
        s = touch[e]
        i = pi[s]
        j = pj[s]
        cx = float(cimg[2 * s])
        cy = float(cimg[2 * s + 1])
        ri = radius[i]
        rj = radius[j]
        rsum = ri + rj
        u = r_ti[e]
        nx = r_nx[e]
        ny = r_ny[e]
        fnx = r_fnx[e]
        fny = r_fny[e]
        # orthonormal_axis = n_old x n (z component); +-0 for a new contact (n_old zeroed),
        # which leaves its zero shear force +0 through the rotation, as YADE's 0 does
        a = nold[2 * s] * ny - nold[2 * s + 1] * nx
        # ScGeom::getIncidentVel with avoidGranularRatcheting:
        # w = (v_j - v_i) alpha + w_j x (-r_j n) - w_i x (r_i n) + alpha K c
        alpha = rsum / (rsum - u)
        wx = (((vel[2 * j] - vel[2 * i]) * alpha + omega[j] * (rj * ny))
              + omega[i] * (ri * ny))
        wy = (((vel[2 * j + 1] - vel[2 * i + 1]) * alpha - omega[j] * (rj * nx))
              - omega[i] * (ri * nx))
        wx = wx + alpha * (k00 * cx + k01 * cy)
        wy = wy + alpha * (k10 * cx + k11 * cy)
        dot = nx * wx + ny * wy
        wx = wx - dot * nx
        wy = wy - dot * ny
        # ScGeom::rotate: Fs -= Fs x (0,0,a) (first order, not norm preserving), then -ks*shearInc
        f0 = fs[2 * s]
        f1 = fs[2 * s + 1]
        ks = knks[2 * s + 1]
        tx = (f0 - f1 * a) - ks * (wx * dt)
        ty = (f1 + f0 * a) - ks * (wy * dt)
        maxfs = (fnx * fnx + fny * fny) * tan2
        fs2 = tx * tx + ty * ty
        # Coulomb, strict >, radial return (computed for every contact, kept where sliding)
        ratio = math.sqrt(maxfs) / math.sqrt(fs2)
        slide = fs2 > maxfs
        tx = tx * ratio if slide else tx
        ty = ty * ratio if slide else ty
        fx = -fnx - tx
        fy = -fny - ty
        cross = nx * fy - ny * fx
        r_tx[e] = tx
        r_ty[e] = ty
        r_ti[e] = (ri - 0.5 * u) * cross
        r_tj[e] = (rj - 0.5 * u) * cross
    return nbad


def contact_sum(nt, touch, pi, pj, r_tx, r_ty, r_nx, r_ny, r_fnx, r_fny, r_ti, r_tj, r_bx, r_by,
                nold, fs, out_fn, out_f, out_t, force, torque, out_s, live, s00, s01, s10, s11,
                frictional, accumulate):
    """Store the history of the ``nt`` contacts listed in ``touch`` and sum, in slot order, their
    forces and torques into the bodies (``accumulate``, serial) or store them per slot, and
    their stress terms into ``s_ab`` (serial) or pack them at ``out_s[4 live]`` onwards
    (threaded). Flat views as in :func:`contact_test` (``force`` too; ``out_s``: 4 per
    contact). Returns (live, s00, s01, s10, s11).

    (Keeping the sums of a run of contacts that share body i in registers measured no faster:
    the run ends unpredictably, 1.2 contacts per body.)
    """
    literally(frictional)
    literally(accumulate)
    for e in range(np.uint64(nt)):
        s = touch[e]
        i = pi[s]
        j = pj[s]
        tx = r_tx[e]
        ty = r_ty[e]
        fnx = r_fnx[e]
        fny = r_fny[e]
        if frictional:
            fs[2 * s] = tx
            fs[2 * s + 1] = ty
            fx = -fnx - tx
            fy = -fny - ty
            ti = r_ti[e]
            tj = r_tj[e]
        else:
            fx = -fnx
            fy = -fny
            ti = 0.0
            tj = 0.0
        # getStress sums (Fn + Fs) over contacts, Fs as stored
        gx = fnx + tx
        gy = fny + ty
        nold[2 * s] = r_nx[e]
        nold[2 * s + 1] = r_ny[e]
        out_fn[2 * s] = fnx
        out_fn[2 * s + 1] = fny
        bx = r_bx[e]
        by = r_by[e]
        if accumulate:
            force[2 * i] += fx
            force[2 * i + 1] += fy
            force[2 * j] -= fx
            force[2 * j + 1] -= fy
            if frictional:
                torque[i] += ti
                torque[j] += tj
            s00 += gx * bx
            s01 += gx * by
            s10 += gy * bx
            s11 += gy * by
        else:
            out_f[2 * s] = fx
            out_f[2 * s + 1] = fy
            out_t[2 * s] = ti
            out_t[2 * s + 1] = tj
            out_s[4 * live] = gx * bx
            out_s[4 * live + 1] = gx * by
            out_s[4 * live + 2] = gy * bx
            out_s[4 * live + 3] = gy * by
            live += 1
    return live, s00, s01, s10, s11


# Plain compilations (kernels._flavour binds its own flavour of each in pair_forces' globals).
CONTACT_TEST = njit(contact_test)
CONTACT_LAW = njit(contact_law)
CONTACT_SUM = njit(contact_sum)


def pair_forces(m, pi, pj, cimg, pos, vel, omega, radius, h00, h01, h10, h11, k00, k01, k10, k11,
                dt, young, poisson, tan2, active, nold, fs, knks, out_f, out_t, out_fn, overlap_limit,
                force, torque, frictional, accumulate, stress, out_s, lz, nchunks, touch, codes,
                rows):
    """Every slot of the list; returns how many overlaps exceed ``overlap_limit`` x the smaller
    radius (blow-up). The stress of this step's contacts goes to ``stress`` (2x2, see
    :func:`reference_engine.control.stress_from_sums`). ``touch``, ``codes`` and ``rows``:
    scratch, one block per chunk (:func:`scratch`).

    ``accumulate`` (serial flavours only) adds each contact's force and torques to its bodies;
    otherwise they are stored per slot and :func:`reference_engine.integrate.newton_update`
    gathers them per body. Both sum a body's contributions in ascending slot order from zero, so
    they give the same bits (adding the +0.0 of a slot apart changes no bit: a sum that starts
    at +0.0 is never -0.0). Threaded, each thread takes one chunk of slots and packs the four
    stress products of its contacts into its part of ``out_s`` (m x 4), summed in slot order
    after the parallel loop, so both flavours add the same terms in the same order.

    Per block of :data:`BLOCK` slots: :func:`contact_test`, :func:`contact_law`,
    :func:`contact_sum` (CONTACT_TEST, CONTACT_LAW, CONTACT_SUM: their compiled flavours). In a
    dense packing about half the candidate slots are in contact, and which ones is not
    predictable: a loop that branches on it per slot pays a mispredicted branch for many of them
    and does not vectorise (docs/performance.md §4.3).
    """
    literally(frictional)
    literally(accumulate)
    # Unsigned views of the body indices: numba then skips the negative-index wrap-around on
    # each body load.
    pi = pi.view(np.uint32)
    pj = pj.view(np.uint32)
    # flat views of the [n, 2] and [m, 2] arrays for the passes (see contact_test)
    cimg1 = cimg.reshape(-1)
    pos1 = pos.reshape(-1)
    vel1 = vel.reshape(-1)
    nold1 = nold.reshape(-1)
    fs1 = fs.reshape(-1)
    knks1 = knks.reshape(-1)
    out_fn1 = out_fn.reshape(-1)
    out_f1 = out_f.reshape(-1)
    out_t1 = out_t.reshape(-1)
    force1 = force.reshape(-1)
    out_s1 = out_s.reshape(-1)
    nbad = 0
    s00 = 0.0
    s01 = 0.0
    s10 = 0.0
    s11 = 0.0
    if accumulate:
        for k in range(force.shape[0]):
            force[k, 0] = 0.0
            force[k, 1] = 0.0
            torque[k] = 0.0
        tch = touch[0]
        cod = codes[0]
        rw = rows[0]
        for b0 in range(0, m, BLOCK):
            b1 = min(b0 + BLOCK, m)
            nt = CONTACT_TEST(b0, b1, pi, pj, cimg1, pos1, radius, h00, h01, h10, h11, young,
                              poisson, active, nold1, fs1, knks1, out_fn1, out_f1, out_t1, tch,
                              cod)
            nbad += CONTACT_LAW(nt, tch, pi, pj, cimg1, pos1, vel1, omega, radius, h00, h01, h10,
                                h11, k00, k01, k10, k11, dt, tan2, nold1, fs1, knks1, rw[R_TX],
                                rw[R_TY], rw[R_NX], rw[R_NY], rw[R_FNX], rw[R_FNY], rw[R_TI],
                                rw[R_TJ], rw[R_BX], rw[R_BY], overlap_limit, frictional)
            _, s00, s01, s10, s11 = CONTACT_SUM(nt, tch, pi, pj, rw[R_TX], rw[R_TY], rw[R_NX],
                                                rw[R_NY], rw[R_FNX], rw[R_FNY], rw[R_TI],
                                                rw[R_TJ], rw[R_BX], rw[R_BY], nold1, fs1,
                                                out_fn1, out_f1, out_t1, force1, torque, out_s1,
                                                0, s00, s01, s10, s11, frictional, accumulate)
    else:
        # One chunk of slots per thread (``nchunks``); each packs the stress terms of its
        # contacts at the start of its range of out_s (counts[c] of them), summed in order after
        # the loop. (numba.get_num_threads() here would make the function uncacheable.)
        counts = np.zeros(nchunks, np.int64)
        for c in prange(nchunks):
            lo = c * m // nchunks
            hi = (c + 1) * m // nchunks
            tch = touch[c]
            cod = codes[c]
            rw = rows[c]
            live = lo
            for b0 in range(lo, hi, BLOCK):
                b1 = min(b0 + BLOCK, hi)
                nt = CONTACT_TEST(b0, b1, pi, pj, cimg1, pos1, radius, h00, h01, h10, h11,
                                  young, poisson, active, nold1, fs1, knks1, out_fn1, out_f1,
                                  out_t1, tch, cod)
                nbad += CONTACT_LAW(nt, tch, pi, pj, cimg1, pos1, vel1, omega, radius, h00, h01,
                                    h10, h11, k00, k01, k10, k11, dt, tan2, nold1, fs1, knks1,
                                    rw[R_TX], rw[R_TY], rw[R_NX], rw[R_NY], rw[R_FNX], rw[R_FNY],
                                    rw[R_TI], rw[R_TJ], rw[R_BX], rw[R_BY], overlap_limit,
                                    frictional)
                live, _, _, _, _ = CONTACT_SUM(nt, tch, pi, pj, rw[R_TX], rw[R_TY], rw[R_NX],
                                               rw[R_NY], rw[R_FNX], rw[R_FNY], rw[R_TI], rw[R_TJ],
                                               rw[R_BX], rw[R_BY], nold1, fs1, out_fn1, out_f1,
                                               out_t1, force1, torque, out_s1, live, 0.0, 0.0,
                                               0.0, 0.0, frictional, accumulate)
            counts[c] = live - lo
        for c in range(nchunks):
            lo = c * m // nchunks
            for e in range(lo, lo + counts[c]):
                s00 += out_s[e, 0]
                s01 += out_s[e, 1]
                s10 += out_s[e, 2]
                s11 += out_s[e, 3]
    stress_from_sums(s00, s01, s10, s11, h00, h01, h10, h11, lz, stress)
    return nbad
