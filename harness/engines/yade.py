"""YADE adapter: run a plan in YADE 2023.02a (a subprocess on YADE's own Python) into trajectory.h5.

The subprocess is ``[interpreter, yade_scripts/launch.py, yade_scripts/shear.py, plan.json]``:
``launch.py`` imports YADE without its launcher (which would open a TCP prompt and an XML-RPC
server on all interfaces) and runs ``shear.py``, which reads the plan and the initial state and
writes one ``.npz`` per frame plus ``done.json`` into ``run_dir/frames``. This module streams the
subprocess' output into ``run_dir/run.log``, shows progress from the frames written, enforces the
timeout, turns exit codes into one-line :class:`EngineError` messages, and converts the frames
into ``run_dir/trajectory.h5`` (published by rename only when complete).
"""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path
from typing import Optional

import numpy as np

from harness import faults
from harness.atomic import partial_path, write_text_atomic
from harness.caseio import LoadedCase
from harness.engines import EngineError, RunInfo, is_complete_publish
from harness.engines.yade_locate import YadeNotFound, find_yade
from harness.run_plan import RunPlan
from harness.trajectory import PHASES, ContactFrame, TrajectoryWriter

SCRIPTS_DIR = Path(__file__).resolve().parents[2] / "yade_scripts"
LAUNCH = SCRIPTS_DIR / "launch.py"
SHEAR = SCRIPTS_DIR / "shear.py"

_POLL_S = 0.1


def scripts_hash() -> str:
    """Short hash (12 hex digits) of the code of the YADE scripts, ``yade_scripts/*.py`` (part of
    the version: a changed script is a new engine). Comments, docstrings and formatting do not
    count (``reference_engine.code_digest``), so a documentation edit keeps cached runs valid."""
    from reference_engine import code_digest

    return code_digest(SCRIPTS_DIR.glob("*.py"))[:12]


def engine_version(version: Optional[str] = None) -> str:
    """'yade VERSION (scripts HASH)': what a run records and run reuse compares."""
    if version is None:
        try:
            version = find_yade().version
        except YadeNotFound:
            version = "missing"
    return f"yade {version} (scripts {scripts_hash()})"


def frame_path(frames_dir: Path, number: int) -> Path:
    return Path(frames_dir) / f"frame_{number:06d}.npz"


def _tail(log_path: Path, n_lines: int = 5, max_chars: int = 400) -> str:
    """The last non-empty lines of the log, joined into one line."""
    try:
        text = Path(log_path).read_text(errors="replace")
    except OSError:
        return "(no run.log)"
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    out = " | ".join(lines[-n_lines:])
    return out if len(out) <= max_chars else "..." + out[-(max_chars - 3):]


def _python_error_line(log_path: Path) -> str:
    """The exception line of the last Python traceback in the log (``ValueError: ...``)."""
    try:
        lines = Path(log_path).read_text(errors="replace").splitlines()
    except OSError:
        return "(no run.log)"
    start = None
    for k, ln in enumerate(lines):
        if ln.startswith("Traceback (most recent call last):"):
            start = k
    if start is not None:
        for ln in lines[start + 1:]:
            if ln.strip() and not ln.startswith((" ", "\t")):
                return ln.strip()
    rest = [ln.strip() for ln in lines if ln.strip()]
    return rest[-1] if rest else "(empty run.log)"


def exit_error(returncode: int, log_path: Path, frames_done: int, n_frames: int) -> EngineError:
    """The one-line error for a YADE subprocess that ended with ``returncode`` != 0.

    ``returncode`` is Popen's: negative for a signal (-6 for SIGABRT), or the exit status (a shell
    reports a signal as 128+N, e.g. 134 for SIGABRT; both forms are understood).
    """
    where = f"at frame {frames_done}/{n_frames}"
    sig_no = -returncode if returncode < 0 else (returncode - 128 if 128 < returncode < 160 else 0)
    if returncode == 1:
        return EngineError(f"YADE script failed (Python error): {_python_error_line(log_path)}; "
                           f"see {log_path}")
    if sig_no == signal.SIGABRT:
        return EngineError(
            f"YADE aborted on a failed C++ assertion (exit 134) {where}, typically a body spanning "
            f"too much of the periodic cell (check lz/cell size); last lines of run.log: "
            f"{_tail(log_path)}")
    if sig_no == signal.SIGSEGV:
        return EngineError(f"YADE crashed with a segmentation fault (exit 139) {where}; last lines "
                           f"of run.log: {_tail(log_path)}")
    if sig_no == signal.SIGKILL:
        return EngineError(f"YADE was killed (SIGKILL, exit 137) {where}, e.g. out of memory; "
                           f"last lines of run.log: {_tail(log_path)}")
    if sig_no:
        try:
            name = signal.Signals(sig_no).name
        except ValueError:
            name = f"signal {sig_no}"
        return EngineError(f"YADE was stopped by {name} (exit {128 + sig_no}) {where}; last lines "
                           f"of run.log: {_tail(log_path)}")
    return EngineError(f"YADE exited with code {returncode} {where}; last lines of run.log: "
                       f"{_tail(log_path)}")


def _progress(total: int, desc: str):
    from harness.progress import bar

    return bar(total, desc, "frame")


def _kill_group(proc: subprocess.Popen) -> None:
    """Kill YADE's whole session (it was started as its own group leader), even when the leader
    has already exited: a helper it forked must not outlive the run."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        if proc.poll() is None:
            proc.kill()
    proc.wait()


_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent_pid: int):
    """A ``preexec_fn`` that makes the kernel SIGKILL YADE when the harness dies, however it dies
    (``kill -9`` included, where no Python code of the harness runs): prctl(PR_SET_PDEATHSIG).
    If the harness died between fork and prctl, the child ends itself."""
    import ctypes

    # resolved here, in the parent: between fork and exec the child only makes two system calls
    prctl = ctypes.CDLL(None, use_errno=True).prctl
    sigkill = int(signal.SIGKILL)

    def preexec() -> None:
        prctl(_PR_SET_PDEATHSIG, sigkill, 0, 0, 0)
        if os.getppid() != parent_pid:
            os._exit(137)

    return preexec


def _command(install) -> list[str]:
    return [install.interpreter, str(LAUNCH), str(SHEAR)]


def _published_run(traj_path: Path, loaded: LoadedCase, n_frames: int) -> Optional[RunInfo]:
    """The RunInfo of a complete published trajectory of this case and scripts version (a crash
    after the publish, or a summary that failed), or None."""
    from harness.trajectory import Trajectory

    if not traj_path.exists():
        return None
    try:
        with Trajectory(traj_path) as t:
            scripts = f"(scripts {scripts_hash()})"
            if not is_complete_publish(t, loaded, n_frames, "yade", lambda v: v.endswith(scripts)):
                return None
            return RunInfo.from_trajectory(
                t, traj_path, {"reused": "published trajectory.h5 (harness run --resume)"})
    except Exception:  # unreadable: not reusable, the run is redone
        return None


def _finished_frames(frames_dir: Path, plan_path: Path, run_plan: RunPlan, n_frames: int) -> bool:
    """Whether ``frames_dir`` holds a finished YADE run of exactly this plan (its plan.json, every
    frame and done.json): its conversion was interrupted, and a resume converts it again."""
    if not (frames_dir / "done.json").is_file() or not plan_path.is_file():
        return False
    if plan_path.read_text() != run_plan.to_json() + "\n":
        return False
    return all(frame_path(frames_dir, k).is_file() for k in range(n_frames))


def run_yade(loaded: LoadedCase, plan: RunPlan, initial_state: Path, run_dir: Path, *,
             timeout_s: Optional[float] = None, resume: bool = False) -> RunInfo:
    """Run ``plan`` from ``initial_state`` in YADE; writes run_dir/{plan.json, run.log, trajectory.h5}.

    ``resume``: a complete published trajectory of this case and scripts version is reused, and
    the frames of a finished YADE run of the same plan whose conversion did not end (a crash, a
    killed harness) are converted without running YADE again."""
    if not plan.material.rotation:
        # the scripts integrate every disc's spin; blocking it is not implemented there
        raise EngineError(f"case {loaded.case.name}: material.rotation: false is implemented by "
                          "the reference engine only; run it with --engines reference")
    try:
        install = find_yade()
    except YadeNotFound as exc:
        raise EngineError(str(exc).splitlines()[0]) from None
    from reference_engine.state import load_initial_state

    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    initial_state = Path(initial_state).resolve()
    try:
        state = load_initial_state(initial_state)
    except (OSError, ValueError, KeyError) as exc:
        raise EngineError(f"cannot read the initial state {initial_state}: {exc}") from None
    frames_dir = (run_dir / "frames").resolve()
    traj_path = run_dir / "trajectory.h5"
    log_path = run_dir / "run.log"
    run_plan = dataclasses.replace(plan, initial_state=str(initial_state), frames_dir=str(frames_dir),
                                   burst_origins=plan.fitting_bursts())
    plan_path = (run_dir / "plan.json").resolve()
    schedule = run_plan.frame_steps()
    n_frames = len(schedule)
    if resume:
        reused = _published_run(traj_path, loaded, n_frames)
        if reused is not None:
            with open(log_path, "a", encoding="utf-8") as log:
                print(f"resume: {traj_path.name} is complete; reusing it", file=log)
            shutil.rmtree(frames_dir, ignore_errors=True)
            return reused
        if _finished_frames(frames_dir, plan_path, run_plan, n_frames):
            with open(log_path, "a", encoding="utf-8") as log:
                print(f"resume: {frames_dir.name}/ holds the finished run of this plan; "
                      "converting it", file=log)
            return _convert_finished(frames_dir, traj_path, run_plan, schedule, state, loaded,
                                     install)
    # A failed run must not leave an older trajectory that looks like its result.
    for stale in (traj_path, partial_path(traj_path)):
        if stale.exists():
            stale.unlink()
    if frames_dir.exists():
        shutil.rmtree(frames_dir)
    write_text_atomic(plan_path, run_plan.to_json() + "\n")

    cmd = _command(install) + [str(plan_path)]
    env = dict(os.environ, OMP_NUM_THREADS="1", HARNESS_YADE_PYDIR=install.package_dir,
               PYTHONUNBUFFERED="1")
    env.pop("PYTHONPATH", None)  # the harness' venv must not leak into YADE's Python
    env.pop("PYTHONHOME", None)
    t_start = time.perf_counter()
    frames_done = 0
    try:
        with open(log_path, "wb") as log:
            log.write(("$ " + " ".join(cmd) + "\n").encode())
            log.flush()
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log,
                                    stderr=subprocess.STDOUT, env=env, cwd=str(run_dir),
                                    start_new_session=True,
                                    preexec_fn=_die_with_parent(os.getpid()))
            try:
                with _progress(n_frames, f"yade {plan.case}") as bar:
                    while True:
                        rc = proc.poll()
                        while frames_done < n_frames and frame_path(frames_dir, frames_done).exists():
                            frames_done += 1
                            bar.update(1)
                        if rc is not None:
                            break
                        if timeout_s is not None and time.perf_counter() - t_start > timeout_s:
                            _kill_group(proc)
                            raise EngineError(f"YADE ran past the {timeout_s:g} s timeout at frame "
                                              f"{frames_done}/{n_frames}; see {log_path}")
                        time.sleep(_POLL_S)
            finally:
                _kill_group(proc)
        if rc != 0:
            raise exit_error(rc, log_path, frames_done, n_frames)
        done_path = frames_dir / "done.json"
        if not done_path.exists() or frames_done != n_frames:
            raise EngineError(f"YADE ended (exit 0) without finishing: {frames_done}/{n_frames} "
                              f"frames{'' if done_path.exists() else ', no done.json'}; "
                              f"last lines of run.log: {_tail(log_path)}")
    except BaseException:
        if os.environ.get("HARNESS_KEEP_FRAMES") != "1" and frames_dir.exists():
            shutil.rmtree(frames_dir, ignore_errors=True)
        raise
    info = _convert_finished(frames_dir, traj_path, run_plan, schedule, state, loaded, install)
    return dataclasses.replace(info, wall_time_s=time.perf_counter() - t_start)


def _convert_finished(frames_dir: Path, traj_path: Path, run_plan: RunPlan, schedule, state,
                      loaded: LoadedCase, install) -> RunInfo:
    """trajectory.h5 from the frames of a finished YADE run; the frames are removed once it is
    published (kept when the conversion fails, so that ``--resume`` can convert them again, or
    always with HARNESS_KEEP_FRAMES=1)."""
    t0 = time.perf_counter()
    faults.point("yade_convert")  # YADE has finished, nothing converted yet (tests)
    done = json.loads((frames_dir / "done.json").read_text())
    version = str(done.get("yade_version") or install.version)
    extra = {"verlet_dist": run_plan.verlet_dist, "lz": run_plan.lz,
             "collider_runs": done.get("collider_runs"),
             "collider_reinits": done.get("collider_reinits"),
             "flips": done.get("flips"), "threads": 1,
             "launcher": "yade_scripts/launch.py (no servers)",
             "interpreter": install.interpreter}
    strain = _convert(frames_dir, traj_path, run_plan, schedule, state, loaded, version, extra,
                      done)
    if os.environ.get("HARNESS_KEEP_FRAMES") != "1":
        shutil.rmtree(frames_dir, ignore_errors=True)
    return RunInfo(engine="yade", engine_version=engine_version(version), n_particles=state.n,
                   steps=run_plan.total_steps, strain=strain,
                   wall_time_s=float(done.get("wall_time_s") or 0.0) + time.perf_counter() - t0,
                   loop_time_s=float(done["loop_time_s"]), trajectory=traj_path,
                   extra=dict(extra, yade_wall_time_s=done.get("wall_time_s")))


def burst_increments(frames_dir: Path, number: int, plan: RunPlan, origin_step: int,
                     x0: np.ndarray, box0: np.ndarray) -> np.ndarray:
    """Non-affine increments [K,N,2] (length) of the burst after frame ``number``: with the
    positions ``x_k`` and cells ``H_k`` YADE recorded at ``origin + lags[k]`` steps,
    ``x_k - A_k x_0`` with ``A_k = H_k H_0^-1`` of the unflipped cells, the reconstruction the
    frame windows use (harness.observables.nonaffine) over the burst's window."""
    from harness.observables.frames import unflip_cells

    path = Path(frames_dir) / f"burst_{number:06d}.npz"
    if not path.exists():
        raise EngineError(f"YADE wrote no burst after frame {number} ({path.name}); the plan has one")
    with np.load(path, allow_pickle=False) as z:
        steps, pos, box = z["step"], z["position"], z["box"]
    want = origin_step + np.asarray(plan.burst_lags, np.int64)
    if steps.shape != want.shape or not np.array_equal(steps, want):
        raise EngineError(f"YADE burst {path.name} is at steps {steps.tolist()[:4]}..., the plan "
                          f"says {want.tolist()[:4]}...")
    cells = unflip_cells(np.concatenate([np.asarray(box0)[None], box], axis=0))
    amap = np.einsum("kij,jl->kil", cells[1:], np.linalg.inv(cells[0]))
    return pos - np.einsum("kij,nj->kni", amap, np.asarray(x0, np.float64))


def _convert(frames_dir: Path, traj_path: Path, plan: RunPlan, schedule, state, loaded,
             version: str, extra: dict, done: dict) -> float:
    """Frames → trajectory.h5 in frame order; returns the final shear strain."""
    writer = TrajectoryWriter(
        traj_path, n_particles=state.n, radius=state.radius, mass=state.mass,
        inertia=state.inertia, case_text=loaded.text, case_hash=loaded.hash, engine="yade",
        engine_version=engine_version(version), dt=plan.dt, lz=plan.lz, extra=extra,
        optional_fields=(), burst_lags=plan.burst_lags)
    origins = set(plan.burst_origins)
    strain = 0.0
    try:
        for step, number, kind in schedule:
            with np.load(frame_path(frames_dir, number), allow_pickle=False) as z:
                if int(z["step"]) != step or int(z["phase"]) != PHASES[kind]:
                    raise EngineError(f"YADE frame {number} is at step {int(z['step'])} "
                                      f"(phase {int(z['phase'])}), the plan says step {step} ({kind})")
                contacts = None
                if number % plan.contacts_every == 0:
                    if "pairs" not in z.files:
                        raise EngineError(f"YADE frame {number} has no contacts")
                    contacts = ContactFrame(z["pairs"].astype(np.int32), z["image"].astype(np.int32),
                                            z["normal_force"], z["shear_force"])
                strain = float(z["strain"])
                writer.write_frame(step=step, time=float(z["time"]), strain=strain,
                                   phase=int(z["phase"]), position=z["position"],
                                   velocity=z["velocity"], angular_velocity=z["angular_velocity"],
                                   box=z["box"], velocity_gradient=z["velocity_gradient"],
                                   stress=z["stress"], contacts=contacts)
                if number in origins:
                    writer.write_burst(origin_step=step, origin_time=float(z["time"]),
                                       increments=burst_increments(frames_dir, number, plan, step,
                                                                   z["position"], z["box"]))
        writer.set_attr("loop_time_s", float(done["loop_time_s"]))
        for key in ("burst_time_s", "burst_read_s"):
            if key in done:
                writer.set_attr(key, float(done[key]))
        writer.close()
    except BaseException as exc:
        writer.abandon()
        partial_path(traj_path).unlink(missing_ok=True)
        if isinstance(exc, EngineError):
            raise
        if isinstance(exc, Exception):
            raise EngineError(f"could not convert the YADE frames into {traj_path.name}: "
                              f"{type(exc).__name__}: {exc}") from exc
        raise
    return strain
