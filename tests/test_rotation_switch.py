"""``material.rotation: false``: the rotational degree of freedom dropped (a physics switch).

The engine integrates no torque (every disc keeps the mean-field spin of the imposed flow), the
schema refuses it where it means nothing or where an engine cannot do it, the time-step bound
follows the tangential mode without rotation, and cases that do not use the switch keep their
hash (committed results name it)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from harness.case import Material, dt_factor_bound
from harness.caseio import CaseError, load_case, parse_case

ROOT = Path(__file__).resolve().parent.parent
DEMO = (ROOT / "cases" / "demo.yaml").read_text()


def _demo(rotation=None, engines=("reference",), mu=0.5) -> str:
    """The demo case as text, on ``engines`` (no engine checks with one engine), with
    ``material.rotation`` written out when given."""
    d = yaml.safe_load(DEMO)
    d["engines"] = list(engines)
    d["material"]["friction_coefficient"] = mu
    if rotation is not None:
        d["material"]["rotation"] = rotation
    if len(engines) < 2:
        d["checks"].pop("engines")
    return yaml.safe_dump(d, sort_keys=False)


def test_default_keeps_the_hash_and_false_changes_it():
    demo = load_case(ROOT / "cases" / "demo.yaml")
    same = parse_case(_demo(engines=("reference", "yade")), "d.yaml")
    written = parse_case(_demo(rotation=True, engines=("reference", "yade")), "d.yaml")
    assert same.hash == demo.hash and written.hash == demo.hash  # the default does not count
    off = parse_case(_demo(rotation=False), "d.yaml")
    assert off.case.material.rotation is False and off.hash != demo.hash


def test_refused_without_friction_and_on_other_engines():
    text = _demo(rotation=False, engines=("reference", "yade"))
    with pytest.raises(CaseError) as info:
        parse_case(text, "d.yaml")
    line = text.splitlines().index("  rotation: false") + 1
    assert [str(p) for p in info.value.problems] == [
        f"d.yaml:{line}: material.rotation: false is implemented by the reference engine only; "
        "drop yade from engines"]
    with pytest.raises(CaseError) as info:
        parse_case(_demo(rotation=False, mu=0.0), "d.yaml")
    assert [p.path for p in info.value.problems] == ["material.rotation"]
    assert "has no effect without friction" in info.value.problems[0].message


def test_time_step_bound_without_rotation():
    with_rot = Material(density=1.0, young=1e4, poisson=0.5, friction_coefficient=0.5)
    without = Material(density=1.0, young=1e4, poisson=0.5, friction_coefficient=0.5, rotation=False)
    assert dt_factor_bound(with_rot) == pytest.approx(math.sqrt(2.0 / 1.5))
    assert dt_factor_bound(without) == pytest.approx(math.sqrt(2.0))


def test_engine_keeps_the_mean_field_spin_without_rotation():
    """Same packing, same steps: with rotation the spins fluctuate about -gdot/2, without it
    every disc holds exactly the spin the mean-field kicks gave it (-gdot/2 once sheared), and
    the translational motion differs (the physics changed)."""
    from harness.bench import dense_packing, engine_params
    from reference_engine.simulate import MODE_SHEAR, Simulation
    from reference_engine.state import InitialState

    pk = dense_packing(150)
    gdot = 0.01
    out = {}
    for rotation in (True, False):
        st = InitialState(pk.radius, pk.mass, pk.inertia, pk.position, np.zeros_like(pk.position),
                          np.zeros(pk.n), pk.cell)
        sim = Simulation(st, engine_params(rotation=rotation))
        sim.run(600, mode=MODE_SHEAR, damping=0.0, p0=10.0, gain=1.0, rate_max=0.02,
                shear_rate=gdot)
        out[rotation] = (sim.omega.copy(), sim.vel.copy())
    spin_on, vel_on = out[True]
    spin_off, vel_off = out[False]
    assert np.all(spin_off == spin_off[0]) and spin_off[0] == pytest.approx(-gdot / 2, rel=1e-12)
    assert np.std(spin_on) > 5 * gdot
    assert not np.allclose(vel_on, vel_off)
