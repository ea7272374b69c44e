# -*- coding: utf-8 -*-
"""YADE side of the harness: run one plan (harness.runplan/1) and write .npz frames.

Run by ``launch.py`` under YADE's own interpreter (no harness imports here: Debian's Python has
numpy but not the harness' dependencies)::

    python3.11 yade_scripts/launch.py yade_scripts/shear.py PLAN.json

The plan is JSON data (never evaluated); the initial state is the .npz of
``reference_engine/state.py``. The scene and the controller follow yade_notes sections 9 and 11:
discs as spheres at z = lz/2 with ``blockedDOFs='zXY'`` and disc mass/inertia, one FrictMat, the
engine list ForceResetter / InsertionSortCollider / InteractionLoop / PyRunner controller
(iterPeriod=1, initRun=True) / NewtonIntegrator, built once; fixed ``O.dt``; flips done by the
controller (dynamics-neutral, section 6.5).

Frames (``frames_dir/frame_%06d.npz``, written atomically) follow RunPlan.frame_steps(); the
keys are listed in yade_scripts/README.md. After each burst origin frame (``burst_origins``) the
positions and the cell are also recorded at the ``burst_lags`` steps that follow
(``frames_dir/burst_%06d.npz``, see run_burst). ``frames_dir/done.json`` is written last.
"""
import json
import math
import os
import sys
import time

import numpy as np

import yade
from yade import O, utils
from yade.wrapper import (Bo1_Sphere_Aabb, ForceResetter, FrictMat, Ig2_Sphere_Sphere_ScGeom,
                          InsertionSortCollider, InteractionLoop, Ip2_FrictMat_FrictMat_FrictPhys,
                          Law2_ScGeom_FrictPhys_CundallStrack, NewtonIntegrator, PyRunner)
from yade.minieigenHP import Matrix3, Vector3

PLAN_SCHEMA = "harness.runplan/1"
PHASE_CODE = {"start": 0, "compaction": 1, "shear": 2, "free": 3}

# ------------------------------------------------------------------------------------ the plan
if len(sys.argv) != 2:
    raise SystemExit("usage: launch.py shear.py PLAN.json")
with open(sys.argv[1], encoding="utf-8") as fh:
    plan = json.load(fh)
if plan.get("schema") != PLAN_SCHEMA:
    raise ValueError("%s: not a %s plan (schema = %r)" % (sys.argv[1], PLAN_SCHEMA, plan.get("schema")))

DT = float(plan["dt"])
LZ = float(plan["lz"])
VERLET = float(plan["verlet_dist"])
CONTACTS_EVERY = int(plan["contacts_every"])
BURST_LAGS = [int(m) for m in plan.get("burst_lags", [])]
BURST_ORIGINS = set(int(f) for f in plan.get("burst_origins", []))
FRAMES_DIR = str(plan["frames_dir"])
MAT = plan["material"]
PHASES = [dict(p) for p in plan["phases"]]
if not FRAMES_DIR:
    raise ValueError("the plan has no frames_dir")
if not (DT > 0.0 and math.isfinite(DT)):
    raise ValueError("dt must be a positive finite number (found %r)" % DT)
if CONTACTS_EVERY < 1:
    raise ValueError("contacts_every must be >= 1 (found %r)" % CONTACTS_EVERY)
for ph in PHASES:
    if ph["kind"] not in ("compaction", "shear", "free"):
        raise ValueError("unknown phase kind %r" % ph["kind"])
    if int(ph["steps"]) < 1 or int(ph["frame_every"]) < 1:
        raise ValueError("phase %s: steps and frame_every must be >= 1" % ph["kind"])
    ph["servo"] = ph["kind"] == "compaction" or (ph["kind"] == "shear" and ph.get("volume", "servo") == "servo")
    if ph["servo"] and not float(ph["pressure"]) > 0.0:
        raise ValueError("phase %s: the servo needs pressure > 0 (found %r)" % (ph["kind"], ph["pressure"]))


def frame_steps():
    """(global step, frame number, phase kind): the same rule as harness.run_plan.RunPlan.frame_steps."""
    out = [(0, 0, "start")]
    step = 0
    for p in PHASES:
        n, every = int(p["steps"]), int(p["frame_every"])
        for k in range(1, n + 1):
            if k % every == 0 or k == n:
                out.append((step + k, len(out), p["kind"]))
        step += n
    return out


# ---------------------------------------------------------------------------- the initial state
with np.load(plan["initial_state"], allow_pickle=False) as z:
    radius = np.array(z["radius"], dtype=np.float64)
    mass = np.array(z["mass"], dtype=np.float64)
    inertia = np.array(z["inertia"], dtype=np.float64)
    position = np.array(z["position"], dtype=np.float64)
    velocity = np.array(z["velocity"], dtype=np.float64)
    spin = np.array(z["angular_velocity"], dtype=np.float64)
    cell = np.array(z["cell"], dtype=np.float64)
N = int(radius.shape[0])
if N < 1 or position.shape != (N, 2) or velocity.shape != (N, 2) or spin.shape != (N,) \
        or mass.shape != (N,) or inertia.shape != (N,) or cell.shape != (2, 2):
    raise ValueError("initial state %s: inconsistent array shapes" % plan["initial_state"])

# Lz requirement (yade_notes 9.4): on z the collider needs span_z = 2 r_max + 2 sweep < Lz/2,
# otherwise it throws, or, beyond 0.99 Lz, aborts on an assert (exit 134, no traceback).
R_MAX = float(radius.max())
SWEEP = VERLET if VERLET >= 0.0 else -VERLET * float(radius.min())
SPAN_Z = 2.0 * R_MAX + 2.0 * SWEEP
if not SPAN_Z < 0.5 * LZ:
    raise ValueError(
        "lz = %g is too small for YADE's periodic collider: it needs 2*r_max + 2*verlet_dist = "
        "%g < lz/2 (yade_notes 9.4); use lz >= %g" % (LZ, SPAN_Z, 2.5 * SPAN_Z))

# ------------------------------------------------------------------------------------- the scene
O.reset()
O.periodic = True
O.cell.hSize = Matrix3(float(cell[0, 0]), float(cell[0, 1]), 0.0,
                       float(cell[1, 0]), float(cell[1, 1]), 0.0,
                       0.0, 0.0, LZ)
O.cell.flipFlippable = False
mat_id = O.materials.append(FrictMat(young=float(MAT["young"]), poisson=float(MAT["poisson"]),
                                     frictionAngle=float(MAT["friction_angle"]),
                                     density=float(MAT["density"]), label="discs"))
bodies = []
for i in range(N):
    b = utils.sphere((float(position[i, 0]), float(position[i, 1]), 0.5 * LZ), float(radius[i]),
                     material=mat_id)
    b.state.blockedDOFs = "zXY"
    b.state.mass = float(mass[i])
    ii = float(inertia[i])
    b.state.inertia = Vector3(ii, ii, ii)
    b.state.vel = Vector3(float(velocity[i, 0]), float(velocity[i, 1]), 0.0)
    b.state.angVel = Vector3(0.0, 0.0, float(spin[i]))
    bodies.append(b)
ids = O.bodies.append(bodies)
if list(ids) != list(range(N)):
    raise RuntimeError("YADE gave body ids %r..., expected 0..N-1" % (list(ids)[:5],))

collider = InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=VERLET, label="collider")
O.engines = [
    ForceResetter(),
    collider,
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    PyRunner(command="ctrl()", iterPeriod=1, initRun=True, label="controller"),
    NewtonIntegrator(damping=float(PHASES[0]["damping"]) if PHASES else 0.0,
                     gravity=(0, 0, 0), label="newton"),
]
O.dt = DT
newton = O.engines[-1]

# ------------------------------------------------------------------------------- the controller
ZERO3 = Matrix3(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
IDENTITY3 = Matrix3(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
sig = ZERO3           # the 2D stress of the last evaluation (force/length)
strain = 0.0          # accumulated shear strain, sum of gdot*dt over the shear steps
flips = 0             # number of cell flips done by the controller
MODE = 0              # 1 compaction, 2 shear with servo, 3 fixed-volume shear, 4 free
P0 = GAIN = EMAX = GDOT = 0.0
STRESS_DUE_ITER = -1  # non-servo phases: O.iter of the step just before a frame


def ctrl():
    """Runs every step, after the InteractionLoop and before Newton (yade_notes 7.1)."""
    global sig, strain, flips
    if MODE == 1:
        sig = utils.getStress() * LZ
        P = -(sig[0, 0] + sig[1, 1]) / 2.0
        r = GAIN * (P - P0) / P0
        r = max(-1.0, min(1.0, r))
        edot = EMAX * r
        O.cell.velGrad = Matrix3(edot, 0.0, 0.0, 0.0, edot, 0.0, 0.0, 0.0, 0.0)
    elif MODE == 2:
        sig = utils.getStress() * LZ
        P = -sig[1, 1]
        r = GAIN * (P - P0) / P0
        r = max(-1.0, min(1.0, r))
        edot = EMAX * r
        O.cell.velGrad = Matrix3(0.0, GDOT, 0.0, 0.0, edot, 0.0, 0.0, 0.0, 0.0)
        strain += GDOT * DT
        if O.cell.flipCell() != IDENTITY3:
            flips += 1
    elif MODE == 3:
        if O.iter == STRESS_DUE_ITER:
            sig = utils.getStress() * LZ
        O.cell.velGrad = Matrix3(0.0, GDOT, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        strain += GDOT * DT
        if O.cell.flipCell() != IDENTITY3:
            flips += 1
    else:
        if O.iter == STRESS_DUE_ITER:
            sig = utils.getStress() * LZ
        O.cell.velGrad = Matrix3(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# ----------------------------------------------------------------------------------- the frames
def _contacts():
    """Real interactions: pairs (id1 < id2), cellDist, normal and shear force on id2."""
    rows = []
    for I in O.interactions:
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


def positions_and_box():
    """Unwrapped centres [N,2] and the cell they belong to [2,2] (see write_frame)."""
    pos = np.empty((N, 2), np.float64)
    for b in O.bodies:
        p = b.state.pos
        pos[b.id, 0], pos[b.id, 1] = p[0], p[1]
    H = O.cell.hSize
    L = O.cell.velGrad
    h = [[H[0, 0], H[0, 1]], [H[1, 0], H[1, 1]]]
    G = [[DT * L[0, 0], DT * L[0, 1]], [DT * L[1, 0], DT * L[1, 1]]]
    box = np.array([[h[i][j] + (G[i][0] * h[0][j] + G[i][1] * h[1][j]) for j in range(2)]
                    for i in range(2)], dtype=np.float64)
    return pos, box


def run_burst(origin_no):
    """Step through the burst lags after origin frame ``origin_no`` and write
    ``frames_dir/burst_%06d.npz``: step [K], time [K], position [K,N,2], box [K,2,2] at
    origin + lag steps (the harness turns them into non-affine increments). Returns the steps done."""
    origin = O.iter
    k = len(BURST_LAGS)
    steps = np.zeros(k, np.int64)
    times = np.zeros(k, np.float64)
    pos = np.zeros((k, N, 2), np.float64)
    box = np.zeros((k, 2, 2), np.float64)
    done = 0
    for r, m in enumerate(BURST_LAGS):
        if USE_RUN:
            O.run(m - done, True)
        else:
            for _ in range(m - done):
                step()
        done = m
        t_r = time.perf_counter()
        steps[r], times[r] = O.iter, O.time
        pos[r], box[r] = positions_and_box()
        BURST_READ[0] += time.perf_counter() - t_r
    if O.iter != origin + BURST_LAGS[-1]:
        raise RuntimeError("burst after frame %d ended at step %d" % (origin_no, O.iter))
    path = os.path.join(FRAMES_DIR, "burst_%06d.npz" % origin_no)
    tmp = path + ".partial"
    with open(tmp, "wb") as fh:
        np.savez(fh, step=steps, time=times, position=pos, box=box)
    os.replace(tmp, path)
    return done


def write_frame(number, phase):
    pos = np.empty((N, 2), np.float64)
    vel = np.empty((N, 2), np.float64)
    omega = np.empty(N, np.float64)
    for b in O.bodies:
        s = b.state
        p, v = s.pos, s.vel
        k = b.id
        pos[k, 0], pos[k, 1] = p[0], p[1]
        vel[k, 0], vel[k, 1] = v[0], v[1]
        omega[k] = s.angVel[2]
    H = O.cell.hSize
    L = O.cell.velGrad
    h = [[H[0, 0], H[0, 1]], [H[1, 0], H[1, 1]]]
    G = [[DT * L[0, 0], DT * L[0, 1]], [DT * L[1, 0], DT * L[1, 1]]]
    # The cell the positions belong to: hSize advanced by the pending prologue H += (dt L) H,
    # in plain floats (as Eigen's 3x3 product sums, no fused multiply-add).
    box = np.array([[h[i][j] + (G[i][0] * h[0][j] + G[i][1] * h[1][j]) for j in range(2)]
                    for i in range(2)], dtype=np.float64)
    arrays = {
        "step": np.array(O.iter, np.int64),
        "time": np.array(O.time, np.float64),
        "strain": np.array(strain, np.float64),
        "phase": np.array(PHASE_CODE[phase], np.int64),
        "position": pos,
        "velocity": vel,
        "angular_velocity": omega,
        "box": box,
        "velocity_gradient": np.array([[L[0, 0], L[0, 1]], [L[1, 0], L[1, 1]]], np.float64),
        "stress": np.array([[sig[0, 0], sig[0, 1]], [sig[1, 0], sig[1, 1]]], np.float64),
    }
    if number % CONTACTS_EVERY == 0:
        arrays["pairs"], arrays["image"], arrays["normal_force"], arrays["shear_force"] = _contacts()
    path = os.path.join(FRAMES_DIR, "frame_%06d.npz" % number)
    tmp = path + ".partial"
    with open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    os.replace(tmp, path)


def write_json(path, obj):
    tmp = path + ".partial"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(obj, fh, indent=1, sort_keys=True)
        fh.write("\n")
    os.replace(tmp, path)


# ------------------------------------------------------------------------------------- the run
# O.run(n, True) waits for the worker thread by polling every 40 ms (yadeWrapper.cpp wait()),
# i.e. 0-40 ms lost per call: 16 s for 400 one-step chunks. O.step() runs the same
# Scene::moveToNextTimeStep() synchronously in this thread, so chunks are stepped with it
# (HARNESS_YADE_USE_RUN=1 switches back to O.run(chunk, True), for checking: bitwise the same).
USE_RUN = os.environ.get("HARNESS_YADE_USE_RUN") == "1"
step = O.step
os.makedirs(FRAMES_DIR, exist_ok=True)
schedule = frame_steps()
t_start = time.perf_counter()
loop_time = 0.0
burst_time = 0.0      # wall time of the bursts (their steps and the position reads), in loop_time
BURST_READ = [0.0]    # of which reading the positions and the cell: the bursts' own cost
write_frame(0, "start")
frame_no = 1
for ph in PHASES:
    kind = ph["kind"]
    n_steps, every = int(ph["steps"]), int(ph["frame_every"])
    P0, GAIN, EMAX = float(ph["pressure"]), float(ph["gain"]), float(ph["strain_rate_max"])
    GDOT = float(ph["shear_rate"]) if kind == "shear" else 0.0
    if kind == "compaction":
        MODE = 1
    elif kind == "shear":
        MODE = 2 if ph["servo"] else 3
    else:
        MODE = 4
    newton.damping = float(ph["damping"])  # the same Newton instance (prevVelGrad kept)
    k = 0
    while k < n_steps:
        nxt = min((k // every + 1) * every, n_steps)
        chunk = nxt - k
        STRESS_DUE_ITER = O.iter + chunk - 1
        t0 = time.perf_counter()
        if frame_no - 1 in BURST_ORIGINS and BURST_LAGS and BURST_LAGS[-1] < chunk:
            t_b = time.perf_counter()
            chunk -= run_burst(frame_no - 1)
            burst_time += time.perf_counter() - t_b
        if USE_RUN:
            O.run(chunk, True)
        else:
            for _ in range(chunk):
                step()
        loop_time += time.perf_counter() - t0
        k = nxt
        want_step, want_no, want_kind = schedule[frame_no]
        if O.iter != want_step or want_kind != kind:
            raise RuntimeError("frame %d: YADE is at step %d, the schedule says step %d (%s)"
                               % (frame_no, O.iter, want_step, want_kind))
        write_frame(frame_no, kind)
        frame_no += 1
if frame_no != len(schedule):
    raise RuntimeError("wrote %d frames, the schedule has %d" % (frame_no, len(schedule)))

write_json(os.path.join(FRAMES_DIR, "done.json"), {
    "loop_time_s": loop_time,
    "burst_time_s": burst_time,
    "burst_read_s": BURST_READ[0],
    "bursts": len([f for f in BURST_ORIGINS if f < frame_no]),
    "wall_time_s": time.perf_counter() - t_start,
    "steps": int(O.iter),
    "frames": frame_no,
    "strain": strain,
    "flips": flips,
    "collider_runs": int(collider.numAction),
    "collider_reinits": int(collider.numReinit),
    "verlet_dist": float(collider.verletDist),
    "n_particles": N,
    "yade_version": str(yade.config.version),
    "omp_threads": os.environ.get("OMP_NUM_THREADS", ""),
})
