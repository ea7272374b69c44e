"""Contact law of one candidate pair: YADE's Ig2_Sphere_Sphere_ScGeom + Ip2_FrictMat_FrictMat_FrictPhys
+ Law2_ScGeom_FrictPhys_CundallStrack in 2D (docs/yade_step.md §3–§5, §12.1), and the stress sum
of ``utils.getStress()`` over the same contacts (docs/yade_step.md §7.1).

These are plain Python functions; :mod:`reference_engine.kernels` compiles each in the flavours
it needs (serial or threaded, exact or fastmath). A slot of the neighbour list is a candidate pair (i < j, image c). Its history: ``active`` (a
real contact exists), the previous unit normal, the shear force (on j), and kn, ks fixed when the
contact was created. Per step the kernel writes the slot's force on i (``-Fn - Fs``), the torques
on i and j, and the normal force on j (for the stress and the output).

Evaluation order follows YADE's C++ expression by expression (written out in each line), with no
fused multiply-add, so that one step agrees with YADE to round-off (the order of the final force
summation over contacts is the only difference left).

A slot that is not in contact holds zeros in ``fs`` and ``out_fn`` (set when the contact ends, and
for every slot at a list build), so a slot that stays apart costs no stores.
"""
from __future__ import annotations

import math

import numpy as np
from numba import literally, prange

from reference_engine.control import stress_from_sums


def pair_forces(m, pi, pj, cimg, pos, vel, omega, radius, h00, h01, h10, h11, k00, k01, k10, k11,
                dt, young, poisson, tan2, active, nold, fs, knks, out_f, out_t, out_fn, overlap_limit,
                force, torque, frictional, accumulate, stress=None, out_s=None, lz=1.0, nchunks=1):
    """Every slot of the list; returns how many overlaps exceed ``overlap_limit`` x the smaller
    radius (blow-up).

    ``accumulate`` (serial flavours only) adds each slot's force and torques to its bodies
    directly; otherwise they are stored per slot (zeros for a slot not in contact) and
    :func:`reference_engine.integrate.newton_update` gathers them per body. Both sum a body's
    contributions in ascending slot order from zero, so they give the same bits (adding the +0.0
    of a slot apart changes no bit: a sum that starts at +0.0 is never -0.0). Stores into the
    gather's order instead (per body, no indirection there) measured slower: the scattered
    stores of the parallel loop share cache lines between the threads.

    With ``stress`` (2x2) the stress of this step's contacts is written there as well (see
    :func:`reference_engine.control.stress_from_sums`): summed in the loop when serial; when
    threaded, each thread takes one chunk of slots and packs the four products of its contacts
    into its part of ``out_s`` (m x 4), summed in slot order after the parallel loop, so both
    flavours add the same terms in the same order.

    The body is written out in the loop: calling a per-slot function with array arguments
    leaves NRT reference counting inside the loop (~100 ns per slot). Slots that are not in
    contact leave early (in a dense packing about half of them); a branch-free version that
    computes everything for every slot measured slower here, since the loop does not vectorise;
    so did splitting geometry and force law into two passes (more memory traffic than it saves).
    """
    literally(frictional)
    literally(accumulate)
    # Unsigned views of the body indices: numba then skips the negative-index wrap-around on
    # each of the ~12 body loads per slot (~7 % of the loop).
    pi = pi.view(np.uint32)
    pj = pj.view(np.uint32)
    nbad = 0
    if accumulate:
        for k in range(force.shape[0]):
            force[k, 0] = 0.0
            force[k, 1] = 0.0
            torque[k] = 0.0
    s00 = 0.0
    s01 = 0.0
    s10 = 0.0
    s11 = 0.0
    # Threaded: one chunk of slots per thread (``nchunks``); each packs the stress terms of its
    # contacts at the start of its range of out_s (counts[c] of them), summed in order after the
    # loop. (numba.get_num_threads() here would make the function uncacheable.)
    if accumulate:
        nchunks = 1
    counts = np.zeros(nchunks, np.int64)
    for c in prange(nchunks):
        lo = c * m // nchunks
        hi = (c + 1) * m // nchunks
        live = lo
        for s in range(lo, hi):
            i = pi[s]
            j = pj[s]
            cx = float(cimg[s, 0])
            cy = float(cimg[s, 1])
            # Ig2: d = (x_j + H c) - x_i
            hcx = h00 * cx + h01 * cy
            hcy = h10 * cx + h11 * cy
            dx = (pos[j, 0] + hcx) - pos[i, 0]
            dy = (pos[j, 1] + hcy) - pos[i, 1]
            ri = radius[i]
            rj = radius[j]
            rsum = ri + rj
            d2 = dx * dx + dy * dy
            is_new = active[s] == 0
            dist = math.sqrt(d2)
            u = rsum - dist
            # a new pair becomes a contact when (r_i+r_j)^2 - |d|^2 >= 0; any contact ends when u < 0
            # (Law2 then erases it: its history is lost and it exerts no force this step)
            if (is_new and rsum * rsum - d2 < 0.0) or u < 0.0:
                if not is_new:
                    active[s] = 0
                    fs[s, 0] = 0.0
                    fs[s, 1] = 0.0
                    out_fn[s, 0] = 0.0
                    out_fn[s, 1] = 0.0
                if not accumulate:
                    out_f[s, 0] = 0.0
                    out_f[s, 1] = 0.0
                    out_t[s, 0] = 0.0
                    out_t[s, 1] = 0.0
                continue
            nx = dx / dist
            ny = dy / dist
            if is_new:
                # Ip2: kn = 2 kna knb/(kna + knb), ks likewise from ks_a = kn_a * poisson
                kna = young * ri
                knb = young * rj
                ksa = kna * poisson
                ksb = knb * poisson
                knks[s, 0] = 2.0 * kna * knb / (kna + knb)
                knks[s, 1] = 2.0 * ksa * ksb / (ksa + ksb) if ksa + ksb > 0.0 else 0.0
                active[s] = 1
            # Law2: Fn = (kn max(u,0)) n
            fnm = knks[s, 0] * u
            fnx = fnm * nx
            fny = fnm * ny
            if frictional:
                # orthonormal_axis = n_old x n (z component); 0 for a new contact
                a = 0.0 if is_new else nold[s, 0] * ny - nold[s, 1] * nx
                # ScGeom::getIncidentVel with avoidGranularRatcheting:
                # w = (v_j - v_i) alpha + w_j x (-r_j n) - w_i x (r_i n) + alpha K c
                alpha = rsum / (rsum - u)
                wx = ((vel[j, 0] - vel[i, 0]) * alpha + omega[j] * (rj * ny)) + omega[i] * (ri * ny)
                wy = ((vel[j, 1] - vel[i, 1]) * alpha - omega[j] * (rj * nx)) - omega[i] * (ri * nx)
                wx = wx + alpha * (k00 * cx + k01 * cy)
                wy = wy + alpha * (k10 * cx + k11 * cy)
                dot = nx * wx + ny * wy
                wx = wx - dot * nx
                wy = wy - dot * ny
                # ScGeom::rotate: Fs -= Fs x (0,0,a) (first order, not norm preserving), then -ks*shearInc
                f0 = 0.0 if is_new else fs[s, 0]
                f1 = 0.0 if is_new else fs[s, 1]
                ks = knks[s, 1]
                tx = (f0 - f1 * a) - ks * (wx * dt)
                ty = (f1 + f0 * a) - ks * (wy * dt)
                maxfs = (fnx * fnx + fny * fny) * tan2
                fs2 = tx * tx + ty * ty
                if fs2 > maxfs:  # Coulomb, strict >, radial return
                    ratio = math.sqrt(maxfs) / math.sqrt(fs2)
                    tx = tx * ratio
                    ty = ty * ratio
                fs[s, 0] = tx
                fs[s, 1] = ty
                fx = -fnx - tx
                fy = -fny - ty
                cross = nx * fy - ny * fx
                ti = (ri - 0.5 * u) * cross
                tj = (rj - 0.5 * u) * cross
                # getStress sums (Fn + Fs) over contacts, Fs as stored
                gx = fnx + tx
                gy = fny + ty
            else:
                fx = -fnx
                fy = -fny
                ti = 0.0
                tj = 0.0
                gx = fnx + fs[s, 0]
                gy = fny + fs[s, 1]
            nold[s, 0] = nx
            nold[s, 1] = ny
            if accumulate:
                force[i, 0] += fx
                force[i, 1] += fy
                force[j, 0] -= fx
                force[j, 1] -= fy
                if frictional:
                    torque[i] += ti
                    torque[j] += tj
            else:
                out_f[s, 0] = fx
                out_f[s, 1] = fy
                out_t[s, 0] = ti
                out_t[s, 1] = tj
            out_fn[s, 0] = fnx
            out_fn[s, 1] = fny
            nbad += 1 if u > overlap_limit * min(ri, rj) else 0
            if stress is not None:
                # getStress: branch x_i - x_j - H c (not -d: YADE evaluates it in this order)
                bx = (pos[i, 0] - pos[j, 0]) - hcx
                by = (pos[i, 1] - pos[j, 1]) - hcy
                if accumulate:
                    s00 += gx * bx
                    s01 += gx * by
                    s10 += gy * bx
                    s11 += gy * by
                else:
                    out_s[live, 0] = gx * bx
                    out_s[live, 1] = gx * by
                    out_s[live, 2] = gy * bx
                    out_s[live, 3] = gy * by
                    live += 1
        counts[c] = live - lo
    if stress is not None:
        if not accumulate:
            for c in range(nchunks):
                lo = c * m // nchunks
                for e in range(lo, lo + counts[c]):
                    s00 += out_s[e, 0]
                    s01 += out_s[e, 1]
                    s10 += out_s[e, 2]
                    s11 += out_s[e, 3]
        stress_from_sums(s00, s01, s10, s11, h00, h01, h10, h11, lz, stress)
    return nbad
