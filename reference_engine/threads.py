"""Serial or threaded, chunk by chunk: the faster flavour as measured while the run goes.

The threaded flavours give the serial flavour's bits (kernels.py: every sum in ascending slot
order), so the engine may switch between them at any chunk boundary without changing a result.
On an idle machine two threads are faster; when another process holds a core, a thread that
loses its core stalls each of the two parallel regions per step, and two threads ran 2 to 8
times slower than one (docs/performance.md §4.1). :class:`ThreadChooser` times every chunk
(wall clock per step of the compiled loop), keeps running the faster flavour, and now and then
runs one chunk of the other to notice a change of load. After a probe that loses, the next
probe waits twice as long (up to ``max_interval`` chunks), which bounds what probing costs on
either machine to about ``slowdown / max_interval`` of the run.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

#: Wall time one chunk aims at [s]: long enough to time, short enough to follow the load.
CHUNK_SECONDS = 0.1
#: Chunk length bounds [steps].
MIN_CHUNK_STEPS = 50
MAX_CHUNK_STEPS = 20000
#: Chunks on the faster flavour before the first probe of the other, and the most after
#: repeated losing probes.
PROBE_INTERVAL = 8
MAX_PROBE_INTERVAL = 64


@dataclass
class ThreadChooser:
    """Which flavour (``threaded`` True or False) runs the next chunk, and how many steps.

    ``seconds_per_step``: the latest measurement of each flavour (None until it ran).
    ``steps_run``: steps each flavour ran. Deterministic in its choices given the timings; the
    results never depend on them."""

    chunk_seconds: float = CHUNK_SECONDS
    probe_interval: int = PROBE_INTERVAL
    max_interval: int = MAX_PROBE_INTERVAL
    seconds_per_step: dict = field(default_factory=lambda: {True: None, False: None})
    steps_run: dict = field(default_factory=lambda: {True: 0, False: 0})
    _current: bool = True
    _since_probe: int = 0
    _interval: int = PROBE_INTERVAL
    _probing: bool = False

    def __post_init__(self) -> None:
        self._interval = self.probe_interval

    def next_flavour(self) -> bool:
        """True: the threaded flavour runs the next chunk."""
        sps = self.seconds_per_step
        if sps[True] is None:
            self._probing = False
            return True
        if sps[False] is None:
            self._probing = False
            return False
        if self._since_probe >= self._interval:
            self._probing = True
            return not self._current
        self._probing = False
        return self._current

    def chunk_steps(self, threaded: bool, remaining: int) -> int:
        """Steps of the next chunk: about ``chunk_seconds`` at the flavour's last measured speed
        (MIN_CHUNK_STEPS before any measurement)."""
        sps = self.seconds_per_step[threaded]
        steps = MIN_CHUNK_STEPS if not sps else int(self.chunk_seconds / sps)
        return max(1, min(remaining, max(MIN_CHUNK_STEPS, min(MAX_CHUNK_STEPS, steps))))

    def record(self, threaded: bool, steps: int, seconds: float) -> None:
        """A chunk of ``steps`` steps ran on ``threaded`` in ``seconds`` of wall clock."""
        if steps <= 0:
            return
        self.steps_run[threaded] += steps
        first = self.seconds_per_step[threaded] is None
        self.seconds_per_step[threaded] = max(seconds, 1e-12) / steps
        sps = self.seconds_per_step
        if first or sps[not threaded] is None:
            # the first timing of a flavour: not a probe, and no chunk on the faster one yet
            self._current = threaded if sps[not threaded] is None else \
                (sps[True] <= sps[False])
            return
        faster = sps[True] <= sps[False]
        if self._probing:
            self._since_probe = 0
            if faster != self._current:
                self._current = faster
                self._interval = self.probe_interval
            else:
                self._interval = min(2 * self._interval, self.max_interval)
        else:
            self._since_probe += 1
            if faster != self._current:
                # the flavour in use got slower than the other's last measurement: switch now
                self._current = faster
                self._since_probe = 0
                self._interval = self.probe_interval

    def threaded_fraction(self) -> Optional[float]:
        """Share of the steps run threaded (None before any step)."""
        total = self.steps_run[True] + self.steps_run[False]
        return None if total == 0 else self.steps_run[True] / total
