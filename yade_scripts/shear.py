# -*- coding: utf-8 -*-
"""YADE side of the harness: run one plan (harness.runplan/1) and write .npz frames.

Run by ``launch.py`` under YADE's own interpreter (no harness imports here: Debian's Python has
numpy but not the harness' dependencies)::

    python3.11 yade_scripts/launch.py yade_scripts/shear.py PLAN.json

This file is the YADE part only: the scene, the engines, the controller ``ctrl`` and the run
loop (:func:`main`). Reading and checking the plan and the initial state, the frame schedule
and writing the frames are numpy-only and live beside it, in ``plan_io.py`` and ``schedule.py``
(imported by name: ``launch.py`` puts this folder first on ``sys.path``).

The plan is JSON data (never evaluated); the initial state is the .npz of
``reference_engine/state.py``. The scene and the controller follow docs/yade_step.md §9 and §11:
discs as spheres at z = lz/2 with ``blockedDOFs='zXY'`` and disc mass/inertia, one FrictMat, the
engine list ForceResetter / InsertionSortCollider / InteractionLoop / PyRunner controller
(iterPeriod=1, initRun=True) / NewtonIntegrator, built once; fixed ``O.dt``; flips done by the
controller (dynamics-neutral, docs/yade_step.md §6.5).

Frames (``frames_dir/frame_%06d.npz``, written atomically) follow the plan's frame schedule
(``schedule.FrameSchedule``, the object of ``RunPlan.frame_steps()``); the keys are listed in
yade_scripts/README.md. After each burst origin frame (``burst_origins``) the positions and the
cell are also recorded at the ``burst_lags`` steps that follow (``frames_dir/burst_%06d.npz``,
see run_burst). ``frames_dir/done.json`` is written last.
"""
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

from plan_io import (burst_path, check_lz, frame_arrays, frame_path, load_initial_state,
                     read_bodies, read_contacts, read_plan, synced_box, write_json, write_npz)

ZERO3 = Matrix3(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
IDENTITY3 = Matrix3(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)

# O.run(n, True) waits for the worker thread by polling every 40 ms (yadeWrapper.cpp wait()),
# i.e. 0-40 ms lost per call: 16 s for 400 one-step chunks. O.step() runs the same
# Scene::moveToNextTimeStep() synchronously in this thread, so chunks are stepped with it
# (HARNESS_YADE_USE_RUN=1 switches back to O.run(chunk, True), for checking: bitwise the same).
USE_RUN = os.environ.get("HARNESS_YADE_USE_RUN") == "1"

# The PyRunner's command "ctrl()" is looked up in this module's globals (sys.modules['__main__']
# while launch.py runs the script): main() puts the Controller there.
ctrl = None


# ------------------------------------------------------------------------------------- the scene
def build_scene(plan, state):
    """The periodic scene of docs/yade_step.md §9 and §11 and its five engines, built once.
    Returns (collider, newton)."""
    lz, cell, mat = plan.lz, state.cell, plan.material
    O.reset()
    O.periodic = True
    O.cell.hSize = Matrix3(float(cell[0, 0]), float(cell[0, 1]), 0.0,
                           float(cell[1, 0]), float(cell[1, 1]), 0.0,
                           0.0, 0.0, lz)
    O.cell.flipFlippable = False
    mat_id = O.materials.append(FrictMat(young=float(mat["young"]), poisson=float(mat["poisson"]),
                                         frictionAngle=float(mat["friction_angle"]),
                                         density=float(mat["density"]), label="discs"))
    bodies = []
    for i in range(state.n):
        b = utils.sphere((float(state.position[i, 0]), float(state.position[i, 1]), 0.5 * lz),
                         float(state.radius[i]), material=mat_id)
        b.state.blockedDOFs = "zXY"
        b.state.mass = float(state.mass[i])
        ii = float(state.inertia[i])
        b.state.inertia = Vector3(ii, ii, ii)
        b.state.vel = Vector3(float(state.velocity[i, 0]), float(state.velocity[i, 1]), 0.0)
        b.state.angVel = Vector3(0.0, 0.0, float(state.spin[i]))
        bodies.append(b)
    ids = O.bodies.append(bodies)
    if list(ids) != list(range(state.n)):
        raise RuntimeError("YADE gave body ids %r..., expected 0..N-1" % (list(ids)[:5],))

    collider = InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=plan.verlet_dist, label="collider")
    O.engines = [
        ForceResetter(),
        collider,
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                        [Law2_ScGeom_FrictPhys_CundallStrack()]),
        PyRunner(command="ctrl()", iterPeriod=1, initRun=True, label="controller"),
        NewtonIntegrator(damping=float(plan.phases[0]["damping"]) if plan.phases else 0.0,
                         gravity=(0, 0, 0), label="newton"),
    ]
    O.dt = plan.dt
    return collider, O.engines[-1]


# ------------------------------------------------------------------------------- the controller
class Controller(object):
    """The controller of docs/yade_step.md §7.1, called by the PyRunner every step, after the
    InteractionLoop and before Newton. ``mode``: 1 compaction, 2 shear with servo, 3
    fixed-volume shear, 4 free (:meth:`start_phase`)."""

    def __init__(self, dt, lz):
        self.dt, self.lz = dt, lz
        self.sig = ZERO3          # the 2D stress of the last evaluation (force/length)
        self.strain = 0.0         # accumulated shear strain, sum of gdot*dt over the shear steps
        self.flips = 0            # number of cell flips done by the controller
        self.mode = 0
        self.p0 = self.gain = self.emax = self.gdot = 0.0
        self.stress_due_iter = -1  # non-servo phases: O.iter of the step just before a frame

    def start_phase(self, ph):
        kind = ph["kind"]
        self.p0, self.gain, self.emax = float(ph["pressure"]), float(ph["gain"]), float(ph["strain_rate_max"])
        self.gdot = float(ph["shear_rate"]) if kind == "shear" else 0.0
        if kind == "compaction":
            self.mode = 1
        elif kind == "shear":
            self.mode = 2 if ph["servo"] else 3
        else:
            self.mode = 4

    def __call__(self):
        mode = self.mode
        if mode == 1:
            sig = self.sig = utils.getStress() * self.lz
            P = -(sig[0, 0] + sig[1, 1]) / 2.0
            r = self.gain * (P - self.p0) / self.p0
            r = max(-1.0, min(1.0, r))
            edot = self.emax * r
            O.cell.velGrad = Matrix3(edot, 0.0, 0.0, 0.0, edot, 0.0, 0.0, 0.0, 0.0)
        elif mode == 2:
            sig = self.sig = utils.getStress() * self.lz
            P = -sig[1, 1]
            r = self.gain * (P - self.p0) / self.p0
            r = max(-1.0, min(1.0, r))
            edot = self.emax * r
            O.cell.velGrad = Matrix3(0.0, self.gdot, 0.0, 0.0, edot, 0.0, 0.0, 0.0, 0.0)
            self.strain += self.gdot * self.dt
            if O.cell.flipCell() != IDENTITY3:
                self.flips += 1
        elif mode == 3:
            if O.iter == self.stress_due_iter:
                self.sig = utils.getStress() * self.lz
            O.cell.velGrad = Matrix3(0.0, self.gdot, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            self.strain += self.gdot * self.dt
            if O.cell.flipCell() != IDENTITY3:
                self.flips += 1
        else:
            if O.iter == self.stress_due_iter:
                self.sig = utils.getStress() * self.lz
            O.cell.velGrad = Matrix3(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# ------------------------------------------------------------------------------------- the run
def advance(n):
    """``n`` steps of the scene (O.step, or O.run with HARNESS_YADE_USE_RUN=1)."""
    if USE_RUN:
        O.run(n, True)
    else:
        step = O.step
        for _ in range(n):
            step()


def write_frame(plan, n, number, phase, controller):
    pos, vel, omega = read_bodies(O.bodies, n)
    contacts = read_contacts(O.interactions) if number % plan.contacts_every == 0 else None
    write_npz(frame_path(plan.frames_dir, number), frame_arrays(
        O.iter, O.time, controller.strain, phase, pos, vel, omega,
        synced_box(O.cell.hSize, O.cell.velGrad, plan.dt), O.cell.velGrad, controller.sig,
        contacts))


def run_burst(plan, n, origin_no, timing):
    """Step through the burst lags after origin frame ``origin_no`` and write
    ``frames_dir/burst_%06d.npz``: step [K], time [K], position [K,N,2], box [K,2,2] at
    origin + lag steps (the harness turns them into non-affine increments). Returns the steps done."""
    origin = O.iter
    lags = plan.burst_lags
    k = len(lags)
    steps = np.zeros(k, np.int64)
    times = np.zeros(k, np.float64)
    pos = np.zeros((k, n, 2), np.float64)
    box = np.zeros((k, 2, 2), np.float64)
    done = 0
    for r, m in enumerate(lags):
        advance(m - done)
        done = m
        t_r = time.perf_counter()
        steps[r], times[r] = O.iter, O.time
        pos[r] = read_bodies(O.bodies, n, velocities=False)[0]
        box[r] = synced_box(O.cell.hSize, O.cell.velGrad, plan.dt)
        timing["burst_read_s"] += time.perf_counter() - t_r
    if O.iter != origin + lags[-1]:
        raise RuntimeError("burst after frame %d ended at step %d" % (origin_no, O.iter))
    write_npz(burst_path(plan.frames_dir, origin_no), {"step": steps, "time": times,
                                                        "position": pos, "box": box})
    return done


def run(plan, n, controller, newton):
    """Step the phases, writing every frame of ``plan.schedule`` and the bursts; returns
    (frames written, timings)."""
    schedule = plan.schedule
    timing = {"loop_time_s": 0.0, "burst_time_s": 0.0, "burst_read_s": 0.0}
    write_frame(plan, n, 0, "start", controller)
    frame_no = 1
    for ph in plan.phases:
        kind = ph["kind"]
        n_steps, every = int(ph["steps"]), int(ph["frame_every"])
        controller.start_phase(ph)
        newton.damping = float(ph["damping"])  # the same Newton instance (prevVelGrad kept)
        k = 0
        while k < n_steps:
            nxt = min((k // every + 1) * every, n_steps)
            chunk = nxt - k
            controller.stress_due_iter = O.iter + chunk - 1
            t0 = time.perf_counter()
            if frame_no - 1 in plan.burst_origins and plan.burst_lags and plan.burst_lags[-1] < chunk:
                t_b = time.perf_counter()
                chunk -= run_burst(plan, n, frame_no - 1, timing)
                timing["burst_time_s"] += time.perf_counter() - t_b
            advance(chunk)
            timing["loop_time_s"] += time.perf_counter() - t0
            k = nxt
            want_step, want_no, want_kind = schedule[frame_no]
            if O.iter != want_step or want_kind != kind:
                raise RuntimeError("frame %d: YADE is at step %d, the schedule says step %d (%s)"
                                   % (frame_no, O.iter, want_step, want_kind))
            write_frame(plan, n, frame_no, kind, controller)
            frame_no += 1
    if frame_no != len(schedule):
        raise RuntimeError("wrote %d frames, the schedule has %d" % (frame_no, len(schedule)))
    return frame_no, timing


def main(argv):
    global ctrl
    if len(argv) != 2:
        raise SystemExit("usage: launch.py shear.py PLAN.json")
    plan = read_plan(argv[1])
    state = load_initial_state(plan.initial_state)
    check_lz(state.radius, plan.verlet_dist, plan.lz)
    collider, newton = build_scene(plan, state)
    ctrl = controller = Controller(plan.dt, plan.lz)
    os.makedirs(plan.frames_dir, exist_ok=True)
    t_start = time.perf_counter()
    frames, timing = run(plan, state.n, controller, newton)
    write_json(os.path.join(plan.frames_dir, "done.json"), {
        "loop_time_s": timing["loop_time_s"],
        "burst_time_s": timing["burst_time_s"],
        "burst_read_s": timing["burst_read_s"],
        "bursts": len([f for f in plan.burst_origins if f < frames]),
        "wall_time_s": time.perf_counter() - t_start,
        "steps": int(O.iter),
        "frames": frames,
        "strain": controller.strain,
        "flips": controller.flips,
        "collider_runs": int(collider.numAction),
        "collider_reinits": int(collider.numReinit),
        "verlet_dist": float(collider.verletDist),
        "n_particles": state.n,
        "yade_version": str(yade.config.version),
        "omp_threads": os.environ.get("OMP_NUM_THREADS", ""),
    })


if __name__ == "__main__":
    main(sys.argv)
