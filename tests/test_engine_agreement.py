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


# ------------------------------------------------------------- the regimes the cases use
def test_threaded_reference_is_bitwise_the_serial_one(tmp_path):
    """numba threads (2) against one thread, 400 steps with a frame every step, through the
    servo switch and a flip: positions, velocities, cells and contact sets bitwise equal."""
    from harness.agreement import threaded_against_serial

    r = threaded_against_serial(load_case(ROOT / "cases" / "ci_small.yaml"), tmp_path, steps=400)
    assert r["flips"], "the run must go through a cell flip"
    assert r["max_abs_dx"] == 0.0 and r["max_abs_dv"] == 0.0
    assert r["same_cells"] and r["same_contacts"]


@pytest.mark.yade
def test_prologue_flip_agrees_step_by_step(tmp_path):
    """A cell beyond H01/H00 = 1/2 (by one whole H00: the same lattice) at the start of the
    isotropic servo phase. The reference engine flips it at its first step; YADE's controller
    (yade_scripts/shear.py) flips only in shear modes, so it keeps the unflipped cell until the
    first shear step (51). The flip is dynamics-neutral: positions and velocities agree to
    round-off, the contact sets for 1000 steps, the two cells are the same lattice at every
    step and the same matrix from the first shear step on."""
    from harness.agreement import prologue_flip_agreement

    r = prologue_flip_agreement(load_case(ROOT / "cases" / "ci_small.yaml"), tmp_path, steps=1000)
    c = r["reference_vs_yade"]
    print(f"prologue flip: flips ref {r['flips_reference'][:3]}, yade {r['flips_yade'][:3]}; "
          f"dx/Dmin at 100: {c['dx_over_dmin'][100]:.2e}, at 1000: {c['dx_over_dmin'][1000]:.2e}")
    assert r["flips_reference"][0] == 1 and r["flips_yade"][0] == 51
    assert r["flips_reference"][1:] == r["flips_yade"][1:] and len(r["flips_reference"]) >= 2
    assert r["cell_representation_differs_at"] == list(range(1, 51))
    assert r["max_cell_difference_same_lattice"] <= 1e-12
    assert max(c["dx_over_dmin"][1:101]) <= 1e-12
    # velocities: 5.9e-12 measured (1e-12 without the flip): for 50 steps the engines form
    # branch vectors with differently written cells, which rounds differently
    assert max(c["dv_over_vmax"][1:101]) <= 1e-10
    first = c["first_contact_mismatch_step"]
    assert first is None or first > 1000


@pytest.mark.yade
def test_demo_shear_at_inertial_number_1e2_agrees_step_by_step(tmp_path):
    """The demo's own shear phase (1000 discs, I = 1e-2, sigma_yy servo with its ramp, damping
    0) from its own compacted packing, 2000 steps: positions within round-off."""
    from harness.agreement import demo_shear_agreement

    r = demo_shear_agreement(load_case(ROOT / "cases" / "demo.yaml"), tmp_path, steps=2000)
    c = r["reference_vs_yade"]
    print(f"demo shear: dx/Dmin at 100 {c['dx_over_dmin'][100]:.2e}, 1000 {c['dx_over_dmin'][1000]:.2e}, "
          f"2000 {c['dx_over_dmin'][2000]:.2e}; first contact difference {c['first_contact_mismatch_step']}; "
          f"wall {r['wall_time_s']}")
    assert c["steps"] == 2000
    assert max(c["dx_over_dmin"][1:1001]) <= 1e-10
    assert max(c["dx_over_dmin"][1:2001]) <= 1e-8
