"""The verdict of a check and of a case, as text, symbol and colour class.

Pass, fail and not computed are told apart by text (``PASS``/``FAIL``/``NOT COMPUTED``) as well
as by colour, so a page printed in grey or read by a screen reader says the same; a check
without a value is never shown as a pass.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional


@dataclass(frozen=True)
class Status:
    key: str      # pass | fail | nc | none
    text: str
    symbol: str
    css: str


PASS = Status("pass", "PASS", "✔", "v-pass")
FAIL = Status("fail", "FAIL", "✘", "v-fail")
NOT_COMPUTED = Status("nc", "NOT COMPUTED", "–", "v-nc")
NO_COMPARISON = Status("none", "NO COMPARISON", "–", "v-none")
NO_CHECKS = Status("none", "NO CHECKS", "–", "v-none")
INCOMPLETE = Status("nc", "INCOMPLETE (not computed)", "–", "v-nc")


def check_status(c: dict) -> Status:
    """The verdict of one check; a check without a value is never a pass."""
    s = str(c.get("status") or "").lower()
    if s == "not computed" or (not s and c.get("value") is None):
        return NOT_COMPUTED
    if s == "pass" or (not s and c.get("passed") is True):
        return PASS if c.get("passed", True) is not False else FAIL
    return FAIL


def verdict_counts(comparison: Optional[dict]) -> dict:
    """``{"pass", "fail", "nc", "total"}`` over the checks of ``comparison`` (None: all 0)."""
    checks = (comparison or {}).get("checks") or []
    st = [check_status(c).key for c in checks if isinstance(c, dict)]
    return {"pass": st.count("pass"), "fail": st.count("fail"), "nc": st.count("nc"), "total": len(st)}


def overall_status(comparison: Optional[dict]) -> Status:
    """One failed check fails the case; a case with a not-computed check is incomplete, not
    passed (a missing number must not read as agreement)."""
    if comparison is None:
        return NO_COMPARISON
    c = verdict_counts(comparison)
    if c["fail"]:
        return FAIL
    if c["total"] == 0:
        return NO_CHECKS
    if c["nc"]:
        return INCOMPLETE
    return PASS if comparison.get("passed", True) else FAIL
