"""Bursts: the non-affine displacement at log-spaced steps after sparse shear frames.

They come from the same steps the run takes anyway (more compiled calls, same dynamics) and hold
exactly ``s(origin + m) - s(origin)`` (to float32 rounding)."""
from __future__ import annotations

import numpy as np
import pytest

from harness.caseio import parse_case
from harness.engines.initial import ensure_initial_state
from harness.engines.reference import run_reference
from harness.run_plan import burst_lags, make_plan
from harness.trajectory import Trajectory

CASE = """\
name: bursts_small
tier: ci
engines: [reference]
packing: {kind: generated, n_particles: 150, diameter: {d_min: 1.0, d_max: 3.0}, seed: 9}
material: {density: 1.0, young: 1.0e4, poisson: 0.5, friction_coefficient: 0.5}
protocol:
  pressure: 10.0
  preparation: {strain_rate_max: 0.05}
  compaction: {steps: 200, strain_rate_max: 0.02, damping: 0.1}
  shear: {shear_rate: 0.05, strain: 0.02, strain_rate_max: 0.02}
numerics:
  dt_factor: 0.1
  output: {frame_steps: FRAMES, contacts_every: 2, bursts_every: BURSTS}
"""


def _case(frames: int, bursts: int):
    return parse_case(CASE.replace("FRAMES", str(frames)).replace("BURSTS", str(bursts)), "bursts_small.yaml")


def test_burst_lags_are_log_spaced_below_one_frame():
    lags = burst_lags(2778)
    assert lags[:6] == (1, 2, 3, 4, 6, 10) and lags[-1] < 2778
    assert np.max(np.diff(np.log10(lags))) <= 0.5  # no gap wider than half a decade
    assert burst_lags(1) == ()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("bursts")
    with_b = _case(60, 2)
    init = ensure_initial_state(with_b, out / "init")
    plan = make_plan(with_b.case, with_b.hash)
    assert plan.burst_lags and plan.burst_origins
    a = run_reference(with_b, plan, init, out / "with")
    fine = _case(1, 0)
    b = run_reference(fine, make_plan(fine.case, fine.hash), init, out / "fine")
    return plan, a.trajectory, b.trajectory


def test_bursts_leave_the_dynamics_bitwise_unchanged_and_hold_the_increments(runs):
    plan, with_path, fine_path = runs
    with Trajectory(with_path) as a, Trajectory(fine_path) as b:
        assert a.has_bursts and not b.has_bursts
        assert list(a.burst_lags) == list(plan.burst_lags)
        steps_b = {int(s): k for k, s in enumerate(b.step)}
        for k, s in enumerate(a.step):   # every frame of the burst run, bitwise in the fine run
            kb = steps_b[int(s)]
            assert np.array_equal(a.position(k), b.position(kb))
            assert np.array_equal(a.nonaffine_displacement(k), b.nonaffine_displacement(kb))
        origins = a.burst_origin_step
        assert origins.size == len(plan.burst_origins)
        for i, o in enumerate(origins):
            inc = a.burst_increment(i)
            s0 = b.nonaffine_displacement(steps_b[int(o)])
            for j, m in enumerate(a.burst_lags):
                want = b.nonaffine_displacement(steps_b[int(o + m)]) - s0
                np.testing.assert_allclose(inc[j], want, rtol=1e-6, atol=1e-7 * np.abs(want).max())
