"""Contact law of one candidate pair: YADE's Ig2_Sphere_Sphere_ScGeom + Ip2_FrictMat_FrictMat_FrictPhys
+ Law2_ScGeom_FrictPhys_CundallStrack in 2D (yade_notes 3-5, 12.1).

A slot of the neighbour list is a candidate pair (i < j, image c). Its history: ``active`` (a
real contact exists), the previous unit normal, the shear force (on j), and kn, ks fixed when the
contact was created. Per step the kernel writes the slot's force on i (``-Fn - Fs``), the torques
on i and j, and the normal force on j (for the stress and the output).

Evaluation order follows YADE's C++ expression by expression (written out in each line), with no
fused multiply-add, so that one step agrees with YADE to round-off (the order of the final force
summation over contacts is the only difference left).
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def zero_slot(s, out_f, out_t, out_fn):
    out_f[s, 0] = 0.0
    out_f[s, 1] = 0.0
    out_t[s, 0] = 0.0
    out_t[s, 1] = 0.0
    out_fn[s, 0] = 0.0
    out_fn[s, 1] = 0.0


@njit(cache=True, inline="always")
def pair_force(s, pi, pj, cimg, pos, vel, omega, radius, H, K, dt, young, poisson, tan2,
               active, nold, fs, knks, out_f, out_t, out_fn, overlap_limit, frictional):
    """One slot; returns 1 when the overlap exceeds ``overlap_limit`` x the smaller radius (blow-up)."""
    i = pi[s]
    j = pj[s]
    cx = float(cimg[s, 0])
    cy = float(cimg[s, 1])
    # Ig2: d = (x_j + H c) - x_i
    shx = H[0, 0] * cx + H[0, 1] * cy
    shy = H[1, 0] * cx + H[1, 1] * cy
    dx = (pos[j, 0] + shx) - pos[i, 0]
    dy = (pos[j, 1] + shy) - pos[i, 1]
    ri = radius[i]
    rj = radius[j]
    rsum = ri + rj
    d2 = dx * dx + dy * dy
    is_new = active[s] == 0
    if is_new and rsum * rsum - d2 < 0.0:
        zero_slot(s, out_f, out_t, out_fn)
        return 0
    dist = math.sqrt(d2)
    nx = dx / dist
    ny = dy / dist
    u = rsum - dist
    if u < 0.0:  # Law2: contact opened, its history is lost (no force this step)
        active[s] = 0
        fs[s, 0] = 0.0
        fs[s, 1] = 0.0
        zero_slot(s, out_f, out_t, out_fn)
        return 0
    if is_new:
        # Ip2: kn = 2 kna knb/(kna + knb), ks likewise from ks_a = kn_a * poisson
        kna = young * ri
        knb = young * rj
        knks[s, 0] = 2.0 * kna * knb / (kna + knb)
        if frictional:
            ksa = kna * poisson
            ksb = knb * poisson
            knks[s, 1] = 2.0 * ksa * ksb / (ksa + ksb) if ksa + ksb > 0.0 else 0.0
        else:
            knks[s, 1] = 0.0
        fs[s, 0] = 0.0
        fs[s, 1] = 0.0
        active[s] = 1
        a = 0.0
    else:
        # orthonormal_axis = n_old x n (z component)
        a = nold[s, 0] * ny - nold[s, 1] * nx
    nold[s, 0] = nx
    nold[s, 1] = ny
    kn = knks[s, 0]
    # Law2: Fn = (kn max(u,0)) n
    fnm = kn * u
    fnx = fnm * nx
    fny = fnm * ny
    if frictional:
        ks = knks[s, 1]
        # ScGeom::getIncidentVel with avoidGranularRatcheting:
        # w = (v_j - v_i) alpha + w_j x (-r_j n) - w_i x (r_i n) + alpha K c
        alpha = rsum / (rsum - u)
        wx = ((vel[j, 0] - vel[i, 0]) * alpha + omega[j] * (rj * ny)) + omega[i] * (ri * ny)
        wy = ((vel[j, 1] - vel[i, 1]) * alpha - omega[j] * (rj * nx)) - omega[i] * (ri * nx)
        kcx = K[0, 0] * cx + K[0, 1] * cy
        kcy = K[1, 0] * cx + K[1, 1] * cy
        wx = wx + alpha * kcx
        wy = wy + alpha * kcy
        dot = nx * wx + ny * wy
        wx = wx - dot * nx
        wy = wy - dot * ny
        dsx = wx * dt
        dsy = wy * dt
        # ScGeom::rotate: Fs -= Fs x (0,0,a)  (first order, not norm preserving)
        f0 = fs[s, 0]
        f1 = fs[s, 1]
        tx = f0 - f1 * a
        ty = f1 + f0 * a
        tx = tx - ks * dsx
        ty = ty - ks * dsy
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
        out_t[s, 0] = (ri - 0.5 * u) * cross
        out_t[s, 1] = (rj - 0.5 * u) * cross
    else:
        fx = -fnx
        fy = -fny
        out_t[s, 0] = 0.0
        out_t[s, 1] = 0.0
    out_f[s, 0] = fx
    out_f[s, 1] = fy
    out_fn[s, 0] = fnx
    out_fn[s, 1] = fny
    return 1 if u > overlap_limit * min(ri, rj) else 0


@njit(cache=True, inline="always")
def gather_body(k, inc_ptr, inc, out_f, out_t, force, torque, frictional):
    """Sum a body's slot contributions in ascending slot order (ForceResetter + addForce)."""
    fx = 0.0
    fy = 0.0
    t = 0.0
    for e in range(inc_ptr[k], inc_ptr[k + 1]):
        code = inc[e]
        s = code >> 1
        if code & 1:
            fx -= out_f[s, 0]
            fy -= out_f[s, 1]
            if frictional:
                t += out_t[s, 1]
        else:
            fx += out_f[s, 0]
            fy += out_f[s, 1]
            if frictional:
                t += out_t[s, 0]
    force[k, 0] = fx
    force[k, 1] = fy
    torque[k] = t
