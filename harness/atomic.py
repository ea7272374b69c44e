"""Atomic file writes: write a temporary sibling, then rename (POSIX rename is atomic)."""
from __future__ import annotations

import json
import os
import uuid
from pathlib import Path
from typing import Any, Union


def partial_path(path: Union[str, Path]) -> Path:
    """The (fixed) temporary name a resumable file is written under until it is complete."""
    path = Path(path)
    return path.with_name(path.name + ".partial")


def _unique_tmp(path: Path) -> Path:
    """A temporary sibling no other writer uses (several processes may publish the same file)."""
    return path.with_name(f"{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.partial")


def write_text_atomic(path: Union[str, Path], text: str) -> None:
    """Write ``text`` to ``path`` so that readers see either the old file or the whole new one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _unique_tmp(path)
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_json_atomic(path: Union[str, Path], obj: Any) -> None:
    """JSON with sorted keys, written atomically; NaN is refused (JSON has none)."""
    write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def write_bytes_atomic(path: Union[str, Path], data: bytes) -> None:
    """Binary counterpart of :func:`write_text_atomic`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _unique_tmp(path)
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
