"""Every observable follows one pattern (harness.observables._base): exported, configured from
the case's settings, ``to_dict()`` / ``summary_part()`` after ``compute`` (NotComputedError
before), nothing raises for a run too short to analyse, and ``plot(ax)`` draws a note instead
of failing when there is nothing to draw. matplotlib through the Agg ``Figure`` only."""
from __future__ import annotations

import importlib
import inspect
import json
import pkgutil

import numpy as np
import pytest
from matplotlib.figure import Figure

import harness.observables as obs
from harness.case import Analysis
from harness.observables import OBSERVABLES, NotComputedError, Observable, SummaryPart
from harness.observables.synthetic import contacts_from_pairs, write_synthetic
from harness.summary import _clean
from harness.trajectory import Trajectory


def _axes():
    return Figure(figsize=(4, 3)).add_subplot()


def _notes(ax) -> str:
    return " ".join(" ".join(t.get_text().split()) for t in ax.texts)


def _file(tmp_path, name, frames, phase=2):
    n = 30
    rng = np.random.default_rng(3)
    pairs = np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)
    return write_synthetic(
        tmp_path / name, radius=np.full(n, 0.5), s0=rng.uniform(size=(n, 2)), l0=6.0, h0=6.0,
        n_frames=frames, interval=0.01, store_optional=True,
        increments=lambda k: 0.05 * rng.normal(size=(n, 2)),
        fluctuation=lambda k, x, c: rng.normal(size=x.shape),
        contacts=lambda k, x, c: contacts_from_pairs(pairs), phase=lambda k: phase)


def _computed(cls, traj, settings):
    """``cls`` from the settings, computed on ``traj`` (its inputs made from the same settings)."""
    if cls is obs.SteadyState:
        return cls.from_settings(settings).compute(traj)
    steady = obs.SteadyState.from_settings(settings).compute(traj)
    if cls in (obs.PackingStructure, obs.StressRatio, obs.NonAffineDisplacement,
               obs.BurstWindows, obs.StepFlatness):
        return cls.from_settings(settings, steady=steady).compute(traj)
    na = obs.NonAffineDisplacement.from_settings(settings, steady).compute(traj)
    return cls.from_settings(settings, nonaffine=na).compute(traj)


def test_every_observable_class_is_exported():
    found = set()
    for mod in pkgutil.iter_modules(obs.__path__):
        m = importlib.import_module(f"harness.observables.{mod.name}")
        for name, c in inspect.getmembers(m, inspect.isclass):
            if issubclass(c, Observable) and c is not Observable and not name.startswith("_"):
                found.add(c)
    assert found == set(OBSERVABLES)
    assert {c.__name__ for c in OBSERVABLES} <= set(obs.__all__)
    assert "StepFlatness" in obs.__all__ and "Analysis" not in dir(obs)


@pytest.mark.parametrize("cls", OBSERVABLES, ids=lambda c: c.__name__)
def test_before_compute_results_raise_and_plot_draws_a_note(cls):
    o = cls()
    for method in ("to_dict", "summary_part"):
        with pytest.raises(NotComputedError, match="compute"):
            getattr(o, method)()
    ax = _axes()
    assert o.plot(ax) is ax
    assert not ax.has_data() and "not computed" in _notes(ax)
    assert o.plot().figure is not None           # a new Agg figure when no axes is given
    if cls is obs.TracerVelocities:
        assert "not computed" in _notes(o.plot_pdf(_axes()))


@pytest.mark.parametrize("cls", OBSERVABLES, ids=lambda c: c.__name__)
def test_a_run_without_steady_state_is_guarded(cls, tmp_path):
    """No shear frames: compute, to_dict and summary_part do not raise, every value that cannot
    be computed is None with a reason, and plot draws the reason instead of data."""
    with Trajectory(_file(tmp_path, "prep.h5", 12, phase=1)) as traj:
        o = _computed(cls, traj, Analysis())
        d = _clean(o.to_dict())
        part = o.summary_part()
    assert isinstance(part, SummaryPart)
    json.dumps(_clean(part.to_dict()), allow_nan=False)
    json.dumps(d, allow_nan=False)
    assert o.reason                  # BurstWindows: first that the file has no bursts
    assert "no shear-phase frames" in o.reason or cls is obs.BurstWindows
    entries = [d] if "value" in d else [v for v in d.values() if isinstance(v, dict)]
    for e in entries:
        if "value" in e:
            assert e["value"] is None and e["reason"], e
    ax = _axes()
    assert o.plot(ax) is ax and not ax.has_data()
    assert o.reason in _notes(ax)


@pytest.mark.parametrize("cls", OBSERVABLES, ids=lambda c: c.__name__)
def test_a_run_too_short_is_guarded(cls, tmp_path):
    """Four steady frames: nothing raises, the JSON has no NaN, plot returns the axes."""
    with Trajectory(_file(tmp_path, "short.h5", 4)) as traj:
        o = _computed(cls, traj, Analysis(steady_state_strain=0.0))
        json.dumps(_clean(o.to_dict()), allow_nan=False)
        json.dumps(_clean(o.summary_part().to_dict()), allow_nan=False)
        ax = _axes()
        kw = {"traj": traj} if cls is obs.SteadyState else {}
        assert o.plot(ax, **kw) is ax
        assert ax.has_data() or _notes(ax)


def test_summary_part_entries_are_to_dict(tmp_path):
    """The summary entries of an observable are its to_dict (one headline: the entry itself)."""
    a = Analysis(steady_state_strain=0.0)
    with Trajectory(_file(tmp_path, "walk.h5", 60)) as traj:
        hom = _computed(obs.Homogeneity, traj, a)
        assert hom.summary_part().observables == {"homogeneity": hom.to_dict()}
        tv = _computed(obs.TracerVelocities, traj, a)
        assert set(tv.to_dict()) == {"flatness", "flatness_short", "flatness_long", "flatness_step"}
        assert set(tv.summary_part().curves["pdf"]) == {"short", "long"}
        ps = _computed(obs.PackingStructure, traj, a)
        assert set(ps.summary_part().observables) == set(ps.to_dict()) == set(ps.SUMMARY)
        st = _computed(obs.SteadyState, traj, a)
        assert st.summary_part().analysis["steady_state"] == st.to_dict()
        for cls in (obs.StressRatio, obs.VelocitySpectrum, obs.PairDispersion,
                    obs.SingleParticleDispersion, obs.StepFlatness):
            o = _computed(cls, traj, a)
            d = o.to_dict()
            assert "value" in d and (d["value"] is not None or d["reason"]), cls
            if cls is not obs.StepFlatness:
                assert d in o.summary_part().observables.values()
