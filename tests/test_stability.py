"""Stability at the extremes (the fast part of harness.stability's map): each extreme setting
either runs with finite observables or stops with the blow-up guard's one-line message, and the
measured critical time step lies above the linear-stability bound the case schema enforces."""
from __future__ import annotations

import math

import pytest

from harness.case import Material, dt_factor_bound
from harness.stability import EXTREMES, QUICK, critical_dt_factor, extreme_run


@pytest.mark.parametrize("label,overrides", [e for e in EXTREMES if e[0] in QUICK], ids=[e[0] for e in EXTREMES if e[0] in QUICK])
def test_extreme_setting_runs_or_stops_cleanly(label, overrides, tmp_path):
    r = extreme_run(label, overrides, tmp_path)
    assert r["status"] in ("ran", "stopped by the blow-up guard"), r
    if r["status"] == "ran":
        assert r["nan_free"], r
        assert r["observables"]["solid_fraction"] is not None
        assert 0.5 < r["observables"]["solid_fraction"] < 0.95
    else:
        assert "\n" not in r["message"] and "blow-up" in r["message"]


def test_stiff_compaction_is_not_mistaken_for_a_blow_up(tmp_path):
    """kn/P0 = 1e6 at a dt factor of 0.1, far below the bound: compacting the loose packing raises
    the fluctuating kinetic energy 1e7-fold in one chunk while the stiff contacts store almost
    nothing. The energy-jump rule once stopped this stable run; it must run."""
    label, overrides = next(e for e in EXTREMES if e[0] == "stiffness number kn/P0 = 1e6")
    r = extreme_run(label, overrides, tmp_path)
    assert r["status"] == "ran", r
    assert r["nan_free"] and 0.5 < r["observables"]["solid_fraction"] < 0.95, r


@pytest.mark.parametrize("frictional", [False, True], ids=["no_rotation", "rotation_friction"])
def test_critical_dt_factor_is_above_the_schema_bound(frictional):
    r = critical_dt_factor(200, frictional=frictional, damping=0.0, steps=1500, rel_tol=0.05)
    bound = dt_factor_bound(Material(density=1.0, young=1e4, poisson=0.5,
                                     friction_coefficient=0.5 if frictional else 0.0))
    assert r["critical"] is not None, r
    assert bound < r["critical"] < 6.0
    # and the bisection is sharp: stable just below, unstable just above
    assert r["bracket"][1] / r["bracket"][0] <= 1.05 + 1e-12
