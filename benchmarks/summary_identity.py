"""Is ``summary.json`` byte-identical after a change to the analysis? Re-analyse and compare.

    .venv/bin/python benchmarks/summary_identity.py RUN_DIR [RUN_DIR ...] [--write DIR]

Each ``RUN_DIR`` is a case output folder of ``harness compare`` (``OUT/CASE``) or an engine's run
folder in it (``OUT/CASE/ENGINE``); every ``trajectory.h5`` below it with a ``summary.json``
beside it is re-analysed by the current code (:func:`harness.summary.build_summary`, with the
case stored in the trajectory and the run's own steps, strain and timings from the stored
summary) and the result is written the way ``write_summary`` writes it. The bytes are compared
with the stored ``summary.json``; where they differ, the keys that differ are listed (dotted
paths, at most 20 per file). Exit 0: every file identical, 1: a difference, 2: nothing found.

``--write DIR`` also writes each re-analysed summary under DIR (``CASE.ENGINE.summary.json``).

Typical use: before a refactor of ``harness/observables`` or ``harness/summary.py`` make real runs
(``harness compare cases/ci_small.yaml --engines reference --out /tmp/before``), then after it
run this script on ``/tmp/before/ci_small``: the stored summaries are the old code's.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Iterator


def _runs(roots: list[Path]) -> Iterator[Path]:
    for root in roots:
        for traj in sorted(root.rglob("trajectory.h5")):
            if (traj.parent / "summary.json").is_file():
                yield traj.parent


def _text(obj: Any) -> str:
    """The bytes ``harness.atomic.write_json_atomic`` writes."""
    return json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n"


def reanalyse(run_dir: Path) -> dict:
    """The summary the current code writes for ``run_dir`` (same run facts as the stored one)."""
    from harness.caseio import parse_case
    from harness.engines import RunInfo
    from harness.models import checked
    from harness.summary import _clean, build_summary
    from harness.trajectory import Trajectory

    stored = json.loads((run_dir / "summary.json").read_text())
    traj_path = Path(stored.get("trajectory") or run_dir / "trajectory.h5")
    if not traj_path.is_file():
        traj_path = run_dir / "trajectory.h5"
    with Trajectory(traj_path) as traj:
        loaded = parse_case(traj.case_text, f"{traj_path}:/parameters/case_text")
    info = RunInfo(engine=stored["engine"], engine_version=stored["engine_version"],
                   n_particles=stored["n_particles"], steps=stored["steps"],
                   strain=stored["strain"], wall_time_s=stored["wall_time_s"],
                   loop_time_s=0.0, trajectory=traj_path, extra=stored.get("run_extra") or {})
    # ns_per_particle_step comes from the run's loop time: keep the stored one
    new = build_summary(traj_path, loaded, info)
    for key in ("ns_per_particle_step", "case_hash", "run_extra", "machine"):
        if key in stored:
            new[key] = stored[key]
    return checked(_clean(new), "summary", run_dir / "summary.json")


def diff_keys(a: Any, b: Any, path: str = "") -> list[str]:
    """Dotted paths where ``a`` and ``b`` differ (a list index as ``[i]``)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            p = f"{path}.{k}" if path else str(k)
            if k not in a or k not in b:
                out.append(f"{p} ({'only after' if k not in a else 'only before'})")
            else:
                out += diff_keys(a[k], b[k], p)
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path} (length {len(a)} -> {len(b)})"]
        out = []
        for i, (x, y) in enumerate(zip(a, b)):
            out += diff_keys(x, y, f"{path}[{i}]")
        return out
    if type(a) is not type(b) or a != b:
        return [f"{path} ({a!r:.60} -> {b!r:.60})"]
    return []


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--write", type=Path, help="also write the re-analysed summaries here")
    args = ap.parse_args(argv)
    found = bad = 0
    for rd in _runs(args.runs):
        found += 1
        before_text = (rd / "summary.json").read_text()
        after = reanalyse(rd)
        after_text = _text(after)
        if args.write:
            args.write.mkdir(parents=True, exist_ok=True)
            (args.write / f"{rd.parent.name}.{rd.name}.summary.json").write_text(after_text)
        n_obs = len(after.get("observables", {}))
        if after_text == before_text:
            print(f"{rd}: identical ({len(before_text.encode())} bytes, {n_obs} observables)")
            continue
        bad += 1
        keys = diff_keys(json.loads(before_text), after)
        print(f"{rd}: DIFFERENT ({len(keys)} keys differ)")
        for k in keys[:20]:
            print(f"  {k}")
        if not keys:
            print("  (same JSON, other bytes: key order or number formatting)")
    if not found:
        print("no run folder with trajectory.h5 and summary.json found", file=sys.stderr)
        return 2
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
