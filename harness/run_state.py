"""One run directory, one writer; and a record of how its last attempt ended.

* ``run.lock`` (:func:`run_lock`): an exclusive ``flock`` held for the whole run, with the pid of
  its holder written inside. A second ``harness run`` (or ``compare``) of the same case and engine
  into the same output folder stops at once with "already running (pid N)". The kernel drops a
  flock when its process dies, ``kill -9`` included, so a lock left by a dead run is simply taken
  over; there is no stale-lock clean-up to get wrong.
* ``last_attempt.json`` (:func:`record_attempt`): ``{"status": "running" | "ok" | "failed",
  "pid", "started", "finished", "error"}``, written atomically at the start and at the end of
  every attempt. A run that fails (or is killed) over a good earlier run leaves the earlier
  ``summary.json`` in place but this file says the last attempt did not succeed;
  ``harness report`` marks such a run and ``harness compare`` does not reuse it.
"""
from __future__ import annotations

import datetime as _dt
import errno
import fcntl
import json
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Optional

from harness.atomic import write_json_atomic

LOCK_FILE = "run.lock"
ATTEMPT_FILE = "last_attempt.json"
ATTEMPT_SCHEMA = "harness.last_attempt/1"


class RunLocked(Exception):
    """Another live process holds the run directory; the message is one line."""


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


@contextmanager
def run_lock(run_dir: Path) -> Iterator[None]:
    """Hold ``run_dir/run.lock`` for the duration; raises :class:`RunLocked` when held."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / LOCK_FILE
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise
            try:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            except OSError:
                holder = "unknown"
            raise RunLocked(f"{run_dir}: already running (pid {holder}); wait for it to end or "
                            f"stop it, or use another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # releases the flock


def record_attempt(run_dir: Path, status: str, *, started: Optional[str] = None,
                   error: Optional[str] = None) -> str:
    """Write ``last_attempt.json``; returns the start time to pass back at the end."""
    started = started or _now()
    rec = {"schema": ATTEMPT_SCHEMA, "status": status, "pid": os.getpid(), "started": started}
    if status != "running":
        rec["finished"] = _now()
    if error:
        rec["error"] = error
    write_json_atomic(Path(run_dir) / ATTEMPT_FILE, rec)
    return started


def last_attempt(run_dir: Path) -> Optional[dict]:
    """The record of the last attempt, or None (none recorded, or unreadable)."""
    try:
        rec = json.loads((Path(run_dir) / ATTEMPT_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) else None


def attempt_failed(run_dir: Path) -> Optional[str]:
    """One line when the last attempt did not succeed (failed, or still 'running' with no live
    holder of the lock: killed), else None."""
    rec = last_attempt(run_dir)
    if rec is None or rec.get("status") == "ok":
        return None
    when = rec.get("finished") or rec.get("started") or "?"
    if rec.get("status") == "running":
        if _lock_held(Path(run_dir)):
            return None
        return f"the last attempt (started {when}) was interrupted before it finished"
    return f"the last attempt ({when}) failed: {rec.get('error') or 'no reason recorded'}"


def _lock_held(run_dir: Path) -> bool:
    path = run_dir / LOCK_FILE
    if not path.exists():
        return False
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False
