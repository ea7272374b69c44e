"""numerics.strain_per_step (the paper's 1e-7): it derives the shear rate from dt, never both."""
from __future__ import annotations

import math
import subprocess
import sys

import pytest

from harness.case import inertial_number, shear_rate, strain_per_step, time_step
from harness.caseio import CaseError, parse_case
from harness.run_plan import make_plan

from tests.test_case_validation import GOOD, problems, replace_line

PER_STEP = replace_line(replace_line(GOOD, "    inertial_number: 1.0e-2\n", ""),
                        "  dt_factor: 0.1\n", "  dt_factor: 0.1\n  strain_per_step: 1.0e-6\n")


def test_strain_per_step_derives_the_shear_rate():
    case = parse_case(PER_STEP, "x.yaml").case
    dt = time_step(case)
    assert shear_rate(case) * dt == pytest.approx(1e-6, rel=1e-12)
    assert strain_per_step(case) == pytest.approx(1e-6, rel=1e-12)
    # I = gdot D sqrt(rho t / P0), with D = 2, rho = t = 1, P0 = 10
    assert inertial_number(case) == pytest.approx(1e-6 / dt * 2.0 * math.sqrt(1 / 10), rel=1e-12)
    plan = make_plan(case, "h")
    shear = [p for p in plan.phases if p.kind == "shear"][0]
    assert shear.shear_rate * plan.dt == pytest.approx(1e-6, rel=1e-12)
    assert shear.steps == round(1.0 / 1e-6)


def test_same_rate_as_the_equivalent_inertial_number():
    """A case given by I and the same case given by the strain per step I implies: same plan."""
    by_i = parse_case(GOOD, "x.yaml").case
    per_step = strain_per_step(by_i)
    text = replace_line(PER_STEP, "strain_per_step: 1.0e-6", f"strain_per_step: {per_step!r}")
    derived = parse_case(text, "x.yaml").case
    assert inertial_number(derived) == pytest.approx(1e-2, rel=1e-12)
    assert make_plan(derived, "h").phases == make_plan(by_i, "h").phases


@pytest.mark.parametrize("extra", ["    inertial_number: 1.0e-2\n", "    shear_rate: 0.01\n"])
def test_over_specified_is_one_error(extra):
    text = replace_line(PER_STEP, "    strain: 1.0\n", "    strain: 1.0\n" + extra)
    [(line, path, msg)] = problems(text)
    key = extra.split(":")[0].strip()
    assert path == f"protocol.shear.{key}"
    assert "over-specified" in msg and f"remove {key}" in msg
    assert text.splitlines()[line - 1].strip().startswith(key)


def test_neither_rate_nor_strain_per_step():
    text = replace_line(GOOD, "    inertial_number: 1.0e-2\n", "")
    [(_, path, msg)] = problems(text)
    assert path == "protocol.shear" and "strain_per_step" in msg


@pytest.mark.parametrize("value", ["0.0", "-1.0e-7", "0.1", ".nan"])
def test_out_of_range(value):
    text = replace_line(PER_STEP, "strain_per_step: 1.0e-6", f"strain_per_step: {value}")
    found = problems(text)
    assert [p for (_, p, _) in found] == ["numerics.strain_per_step"]


def test_needs_a_shear_phase():
    text = PER_STEP.replace("  shear:\n    strain: 1.0\n    strain_rate_max: 0.02\n",
                            "  compaction:\n    steps: 100\n    strain_rate_max: 0.02\n")
    text = text.replace("frame_strain: 0.01", "frame_steps: 10")
    with pytest.raises(CaseError) as info:
        parse_case(text, "x.yaml")
    assert any(p.path == "numerics.strain_per_step" for p in info.value.problems)


def test_validate_says_what_was_derived(tmp_path):
    f = tmp_path / "t.yaml"
    f.write_text(PER_STEP)
    out = subprocess.run([sys.executable, "-m", "harness", "validate", str(f)],
                         capture_output=True, text=True)
    assert out.returncode == 0
    line = out.stdout.strip()
    assert line.startswith("ok t (") and "gdot = strain_per_step/dt" in line
    assert "I = " in line and "(derived)" in line and "strain per step 1e-06" in line


def test_the_new_field_leaves_existing_hashes_alone(hash_by_hand):
    """Committed results carry the hash of their case: a field added later must not change it
    while at its default, and must change it once set to something else."""
    from harness.caseio import HASH_NEUTRAL_DEFAULTS, case_hash

    loaded = parse_case(GOOD, "x.yaml")
    assert ("numerics", "strain_per_step") in HASH_NEUTRAL_DEFAULTS
    d = loaded.case.model_dump(mode="json")
    assert d["numerics"]["strain_per_step"] is None          # the field is in the model ...
    assert case_hash(loaded.case) == hash_by_hand(loaded.case)  # ... not in the hash
    assert parse_case(PER_STEP, "x.yaml").hash != loaded.hash
    explicit = replace_line(GOOD, "    frame_strain: 0.01\n", "    frame_strain: 0.01\n    bursts_every: 10\n")
    assert parse_case(explicit, "x.yaml").hash == loaded.hash    # the default written out
    other = explicit.replace("bursts_every: 10", "bursts_every: 5")
    assert parse_case(other, "x.yaml").hash != loaded.hash
