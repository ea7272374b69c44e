"""Command line: ``harness validate|schema|run|compare|report|bench|demo|sweep`` (DESIGN 4).

Exit codes: 0 success, 1 a check failed, 2 bad input or an engine failure.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Callable, Optional, Sequence

EXIT_OK, EXIT_FAIL, EXIT_BAD = 0, 1, 2


def _cmd_validate(args: argparse.Namespace) -> int:
    from harness.caseio import CaseError, load_case

    rc = EXIT_OK
    for path in args.cases:
        try:
            loaded = load_case(path)
        except CaseError as exc:
            for problem in exc.problems:
                print(problem)
            rc = EXIT_BAD
        else:
            print(f"ok {loaded.case.name}")
    return rc


def _cmd_schema(args: argparse.Namespace) -> int:
    from harness.case import Case

    print(json.dumps(Case.model_json_schema(), indent=2))
    return EXIT_OK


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
    from harness.report import write_reports
    from harness.sweep import STABILITY_FILE, write_sweep_report

    out = Path(args.dir)
    index = write_reports(out)
    print(index)
    for sweep_json in sorted(out.glob("sweeps/*/sweep.json")):
        print(write_sweep_report(sweep_json.parent, out / STABILITY_FILE))
    return EXIT_OK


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
    ap = argparse.ArgumentParser(prog="harness", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("validate", help="check case files")
    p.add_argument("cases", nargs="+", metavar="CASE")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("schema", help="print the case JSON schema")
    p.set_defaults(func=_cmd_schema)

    p = sub.add_parser("run", help="run one engine on one case")
    p.add_argument("case", metavar="CASE")
    p.add_argument("--engine", choices=("reference", "yade"), required=True)
    p.add_argument("--out", default="reports", metavar="DIR")
    p.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    p.add_argument("--timeout", type=float, default=None, metavar="S", help="YADE wall-time limit")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("compare", help="run what is missing, check, write comparison.json")
    p.add_argument("case", metavar="CASE")
    p.add_argument("--out", default="reports", metavar="DIR")
    p.add_argument("--engines", nargs="+", choices=("reference", "yade"), default=None,
                   help="restrict to these engines (default: those the case names)")
    p.add_argument("--rerun", action="store_true", help="ignore cached runs")
    p.add_argument("--seeds", type=int, default=None, metavar="K",
                   help="run every engine on K packings (packing.seed, +1, ...; replaces the "
                        "case's ensemble section); engine checks become Welch t-tests")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="ensemble runs on a dask.distributed scheduler (default: local pool)")
    p.add_argument("--workers", type=int, default=None, help="local pool size for ensemble runs")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("report", help="(re)write HTML reports (cases and sweeps) from what is on disk")
    p.add_argument("dir", nargs="?", default="reports", metavar="DIR")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("bench", help="speed of both engines on the same case")
    p.add_argument("--sizes", type=int, nargs="+", default=None, metavar="N")
    p.add_argument("--steps", type=int, default=None)
    p.add_argument("--threads", type=int, nargs="+", default=None)
    p.add_argument("--no-yade", action="store_true")
    p.add_argument("--variants", action="store_true", help="also time the physics variants")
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
    p.set_defaults(func=_cmd_sweep)
    return ap


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except KeyboardInterrupt:
        print("harness: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
