"""The numpy-only part of ``shear.py``: the plan, the initial state, the frames (no YADE imports).

``shear.py`` runs under YADE's own interpreter (Debian's Python 3.11: numpy, none of the harness'
dependencies) and imports this module by name from its own folder; the harness' tests import it
as ``yade_scripts.plan_io``. Everything here works on plain data or on duck-typed YADE objects
(bodies with ``id`` and ``state``, interactions with ``isReal``, ``cellDist`` and ``phys``,
3x3 matrices indexed ``[i, j]``), so that it runs and is tested without YADE.

* :func:`read_plan`: the plan JSON (``harness.runplan/1``, data only, never evaluated), checked.
* :func:`load_initial_state`: the initial-state ``.npz`` of ``reference_engine/state.py``, with
  the shape checks, and :func:`check_lz` (docs/yade_step.md §9.4).
* :func:`synced_box`, :func:`read_bodies`, :func:`read_contacts`, :func:`frame_arrays`: what a
  frame or a burst holds (keys in ``yade_scripts/README.md``).
* :func:`write_npz`, :func:`write_json`: written as ``PATH.partial``, then renamed.
"""
import json
import math
import os

import numpy as np

if __package__:  # yade_scripts.plan_io (the harness' tests)
    from .schedule import FrameSchedule
else:            # plan_io, imported by shear.py from its own folder
    from schedule import FrameSchedule

PLAN_SCHEMA = "harness.runplan/1"
PHASE_CODE = {"start": 0, "compaction": 1, "shear": 2, "free": 3}
PHASE_KINDS = ("compaction", "shear", "free")


# ------------------------------------------------------------------------------------ the plan
class Plan(object):
    """The values of a ``harness.runplan/1`` plan that ``shear.py`` uses, checked.

    ``phases`` are the plan's phase dicts with ``servo`` added (compaction, or shear at
    ``volume = "servo"``); ``schedule`` is their :class:`schedule.FrameSchedule`, the object
    ``harness.run_plan.RunPlan.frame_steps()`` returns for the same phases.
    """

    def __init__(self, data, source="the plan"):
        if data.get("schema") != PLAN_SCHEMA:
            raise ValueError("%s: not a %s plan (schema = %r)" % (source, PLAN_SCHEMA, data.get("schema")))
        self.data = data
        self.dt = float(data["dt"])
        self.lz = float(data["lz"])
        self.verlet_dist = float(data["verlet_dist"])
        self.contacts_every = int(data["contacts_every"])
        self.burst_lags = [int(m) for m in data.get("burst_lags", [])]
        self.burst_origins = set(int(f) for f in data.get("burst_origins", []))
        self.frames_dir = str(data["frames_dir"])
        self.initial_state = data["initial_state"]
        self.material = data["material"]
        self.phases = [dict(p) for p in data["phases"]]
        if not self.frames_dir:
            raise ValueError("the plan has no frames_dir")
        if not (self.dt > 0.0 and math.isfinite(self.dt)):
            raise ValueError("dt must be a positive finite number (found %r)" % self.dt)
        if self.contacts_every < 1:
            raise ValueError("contacts_every must be >= 1 (found %r)" % self.contacts_every)
        for ph in self.phases:
            if ph["kind"] not in PHASE_KINDS:
                raise ValueError("unknown phase kind %r" % ph["kind"])
            if int(ph["steps"]) < 1 or int(ph["frame_every"]) < 1:
                raise ValueError("phase %s: steps and frame_every must be >= 1" % ph["kind"])
            ph["servo"] = ph["kind"] == "compaction" or (
                ph["kind"] == "shear" and ph.get("volume", "servo") == "servo")
            if ph["servo"] and not float(ph["pressure"]) > 0.0:
                raise ValueError("phase %s: the servo needs pressure > 0 (found %r)"
                                 % (ph["kind"], ph["pressure"]))
        self.schedule = FrameSchedule(self.phases)


def read_plan(path):
    """The checked :class:`Plan` of the JSON file ``path``."""
    with open(path, encoding="utf-8") as fh:
        data = json.load(fh)
    return Plan(data, source=str(path))


# ---------------------------------------------------------------------------- the initial state
class InitialState(object):
    """The arrays of an initial-state ``.npz`` (float64 copies): ``radius``, ``mass``,
    ``inertia``, ``position`` [N,2], ``velocity`` [N,2], ``spin`` (``angular_velocity``) [N] and
    ``cell`` [2,2]."""

    def __init__(self, radius, mass, inertia, position, velocity, spin, cell, source="the initial state"):
        self.radius, self.mass, self.inertia = radius, mass, inertia
        self.position, self.velocity, self.spin, self.cell = position, velocity, spin, cell
        n = self.n = int(radius.shape[0])
        if n < 1 or position.shape != (n, 2) or velocity.shape != (n, 2) or spin.shape != (n,) \
                or mass.shape != (n,) or inertia.shape != (n,) or cell.shape != (2, 2):
            raise ValueError("initial state %s: inconsistent array shapes" % source)


def load_initial_state(path):
    """The checked :class:`InitialState` of the ``.npz`` file ``path``."""
    with np.load(path, allow_pickle=False) as z:
        arrays = [np.array(z[key], dtype=np.float64) for key in
                  ("radius", "mass", "inertia", "position", "velocity", "angular_velocity", "cell")]
    return InitialState(*arrays, source=path)


def check_lz(radius, verlet_dist, lz):
    """Refuse a cell depth YADE's periodic collider cannot take (docs/yade_step.md §9.4): on z it
    needs span_z = 2 r_max + 2 sweep < Lz/2, otherwise it throws, or, beyond 0.99 Lz, aborts on
    an assert (exit 134, no traceback). ``sweep`` is ``verlet_dist``, or ``-verlet_dist`` times
    the smallest radius when negative (YADE's relative form)."""
    r_max = float(np.max(radius))
    sweep = verlet_dist if verlet_dist >= 0.0 else -verlet_dist * float(np.min(radius))
    span_z = 2.0 * r_max + 2.0 * sweep
    if not span_z < 0.5 * lz:
        raise ValueError(
            "lz = %g is too small for YADE's periodic collider: it needs 2*r_max + 2*verlet_dist = "
            "%g < lz/2 (docs/yade_step.md#s9-4); use lz >= %g" % (lz, span_z, 2.5 * span_z))
    return span_z


# ----------------------------------------------------------------------------------- the frames
def synced_box(hsize, velgrad, dt):
    """The cell the positions of the current step belong to [2,2]: ``hSize`` advanced by the
    pending prologue ``H += (dt L) H``, in plain floats (as Eigen's 3x3 product sums, no fused
    multiply-add). ``hsize`` and ``velgrad`` are YADE's ``O.cell.hSize`` and ``O.cell.velGrad``
    (anything indexed ``[i, j]``)."""
    H, L = hsize, velgrad
    h = [[H[0, 0], H[0, 1]], [H[1, 0], H[1, 1]]]
    G = [[dt * L[0, 0], dt * L[0, 1]], [dt * L[1, 0], dt * L[1, 1]]]
    return np.array([[h[i][j] + (G[i][0] * h[0][j] + G[i][1] * h[1][j]) for j in range(2)]
                     for i in range(2)], dtype=np.float64)


def top_left(m):
    """The x-y block [2,2] of a 3x3 matrix indexed ``[i, j]`` (velGrad, the stress)."""
    return np.array([[m[0, 0], m[0, 1]], [m[1, 0], m[1, 1]]], np.float64)


def read_bodies(bodies, n, velocities=True):
    """Unwrapped centres [N,2] of ``bodies`` (YADE's ``O.bodies``, ids 0..N-1) and, with
    ``velocities``, their velocities [N,2] and spins ``angVel[2]`` [N] (else None, None)."""
    pos = np.empty((n, 2), np.float64)
    if not velocities:
        for b in bodies:
            p = b.state.pos
            pos[b.id, 0], pos[b.id, 1] = p[0], p[1]
        return pos, None, None
    vel = np.empty((n, 2), np.float64)
    omega = np.empty(n, np.float64)
    for b in bodies:
        s = b.state
        p, v = s.pos, s.vel
        k = b.id
        pos[k, 0], pos[k, 1] = p[0], p[1]
        vel[k, 0], vel[k, 1] = v[0], v[1]
        omega[k] = s.angVel[2]
    return pos, vel, omega


def read_contacts(interactions):
    """Real interactions of ``interactions`` (YADE's ``O.interactions``): pairs [M,2] (id1 < id2,
    sorted), cellDist [M,2], normal and shear force on id2 [M,2]."""
    rows = []
    for I in interactions:
        if not I.isReal:
            continue
        i, j = I.id1, I.id2
        c = I.cellDist
        fn = I.phys.normalForce
        fs = I.phys.shearForce
        if i < j:
            rows.append((i, j, c[0], c[1], fn[0], fn[1], fs[0], fs[1]))
        else:  # never seen for spheres; swap roles: image -c, forces on the other body
            rows.append((j, i, -c[0], -c[1], -fn[0], -fn[1], -fs[0], -fs[1]))
    rows.sort(key=lambda t: (t[0], t[1]))
    m = len(rows)
    pairs = np.zeros((m, 2), np.int32)
    image = np.zeros((m, 2), np.int32)
    fnorm = np.zeros((m, 2), np.float64)
    fshear = np.zeros((m, 2), np.float64)
    for k, t in enumerate(rows):
        pairs[k, 0], pairs[k, 1] = t[0], t[1]
        image[k, 0], image[k, 1] = t[2], t[3]
        fnorm[k, 0], fnorm[k, 1] = t[4], t[5]
        fshear[k, 0], fshear[k, 1] = t[6], t[7]
    return pairs, image, fnorm, fshear


def frame_arrays(step, time, strain, phase, position, velocity, angular_velocity, box, velgrad,
                 stress, contacts=None):
    """The arrays of one frame file (keys in yade_scripts/README.md); ``velgrad`` and ``stress``
    are 3x3 (their x-y block is stored), ``contacts`` the tuple of :func:`read_contacts`."""
    arrays = {
        "step": np.array(step, np.int64),
        "time": np.array(time, np.float64),
        "strain": np.array(strain, np.float64),
        "phase": np.array(PHASE_CODE[phase], np.int64),
        "position": position,
        "velocity": velocity,
        "angular_velocity": angular_velocity,
        "box": box,
        "velocity_gradient": top_left(velgrad),
        "stress": top_left(stress),
    }
    if contacts is not None:
        arrays["pairs"], arrays["image"], arrays["normal_force"], arrays["shear_force"] = contacts
    return arrays


def frame_path(frames_dir, number):
    return os.path.join(frames_dir, "frame_%06d.npz" % number)


def burst_path(frames_dir, origin_no):
    return os.path.join(frames_dir, "burst_%06d.npz" % origin_no)


def write_npz(path, arrays):
    """``np.savez`` of ``arrays`` into ``path``, atomically (``PATH.partial``, then renamed)."""
    tmp = path + ".partial"
    with open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    os.replace(tmp, path)


def write_json(path, obj):
    """``obj`` as indented JSON with sorted keys into ``path``, atomically."""
    tmp = path + ".partial"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(obj, fh, indent=1, sort_keys=True)
        fh.write("\n")
    os.replace(tmp, path)
