"""The benchmarks the docs quote still run: each on a small packing, through its own main(), and
its report has the lines the docs read (timings are not checked: benchmarks measure, tests do
not)."""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))


def test_bench_bursts_runs(capsys):
    import bench_bursts

    assert bench_bursts.main(["--n", "300", "--frame-steps", "300", "--every", "20",
                              "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert "frame with burst" in out and "burst overhead per origin" in out


def test_bench_pair_passes_runs(capsys):
    import bench_pair_passes

    assert bench_pair_passes.main(["--n", "300", "--reps", "5", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    for name in ("contact_test", "contact_law", "contact_sum", "pair_forces (all)", "whole step"):
        assert name in out
