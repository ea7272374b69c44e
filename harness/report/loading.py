"""What is on disk for one case, read once: the report draws from these files, never from a run.

* ``DIR/<case>/comparison.json``          the verdict table (``harness compare``);
* ``DIR/<case>/<engine>/summary.json``    observables and the ``curves`` every figure needs, for
  every engine with a folder (so a report can be rebuilt from committed JSON files alone);
* ``DIR/<case>/divergence.json``          step-by-step divergence (:mod:`harness.agreement`);
* ``DIR/<case>/bench.json``, else ``DIR/bench.json``   speed/cost table (see :func:`read_bench`);
* ``DIR/<case>/<engine>/trajectory.h5``   optional: the case text, and the Fig. 1/5 data when an
  older summary lacks them. Nothing fails when it is absent.

Result files go through :func:`harness.models.load_result`: a file that does not validate is left
out and its one-line error is shown on the page (``CaseFiles.problems``), so one bad file never
hides the rest of a report.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from harness.engines import registry
from harness.report.formatting import fmt


@dataclass
class CaseFiles:
    """What is on disk for one case."""

    name: str
    dir: Path
    comparison: Optional[dict] = None
    summaries: dict = field(default_factory=dict)          # engine -> summary dict
    divergence: Optional[dict] = None
    bench: Optional[dict] = None                          # {"rows", "source", "note"}
    trajectories: dict = field(default_factory=dict)      # engine -> Path
    problems: list = field(default_factory=list)
    failed_attempts: dict = field(default_factory=dict)   # engine -> one line (last_attempt.json)

    @property
    def engines(self) -> list[str]:
        listed = list((self.comparison or {}).get("engines") or [])
        for e in registry.names():
            if e in self.summaries and e not in listed:
                listed.append(e)
        for e in self.summaries:
            if e not in listed:
                listed.append(e)
        return listed


def _read_json(path: Path, problems: list, kind: Optional[str] = None) -> Optional[Any]:
    """The JSON at ``path``, or None when absent. With ``kind`` (summary, comparison) it is read
    through :func:`harness.models.load_result`; a file that cannot be read or does not validate
    is left out and its one-line error goes to ``problems`` (shown on the page)."""
    if not path.is_file():
        return None
    try:
        if kind is not None:
            from harness.models import load_result

            return load_result(path, kind)
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:  # ResultFileError is a ValueError, already one line
        problems.append(str(exc) if kind is not None else f"{path}: {exc}")
        return None


def read_bench(path: Path, case: Optional[str] = None) -> Optional[dict]:
    """The speed/cost table of ``harness bench --json``, in any of three shapes:

    * a list of rows, each an object: ``[{"engine": "reference", "n_particles": 1000,
      "ns_per_particle_step": 85.2, ...}, ...]`` (columns: the keys, in first-seen order);
    * an object with such a list under ``"rows"`` (``"note"``, a string, is shown). This is what
      ``harness bench --json`` writes (``"schema": "harness.bench/1"``); its ``"yade"`` and
      ``"reference_same_run"`` objects and its ``"variants"`` list are added as rows, and its
      ``"machine"`` and ``"startup"`` objects go to the note;
    * an object ``{"columns": [..], "rows": [[..], ..]}`` (rows as lists).

    The file is read through :func:`harness.models.load_result` (kind ``bench``): the shapes
    without a schema string are normalised to one ``harness.bench/1`` object there
    (:meth:`harness.models.Bench.migrate`: rows as objects, ``columns`` their order).

    Values are shown as they are (numbers to 4 significant digits; objects as compact JSON).

    When rows carry a ``"case"`` key and some match ``case``, only those are kept.
    Returns ``{"columns", "rows" (lists), "source", "note"}`` or None (absent or unreadable:
    an unreadable or invalid file gives ``{"error": ...}``, one line)."""
    from harness.models import load_result

    if not path.is_file():
        return None
    try:
        data = load_result(path, "bench")
    except (OSError, ValueError) as exc:  # ResultFileError is a ValueError, already one line
        return {"error": str(exc) if not isinstance(exc, OSError) else f"{path}: {exc}",
                "source": str(path)}
    note = data.get("note") or ""
    # harness bench --json: the YADE row, the reference row timed in the same run, and the
    # physics variants join the table; machine and start-up go to the note
    rows = list(data["rows"])
    for key in ("reference_same_run", "yade"):
        if isinstance(data.get(key), dict):
            rows.append(dict(data[key], timed="beside YADE" if key == "reference_same_run"
                             else data[key].get("timed", "")))
    rows += data.get("variants") or []
    extra = []
    m = data.get("machine")
    if isinstance(m, dict):
        extra.append(f"machine {m.get('platform', '?')}, {m.get('cpus', '?')} CPUs")
    s = data.get("startup")
    if isinstance(s, dict):
        extra.append("start-up " + ", ".join(f"{k} = {fmt(v, 3)}" for k, v in s.items()))
    note = "; ".join([note] * bool(note) + extra)
    if case is not None and any("case" in r for r in rows):
        mine = [r for r in rows if r.get("case") == case]
        rows = mine or rows
    cols: list = list(data.get("columns") or [])
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    table = [[r.get(c) for c in cols] for r in rows]
    return {"columns": [str(c) for c in cols], "rows": table, "source": str(path), "note": note}


def read_case(out_dir: Path, case: str) -> CaseFiles:
    """Load every file the report of ``case`` may use (missing files are simply absent)."""
    out_dir = Path(out_dir)
    d = out_dir / case
    cf = CaseFiles(name=case, dir=d)
    cf.comparison = _read_json(d / "comparison.json", cf.problems, "comparison")
    from harness.run_state import attempt_failed

    for sub in sorted(p for p in d.iterdir() if p.is_dir()) if d.is_dir() else []:
        failed = attempt_failed(sub)
        if failed:
            cf.failed_attempts[sub.name] = failed
        s = _read_json(sub / "summary.json", cf.problems, "summary")
        if isinstance(s, dict):
            cf.summaries[str(s.get("engine") or sub.name)] = s
            traj = sub / "trajectory.h5"
            if traj.is_file():
                cf.trajectories[str(s.get("engine") or sub.name)] = traj
    ens = cf.comparison.get("ensemble") if isinstance(cf.comparison, dict) else None
    if not cf.summaries and isinstance(ens, dict):
        # an ensemble: the curve figures show the first seed's runs (the strip plot all seeds)
        for engine, runs in (ens.get("runs") or {}).items():
            if runs:
                sub = Path(runs[0].get("dir", ""))
                s = _read_json(sub / "summary.json", cf.problems, "summary")
                if isinstance(s, dict):
                    cf.summaries[engine] = s
                    if (sub / "trajectory.h5").is_file():
                        cf.trajectories[engine] = sub / "trajectory.h5"
    cf.summaries = dict(sorted(cf.summaries.items(), key=lambda kv: registry.order_key(kv[0])))
    cf.divergence = _read_json(d / "divergence.json", cf.problems)
    cf.bench = read_bench(d / "bench.json", case) or read_bench(out_dir / "bench.json", case)
    if cf.bench and "error" in cf.bench:
        cf.problems.append(cf.bench["error"])
        cf.bench = None
    return cf


def case_names(out_dir: Path) -> list[str]:
    """Folders of ``out_dir`` holding a comparison, an engine summary or a divergence file."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return []
    names = []
    for d in sorted(p for p in out_dir.iterdir() if p.is_dir()):
        if (d / "comparison.json").is_file() or (d / "divergence.json").is_file() or \
                any((s / "summary.json").is_file() for s in d.iterdir() if s.is_dir()):
            names.append(d.name)
    return names
