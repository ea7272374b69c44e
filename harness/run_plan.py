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
"""
from __future__ import annotations

import bisect
import json
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field
from typing import Literal, Optional

from harness.case import (Case, GeneratedPacking, mean_diameter, radius_bounds, shear_rate,
                          time_step)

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
    schema: str = field(default=PLAN_SCHEMA)

    @property
    def total_steps(self) -> int:
        return sum(p.steps for p in self.phases)

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1, sort_keys=True)

    @staticmethod
    def from_json(text: str) -> "RunPlan":
        d = json.loads(text)
        if d.get("schema") != PLAN_SCHEMA:
            raise ValueError(f"not a {PLAN_SCHEMA} plan (schema = {d.get('schema')!r})")
        d["material"] = MaterialPlan(**d["material"])
        d["phases"] = tuple(PhasePlan(**p) for p in d["phases"])
        return RunPlan(**d)

    def frame_steps(self) -> "FrameSchedule":
        """(global step, frame number, phase kind) of every frame, frame 0 first (a lazy
        sequence: its length and items are computed, never stored)."""
        return FrameSchedule(self.phases)


class FrameSchedule(Sequence):
    """The frame schedule of a plan as a read-only sequence of (step, frame number, kind).

    Inside a phase of ``steps`` steps a frame follows every ``frame_every`` steps and the last
    step, so the phase holds ``ceil(steps / frame_every)`` frames; item ``i`` is found by
    arithmetic, so that a schedule of 10^9 frames costs nothing until it is walked.
    """

    def __init__(self, phases: Sequence[PhasePlan]):
        self._phases = [(int(p.steps), int(p.frame_every), p.kind) for p in phases]
        self._first: list[int] = []      # frame number of each phase's first frame
        self._start: list[int] = []      # global step before each phase
        n, step = 1, 0
        for steps, every, _ in self._phases:
            self._first.append(n)
            self._start.append(step)
            n += -(-steps // every)
            step += steps
        self._n = n

    def __len__(self) -> int:
        return self._n

    def _item(self, i: int) -> tuple[int, int, str]:
        if i == 0:
            return (0, 0, "start")
        k = bisect.bisect_right(self._first, i) - 1
        steps, every, kind = self._phases[k]
        j = i - self._first[k] + 1          # 1-based frame within the phase
        return (self._start[k] + min(j * every, steps), i, kind)

    def __getitem__(self, index):  # type: ignore[override]
        if isinstance(index, slice):
            return (self._item(i) for i in range(*index.indices(self._n)))
        i = int(index)
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(f"frame {index} of a {self._n}-frame schedule")
        return self._item(i)

    def __iter__(self) -> Iterator[tuple[int, int, str]]:
        return (self._item(i) for i in range(self._n))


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
    return RunPlan(
        case=case.name, case_hash=case_hash, dt=dt,
        material=MaterialPlan(float(m.density), float(m.thickness), float(m.young),
                              float(m.poisson), m.friction_angle_rad),
        phases=tuple(phases), contacts_every=int(out.contacts_every),
        skin=float(nu.skin) * mean_diameter(case), verlet_dist=verlet,
        lz=3.0 * (2.0 * r_max + 2.0 * verlet), threads=int(nu.threads), variant=nu.variant,
        checkpoint_every_s=float(nu.checkpoint_every_s))


def preparation_key(case: Case) -> dict:
    """What the initial state depends on (a generated packing's preparation or an explicit scene)."""
    d = {"packing": case.packing.model_dump(mode="json"),
         "material": case.material.model_dump(mode="json"),
         "dt": time_step(case), "skin": case.numerics.skin}
    if isinstance(case.packing, GeneratedPacking):
        d["pressure"] = case.protocol.pressure
        d["preparation"] = case.protocol.preparation.model_dump(mode="json") if case.protocol.preparation else None
    return d
