"""How numbers read on every page: one rule, so a value looks the same in a table, a figure's
legend and a note (4 significant digits; None as an em dash, never as "None" or "nan")."""
from __future__ import annotations

import json
import math
from typing import Any

import numpy as np


def fmt(v: Any, digits: int = 4) -> str:
    """A number with ``digits`` significant digits; None as an em dash; other values as text."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if not math.isfinite(x):
            return str(x)
        return f"{x:.{digits}g}"
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, sort_keys=True, default=str)
    return str(v)


def fmt_pm(v: Any, se: Any) -> str:
    """``value ± se`` (the error to 2 digits: more would claim a precision it does not have)."""
    if v is None:
        return "—"
    return fmt(v) + (f" ± {fmt(se, 2)}" if isinstance(se, (int, float)) and se is not None else "")
