"""The adaptive thread policy: it picks the flavour measured faster and probes the other with a
backing-off interval (that it never changes a bit: tests/test_engine_physics.py
test_threads_give_the_serial_bits)."""
from __future__ import annotations

import numpy as np

from reference_engine.threads import MAX_PROBE_INTERVAL, PROBE_INTERVAL, ThreadChooser


def _drive(chooser: ThreadChooser, seconds_per_step: dict, chunks: int) -> list[bool]:
    used = []
    for _ in range(chunks):
        th = chooser.next_flavour()
        steps = chooser.chunk_steps(th, 10**9)
        chooser.record(th, steps, steps * seconds_per_step[th])
        used.append(th)
    return used


def test_chooser_runs_the_faster_flavour_and_backs_off_its_probes():
    # idle machine: threaded faster; it measures both, then runs threaded but for rare probes
    c = ThreadChooser()
    used = _drive(c, {True: 1.0e-4, False: 1.6e-4}, 400)
    assert used[:4] == [True, True, False, False]       # two warm-up chunks of each
    assert sum(1 for u in used[4:] if not u) <= 400 // PROBE_INTERVAL
    probes = [i for i, u in enumerate(used) if not u and i >= 4]
    gaps = np.diff(probes)
    # first probe after PROBE_INTERVAL chunks, each losing probe doubles the wait, up to the cap
    assert probes[0] == 4 + PROBE_INTERVAL
    assert gaps[0] == 2 * PROBE_INTERVAL + 1 and gaps.max() == MAX_PROBE_INTERVAL + 1
    assert c.threaded_fraction() > 0.9
    # another process holds a core: threaded 4x slower; the chooser moves to serial
    used = _drive(c, {True: 6.4e-4, False: 1.6e-4}, 200)
    assert used[-100:].count(True) <= 100 // PROBE_INTERVAL
    # the load goes away: the next probe finds threaded faster again and switches back
    used = _drive(c, {True: 1.0e-4, False: 1.6e-4}, 200)
    assert used[-50:].count(True) >= 45


def test_chunk_length_follows_the_measured_speed():
    c = ThreadChooser(chunk_seconds=0.1)
    assert c.chunk_steps(True, 10**9) == 50          # nothing measured yet
    c.record(True, 100, 0.01)                        # 1e-4 s per step
    assert c.chunk_steps(True, 10**9) == 1000
    assert c.chunk_steps(True, 300) == 300           # never beyond what is left


def test_one_slow_chunk_does_not_flip_the_choice():
    """Timings with 25 % noise per chunk (a shared machine), threaded 1.3x faster: the chooser
    stays on the threaded flavour for nearly all of the run."""
    rng = np.random.default_rng(1)
    c = ThreadChooser()
    for _ in range(600):
        th = c.next_flavour()
        steps = c.chunk_steps(th, 10**9)
        base = 1.0e-4 if th else 1.3e-4
        c.record(th, steps, steps * base * (1.0 + 0.25 * rng.random()))
    assert c.threaded_fraction() > 0.9
