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


def test_bench_pair_passes_law_parts_still_match_the_law():
    # each part's source text must still be in contact_law (else --law-parts stops and says
    # which); the control copy compiles and gives the law's own results
    import numpy as np
    import bench_pair_passes
    from reference_engine import contact, kernels

    for _, subs in bench_pair_passes.LAW_PARTS:
        assert bench_pair_passes.law_source_without(subs, contact) != ""
    copy = bench_pair_passes.law_without([], kernels, contact)
    rng = np.random.default_rng(5)
    n, m = 4, 3
    pos = rng.uniform(0.0, 2.0, 2 * n)
    args = (np.arange(m, dtype=np.uint32), np.array([0, 1, 2], np.uint32),
            np.array([1, 2, 3], np.uint32), np.zeros(2 * m, np.int32), pos,
            rng.normal(size=2 * n), rng.normal(size=n), np.full(n, 1.5), 10.0, 0.0, 0.0, 10.0,
            0.0, 0.1, 0.0, 0.0, 1e-3, 0.25, rng.normal(size=2 * m), rng.normal(size=2 * m),
            np.full(2 * m, 1e4))
    out_a = [np.zeros(m) for _ in range(10)]
    out_b = [np.zeros(m) for _ in range(10)]
    assert copy(m, *args, *out_a, 0.5, True) == contact.CONTACT_LAW(m, *args, *out_b, 0.5, True)
    for a, b in zip(out_a, out_b):
        assert np.array_equal(a, b)


def test_bench_engine_kernels_checks_the_threaded_loop_at_every_step(tmp_path, capsys):
    # --thread-policy fixed runs the two-thread flavour threaded at every step: its bits must
    # be the serial flavour's, and a saved reference must be met again
    import bench_engine_kernels

    args = ["--n", "300", "--flavours", "exact1", "exact2", "--thread-policy", "fixed"]
    try:
        assert bench_engine_kernels.main(args + ["--save-ref", str(tmp_path)]) == 0
        assert bench_engine_kernels.THREAD_POLICY == "fixed"
        assert bench_engine_kernels.main(args + ["--check", str(tmp_path)]) == 0
    finally:
        bench_engine_kernels.THREAD_POLICY = "adaptive"
    out = capsys.readouterr().out
    assert "exact1 == exact2 bitwise: PASS" in out and "bitwise check: PASS" in out
