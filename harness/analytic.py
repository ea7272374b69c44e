"""Closed forms of the analytic scenes and their measurement from a trajectory.

Scenes (explicit bodies, free motion, a frame every step, contacts in every frame):

* two-disc impact, bodies 0 and 1 approaching along the line of centres with zero total momentum:
  contact duration ``pi sqrt(m*/kn)``; with YADE's non-viscous damping lambda the acceleration is
  scaled by ``1 + lambda`` while compressing (force against velocity) and ``1 - lambda`` while
  restituting, so the duration is ``pi/2 (1/w+ + 1/w-)`` with ``w+- = sqrt((1 +- lambda) kn/m*)``
  and the restitution coefficient ``sqrt((1 - lambda)/(1 + lambda))``;
* oblique impact sliding throughout: ``|Fs| = mu |Fn|`` at every contact step, and the spin of
  body 0 changes by ``-sign(v_t) mu J_n r_0/I_0`` with ``J_n = (1 + e) m* v_n`` (normal impulse);
* a periodic chain of four equal discs, compressed by an overlap delta, neighbours given opposite
  tangential velocities below the sliding threshold: they stick and oscillate tangentially with
  ``w^2 = 4 (ks alpha - kn delta/l)/m``: ``alpha = 2r/(2r - delta)`` is YADE's anti-ratcheting
  factor on the shear increment and ``-Fn/l`` (``l = 2r - delta``) the geometric stiffness of a
  chain under compression (the normal force tilts with the contact); rotations cancel by symmetry.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from harness.case import Case, ExplicitPacking, time_step
from harness.trajectory import Trajectory


class AnalyticError(Exception):
    """The scene does not fit the closed form asked for (one line: why)."""


@dataclass(frozen=True)
class Measured:
    value: Optional[float]
    expected: float
    reason: str = ""


def _bodies(case: Case):
    if not isinstance(case.packing, ExplicitPacking):
        raise AnalyticError("analytic checks need an explicit scene (packing.kind: explicit)")
    return case.packing.bodies


def _mass(case: Case, r: float) -> float:
    return case.material.density * math.pi * r * r * case.material.thickness


def _kn(case: Case, ri: float, rj: float) -> float:
    e = case.material.young
    return 2.0 * (e * ri) * (e * rj) / (e * ri + e * rj)


def _damping(case: Case) -> float:
    return float(case.protocol.free.damping) if case.protocol.free is not None else 0.0


def _pair_frames(traj: Trajectory, i: int = 0, j: int = 1) -> list[int]:
    """Contact frames in which bodies i and j touch."""
    out = []
    for c in range(traj.contact_step.shape[0]):
        pairs = traj.contacts(c).pairs
        if np.any((pairs[:, 0] == i) & (pairs[:, 1] == j)):
            out.append(c)
    return out


def _normal_speed(case: Case) -> tuple[float, np.ndarray, float]:
    """Approach speed of bodies 0, 1 along their line of centres, the unit normal and m*."""
    b = _bodies(case)
    if len(b) < 2:
        raise AnalyticError("an impact scene needs two bodies")
    n = np.subtract(b[1].position, b[0].position)
    n = n / np.linalg.norm(n)
    vrel = np.subtract(b[1].velocity, b[0].velocity)
    m0, m1 = _mass(case, b[0].radius), _mass(case, b[1].radius)
    return float(-vrel @ n), n, m0 * m1 / (m0 + m1)


def _overlap(traj: Trajectory, i: int = 0, j: int = 1) -> np.ndarray:
    """Overlap r_i + r_j - |x_j - x_i| of a pair in every frame (nearest image)."""
    pos = traj.position(slice(None))
    d = pos[:, j] - pos[:, i]
    box = traj.box
    frac = np.einsum("fab,fb->fa", np.linalg.inv(box), d)
    d = d - np.einsum("fab,fb->fa", box, np.round(frac))
    return traj.radius[i] + traj.radius[j] - np.hypot(d[:, 0], d[:, 1])


def contact_duration(case: Case, traj: Trajectory) -> Measured:
    """Time bodies 0 and 1 overlap [time]: zero crossings of the overlap, interpolated linearly
    between frames (so the measurement is not limited to whole steps)."""
    b = _bodies(case)
    vn, _, mstar = _normal_speed(case)
    kn = _kn(case, b[0].radius, b[1].radius)
    lam = _damping(case)
    expected = 0.5 * math.pi * (1.0 / math.sqrt((1 + lam) * kn / mstar) + 1.0 / math.sqrt((1 - lam) * kn / mstar))
    u = _overlap(traj)
    t = traj.time
    inside = np.nonzero(u >= 0)[0]
    if inside.size == 0:
        return Measured(None, expected, "the bodies never touched")
    a, z = int(inside[0]), int(inside[-1])
    if a == 0 or z == u.shape[0] - 1:
        return Measured(None, expected, "the contact was under way at the first or last frame")
    if np.any(np.diff(inside) != 1):
        return Measured(None, expected, "the bodies touched more than once")
    t_in = t[a - 1] + (t[a] - t[a - 1]) * (0 - u[a - 1]) / (u[a] - u[a - 1])
    t_out = t[z] + (t[z + 1] - t[z]) * (0 - u[z]) / (u[z + 1] - u[z])
    return Measured(float(t_out - t_in), expected)


def restitution_coefficient(case: Case, traj: Trajectory) -> Measured:
    """Separation speed after / approach speed before, along the initial line of centres [-]."""
    vn, n, _ = _normal_speed(case)
    lam = _damping(case)
    expected = math.sqrt((1 - lam) / (1 + lam))
    frames = _pair_frames(traj)
    if not frames or traj.contact_step[frames[-1]] == traj.contact_step[-1]:
        return Measured(None, expected, "no completed contact")
    v = traj.velocity(traj.n_frames - 1)
    return Measured(float(((v[1] - v[0]) @ n) / vn), expected)


def sliding_force_ratio(case: Case, traj: Trajectory) -> Measured:
    """Mean over contact steps of |Fs| / |Fn| of the pair (0, 1); mu while sliding [-]."""
    mu = case.material.tan_friction
    frames = _pair_frames(traj)
    ratios = []
    for c in frames:
        cf = traj.contacts(c)
        k = int(np.nonzero((cf.pairs[:, 0] == 0) & (cf.pairs[:, 1] == 1))[0][0])
        fn = float(np.hypot(*cf.normal_force[k]))
        if fn > 0:
            ratios.append(float(np.hypot(*cf.shear_force[k])) / fn)
    if not ratios:
        return Measured(None, mu, "no contact step with a normal force")
    return Measured(float(np.mean(ratios)), mu)


def final_spin(case: Case, traj: Trajectory) -> Measured:
    """Spin of body 0 after an impact that slides throughout [rad/time]."""
    b = _bodies(case)
    vn, n, mstar = _normal_speed(case)
    t = np.array([-n[1], n[0]])
    vt = float(np.subtract(b[0].velocity, b[1].velocity) @ t)
    mu = case.material.tan_friction
    lam = _damping(case)
    e = math.sqrt((1 - lam) / (1 + lam))
    jn = (1 + e) * mstar * vn
    r0 = b[0].radius
    i0 = 0.5 * _mass(case, r0) * r0 * r0
    expected = b[0].angular_velocity - math.copysign(1.0, vt) * mu * jn * r0 / i0
    frames = _pair_frames(traj)
    if not frames or traj.contact_step[frames[-1]] == traj.contact_step[-1]:
        return Measured(None, expected, "no completed contact")
    return Measured(float(traj.angular_velocity(traj.n_frames - 1)[0]), expected)


def stick_oscillation_period(case: Case, traj: Trajectory) -> Measured:
    """Period of the tangential oscillation of a sticking chain (body 1's velocity) [time]."""
    b = _bodies(case)
    if len(b) != 4 or len({x.radius for x in b}) != 1:
        raise AnalyticError("the stick scene is a chain of four equal discs")
    r = b[0].radius
    width = case.packing.cell[0]
    delta = 2 * r - width / 4
    if delta <= 0:
        raise AnalyticError("the chain must be compressed: cell width < 8 r")
    m = _mass(case, r)
    kn = case.material.young * r
    ks = kn * case.material.poisson
    alpha = 2 * r / (2 * r - delta)
    expected = 2 * math.pi * math.sqrt(m / (4 * (ks * alpha - kn * delta / (2 * r - delta))))
    vy = traj.velocity(slice(None))[:, 1, 1]
    t = traj.time
    s = np.sign(vy)
    idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
    if idx.size < 3:
        return Measured(None, expected, "fewer than two full oscillations recorded")
    # zero crossings by linear interpolation; half a period between consecutive ones
    tc = t[idx] - vy[idx] * (t[idx + 1] - t[idx]) / (vy[idx + 1] - vy[idx])
    return Measured(float(2 * np.mean(np.diff(tc))), expected)


QUANTITIES = {
    "contact_duration": contact_duration,
    "restitution_coefficient": restitution_coefficient,
    "sliding_force_ratio": sliding_force_ratio,
    "final_spin": final_spin,
    "stick_oscillation_period": stick_oscillation_period,
}


def measure(case: Case, quantity: str, traj: Trajectory) -> Measured:
    """Measured value and closed form of one analytic quantity."""
    if time_step(case) <= 0:  # pragma: no cover - validated
        raise AnalyticError("dt must be positive")
    return QUANTITIES[quantity](case, traj)
