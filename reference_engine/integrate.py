"""YADE's NewtonIntegrator for discs in a periodic cell (yade_notes 2): leapfrog with the mean-field
impulse, the convective term and non-viscous (Cundall) damping per component.

Velocities v and spins w are absolute half-step values (they include L x and the mean spin).
With Lp the velocity gradient of the previous step and L the one set this step:

    v_f = v - Lp x                                  (fluctuation, used by the damping only)
    a   = f/m ;  a_c *= 1 - lam sgn(a_c (v_f,c + dt/2 a_c))
    a  += Lp v ;  v += dt a                         (convective term, homoDeform = 2)
    al  = tau/I ; al *= 1 - lam sgn(al (w + dt/2 al)) ; w += dt al
    v  += (L - Lp) x ;  x += v dt ;  w += -(dL_xy - dL_yx)/2

:func:`newton_update` is a plain Python function compiled by :mod:`reference_engine.kernels`
(serial or threaded, exact or fastmath). The per-step non-affine displacement is ``dt (v - L x_n)`` with the velocity after the update:
the part of x_{n+1} - x_n that the affine map (I + dt L) of this step does not explain.
"""
from __future__ import annotations

from numba import njit, prange


@njit(cache=True, inline="always")
def sgn(x):
    """YADE's Mathr::Sign: 1, -1, or 0 (also for NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


def newton_update(n, pos, vel, omega, force, torque, mass, inertia, lp00, lp01, lp10, lp11,
                  l00, l01, l10, l11, d_omega, dt, lam, nonaffine, vfluct, damped, frictional,
                  track_nonaffine):
    """Advance every body by one step; returns how many have a non-finite new state.

    ``lp`` is the previous velocity gradient, ``l`` the one set this step.
    """
    nbad = 0
    half = 0.5 * dt
    for k in prange(n):
        x = pos[k, 0]
        y = pos[k, 1]
        vx = vel[k, 0]
        vy = vel[k, 1]
        m = mass[k]
        ax = force[k, 0] / m
        ay = force[k, 1] / m
        if damped:
            vfx = vx - (lp00 * x + lp01 * y)
            vfy = vy - (lp10 * x + lp11 * y)
            ax = ax * (1.0 - lam * sgn(ax * (vfx + half * ax)))
            ay = ay * (1.0 - lam * sgn(ay * (vfy + half * ay)))
        ax = ax + (lp00 * vx + lp01 * vy)
        ay = ay + (lp10 * vx + lp11 * vy)
        vx = vx + dt * ax
        vy = vy + dt * ay
        w = omega[k]
        if frictional:
            al = torque[k] / inertia[k]
            if damped:
                al = al * (1.0 - lam * sgn(al * (w + half * al)))
            w = w + dt * al
        vx = vx + ((l00 - lp00) * x + (l01 - lp01) * y)
        vy = vy + ((l10 - lp10) * x + (l11 - lp11) * y)
        vel[k, 0] = vx
        vel[k, 1] = vy
        pos[k, 0] = x + vx * dt
        pos[k, 1] = y + vy * dt
        omega[k] = w + d_omega
        if track_nonaffine:
            fx = vx - (l00 * x + l01 * y)
            fy = vy - (l10 * x + l11 * y)
            vfluct[k, 0] = fx
            vfluct[k, 1] = fy
            nonaffine[k, 0] += dt * fx
            nonaffine[k, 1] += dt * fy
        # Finite-ness test without a float reduction (so the loop vectorises).
        nbad += 0 if (abs(vx) < 1e300 and abs(vy) < 1e300 and abs(w) < 1e300) else 1
    return nbad
