"""Command line: ``harness validate|schema|engines|run|compare|analyse|report|bench|demo|sweep``.

Exit codes: 0 success, 1 a check failed, 2 bad input or an engine failure (one line naming the
file and the fix), 3 an internal error of the harness (a bug: one line on the terminal, the
traceback in the run's run.log or in DIR/harness-error.log), 130 interrupted (Ctrl-C), 143
stopped by SIGTERM.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Callable, Optional, Sequence

EXIT_OK, EXIT_FAIL, EXIT_BAD, EXIT_INTERNAL = 0, 1, 2, 3
EXIT_SIGINT, EXIT_SIGTERM = 130, 143
ERROR_LOG = "harness-error.log"


def _is_sweep_file(path: str) -> bool:
    """A sweep file (``cases/sweeps/``: a mapping with ``base`` and ``axes``), not a case. Read
    with the strict loader (no aliases, bounded depth and size): anything it refuses is left to
    the case loader, which says what is wrong with it."""
    from harness.caseio import MAX_CASE_BYTES, CaseError, parse_yaml

    try:
        raw = Path(path).read_bytes()
        if len(raw) > MAX_CASE_BYTES:
            return False
        data, _ = parse_yaml(raw.decode("utf-8"), str(path))
    except (OSError, UnicodeDecodeError, CaseError):
        return False
    return isinstance(data, dict) and "base" in data and "axes" in data


def _cmd_validate(args: argparse.Namespace) -> int:
    from harness.caseio import CaseError, load_case

    rc = EXIT_OK
    for path in args.cases:
        if _is_sweep_file(path):
            from harness.sweep import load_sweep, planned_runs

            try:
                spec, base = load_sweep(path)
                n = len(planned_runs(spec, base, Path(".")))
            except CaseError as exc:
                for problem in exc.problems:
                    print(problem)
                rc = EXIT_BAD
            else:
                print(f"ok sweep {spec.name} ({n} runs)")
            continue
        try:
            loaded = load_case(path)
        except CaseError as exc:
            for problem in exc.problems:
                print(problem)
            rc = EXIT_BAD
        else:
            from harness.case import shear_rate_summary

            # the strain per step derives the shear rate: say what it became
            derived = shear_rate_summary(loaded.case) if loaded.case.numerics.strain_per_step else None
            print(f"ok {loaded.case.name}" + (f" ({derived})" if derived else ""))
    return rc


#: what ``harness schema [WHAT]`` prints: the case file, or a result file (harness.models)
SCHEMA_TOPICS = ("case", "summary", "comparison", "sweep", "bench")


def _cmd_schema(args: argparse.Namespace) -> int:
    if args.what == "case":
        from harness.case import Case

        schema = Case.model_json_schema()
    else:
        from harness.models import json_schema

        schema = json_schema(args.what)
    print(json.dumps(schema, indent=2))
    return EXIT_OK


def _engine_name(name: str) -> str:
    """argparse type of an engine name: any registered engine (built-in or entry point)."""
    from harness.engines.registry import EngineRegistryError, get

    try:
        get(name)
    except EngineRegistryError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return name


def _cmd_engines(args: argparse.Namespace) -> int:
    from harness.engines import registry

    for name in registry.names():
        a = registry.get(name)
        print(f"{name:<12} {a.label} ({a.source}): {a.description}")
    for name, why in registry.broken().items():
        print(f"{name:<12} not usable: {why}")
    return EXIT_OK


def _cmd_analyse(args: argparse.Namespace) -> int:
    from harness.analyse import analyse_file

    return analyse_file(Path(args.trajectory), args.case, Path(args.out) if args.out else None,
                        force=args.force)


def _load_or_exit(path: str):
    from harness.caseio import CaseError, load_case

    try:
        return load_case(path)
    except CaseError as exc:
        for problem in exc.problems:
            print(problem, file=sys.stderr)
        return None


def _cmd_run(args: argparse.Namespace) -> int:
    from harness.engines import EngineError, run_engine

    import math

    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        print(f"harness run: --timeout must be a positive number of seconds (found {args.timeout:g})",
              file=sys.stderr)
        return EXIT_BAD
    loaded = _load_or_exit(args.case)
    if loaded is None:
        return EXIT_BAD
    try:
        summary = run_engine(loaded, args.engine, Path(args.out), resume=args.resume,
                             timeout_s=args.timeout)
    except EngineError as exc:
        print(f"harness run: {exc}", file=sys.stderr)
        return EXIT_BAD
    print(f"{args.engine}: {summary['steps']} steps, strain {summary['strain']:.4g}, "
          f"{summary['wall_time_s']:.1f} s -> {Path(args.out) / loaded.case.name / args.engine}")
    return EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    from harness.compare import compare_case_cli

    return compare_case_cli(args.case, Path(args.out), engines=args.engines, rerun=args.rerun,
                            seeds=args.seeds, scheduler=args.scheduler, workers=args.workers)


def _cmd_report(args: argparse.Namespace) -> int:
    from harness.models import ResultFileError, load_result
    from harness.report import STABILITY_FILE, write_reports, write_sweep_report
    from harness.report.knobs_report import write_knobs_report
    from harness.tables import sweep_table, write_csv

    out = Path(args.dir)
    index = write_reports(out)
    print(index)
    rc = EXIT_OK
    sweeps = []
    for sweep_json in sorted(out.glob("sweeps/*/sweep.json")):
        try:
            print(write_sweep_report(sweep_json.parent, out / STABILITY_FILE))
            # the flat table beside the JSON (derived from it: a committed sweep gets one too)
            sweeps.append(load_result(sweep_json, "sweep"))
            write_csv(sweep_json.with_name("sweep.csv"), sweep_table(sweeps[-1]))
        except ResultFileError as exc:  # a bad file, not a bug: say which and go on
            print(f"harness report: {exc}", file=sys.stderr)
            rc = EXIT_BAD
    knobs = write_knobs_report(out / "sweeps", sweeps)
    if knobs is not None:
        print(knobs)
    return rc


def _cmd_bench(args: argparse.Namespace) -> int:
    from harness.bench import bench_cli

    return bench_cli(args)


def _cmd_demo(args: argparse.Namespace) -> int:
    from harness.compare import compare_case_cli
    from harness.report import write_reports

    root = Path(__file__).resolve().parent.parent
    out = Path(args.out) / "demo"  # reports/demo/index.html, the case under reports/demo/demo/
    rc = compare_case_cli(str(root / "cases" / "demo.yaml"), out)
    if rc == EXIT_BAD:
        return rc
    index = write_reports(out)
    print(f"report: {index}")
    return rc


def _cmd_sweep(args: argparse.Namespace) -> int:
    from harness.sweep import sweep_cli

    return sweep_cli(args)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="harness", description=__doc__.splitlines()[0],
                                 epilog=" ".join(__doc__.split("\n\n")[1].split()),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("validate", help="check case files (and sweep files: base and axes)")
    p.add_argument("cases", nargs="+", metavar="CASE")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("schema", help="print the JSON schema of case files, or of a result file "
                                      "(summary.json, comparison.json, sweep.json, bench.json)")
    p.add_argument("what", nargs="?", choices=SCHEMA_TOPICS, default="case",
                   help="case (default) | summary | comparison | sweep | bench")
    p.set_defaults(func=_cmd_schema)

    p = sub.add_parser("engines", help="list the registered engines (built-in and entry points)")
    p.set_defaults(func=_cmd_engines)

    p = sub.add_parser("run", help="run one engine on one case")
    p.add_argument("case", metavar="CASE")
    p.add_argument("--engine", type=_engine_name, required=True, metavar="ENGINE",
                   help="a registered engine: reference, yade, or one of `harness engines`")
    p.add_argument("--out", default="reports", metavar="DIR")
    p.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    p.add_argument("--timeout", type=float, default=None, metavar="S", help="YADE wall-time limit")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("compare", help="run what is missing, check, write comparison.json")
    p.add_argument("case", metavar="CASE")
    p.add_argument("--out", default="reports", metavar="DIR")
    p.add_argument("--engines", nargs="+", type=_engine_name, default=None, metavar="ENGINE",
                   help="run these registered engines (default: those the case names); the "
                        "first, or reference, is checked against each other")
    p.add_argument("--rerun", action="store_true", help="ignore cached runs")
    p.add_argument("--seeds", type=int, default=None, metavar="K",
                   help="run every engine on K packings (packing.seed, +1, ...; replaces the "
                        "case's ensemble section); engine checks become Welch t-tests")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="ensemble runs on a dask.distributed scheduler (default: local pool)")
    p.add_argument("--workers", type=int, default=None, help="local pool size for ensemble runs")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("analyse", help="the summary of a trajectory file (any engine's)")
    p.add_argument("trajectory", metavar="TRAJECTORY.h5")
    p.add_argument("--case", default=None, metavar="CASE",
                   help="analysis settings from this case (default: the case stored in the file)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="where to write the summary (default: summary.json beside the file)")
    p.add_argument("--force", action="store_true", help="replace an existing summary file")
    p.set_defaults(func=_cmd_analyse)

    p = sub.add_parser("report", help="(re)write HTML reports (cases and sweeps) from what is on disk")
    p.add_argument("dir", nargs="?", default="reports", metavar="DIR")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("bench", help="speed of both engines on the same case")
    p.add_argument("--sizes", type=int, nargs="+", default=None, metavar="N")
    p.add_argument("--steps", type=int, default=None)
    p.add_argument("--threads", type=int, nargs="+", default=None)
    p.add_argument("--no-yade", action="store_true")
    p.add_argument("--yade-repeats", type=int, default=3, metavar="K",
                   help="YADE runs, each paired with a reference timing just after it; the "
                        "ratio quoted is the median of the pairs' ratios (default 3)")
    p.add_argument("--variants", action="store_true", help="also time the physics variants")
    p.add_argument("--roofline", action="store_true",
                   help="also count flops and bytes per particle-step and measure this machine's "
                        "bounds (at N = 4000, or the first size; harness/roofline.py)")
    p.add_argument("--json", default=None, metavar="FILE", help="also write the table as JSON")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("demo", help="compare on cases/demo.yaml into reports/demo/")
    p.add_argument("--out", default="reports", metavar="DIR")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("sweep", help="run a speed-accuracy sweep")
    p.add_argument("sweep", metavar="SWEEP")
    p.add_argument("--out", default="reports", metavar="DIR")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="dask.distributed scheduler")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--estimate", action="store_true",
                   help="print the runs, steps and compute the sweep needs; run nothing")
    p.set_defaults(func=_cmd_sweep)
    return ap


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that clean-up (YADE, locks, records) runs."""


def _on_sigterm(signum, frame) -> None:
    raise Terminated()


def _error_log(args: argparse.Namespace) -> Path:
    """Where the traceback of an internal error goes: the run's run.log for ``harness run``,
    else DIR/harness-error.log (DIR the command's output folder), else the temporary folder."""
    import tempfile

    out = getattr(args, "out", None) or getattr(args, "dir", None)
    if args.command == "run" and out:
        try:
            from harness.caseio import load_case
            from harness.engines import run_directory

            rdir = run_directory(Path(out), load_case(args.case).case.name, args.engine)
            if rdir.is_dir():
                return rdir / "run.log"
        except Exception:
            pass
    if out and Path(out).is_dir():
        return Path(out) / ERROR_LOG
    return Path(tempfile.gettempdir()) / f"harness-error-{os.getpid()}.log"


def _internal_error(args: argparse.Namespace, exc: BaseException) -> int:
    import datetime
    import traceback

    path = _error_log(args)
    try:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(f"\n--- harness internal error, "
                     f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M:%S} UTC, "
                     f"argv: {' '.join(sys.argv)}\n")
            fh.write("".join(traceback.format_exception(type(exc), exc, exc.__traceback__)))
        where = f"traceback in {path}"
    except OSError:
        where = "the traceback could not be written"
    first = str(exc).splitlines()[0] if str(exc) else ""
    print(f"harness {args.command}: internal error ({type(exc).__name__}: {first[:200]}); {where}; "
          "this is a bug of the harness, please report it with that file", file=sys.stderr)
    return EXIT_INTERNAL


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    else:  # pragma: no cover - called from a worker thread: leave signals alone
        previous = None
    try:
        return func(args)
    except KeyboardInterrupt:
        print("harness: interrupted", file=sys.stderr)
        return EXIT_SIGINT
    except Terminated:
        print("harness: stopped (SIGTERM)", file=sys.stderr)
        return EXIT_SIGTERM
    except OSError as exc:
        import errno

        if exc.errno in (errno.EACCES, errno.EPERM, errno.ENOSPC, errno.EROFS, errno.EDQUOT):
            # the machine, not the harness: a full disk or a folder that cannot be written
            print(f"harness {args.command}: {exc.filename or '?'}: {exc.strerror}; free some space "
                  "or choose another --out", file=sys.stderr)
            return EXIT_BAD
        return _internal_error(args, exc)
    except Exception as exc:
        return _internal_error(args, exc)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
