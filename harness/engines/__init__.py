"""Engine adapters: run a case on one engine into ``DIR/<case>/<engine>/``.

The adapters are found by name in :mod:`harness.engines.registry` (built-ins and entry points).
Each adapter takes the same :class:`harness.run_plan.RunPlan` and the same initial-state file and
returns a :class:`RunInfo`; this module then writes ``summary.json`` from ``trajectory.h5`` alone
(the observables never look at engine internals).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from harness.caseio import LoadedCase


class EngineError(Exception):
    """An engine could not run or stopped abnormally; the message is one line for the user.
    ``blow_up``: the run became unphysical (the blow-up guard stopped it), as opposed to any
    other failure (bad input, no convergence, a crash)."""

    def __init__(self, message: str, *, blow_up: bool = False):
        super().__init__(message)
        self.blow_up = blow_up


@dataclass
class RunInfo:
    """What an adapter reports besides the trajectory file."""

    engine: str
    engine_version: str
    n_particles: int
    steps: int
    strain: float
    wall_time_s: float          # whole run, start-up included
    loop_time_s: float          # time inside the engine's step loop only
    trajectory: Path
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_trajectory(cls, traj, path: Path, extra: Optional[dict] = None) -> "RunInfo":
        """What a published trajectory says of its run: engine, version, size, the last frame's
        step and strain, and the ``wall_time_s``/``loop_time_s`` attributes (0 when absent)."""
        return cls(engine=traj.engine, engine_version=traj.engine_version,
                   n_particles=int(traj.n_particles),
                   steps=int(traj.step[-1]) if traj.n_frames else 0,
                   strain=float(traj.strain[-1]) if traj.n_frames else 0.0,
                   wall_time_s=float(traj.attrs.get("wall_time_s", 0.0)),
                   loop_time_s=float(traj.attrs.get("loop_time_s", 0.0)), trajectory=Path(path),
                   extra=dict(extra or {}))

    @property
    def ns_per_particle_step(self) -> float:
        return 1e9 * self.loop_time_s / max(1, self.n_particles * self.steps)


def is_complete_publish(traj, loaded: LoadedCase, n_frames: int, engine: str,
                        version_ok) -> bool:
    """Whether the published trajectory ``traj`` is a complete run of this case by this engine
    at an acceptable version (``version_ok(engine_version) -> bool``): what a resume may reuse
    instead of running again (a crash after the publish, or a summary that failed)."""
    return bool(traj.case_hash == loaded.hash and traj.n_frames == n_frames
                and "loop_time_s" in traj.attrs and traj.engine == engine
                and version_ok(traj.engine_version))


def run_directory(out: Path, case_name: str, engine: str) -> Path:
    return Path(out) / case_name / engine


def run_engine(loaded: LoadedCase, engine: str, out: Path, *, resume: bool = False,
               timeout_s: Optional[float] = None) -> dict:
    """Run ``engine`` on the case; writes trajectory.h5, run.log and summary.json; returns the summary.

    ``engine`` is any registered engine (:mod:`harness.engines.registry`), listed in the case's
    ``engines`` or not: a user's own engine runs the project's cases as they are.

    The run directory is locked for the run (:mod:`harness.run_state`: a second run into it stops
    with "already running (pid N)") and ``last_attempt.json`` records how the attempt ended."""
    from harness.engines.registry import EngineRegistryError, get
    from harness.run_plan import make_plan

    try:
        adapter = get(engine)
    except EngineRegistryError as exc:
        raise EngineError(str(exc)) from None
    from harness.run_state import RunLocked, record_attempt, run_lock

    plan = make_plan(loaded.case, loaded.hash)
    case_dir = Path(out) / loaded.case.name
    rdir = run_directory(out, loaded.case.name, engine)
    try:
        with run_lock(rdir):
            started = record_attempt(rdir, "running")
            try:
                summary = _run_locked(loaded, engine, adapter, plan, case_dir, rdir,
                                      resume=resume, timeout_s=timeout_s)
            except BaseException as exc:
                # a failed attempt over a good run must not leave the old summary looking current
                msg = str(exc).splitlines()[0] if str(exc) else ""
                record_attempt(rdir, "failed", started=started,
                               error=f"{type(exc).__name__}: {msg}"[:500] if not isinstance(exc, EngineError)
                               else msg[:500])
                raise
            record_attempt(rdir, "ok", started=started)
            return summary
    except RunLocked as exc:
        raise EngineError(str(exc)) from None


def _run_locked(loaded: LoadedCase, engine: str, adapter, plan, case_dir: Path, rdir: Path, *,
                resume: bool, timeout_s: Optional[float]) -> dict:
    """The body of :func:`run_engine`, run while holding the run directory's lock."""
    from harness.engines.initial import ensure_initial_state
    from harness.engines.registry import RunRequest
    from harness.summary import build_summary, write_summary
    from reference_engine.prepare import PreparationError
    from reference_engine.simulate import BlowUp

    try:
        initial = ensure_initial_state(loaded, case_dir)
    except (PreparationError, BlowUp) as exc:
        raise EngineError(f"preparation of case {loaded.case.name} (reference engine): {exc}",
                          blow_up=isinstance(exc, BlowUp)) from None
    info = adapter.run(RunRequest(loaded=loaded, plan=plan, initial_state=Path(initial),
                                  run_dir=rdir, resume=resume, timeout_s=timeout_s))
    if not isinstance(info, RunInfo) or not Path(info.trajectory).is_file():
        raise EngineError(f"engine '{engine}' ({adapter.source}): its run returned "
                          f"{type(info).__name__} without a trajectory file; an adapter's run "
                          "must write trajectory.h5 and return a harness.engines.RunInfo")
    if info.engine != engine:
        raise EngineError(f"engine '{engine}' ({adapter.source}): its run reports engine "
                          f"'{info.engine}'; RunInfo.engine must be the registered name")
    summary = build_summary(info.trajectory, loaded, info)
    from harness.bench import machine

    summary["case_hash"] = loaded.hash
    summary["run_extra"] = info.extra
    summary["machine"] = machine()
    write_summary(rdir / "summary.json", summary)
    return summary
