"""Long runs write checkpoints; a resumed run is bitwise identical to an uninterrupted one."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.caseio import parse_case
from harness.engines import run_engine
from harness.engines.initial import ensure_initial_state
from harness.engines.reference import run_reference
from harness.run_plan import make_plan
from harness.trajectory import Trajectory

ROOT = Path(__file__).resolve().parent.parent
CASE = """\
name: resume_small
tier: ci
engines: [reference]
packing: {kind: generated, n_particles: 150, diameter: {d_min: 1.0, d_max: 3.0}, seed: 9}
material: {density: 1.0, young: 1.0e4, poisson: 0.5, friction_coefficient: 0.5}
protocol:
  pressure: 10.0
  preparation: {strain_rate_max: 0.05}
  compaction: {steps: 300, strain_rate_max: 0.02, damping: 0.1}
  shear: {shear_rate: 0.05, strain: 0.04, strain_rate_max: 0.02}
numerics:
  dt_factor: 0.1
  checkpoint_every_s: 1.0e-9
  output: {frame_steps: 100, contacts_every: 2}
"""


class Interrupt(Exception):
    pass


def _fields(traj: Trajectory) -> dict:
    out = {"step": traj.step, "strain": traj.strain, "box": traj.box, "stress": traj.stress}
    for k in range(traj.n_frames):
        for name in ("position", "velocity", "angular_velocity", "nonaffine_displacement"):
            out[f"{name}{k}"] = getattr(traj, name)(k)
    for c in range(traj.contact_step.shape[0]):
        cf = traj.contacts(c)
        out[f"contacts{c}"] = np.concatenate([cf.pairs, cf.image]), np.concatenate([cf.normal_force, cf.shear_force])
    return out


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    out = tmp_path_factory.mktemp("resume")
    loaded = parse_case(CASE, "resume_small.yaml")
    init = ensure_initial_state(loaded, out / loaded.case.name)
    return loaded, init, out


def test_resumed_run_is_bitwise_identical(setup):
    loaded, init, out = setup
    plan = make_plan(loaded.case, loaded.hash)
    whole = run_reference(loaded, plan, init, out / "whole")

    def stop_at(sim, frame_no):
        if frame_no == 5:
            raise Interrupt()

    with pytest.raises(Interrupt):
        run_reference(loaded, plan, init, out / "cut", on_frame=stop_at)
    assert (out / "cut" / "checkpoint.npz").exists()
    assert not (out / "cut" / "trajectory.h5").exists()  # nothing published half-way
    resumed = run_reference(loaded, plan, init, out / "cut", resume=True)
    assert "resumed at step" in (out / "cut" / "run.log").read_text()
    assert resumed.steps == whole.steps
    with Trajectory(whole.trajectory) as a, Trajectory(resumed.trajectory) as b:
        fa, fb = _fields(a), _fields(b)
        assert fa.keys() == fb.keys()
        for key in fa:
            va, vb = fa[key], fb[key]
            if isinstance(va, tuple):
                assert all(np.array_equal(x, y) for x, y in zip(va, vb)), key
            else:
                assert np.array_equal(va, vb), key
    assert not (out / "cut" / "checkpoint.npz").exists()


def test_cli_run_writes_trajectory_and_summary(setup, tmp_path):
    loaded, _, _ = setup
    case_file = tmp_path / "resume_small.yaml"
    case_file.write_text(CASE)
    run = subprocess.run([sys.executable, "-m", "harness", "run", str(case_file), "--engine", "reference",
                          "--out", str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    rdir = tmp_path / "out" / "resume_small" / "reference"
    assert (rdir / "trajectory.h5").exists() and (rdir / "summary.json").exists() and (rdir / "run.log").exists()
    with Trajectory(rdir / "trajectory.h5") as t:
        assert t.engine == "reference" and t.case_text == CASE
        assert t.phase[0] == 0 and t.phase[-1] == 2


def test_cli_run_reports_a_blow_up_in_one_line(tmp_path):
    """A packing far too soft for its pressure: the guard stops the preparation (overlap above
    half the smaller radius) with one line and no traceback. (A dt above the stability bound is
    refused by the case schema; tests/test_engine_physics.py drives the engine past it.)"""
    case_file = tmp_path / "blowup.yaml"
    case_file.write_text(CASE.replace("pressure: 10.0", "pressure: 20000.0").replace("name: resume_small", "name: blowup"))
    run = subprocess.run([sys.executable, "-m", "harness", "run", str(case_file), "--engine", "reference",
                          "--out", str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 2, run.stdout
    lines = [ln for ln in run.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert "preparation" in lines[0] and "blow-up at step" in lines[0] and "overlap" in lines[0]
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "out" / "blowup" / "reference" / "trajectory.h5").exists()


def test_a_publish_is_reused_only_when_complete_and_of_this_version():
    """The one rule both adapters' resumes use before reusing a published trajectory.h5."""
    from types import SimpleNamespace

    from harness.engines import is_complete_publish

    loaded = SimpleNamespace(hash="h" * 64)
    good = dict(case_hash="h" * 64, n_frames=12, attrs={"loop_time_s": 1.0}, engine="reference",
                engine_version="reference 0.1.0+abc (exact)")
    same = lambda v: v == "reference 0.1.0+abc (exact)"          # noqa: E731
    assert is_complete_publish(SimpleNamespace(**good), loaded, 12, "reference", same)
    for change in ({"case_hash": "x" * 64}, {"n_frames": 11}, {"attrs": {}},
                   {"engine": "yade"}, {"engine_version": "reference 0.1.0+def (exact)"}):
        assert not is_complete_publish(SimpleNamespace(**{**good, **change}), loaded, 12,
                                       "reference", same), change
