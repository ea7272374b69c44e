"""The run plan: every number both engines need, computed once from a case.

Both adapters (reference and YADE) run from the same plan, so the two engines cannot disagree on
dt, step counts, rates or output frames. The plan is also the JSON parameter file the YADE script
reads (``harness.runplan/1``); case values travel as data, never as code.

Frame schedule (both engines): frame 0 is the initial state (phase ``start``); inside each phase a
frame is written after every ``frame_every`` steps of that phase and after its last step. Frame
numbers count across phases. Contacts are stored in frames whose number is a multiple of
``contacts_every``. A frame "at step s" holds the state after s steps: unwrapped positions x_s,
half-step velocities v_{s-1/2}, spins, the cell ``H_s = (I + dt L) H`` that those positions
belong to (YADE's hSize advanced by the pending prologue), the velocity gradient L in force,
and the stress and contacts of the last force evaluation.

Bursts (both engines): after each burst origin frame (``burst_origins``, see
:func:`burst_schedule`) the engine records the non-affine displacement increment
``s(origin + m steps) - s(origin)`` for every lag ``m`` of ``burst_lags`` (1 step up to below one
frame interval), so that the tracer windows between one step and one frame are measured from the
same quantity as the frame windows (``/bursts`` in :mod:`harness.trajectory`).
"""
from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Literal, Optional

from harness.case import (Case, GeneratedPacking, mean_diameter, radius_bounds, shear_rate,
                          time_step)
from yade_scripts.schedule import FrameSchedule  # the one schedule: shear.py steps by it too

PLAN_SCHEMA = "harness.runplan/1"


@dataclass(frozen=True)
class PhasePlan:
    """One phase of the protocol as both engines execute it."""

    kind: Literal["compaction", "shear", "free"]
    steps: int
    frame_every: int
    damping: float
    pressure: float = 0.0          # P0 [force/length] of the servo (0: no servo)
    strain_rate_max: float = 0.0   # [1/time]
    gain: float = 1.0
    shear_rate: float = 0.0        # gdot [1/time]
    volume: Literal["servo", "fixed"] = "servo"

    @property
    def servo(self) -> bool:
        return self.kind == "compaction" or (self.kind == "shear" and self.volume == "servo")


@dataclass(frozen=True)
class MaterialPlan:
    density: float
    thickness: float
    young: float
    poisson: float
    friction_angle: float  # [rad]; tan() of it is YADE's tangensOfFrictionAngle
    rotation: bool = True  # False: torques not integrated (harness.case.Material.rotation)


@dataclass(frozen=True)
class RunPlan:
    """Everything an engine needs besides the initial state."""

    case: str
    case_hash: str
    dt: float
    material: MaterialPlan
    phases: tuple[PhasePlan, ...]
    contacts_every: int
    skin: float                 # Verlet skin of the reference engine [length]
    verlet_dist: float          # YADE InsertionSortCollider.verletDist [length]
    lz: float                   # YADE cell depth [length] (2D stress = getStress()*lz)
    threads: int = 1
    variant: str = "exact"
    checkpoint_every_s: float = 300.0
    initial_state: str = ""     # path of the .npz initial state (filled by the adapter)
    frames_dir: str = ""        # YADE: where to write frame_XXXXXX.npz (filled by the adapter)
    burst_lags: tuple[int, ...] = ()     # steps after a burst origin at which s is recorded
    burst_origins: tuple[int, ...] = ()  # frame numbers of the burst origins (shear frames)
    schema: str = field(default=PLAN_SCHEMA)

    @property
    def total_steps(self) -> int:
        return sum(p.steps for p in self.phases)

    def to_json(self) -> str:
        d = asdict(self)
        if d["material"]["rotation"] is True:
            # a later-added field at its default: the plan of an existing case reads as it did
            # (YADE's adapter reuses a finished run whose plan.json is the same text)
            del d["material"]["rotation"]
        return json.dumps(d, indent=1, sort_keys=True)

    @staticmethod
    def from_json(text: str) -> "RunPlan":
        d = json.loads(text)
        if d.get("schema") != PLAN_SCHEMA:
            raise ValueError(f"not a {PLAN_SCHEMA} plan (schema = {d.get('schema')!r})")
        d["material"] = MaterialPlan(**d["material"])
        d["phases"] = tuple(PhasePlan(**p) for p in d["phases"])
        d["burst_lags"] = tuple(int(m) for m in d.get("burst_lags", ()))
        d["burst_origins"] = tuple(int(f) for f in d.get("burst_origins", ()))
        return RunPlan(**d)

    def fitting_bursts(self) -> tuple[int, ...]:
        """The ``burst_origins`` that fit the current frame schedule (a shear frame followed by a
        shear frame further away than the longest lag): a plan whose phases were replaced after
        :func:`make_plan` (harness.agreement) keeps only those."""
        if not self.burst_lags or not self.burst_origins:
            return ()
        frames = self.frame_steps()
        want = set(self.burst_origins)
        return tuple(no for (step, no, kind), (step2, _, kind2) in zip(frames[:-1], frames[1:])
                     if no in want and kind == "shear" and kind2 == "shear"
                     and step2 - step > self.burst_lags[-1])

    def phase_at(self, step: int) -> PhasePlan:
        """The phase that step number ``step`` (1-based count of steps done) belongs to."""
        done = 0
        for ph in self.phases:
            if step <= done + ph.steps:
                return ph
            done += ph.steps
        raise ValueError(f"step {step} is past the end of the plan")

    def frame_steps(self) -> FrameSchedule:
        """(global step, frame number, phase kind) of every frame, frame 0 first (a lazy
        sequence: its length and items are computed, never stored). The class is
        ``yade_scripts.schedule.FrameSchedule``, the one ``yade_scripts/shear.py`` steps by."""
        return FrameSchedule(self.phases)


#: burst lags per decade of steps (log spaced; gaps never wider than 10**(1/5) = 0.2 decade)
BURST_LAGS_PER_DECADE = 5


def burst_lags(frame_every: int) -> tuple[int, ...]:
    """Log-spaced step lags 1, 2, 3, 4, 6, 10, 16, 25, 40, 63, 100, ... below ``frame_every``.

    Windows of a whole frame interval and longer come from the frames themselves."""
    out: list[int] = []
    k = 0
    while True:
        m = int(round(10.0 ** (k / BURST_LAGS_PER_DECADE)))
        if m >= frame_every:
            return tuple(out)
        if not out or m > out[-1]:
            out.append(m)
        k += 1


def burst_schedule(phases: tuple[PhasePlan, ...], frames: Sequence[tuple[int, int, str]],
                   bursts_every: int, contacts_every: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(lags, origin frame numbers) of the bursts: origins are shear frames whose number is a
    multiple of ``bursts_every`` and ``contacts_every`` (so that the contacts at the window start
    are stored) and whose next frame is a shear frame further away than the longest lag."""
    shear = [p for p in phases if p.kind == "shear"]
    if bursts_every <= 0 or not shear:
        return (), ()
    lags = burst_lags(shear[0].frame_every)
    if not lags:
        return (), ()
    every = bursts_every * contacts_every // math.gcd(bursts_every, contacts_every)
    origins = [no for (step, no, kind), (step2, _, kind2) in zip(frames[:-1], frames[1:])
               if kind == "shear" and kind2 == "shear" and no % every == 0 and step2 - step > lags[-1]]
    return lags, tuple(origins)


def _steps(amount: float, per_step: float, what: str) -> int:
    n = int(round(amount / per_step))
    if n < 1:
        raise ValueError(f"{what} is shorter than one time step")
    return n


def make_plan(case: Case, case_hash: str) -> RunPlan:
    """The plan of a validated case."""
    dt = time_step(case)
    pr, nu = case.protocol, case.numerics
    gdot = shear_rate(case)
    out = nu.output
    if out.frame_steps is not None:
        interval_steps = int(out.frame_steps)
    else:
        assert out.frame_strain is not None and gdot is not None
        interval_steps = max(1, int(round(out.frame_strain / (gdot * dt))))
    phases: list[PhasePlan] = []
    p0 = float(pr.pressure or 0.0)
    if pr.compaction is not None:
        c = pr.compaction
        phases.append(PhasePlan("compaction", int(c.steps), interval_steps, float(c.damping), p0,
                                float(c.strain_rate_max), float(c.gain)))
    if pr.shear is not None:
        s = pr.shear
        assert gdot is not None
        servo = s.volume == "servo"
        phases.append(PhasePlan("shear", _steps(s.strain, gdot * dt, "the shear strain"),
                                interval_steps, float(s.damping), p0 if servo else 0.0,
                                float(s.strain_rate_max or 0.0) if servo else 0.0,
                                float(s.gain), float(gdot), s.volume))
    if pr.free is not None:
        phases.append(PhasePlan("free", _steps(pr.free.duration, dt, "the free-motion duration"),
                                interval_steps, float(pr.free.damping)))
    m = case.material
    r_min, r_max = radius_bounds(case)
    verlet = 0.5 * r_min  # YADE's default verletDist (-0.5 = half the smallest radius), made explicit
    plan = RunPlan(
        case=case.name, case_hash=case_hash, dt=dt,
        material=MaterialPlan(float(m.density), float(m.thickness), float(m.young),
                              float(m.poisson), m.friction_angle_rad, bool(m.rotation)),
        phases=tuple(phases), contacts_every=int(out.contacts_every),
        skin=float(nu.skin) * mean_diameter(case), verlet_dist=verlet,
        lz=3.0 * (2.0 * r_max + 2.0 * verlet), threads=int(nu.threads), variant=nu.variant,
        checkpoint_every_s=float(nu.checkpoint_every_s))
    lags, origins = burst_schedule(plan.phases, plan.frame_steps(), int(out.bursts_every),
                                   int(out.contacts_every))
    return dataclasses.replace(plan, burst_lags=lags, burst_origins=origins)


def preparation_key(case: Case) -> dict:
    """What the initial state depends on (a generated packing's preparation or an explicit scene)."""
    material = case.material.model_dump(mode="json")
    if material.get("rotation") is True:
        # a later-added field at its default (harness.caseio.HASH_NEUTRAL_DEFAULTS): existing
        # cases keep the key, and so the initial state, they had
        del material["rotation"]
    d = {"packing": case.packing.model_dump(mode="json"),
         "material": material,
         "dt": time_step(case), "skin": case.numerics.skin}
    if isinstance(case.packing, GeneratedPacking):
        d["pressure"] = case.protocol.pressure
        d["preparation"] = case.protocol.preparation.model_dump(mode="json") if case.protocol.preparation else None
    return d


# ------------------------------------------------------------------------- windows of the analysis
def analysis_windows(case: Case) -> Optional[dict]:
    """The tracer / dispersion windows [strain] a run of ``case`` will measure (None: no shear).

    ``step``: one step; ``frame``: one frame interval; ``bursts``: the burst windows (below one
    frame); ``frames``: the log-spaced frame windows up to ``analysis.tau_max`` and the shear strain.
    The steady state is not known before the run, so the longest window is bounded by the whole
    shear strain (a shorter steady state drops windows with a note in the summary)."""
    from harness.stats import log_spaced_lags

    gdot = shear_rate(case)
    if case.protocol.shear is None or gdot is None:
        return None
    plan = make_plan(case, "")
    shear = [p for p in plan.phases if p.kind == "shear"][0]
    tau_step = gdot * plan.dt
    frame = shear.frame_every * tau_step
    a = case.analysis
    strain = float(case.protocol.shear.strain)
    lags = log_spaced_lags(a.tau_min or frame, min(a.tau_max, strain), a.n_tau, frame)
    frames = [m * frame for m in lags.tolist() if m * frame <= strain]
    bursts = [m * tau_step for m in plan.burst_lags] if plan.burst_origins else []
    return {"step": tau_step, "frame": frame, "bursts": bursts, "frames": frames}


def analysis_window_problems(case: Case) -> list[tuple[tuple, str]]:
    """Analysis windows and fit ranges the run's data cannot support, as (path, message):
    a requested window shorter than the finest resolution (one step with bursts, else one frame
    for the dispersion), beyond the shear strain, or a fit range with fewer than 3 windows.
    Only the settings the case file gives are checked (a default that does not fit is reported
    as "not computed: why" in the summary instead)."""
    w = analysis_windows(case)
    if w is None:
        return []
    a = case.analysis
    given = a.model_fields_set
    out: list[tuple[tuple, str]] = []
    tol = 1e-9
    have = sorted(w["bursts"] + w["frames"])
    fine = w["bursts"][0] if w["bursts"] else w["frame"]
    how = ("bursts from one step" if w["bursts"] else
           "no bursts (numerics.output.bursts_every = 0 or no burst fits a frame), frames only")
    for name in ("flatness_short_tau", "flatness_long_tau"):
        tau = getattr(a, name)
        if tau is None or name not in given:
            continue
        if tau > w["frames"][-1] * (1 + tol) if w["frames"] else True:
            out.append((("analysis", name), f"window {tau:g} is longer than the longest window of "
                        f"this case ({w['frames'][-1] if w['frames'] else 0:.3g} strain)"))
        elif tau < 0.5 * w["frame"] and not w["bursts"]:
            out.append((("analysis", name), f"window {tau:g} is shorter than one frame "
                        f"({w['frame']:.3g} strain) and the case has {how}"))
    for k, tau in enumerate(a.pdf_taus if "pdf_taus" in given else ()):
        if tau < 0.5 * w["frame"]:
            near = [t for t in w["bursts"] if abs(math.log10(t / tau)) <= 0.11]
            if not near:
                out.append((("analysis", "pdf_taus", k), f"window {tau:g} is shorter than one frame "
                            f"({w['frame']:.3g} strain) and no burst window lies within 0.11 decade "
                            f"of it ({how}; one step = {w['step']:.3g} strain)"))
        elif not w["frames"] or tau > w["frames"][-1] * (1 + tol):
            out.append((("analysis", "pdf_taus", k), f"window {tau:g} is longer than the shear "
                        f"strain or analysis.tau_max allow"))
    lo = a.diffusion_tau_min if a.diffusion_tau_min is not None else (a.tau_min or fine)
    hi = a.diffusion_tau_max if a.diffusion_tau_max is not None else a.tau_max
    inside = [t for t in have if lo * (1 - tol) <= t <= hi * (1 + tol)]
    field = "diffusion_tau_min" if a.diffusion_tau_min is not None else "diffusion_tau_max"
    if not given & {"diffusion_tau_min", "diffusion_tau_max"}:
        pass
    elif lo < fine * (1 - 1e-6):
        out.append((("analysis", "diffusion_tau_min"),
                    f"fit range starts at {lo:g}, below the finest window of this case ({fine:.3g} "
                    f"strain: {how})"))
    elif len(inside) < 3:
        out.append((("analysis", field),
                    f"fit range [{lo:g}, {hi:g}] holds {len(inside)} window(s) of this case, at least "
                    f"3 are needed ({how}; frame windows up to {w['frames'][-1] if w['frames'] else 0:.3g})"))
    return out
