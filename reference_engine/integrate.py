"""YADE's NewtonIntegrator for discs in a periodic cell (docs/yade_step.md §2): leapfrog with the
mean-field impulse, the convective term and non-viscous (Cundall) damping per component.

Velocities v and spins w are absolute half-step values (they include L x and the mean spin).
With Lp the velocity gradient of the previous step and L the one set this step:

    v_f = v - Lp x                                  (fluctuation, used by the damping only)
    a   = f/m ;  a_c *= 1 - lam sgn(a_c (v_f,c + dt/2 a_c))
    a  += Lp v ;  v += dt a                         (convective term, homoDeform = 2)
    al  = tau/I ; al *= 1 - lam sgn(al (w + dt/2 al)) ; w += dt al
    v  += (L - Lp) x ;  x += v dt ;  w += -(dL_xy - dL_yx)/2

Without rotation (``rotating`` false: frictionless discs, or ``material.rotation: false``) the
torque is not integrated: ``w`` changes only by the mean-field spin kick of the last line, so every
disc keeps the spin of the imposed flow (-L_xy/2 once sheared) and no rotational fluctuation.

:func:`newton_update` is a plain Python function compiled by :mod:`reference_engine.kernels`
(serial or threaded, exact or fastmath). The per-step non-affine displacement is ``dt (v - L x_n)`` with the velocity after the update:
the part of x_{n+1} - x_n that the affine map (I + dt L) of this step does not explain.
"""
from __future__ import annotations

from numba import literally, njit, prange

# Threaded flavours sum each body's slot forces here (kernels._flavour rebinds it per flavour:
# a compile-time constant, so the serial loop has no inner loop and vectorises).
GATHER = False


@njit(cache=True, inline="always")
def sgn(x):
    """YADE's Mathr::Sign: 1, -1, or 0 (also for NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


def newton_update(n, pos, vel, omega, force, torque, mass, inertia, lp00, lp01, lp10, lp11,
                  l00, l01, l10, l11, d_omega, dt, lam, nonaffine, vfluct, damped, rotating,
                  track_nonaffine, xref, a00, a01, a10, a11, thr2, row_ptr, jinc_ptr, jinc, out_f,
                  out_t, nchunks):
    """Advance every body by one step; returns (how many have a non-finite new state, how many
    moved further than sqrt(thr2) from the affine image ``A xref`` of their position at the last
    list build: the next step's :func:`reference_engine.partition.count_beyond`, fused here).

    ``lp`` is the previous velocity gradient, ``l`` the one set this step. The [n, 2] arrays
    (pos, vel, force, nonaffine, vfluct, xref; out_f and out_t [m, 2]) come as flat views, x at
    2k and y at 2k + 1: with a constant stride LLVM vectorises the serial loop (~2.5x; with
    ``a[k, 0]`` the stride is a run-time shape). With ``GATHER`` (threaded flavours) each body
    first sums the slot forces of :func:`reference_engine.contact.pair_forces` in ascending slot
    order: its slots as j, then its row (:func:`reference_engine.partition.build_incidence`);
    each thread gathers its chunk of bodies in a loop of its own and then updates them (one
    loop over gather and update measured 2x slower: it does not vectorise), through views of
    its chunk indexed from 0 (a loop from the chunk's first body does not vectorise either: the
    threaded update took 2x the serial one's time on one thread).
    The flags are compile-time (``literally``): with run-time flags the loop measured 2x slower.
    ``rotating``: the torques are gathered and integrated (frictional discs with rotation on).
    """
    literally(damped)
    literally(rotating)
    literally(track_nonaffine)
    nbad = 0
    nfar = 0
    half = 0.5 * dt
    # Threaded: one chunk of bodies per thread (``nchunks``), gathered first in a loop of its own,
    # so that the update loop still vectorises. Serial: one chunk, nothing to gather.
    if not GATHER:
        nchunks = 1
    for c in prange(nchunks):
        lo = c * n // nchunks
        hi = (c + 1) * n // nchunks
        if GATHER:
            for k in range(lo, hi):
                # ForceResetter + addForce, in ascending slot order
                fx = 0.0
                fy = 0.0
                t = 0.0
                for e in range(jinc_ptr[k], jinc_ptr[k + 1]):
                    s = jinc[e]
                    fx -= out_f[2 * s]
                    fy -= out_f[2 * s + 1]
                    if rotating:
                        t += out_t[2 * s + 1]
                for s in range(row_ptr[k], row_ptr[k + 1]):
                    fx += out_f[2 * s]
                    fy += out_f[2 * s + 1]
                    if rotating:
                        t += out_t[2 * s]
                force[2 * k] = fx
                force[2 * k + 1] = fy
                torque[k] = t
        # the chunk's bodies as views from 0 (see the docstring)
        cforce = force[2 * lo:2 * hi]
        ctorque = torque[lo:hi]
        cpos = pos[2 * lo:2 * hi]
        cvel = vel[2 * lo:2 * hi]
        comega = omega[lo:hi]
        cmass = mass[lo:hi]
        cinertia = inertia[lo:hi]
        cnonaffine = nonaffine[2 * lo:2 * hi]
        cvfluct = vfluct[2 * lo:2 * hi]
        cxref = xref[2 * lo:2 * hi]
        for k in range(hi - lo):
            fx = cforce[2 * k]
            fy = cforce[2 * k + 1]
            t = ctorque[k]
            x = cpos[2 * k]
            y = cpos[2 * k + 1]
            vx = cvel[2 * k]
            vy = cvel[2 * k + 1]
            m = cmass[k]
            ax = fx / m
            ay = fy / m
            if damped:
                vfx = vx - (lp00 * x + lp01 * y)
                vfy = vy - (lp10 * x + lp11 * y)
                ax = ax * (1.0 - lam * sgn(ax * (vfx + half * ax)))
                ay = ay * (1.0 - lam * sgn(ay * (vfy + half * ay)))
            ax = ax + (lp00 * vx + lp01 * vy)
            ay = ay + (lp10 * vx + lp11 * vy)
            vx = vx + dt * ax
            vy = vy + dt * ay
            w = comega[k]
            if rotating:
                al = t / cinertia[k]
                if damped:
                    al = al * (1.0 - lam * sgn(al * (w + half * al)))
                w = w + dt * al
            vx = vx + ((l00 - lp00) * x + (l01 - lp01) * y)
            vy = vy + ((l10 - lp10) * x + (l11 - lp11) * y)
            px = x + vx * dt
            py = y + vy * dt
            cvel[2 * k] = vx
            cvel[2 * k + 1] = vy
            cpos[2 * k] = px
            cpos[2 * k + 1] = py
            comega[k] = w + d_omega
            if track_nonaffine:
                fx = vx - (l00 * x + l01 * y)
                fy = vy - (l10 * x + l11 * y)
                cvfluct[2 * k] = fx
                cvfluct[2 * k + 1] = fy
                cnonaffine[2 * k] += dt * fx
                cnonaffine[2 * k + 1] += dt * fy
            # Finite-ness test without a float reduction (so the loop vectorises).
            nbad += 0 if (abs(vx) < 1e300 and abs(vy) < 1e300 and abs(w) < 1e300) else 1
            # partition.count_beyond's test of the new position, same expression
            ex = px - (a00 * cxref[2 * k] + a01 * cxref[2 * k + 1])
            ey = py - (a10 * cxref[2 * k] + a11 * cxref[2 * k + 1])
            nfar += 1 if ex * ex + ey * ey >= thr2 else 0
    return nbad, nfar
