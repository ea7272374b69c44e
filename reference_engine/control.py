"""Stress and the strain-rate servo of yade_notes 7.1, run after the force loop of a step.

The stress is YADE's ``utils.getStress()*Lz``: ``sum (Fn + Fs) (x_i - x_j - H c)^T / det3 * Lz``
with ``det3 = H00 (H11 Lz)`` (Eigen's 3x3 determinant of the block-diagonal cell), tension > 0.
The servo sets the next velocity gradient from it:

    isotropic: P = -(s_xx + s_yy)/2 ;  L = diag(e, e)
    shear:     P = -s_yy            ;  L = [[0, gdot], [0, e]]
    e = e_max * clip(g (P - P0)/P0, -1, 1)

written exactly as the Python controller of the YADE script evaluates it.
"""
from __future__ import annotations

from numba import njit

MODE_FIXED = 0   # L held at a given matrix (free motion, fixed-volume shear)
MODE_ISO = 1     # isotropic servo (compaction)
MODE_SHEAR = 2   # simple shear with the sigma_yy servo


@njit(cache=True)
def stress_sum(m, pi, pj, cimg, active, pos, H, out_fn, fs, lz, out):
    """2D stress tensor of the current contacts into ``out`` (2x2)."""
    s00 = 0.0
    s01 = 0.0
    s10 = 0.0
    s11 = 0.0
    for s in range(m):
        if active[s] == 0:
            continue
        i = pi[s]
        j = pj[s]
        cx = float(cimg[s, 0])
        cy = float(cimg[s, 1])
        bx = (pos[i, 0] - pos[j, 0]) - (H[0, 0] * cx + H[0, 1] * cy)
        by = (pos[i, 1] - pos[j, 1]) - (H[1, 0] * cx + H[1, 1] * cy)
        fx = out_fn[s, 0] + fs[s, 0]
        fy = out_fn[s, 1] + fs[s, 1]
        s00 += fx * bx
        s01 += fx * by
        s10 += fy * bx
        s11 += fy * by
    vol = H[0, 0] * (H[1, 1] * lz) - H[1, 0] * (H[0, 1] * lz)
    out[0, 0] = (s00 / vol) * lz
    out[0, 1] = (s01 / vol) * lz
    out[1, 0] = (s10 / vol) * lz
    out[1, 1] = (s11 / vol) * lz


@njit(cache=True, inline="always")
def servo_rate(p, p0, gain, rate_max):
    """e_max * clip(g (P - P0)/P0, -1, 1) with Python's min/max semantics (NaN -> +1)."""
    r = gain * (p - p0) / p0
    r = r if r < 1.0 else 1.0
    r = r if r > -1.0 else -1.0
    return rate_max * r


@njit(cache=True, inline="always")
def next_velocity_gradient(mode, stress, p0, gain, rate_max, l_fixed, out):
    """The L the integrator applies this step (the servo's choice, or the fixed matrix)."""
    if mode == MODE_ISO:
        p = -(stress[0, 0] + stress[1, 1]) / 2.0
        e = servo_rate(p, p0, gain, rate_max)
        out[0, 0] = e
        out[0, 1] = 0.0
        out[1, 0] = 0.0
        out[1, 1] = e
    elif mode == MODE_SHEAR:
        p = -stress[1, 1]
        e = servo_rate(p, p0, gain, rate_max)
        out[0, 0] = 0.0
        out[0, 1] = l_fixed[0, 1]
        out[1, 0] = 0.0
        out[1, 1] = e
    else:
        for a in range(2):
            for b in range(2):
                out[a, b] = l_fixed[a, b]
