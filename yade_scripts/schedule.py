"""The frame schedule of a run plan: pure Python, no harness imports (shared by both sides).

``harness.run_plan.RunPlan.frame_steps()`` (the harness, any engine) and ``plan_io.read_plan``
(``shear.py`` under YADE's own interpreter, which has none of the harness' dependencies) build
the schedule with this one class, so the two sides cannot disagree on where a frame falls.

Rule: frame 0 is the initial state (phase ``start``); inside a phase of ``steps`` steps a frame
follows every ``frame_every`` steps of that phase and its last step, so the phase holds
``ceil(steps / frame_every)`` frames. Frame numbers count across phases; steps are global.
"""
import bisect

from collections.abc import Mapping, Sequence


def phase_triple(phase):
    """(steps, frame_every, kind) of a phase given as a mapping (the plan's JSON) or as an object
    with those attributes (``harness.run_plan.PhasePlan``)."""
    if isinstance(phase, Mapping):
        return int(phase["steps"]), int(phase["frame_every"]), str(phase["kind"])
    return int(phase.steps), int(phase.frame_every), str(phase.kind)


class FrameSchedule(Sequence):
    """The frame schedule of a plan as a read-only sequence of (global step, frame number, kind).

    Item ``i`` is found by arithmetic (a bisection over the phases), so that a schedule of 10^9
    frames costs nothing until it is walked. Two schedules are equal when their items are.
    """

    def __init__(self, phases):
        self._phases = [phase_triple(p) for p in phases]  # checked by the plan's readers
        self._first = []      # frame number of each phase's first frame
        self._start = []      # global step before each phase
        n, step = 1, 0
        for steps, every, _ in self._phases:
            self._first.append(n)
            self._start.append(step)
            n += -(-steps // every)
            step += steps
        self._n = n

    def __len__(self):
        return self._n

    def _item(self, i):
        if i == 0:
            return (0, 0, "start")
        k = bisect.bisect_right(self._first, i) - 1
        steps, every, kind = self._phases[k]
        j = i - self._first[k] + 1          # 1-based frame within the phase
        return (self._start[k] + min(j * every, steps), i, kind)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return (self._item(i) for i in range(*index.indices(self._n)))
        i = int(index)
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError("frame %s of a %d-frame schedule" % (index, self._n))
        return self._item(i)

    def __iter__(self):
        return (self._item(i) for i in range(self._n))

    def __eq__(self, other):
        if isinstance(other, FrameSchedule):
            return self._phases == other._phases
        return NotImplemented

    def __ne__(self, other):
        eq = self.__eq__(other)
        return eq if eq is NotImplemented else not eq

    __hash__ = None

    def __repr__(self):
        return "FrameSchedule(%d frames, phases %r)" % (self._n, self._phases)
