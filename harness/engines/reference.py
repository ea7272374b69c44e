"""Reference-engine adapter: runs a :class:`RunPlan` in-process, frames into ``trajectory.h5``.

Checkpoints are written at frame boundaries every ``plan.checkpoint_every_s`` seconds of wall
time (``checkpoint.npz`` beside the partial trajectory); ``resume=True`` continues from the last
one, and the resumed run is bitwise identical to an uninterrupted one (the checkpoint holds every
array the step loop reads, the neighbour list included). On a blow-up the last good state is
saved as ``last_good.npz`` and the run stops with one line saying where and why.
Bursts (``plan.burst_origins``/``burst_lags``) are recorded between a burst origin frame and the
next frame (:func:`_burst`).

Crash safety (a ``kill -9`` at any moment): a checkpoint is written only after the frames it
counts are flushed and fsynced, under a temporary name, fsynced, and renamed into place; the
one before it is kept as ``checkpoint.prev.npz``. A resume takes the newest checkpoint that
loads and whose frame count and frame digests match the partial trajectory
(:class:`harness.trajectory.TrajectoryWriter`); when none does (a truncated or garbage
checkpoint, a damaged partial file) it says so in one line and starts the run over, which gives
the same bits. A resume after the trajectory was published reuses it.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Optional

from harness import faults
from harness.atomic import partial_path
from harness.caseio import LoadedCase
from harness.engines import EngineError, RunInfo, is_complete_publish
from harness.run_plan import PhasePlan, RunPlan
from harness.trajectory import (PHASES, ContactFrame, Trajectory, TrajectoryFormatError,
                                TrajectoryWriter, _fsync_dir)

CHECKPOINT = "checkpoint.npz"
CHECKPOINT_PREV = "checkpoint.prev.npz"
CHECKPOINT_NEW = "checkpoint.new.npz"


def engine_version(plan: RunPlan) -> str:
    import reference_engine

    return f"reference {reference_engine.__version__}+{reference_engine._source_hash()[:12]} ({plan.variant})"


def _params(plan: RunPlan):
    from reference_engine.simulate import EngineParams

    m = plan.material
    return EngineParams(dt=plan.dt, young=m.young, poisson=m.poisson, friction_angle=m.friction_angle,
                        rotation=m.rotation, lz=plan.lz, skin=plan.skin, variant=plan.variant,
                        threads=plan.threads)


def run_phase_steps(sim, phase: PhasePlan, nsteps: int) -> None:
    """Advance ``nsteps`` steps of ``phase`` (the mapping from a plan phase to an engine mode)."""
    import numpy as np

    from reference_engine.simulate import MODE_FIXED, MODE_ISO, MODE_SHEAR

    if phase.kind == "compaction":
        sim.run(nsteps, mode=MODE_ISO, damping=phase.damping, p0=phase.pressure, gain=phase.gain,
                rate_max=phase.strain_rate_max)
    elif phase.kind == "shear" and phase.volume == "servo":
        sim.run(nsteps, mode=MODE_SHEAR, damping=phase.damping, p0=phase.pressure, gain=phase.gain,
                rate_max=phase.strain_rate_max, shear_rate=phase.shear_rate)
    elif phase.kind == "shear":
        sim.run(nsteps, mode=MODE_FIXED, damping=phase.damping,
                fixed_gradient=np.array([[0.0, phase.shear_rate], [0.0, 0.0]]))
    else:
        sim.run(nsteps, mode=MODE_FIXED, damping=phase.damping)


def _contacts(sim) -> ContactFrame:
    c = sim.contact_arrays()
    return ContactFrame(c["pairs"], c["image"], c["normal_force"], c["shear_force"])


def _burst(sim, plan: RunPlan, writer: TrajectoryWriter) -> None:
    """Record ``s(origin + m) - s(origin)`` at every burst lag ``m`` after the current step (a
    burst origin frame). The steps are the same ones the run takes anyway, cut into more compiled
    calls: the state after each call is what one call would give (tests/test_trajectory.py checks
    the frames bitwise), so the dynamics do not change."""
    import numpy as np

    origin, t0 = sim.step, sim.time
    s0 = sim.nonaffine.copy()
    inc = np.empty((len(plan.burst_lags), sim.n, 2))
    for k, m in enumerate(plan.burst_lags):
        target = origin + int(m)
        run_phase_steps(sim, plan.phase_at(target), target - sim.step)
        inc[k] = sim.nonaffine - s0
    writer.write_burst(origin_step=origin, origin_time=t0, increments=inc)


def _checkpoint_files(run_dir: Path) -> list[Path]:
    """Every file a checkpoint write can leave behind (for clean-up)."""
    names = (CHECKPOINT, CHECKPOINT_PREV, CHECKPOINT_NEW)
    return [run_dir / n for n in names] + [partial_path(run_dir / n) for n in names]


def save_checkpoint(sim, run_dir: Path, extra: dict) -> None:
    """Write ``checkpoint.npz`` so that a crash at any moment leaves a loadable one (or the
    previous one): temporary name, fsync, keep the old as ``checkpoint.prev.npz``, rename."""
    new, ckpt, prev = run_dir / CHECKPOINT_NEW, run_dir / CHECKPOINT, run_dir / CHECKPOINT_PREV
    sim.save_checkpoint(new, extra=extra)
    with open(new, "rb") as fh:
        os.fsync(fh.fileno())
    if ckpt.exists():
        os.replace(ckpt, prev)
    faults.point("checkpoint_write")  # between the two renames (tests)
    os.replace(new, ckpt)
    _fsync_dir(run_dir)


def _load_any(path: Path):
    """(sim, extra) of a checkpoint file, or the one-line reason it cannot be used."""
    from reference_engine.simulate import Simulation

    try:
        sim, extra = Simulation.load_checkpoint(path)
        int(extra["frames_written"])
        return sim, extra
    except Exception as exc:  # a truncated zip, garbage, a missing array: all mean "unusable"
        return f"{path.name}: unreadable ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"


def _resume_point(run_dir: Path, traj: Path, loaded: LoadedCase, writer_args: dict, log):
    """The newest checkpoint consistent with the partial trajectory: (sim, frames, writer), or
    None with the reasons written to ``log``."""
    loaded_ckpts, reasons = [], []
    for path in (run_dir / CHECKPOINT, run_dir / CHECKPOINT_NEW, run_dir / CHECKPOINT_PREV):
        if not path.exists():
            continue
        got = _load_any(path)
        if isinstance(got, str):
            reasons.append(got)
            continue
        sim, extra = got
        if extra.get("case_hash") != loaded.hash:
            raise EngineError(f"{path}: checkpoint of another version of case {loaded.case.name}; "
                              "run without --resume")
        loaded_ckpts.append((int(extra["frames_written"]), path, sim, extra))
    found = None
    for frames, path, sim, extra in sorted(loaded_ckpts, key=lambda t: -t[0]):
        try:
            writer = TrajectoryWriter(traj, resume_after_step=sim.step, resume_frames=frames,
                                      resume_digests=extra.get("digests"), **writer_args)
        except TrajectoryFormatError as exc:
            reasons.append(f"{path.name}: {exc}")
            continue
        found = (sim, frames, writer)
        reasons.append(f"using {path.name} (step {sim.step}, {frames} frames)")
        break
    for r in reasons:
        print(f"resume: {r}", file=log, flush=True)
    return found


def _published(traj: Path, loaded: LoadedCase, n_frames: int, version: str) -> Optional[Trajectory]:
    """The published trajectory of this case if it is complete and from this engine version (a
    crash after the publish)."""
    if not traj.exists():
        return None
    try:
        t = Trajectory(traj)
    except Exception:
        return None
    if is_complete_publish(t, loaded, n_frames, "reference", lambda v: v == version):
        return t
    t.close()
    return None


def run_reference(loaded: LoadedCase, plan: RunPlan, initial_state: Path, run_dir: Path, *,
                  resume: bool = False, on_frame=None) -> RunInfo:
    """Run the plan; returns what the dispatcher needs to write the summary."""
    from reference_engine.simulate import BlowUp, Simulation
    from reference_engine.state import load_initial_state

    t_start = time.perf_counter()
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    traj = run_dir / "trajectory.h5"
    log = open(run_dir / "run.log", "a" if resume else "w", encoding="utf-8")
    schedule = plan.frame_steps()
    version = engine_version(plan)
    init = load_initial_state(initial_state)
    writer_args = dict(n_particles=init.n, radius=init.radius, mass=init.mass, inertia=init.inertia,
                       case_text=loaded.text, case_hash=loaded.hash, engine="reference",
                       engine_version=version, dt=plan.dt, lz=plan.lz,
                       extra={"skin": plan.skin, "variant": plan.variant, "threads": plan.threads},
                       burst_lags=plan.burst_lags)
    next_frame = 0
    sim = None
    point = None
    if resume:
        done = _published(traj, loaded, len(schedule), version)
        if done is not None:
            with done:
                print(f"resume: {traj.name} is complete (step {int(done.step[-1])}); reusing it",
                      file=log, flush=True)
                info = RunInfo(engine="reference", engine_version=version, n_particles=init.n,
                               steps=int(done.step[-1]), strain=float(done.strain[-1]),
                               wall_time_s=float(done.attrs.get("wall_time_s", 0.0)),
                               loop_time_s=float(done.attrs["loop_time_s"]), trajectory=traj,
                               extra={"n_rebuilds": int(done.attrs.get("n_rebuilds", 0)),
                                      "n_flips": int(done.attrs.get("n_flips", 0)),
                                      "threads": plan.threads, "variant": plan.variant})
            for stale in _checkpoint_files(run_dir):
                stale.unlink(missing_ok=True)
            log.close()
            return info
        if partial_path(traj).exists() or any(p.exists() for p in _checkpoint_files(run_dir)):
            point = _resume_point(run_dir, traj, loaded, writer_args, log)
            if point is None:
                msg = (f"harness run: warning: {run_dir}: no checkpoint matches the partial "
                       f"trajectory (reasons in {run_dir / 'run.log'}); starting the run over")
                print(msg, file=sys.stderr)
                print(msg, file=log, flush=True)
    if point is not None:
        sim, next_frame, writer = point
        print(f"resumed at step {sim.step} (frame {next_frame})", file=log, flush=True)
    else:
        for stale in [traj, partial_path(traj)] + _checkpoint_files(run_dir):
            if stale.exists():
                stale.unlink()
        sim = Simulation(init, _params(plan), track_nonaffine=True)
        writer = TrajectoryWriter(traj, **writer_args)
    print(f"reference engine {version}: {init.n} discs, {plan.total_steps} steps, dt = {plan.dt:.6g}",
          file=log, flush=True)

    from harness.progress import bar as progress_bar, shown

    bar = progress_bar(plan.total_steps, f"reference {loaded.case.name}", "step",
                       initial=sim.step) if shown() else None
    last_ckpt = time.perf_counter()
    try:
        origins = set(plan.fitting_bursts())
        for step, frame_no, kind in schedule[next_frame:]:
            if frame_no - 1 in origins:
                _burst(sim, plan, writer)
            if step > sim.step:
                run_phase_steps(sim, plan.phase_at(step), step - sim.step)
            contacts = _contacts(sim) if frame_no % plan.contacts_every == 0 else None
            writer.write_frame(step=sim.step, time=sim.time, strain=sim.strain, phase=PHASES[kind],
                               contacts=contacts, **sim.frame())
            if on_frame is not None:
                on_frame(sim, frame_no)
            if bar is not None:
                bar.update(sim.step - bar.n)
            if time.perf_counter() - last_ckpt > plan.checkpoint_every_s and frame_no + 1 < len(schedule):
                writer.flush()
                save_checkpoint(sim, run_dir, {"frames_written": frame_no + 1, "case_hash": loaded.hash,
                                               "digests": writer.digests()})
                last_ckpt = time.perf_counter()
                print(f"checkpoint at step {sim.step} (frame {frame_no})", file=log, flush=True)
    except BlowUp as exc:
        writer.flush()
        writer.abandon()
        sim.save_checkpoint(run_dir / "last_good.npz", extra={"case_hash": loaded.hash})
        print(f"error: {exc}", file=log, flush=True)
        log.close()
        raise EngineError(f"reference engine, case {loaded.case.name}: {exc}; last good state "
                          f"(step {sim.step}) saved in {run_dir / 'last_good.npz'}",
                          blow_up=True) from None
    except BaseException:
        writer.flush()
        writer.abandon()
        log.close()
        raise
    finally:
        if bar is not None:
            bar.close()
    writer.set_attr("wall_time_s", time.perf_counter() - t_start)
    writer.set_attr("n_rebuilds", sim.n_rebuilds)
    writer.set_attr("n_flips", sim.n_flips)
    writer.set_attr("loop_time_s", sim.wall_loop_s)
    writer.close()
    faults.point("after_publish")  # published, checkpoints not yet removed (tests)
    for stale in _checkpoint_files(run_dir):
        stale.unlink(missing_ok=True)
    wall = time.perf_counter() - t_start
    print(f"done: {sim.step} steps, strain {sim.strain:.6g}, {sim.n_rebuilds} list builds, "
          f"{sim.n_flips} flips, loop {sim.wall_loop_s:.2f} s, wall {wall:.2f} s", file=log, flush=True)
    log.close()
    return RunInfo(engine="reference", engine_version=version, n_particles=init.n, steps=sim.step,
                   strain=sim.strain, wall_time_s=wall, loop_time_s=sim.wall_loop_s, trajectory=traj,
                   extra={"n_rebuilds": sim.n_rebuilds, "n_flips": sim.n_flips, "threads": plan.threads,
                          "variant": plan.variant})
