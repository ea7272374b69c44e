"""Fault injection for the crash-safety tests: stop this process at a named point of a write.

``HARNESS_FAULT=POINT:N[:ACTION]`` makes the N-th pass through :func:`point` ``POINT`` send this
process SIGKILL (ACTION ``kill``, the default: a real ``kill -9`` at an exact moment, e.g. halfway
through a block of frames) or SIGSTOP (``stop``: the process stays alive, holding its locks).
Unset (always, outside tests) it costs one dictionary lookup.
"""
from __future__ import annotations

import os
import signal

_counts: dict[str, int] = {}


def point(name: str) -> None:
    """A place where the tests may stop the process (see the module docstring)."""
    spec = os.environ.get("HARNESS_FAULT")
    if not spec:
        return
    parts = spec.split(":")
    if parts[0] != name:
        return
    _counts[name] = _counts.get(name, 0) + 1
    if _counts[name] == int(parts[1]):
        sig = signal.SIGSTOP if len(parts) > 2 and parts[2] == "stop" else signal.SIGKILL
        os.kill(os.getpid(), sig)
