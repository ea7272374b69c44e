"""``harness analyse TRAJECTORY.h5``: the summary of any trajectory file in the harness format.

For a DEM code that writes ``trajectory.h5`` itself (docs/architecture.md §4.6) without an
engine adapter: the file is analysed exactly as a run of a registered engine is
(:func:`harness.summary.build_summary`), with the analysis settings of the case stored in the
file or of ``--case``. The engine name, version, step count and strain come from the file; its
``loop_time_s`` and ``wall_time_s`` attributes, when present, give the timings.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

EXIT_OK, EXIT_BAD = 0, 2


def analyse_file(trajectory: Path, case_path: Optional[str], out: Optional[Path],
                 force: bool = False) -> int:
    """CLI body: exit 0 written, 2 bad input (one line naming the file and the fix)."""
    from harness.caseio import CaseError, load_case, parse_case
    from harness.summary import build_summary, write_summary
    from harness.trajectory import Trajectory, TrajectoryFormatError

    trajectory = Path(trajectory)
    target = Path(out) if out is not None else trajectory.parent / "summary.json"
    if target.exists() and not force:
        print(f"harness analyse: {target} exists; give --out FILE or --force to replace it",
              file=sys.stderr)
        return EXIT_BAD
    try:
        traj = Trajectory(trajectory)
    except (OSError, TrajectoryFormatError, KeyError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"harness analyse: {trajectory}: not a readable trajectory file ({first}); see "
              "docs/architecture.md §4.6 for the format", file=sys.stderr)
        return EXIT_BAD
    with traj:
        try:
            loaded = load_case(case_path) if case_path else \
                parse_case(traj.case_text, f"{trajectory}:/parameters/case_text")
        except CaseError as exc:
            hint = "" if case_path else "; give the case with --case CASE"
            print(f"harness analyse: {exc.problems[0]}{hint}", file=sys.stderr)
            return EXIT_BAD
        if traj.n_frames < 2:
            print(f"harness analyse: {trajectory}: {traj.n_frames} frame(s); the observables need "
                  "a run with frames (rerun the engine)", file=sys.stderr)
            return EXIT_BAD
        from harness.engines import RunInfo

        info = RunInfo.from_trajectory(traj, trajectory, {"analysed_by": "harness analyse"})
    from harness.bench import machine

    summary = build_summary(trajectory, loaded, info)
    summary["case_hash"] = loaded.hash
    summary["run_extra"] = info.extra
    summary["machine"] = machine()
    write_summary(target, summary)
    print(format_observables(summary))
    print(f"summary: {target}")
    return EXIT_OK


def format_observables(summary: dict) -> str:
    """One line per scalar observable: name, value +- standard error (or why it is missing)."""
    rows = []
    for name, entry in (summary.get("observables") or {}).items():
        if not isinstance(entry, dict) or "value" not in entry:
            continue
        v, se = entry.get("value"), entry.get("stderr")
        if v is None:
            text = f"not computed ({entry.get('reason') or 'no value'})"
        else:
            text = f"{v:.4g}" + (f" +- {se:.2g}" if se is not None else "")
        rows.append((name, text))
    width = max((len(n) for n, _ in rows), default=0)
    head = f"{summary.get('case')} / {summary.get('engine')} ({summary.get('engine_version')})"
    return "\n".join([head] + [f"  {n.ljust(width)}  {t}" for n, t in rows])
