"""Progress bars of long loops (tqdm on stderr), quiet under ``CI=true`` or without a terminal."""
from __future__ import annotations

import os
import sys
from typing import Optional


def shown() -> bool:
    """Whether progress is drawn: a terminal on stderr and not CI."""
    return os.environ.get("CI") != "true" and sys.stderr.isatty()


def bar(total: Optional[float], desc: str, unit: str = "it", *, initial: float = 0,
        quiet: bool = False):
    """A tqdm bar (disabled when not :func:`shown` or ``quiet``); ``total`` None: a counter."""
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit=unit, unit_scale=True, leave=False,
                file=sys.stderr, disable=quiet or not shown())
