"""harness.bench's YADE ratio: YADE runs and reference timings alternate, and the ratio is taken
within each pair (a shared machine's load moves both alike), then the median of those."""
from __future__ import annotations

import statistics

import pytest

from harness.bench import paired_ratios


def test_timings_alternate_and_each_ratio_is_within_its_pair():
    calls = []
    slow_ns = iter([100.0, 300.0, 200.0])    # the machine loaded in the second pair
    fast_ns = iter([10.0, 20.0, 10.0])

    def slow():
        calls.append("slow")
        return {"ns_per_particle_step": next(slow_ns)}

    def fast():
        calls.append("fast")
        return {"ns_per_particle_step": next(fast_ns)}

    seen = []
    s, f, ratios = paired_ratios(slow, fast, 3, on_pair=lambda a, b, q: seen.append(q))
    assert calls == ["slow", "fast"] * 3
    assert ratios == [10.0, 15.0, 20.0] == seen
    assert [r["ns_per_particle_step"] for r in s] == [100.0, 300.0, 200.0]
    assert [r["ns_per_particle_step"] for r in f] == [10.0, 20.0, 10.0]
    # the median of the pairs' ratios is not the ratio of the medians (200 / 10 = 20)
    assert statistics.median(ratios) == 15.0


def test_at_least_one_pair():
    with pytest.raises(ValueError, match="repeats must be >= 1"):
        paired_ratios(dict, dict, 0)


def test_cli_rejects_no_pairs(capsys):
    from harness.cli import main

    assert main(["bench", "--sizes", "200", "--yade-repeats", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--yade-repeats must be >= 1" in err[0]


def test_a_paired_row_quotes_the_median_of_its_runs():
    from harness.bench import _median_row

    rows = [{"engine": "yade", "ns_per_particle_step": v} for v in (900.0, 500.0, 600.0)]
    assert _median_row(rows) == {"engine": "yade", "ns_per_particle_step": 600.0, "runs": 3}
