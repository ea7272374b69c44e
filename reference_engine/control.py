"""Stress and the strain-rate servo of docs/yade_step.md §7.1, run after the force loop of a step
(the stress sums themselves are taken inside the force loop, contact.pair_forces).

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


@njit(cache=True, inline="always")
def stress_from_sums(s00, s01, s10, s11, h00, h01, h10, h11, lz, out):
    """2D stress tensor into ``out`` (2x2) from the contact sums ``s_ab = sum (Fn + Fs)_a b_b``
    (b = x_i - x_j - H c), summed in slot order by :func:`reference_engine.contact.pair_forces`."""
    vol = h00 * (h11 * lz) - h10 * (h01 * lz)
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
