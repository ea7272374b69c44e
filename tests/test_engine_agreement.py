"""The core cross-check: the reference engine against the real YADE, step by step.

Both engines start from the same dense sheared packing of ci_small (300 discs) at rest, run an
isotropic servo phase (50 steps), switch to simple shear under the sigma_yy servo and flip the
cell within the first 100 steps, with damping on and off (harness.agreement). The divergence
curve (max position difference / D_min against step, to 5000 steps) is written to
reports/ci_small/divergence.json and printed.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from harness.agreement import AgreementSetup, run_agreement
from harness.caseio import load_case

ROOT = Path(__file__).resolve().parent.parent
CHECK_STEPS = (1000, 2000, 3000, 4000)


@pytest.fixture(scope="module")
def divergence():
    return run_agreement(load_case(ROOT / "cases" / "ci_small.yaml"), ROOT / "reports", AgreementSetup())


def _print_curve(run, capsys):
    r, y = run["reference_vs_yade"], run["yade_vs_yade_verlet0"]
    with capsys.disabled():
        print(f"\n[divergence] damping {run['damping']}: flips at step {run['flips_reference']} "
              f"(YADE {run['flips_yade']}); max |dx|/Dmin ref-YADE vs YADE-YADE(verletDist=0):")
        for s in (1, 10, 100, 500, 1000, 2000, 3000, 4000, 5000):
            print(f"[divergence]   step {s:5d}: {r['dx_over_dmin'][s]:.2e}   {y['dx_over_dmin'][s]:.2e}")
        print(f"[divergence]   first contact-set difference at step {r['first_contact_mismatch_step']} "
              f"(YADE-YADE': {y['first_contact_mismatch_step']})")


@pytest.mark.yade
@pytest.mark.slow
@pytest.mark.parametrize("index", [0, 1], ids=["damping_0.2", "damping_0"])
def test_step_by_step_agreement(divergence, index, capsys):
    run = divergence["runs"][index]
    _print_curve(run, capsys)
    r = run["reference_vs_yade"]
    # the protocol really went through the switch and a flip inside the compared window
    assert run["flips_reference"] and run["flips_reference"][0] <= 100
    assert run["flips_reference"][:1] == run["flips_yade"][:1]
    assert run["compaction_steps"] < 100
    # positions and velocities to 1e-12 relative for the first 100 steps
    assert max(r["dx_over_dmin"][1:101]) <= 1e-12
    assert max(r["dv_over_vmax"][1:101]) <= 1e-12
    # identical contact sets over the first 1000 steps
    first = r["first_contact_mismatch_step"]
    assert first is None or first > 1000


@pytest.mark.yade
@pytest.mark.slow
@pytest.mark.parametrize("index", [0, 1], ids=["damping_0.2", "damping_0"])
def test_divergence_is_round_off_chaos_like_yade_against_itself(divergence, index):
    run = divergence["runs"][index]
    r, y = run["reference_vs_yade"]["dx_over_dmin"], run["yade_vs_yade_verlet0"]["dx_over_dmin"]
    for s in CHECK_STEPS:
        # the same size as YADE's own sensitivity to its summation order, within 1.5 decades
        assert abs(math.log10(r[s]) - math.log10(y[s])) <= 1.5, (s, r[s], y[s])
    # chaotic growth from round-off (exponential), not a constant offset from a modelling difference
    assert r[4000] / r[1000] >= 1e4 and y[4000] / y[1000] >= 1e4
    assert max(r[1:101]) < 1e-12
