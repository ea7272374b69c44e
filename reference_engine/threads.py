"""Serial or threaded, chunk by chunk: the faster flavour as measured while the run goes.

The exact threaded flavour gives the exact serial flavour's bits (kernels.py: every sum in
ascending slot order), so the engine may switch between them at any chunk boundary without
changing a result (the fast, fastmath, pair differs in the last bits: the engine never switches
it, reference_engine/simulate.py).
On an idle machine two threads are faster; when another process holds a core, a thread that
loses its core stalls each of the two parallel regions per step, and two threads ran 2 to 8
times slower than one (docs/performance.md §4.1). :class:`ThreadChooser` times every chunk
(wall clock per step of the compiled loop), keeps running the faster flavour, and now and then
runs a short chunk of the other (a quarter of a chunk's wall time) to notice a change of load.
After a probe that loses, the next probe waits twice as long (up to ``max_interval`` chunks),
which bounds the wall time spent probing to about 1/(4 max_interval) of the run, 0.4 %.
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
#: Chunks each flavour runs before the choice starts (the last one's timing counts).
WARM_CHUNKS = 2
#: A probe runs this fraction of a chunk's wall time (at the probed flavour's last speed).
PROBE_FRACTION = 0.25
#: A flavour's speed is the median of its last few chunks (one slow chunk on a shared machine
#: does not flip the choice), and the other must be faster by this margin to take over.
HISTORY = 3
MARGIN = 0.05


@dataclass
class ThreadChooser:
    """Which flavour (``threaded`` True or False) runs the next chunk, and how many steps.

    ``history``: each flavour's seconds per step over its last HISTORY chunks;
    ``seconds_per_step`` their median (None until it ran). ``steps_run``: steps each flavour
    ran. Deterministic in its choices given the timings; the results never depend on them."""

    chunk_seconds: float = CHUNK_SECONDS
    probe_interval: int = PROBE_INTERVAL
    max_interval: int = MAX_PROBE_INTERVAL
    history: dict = field(default_factory=lambda: {True: [], False: []})
    steps_run: dict = field(default_factory=lambda: {True: 0, False: 0})
    _warm: dict = field(default_factory=lambda: {True: 0, False: 0})
    _current: bool = True
    _since_probe: int = 0
    _interval: int = PROBE_INTERVAL
    _probing: bool = False

    def __post_init__(self) -> None:
        self._interval = self.probe_interval

    @property
    def seconds_per_step(self) -> dict:
        """{threaded: median seconds per step of its recent chunks, or None before any}."""
        return {f: (sorted(h)[len(h) // 2] if h else None) for f, h in self.history.items()}

    def next_flavour(self) -> bool:
        """True: the threaded flavour runs the next chunk."""
        # two chunks of each flavour first: the first threaded one also starts the thread pool
        if self._warm[True] < WARM_CHUNKS:
            self._probing = False
            return True
        if self._warm[False] < WARM_CHUNKS:
            self._probing = False
            return False
        if self._since_probe >= self._interval:
            self._probing = True
            return not self._current
        self._probing = False
        return self._current

    def chunk_steps(self, threaded: bool, remaining: int) -> int:
        """Steps of the next chunk: about ``chunk_seconds`` at the flavour's last measured speed
        (a probe: PROBE_FRACTION of that; MIN_CHUNK_STEPS before any measurement)."""
        sps = self.seconds_per_step[threaded]
        seconds = self.chunk_seconds * (PROBE_FRACTION if self._probing else 1.0)
        steps = MIN_CHUNK_STEPS if not sps else int(seconds / sps)
        return max(1, min(remaining, max(MIN_CHUNK_STEPS, min(MAX_CHUNK_STEPS, steps))))

    def record(self, threaded: bool, steps: int, seconds: float) -> None:
        """A chunk of ``steps`` steps ran on ``threaded`` in ``seconds`` of wall clock."""
        if steps <= 0:
            return
        self.steps_run[threaded] += steps
        h = self.history[threaded]
        if self._probing or self._warm[threaded] < WARM_CHUNKS:
            # a probe reports the flavour as it is now; a warm-up chunk replaces the one before
            h.clear()
        h.append(max(seconds, 1e-12) / steps)
        del h[:-HISTORY]
        sps = self.seconds_per_step
        if self._warm[threaded] < WARM_CHUNKS:
            self._warm[threaded] += 1
            if sps[not threaded] is not None and min(self._warm.values()) >= WARM_CHUNKS:
                self._current = sps[True] <= sps[False]
            return
        cur, other = sps[self._current], sps[not self._current]
        faster = (not self._current) if other < cur * (1.0 - MARGIN) else self._current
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
