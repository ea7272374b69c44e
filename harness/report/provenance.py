"""Where a report's numbers come from: the case text (with its hash checked against the results'),
the seeds, and the software and machine that drew the page.

A report names no time of writing: the same files give the same page, so a committed report
changes only when its inputs or the harness do. What drew it is still said: the harness version
and git commit, Python, numpy and matplotlib, the platform.
"""
from __future__ import annotations

import os
import platform
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np

from harness.report.loading import CaseFiles

REPO_ROOT = Path(__file__).resolve().parents[2]
#: files under these repository folders are outputs: writing reports there must not mark the
#: harness as "with uncommitted changes" (the second page of one run would say so, the first not)
OUTPUT_FOLDERS = ("reports",)


def git_commit() -> str:
    """HEAD of the harness checkout, flagged when tracked files outside the output folders
    differ from it (the code that drew the page is then not that commit)."""
    try:
        head = subprocess.run(["git", "-C", str(REPO_ROOT), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=10)
        if head.returncode != 0:
            return "not available (not a git checkout)"
        dirty = subprocess.run(["git", "-C", str(REPO_ROOT), "status", "--porcelain",
                                "--untracked-files=no", "--", "."] +
                               [f":(exclude){d}" for d in OUTPUT_FOLDERS],
                               capture_output=True, text=True, timeout=10)
        flag = " (with uncommitted changes)" if dirty.returncode == 0 and dirty.stdout.strip() else ""
        return head.stdout.strip() + flag
    except (OSError, subprocess.SubprocessError):
        return "not available (git not found)"


def software_provenance() -> list[tuple[str, str]]:
    """(name, value) pairs of the software and machine drawing the page."""
    import matplotlib

    try:
        from importlib.metadata import version

        hv = version("granulence-harness")
    except Exception:
        hv = "unknown"
    return [
        ("harness", hv),
        ("git commit (at report time)", git_commit()),
        ("report written on", platform.platform()),
        ("machine", f"{platform.machine()}, {os.cpu_count()} CPUs"),
        ("Python", sys.version.split()[0]),
        ("numpy / matplotlib", f"{np.__version__} / {matplotlib.__version__}"),
    ]


@dataclass
class CaseText:
    """The case file a report shows, where it came from, and its parsed YAML (None when absent)."""

    text: Optional[str]
    source: str                      # where from, with the verdict of the hash check
    data: Any = None                 # yaml.safe_load(text), None when absent or not YAML
    expected_hash: Optional[str] = None

    @property
    def from_trajectory(self) -> bool:
        return bool(self.text) and "parameters/case_text" in self.source


def expected_hash(cf: CaseFiles) -> Optional[str]:
    """The case hash the results record: the comparison's, else the first summary's."""
    return (cf.comparison or {}).get("case_hash") or next(
        (s.get("case_hash") for s in cf.summaries.values() if s.get("case_hash")), None)


def _case_text(cf: CaseFiles, expected_hash: Optional[str]) -> tuple[Optional[str], str]:
    """(text, where it came from) of the case file: trajectory.h5, else a copy beside the results
    (``case.yaml``), else the repository's ``cases/*.yaml`` with the same name and hash."""
    from harness.caseio import CaseError, load_case, parse_case

    def verified(text: str) -> str:
        if not expected_hash:
            return ""
        try:
            h = parse_case(text).hash
        except CaseError:
            return " (does not parse with this harness)"
        return " (hash verified)" if h == expected_hash else f" (its hash {h[:12]} differs from the results')"

    for e, p in cf.trajectories.items():
        try:
            import h5py

            with h5py.File(p, "r") as fh:
                raw = fh["parameters/case_text"][()]
            text = raw.decode() if isinstance(raw, bytes) else str(raw)
            return text, f"{p.relative_to(cf.dir.parent)} (parameters/case_text){verified(text)}"
        except Exception:
            continue
    copy = cf.dir / "case.yaml"
    if copy.is_file():
        text = copy.read_text(encoding="utf-8")
        return text, f"{cf.name}/case.yaml{verified(text)}"
    cases = REPO_ROOT / "cases"
    if cases.is_dir():
        for p in sorted(cases.glob("*.yaml")):
            try:
                loaded = load_case(p)
            except CaseError:
                continue
            if loaded.case.name != cf.name:
                continue
            # relative to the checkout: the page must not depend on where the repository lives
            shown = p.relative_to(REPO_ROOT)
            if expected_hash and loaded.hash == expected_hash:
                return loaded.text, f"{shown} (same name and hash)"
            if not expected_hash:
                return loaded.text, f"{shown} (matched by name only: the results record no case hash)"
    return None, "no trajectory.h5, no case.yaml beside the results, and no file in cases/ with this hash"


def read_case_text(cf: CaseFiles) -> CaseText:
    """The case text of ``cf`` with its source and hash check (see :func:`_case_text`)."""
    import yaml

    h = expected_hash(cf)
    text, source = _case_text(cf, h)
    try:
        data = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        data = None
    return CaseText(text, source, data, h)


def seeds_text(case_data: Any) -> str:
    """What randomness the case used: its packing seed, or why it has none."""
    if not isinstance(case_data, dict):
        return "unknown (no case text)"
    p = case_data.get("packing") or {}
    if isinstance(p, dict) and p.get("seed") is not None:
        return f"packing.seed = {p['seed']}"
    if isinstance(p, dict) and p.get("kind") == "explicit":
        return "none (explicit bodies, no random placement)"
    return "none recorded"
