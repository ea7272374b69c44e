"""YADE's NewtonIntegrator for discs in a periodic cell (yade_notes 2): leapfrog with the mean-field
impulse, the convective term and non-viscous (Cundall) damping per component.

Velocities v and spins w are absolute half-step values (they include L x and the mean spin).
With Lp the velocity gradient of the previous step and L the one set this step:

    v_f = v - Lp x                                  (fluctuation, used by the damping only)
    a   = f/m ;  a_c *= 1 - lam sgn(a_c (v_f,c + dt/2 a_c))
    a  += Lp v ;  v += dt a                         (convective term, homoDeform = 2)
    al  = tau/I ; al *= 1 - lam sgn(al (w + dt/2 al)) ; w += dt al
    v  += (L - Lp) x ;  x += v dt ;  w += -(dL_xy - dL_yx)/2

The per-step non-affine displacement is ``dt (v - L x_n)`` with the velocity after the update:
the part of x_{n+1} - x_n that the affine map (I + dt L) of this step does not explain.
"""
from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def sgn(x):
    """YADE's Mathr::Sign: 1, -1, or 0 (also for NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True, inline="always")
def newton_body(k, pos, vel, omega, force, torque, mass, inertia, Lp, L, d_omega, dt, lam,
                nonaffine, vfluct, damped, frictional, track_nonaffine):
    """Advance body k by one step; returns 1 when its new state is not finite."""
    x = pos[k, 0]
    y = pos[k, 1]
    vx = vel[k, 0]
    vy = vel[k, 1]
    m = mass[k]
    ax = force[k, 0] / m
    ay = force[k, 1] / m
    if damped:
        half = 0.5 * dt
        vfx = vx - (Lp[0, 0] * x + Lp[0, 1] * y)
        vfy = vy - (Lp[1, 0] * x + Lp[1, 1] * y)
        ax = ax * (1.0 - lam * sgn(ax * (vfx + half * ax)))
        ay = ay * (1.0 - lam * sgn(ay * (vfy + half * ay)))
    ax = ax + (Lp[0, 0] * vx + Lp[0, 1] * vy)
    ay = ay + (Lp[1, 0] * vx + Lp[1, 1] * vy)
    vx = vx + dt * ax
    vy = vy + dt * ay
    w = omega[k]
    if frictional:
        al = torque[k] / inertia[k]
        if damped:
            al = al * (1.0 - lam * sgn(al * (w + (0.5 * dt) * al)))
        w = w + dt * al
    vx = vx + ((L[0, 0] - Lp[0, 0]) * x + (L[0, 1] - Lp[0, 1]) * y)
    vy = vy + ((L[1, 0] - Lp[1, 0]) * x + (L[1, 1] - Lp[1, 1]) * y)
    vel[k, 0] = vx
    vel[k, 1] = vy
    pos[k, 0] = x + vx * dt
    pos[k, 1] = y + vy * dt
    omega[k] = w + d_omega
    if track_nonaffine:
        fx = vx - (L[0, 0] * x + L[0, 1] * y)
        fy = vy - (L[1, 0] * x + L[1, 1] * y)
        vfluct[k, 0] = fx
        vfluct[k, 1] = fy
        nonaffine[k, 0] += dt * fx
        nonaffine[k, 1] += dt * fy
    # Finite-ness test without a float reduction (so the loop vectorises).
    bad = not (abs(vx) < 1e300 and abs(vy) < 1e300 and abs(w) < 1e300)
    return 1 if bad else 0
