"""Trajectory format v1: round trips, atomic publication, resume, version refusal."""
from __future__ import annotations

import uuid
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness.trajectory import (FORMAT_VERSION, ContactFrame, Trajectory, TrajectoryFormatError,
                                TrajectoryWriter)


def _writer(path: Path, n: int, optional=("nonaffine_displacement", "fluctuating_velocity"), **kw):
    rng = np.random.default_rng(n)
    return TrajectoryWriter(path, n_particles=n, radius=rng.uniform(0.5, 1.5, n),
                            mass=rng.uniform(1, 2, n), inertia=rng.uniform(1, 2, n),
                            case_text="name: t\n", case_hash="ab" * 32, engine="reference",
                            engine_version="0.1.0", dt=1e-3, lz=7.5, extra={"seed": 3},
                            optional_fields=optional, **kw)


def _frame(rng, n, step, with_contacts=True, m=None):
    m = rng.integers(0, 3 * n + 1) if m is None else m
    contacts = None
    if with_contacts:
        contacts = ContactFrame(rng.integers(0, n, (m, 2)).astype(np.int32),
                                rng.integers(-3, 4, (m, 2)).astype(np.int32),
                                rng.normal(size=(m, 2)), rng.normal(size=(m, 2)))
    return dict(step=step, time=step * 1e-3, strain=step * 1e-5, phase=2,
                position=rng.normal(size=(n, 2)), velocity=rng.normal(size=(n, 2)),
                angular_velocity=rng.normal(size=n), box=rng.normal(size=(2, 2)),
                velocity_gradient=rng.normal(size=(2, 2)), stress=rng.normal(size=(2, 2)),
                nonaffine_displacement=rng.normal(size=(n, 2)),
                fluctuating_velocity=rng.normal(size=(n, 2)), contacts=contacts)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(n=st.integers(1, 40), frames=st.integers(0, 6), seed=st.integers(0, 2**32 - 1),
       contact_mask=st.lists(st.booleans(), min_size=6, max_size=6))
def test_round_trip(tmp_path, n, frames, seed, contact_mask):
    rng = np.random.default_rng(seed)
    path = tmp_path / f"{uuid.uuid4().hex}.h5"
    w = _writer(path, n)
    written = []
    for k in range(frames):
        fr = _frame(rng, n, 10 * k, with_contacts=contact_mask[k])
        w.write_frame(**fr)
        written.append(fr)
    assert not path.exists(), "published before close"
    w.close()
    with Trajectory(path) as t:
        assert t.n_frames == frames and t.n_particles == n
        assert t.engine == "reference" and t.case_text == "name: t\n" and t.extra == {"seed": 3}
        assert t.dt == 1e-3 and t.lz == 7.5
        np.testing.assert_array_equal(t.step, [f["step"] for f in written])
        c = 0
        for k, fr in enumerate(written):
            for name in ("position", "velocity", "angular_velocity", "nonaffine_displacement",
                         "fluctuating_velocity"):
                np.testing.assert_array_equal(getattr(t, name)(k), fr[name])
            np.testing.assert_array_equal(t.box[k], fr["box"])
            np.testing.assert_array_equal(t.stress[k], fr["stress"])
            np.testing.assert_array_equal(t.velocity_gradient[k], fr["velocity_gradient"])
            assert t.strain[k] == fr["strain"] and t.phase[k] == 2
            if fr["contacts"] is not None:
                got = t.contacts(c)
                assert t.contact_step[c] == fr["step"]
                for name in ("pairs", "image", "normal_force", "shear_force"):
                    np.testing.assert_array_equal(getattr(got, name), getattr(fr["contacts"], name))
                assert t.contacts_at_step(fr["step"]).n == fr["contacts"].n
                c += 1
            else:
                assert t.contacts_at_step(fr["step"]) is None
        assert t.contact_step.shape[0] == c


def test_optional_fields_absent(tmp_path):
    w = _writer(tmp_path / "t.h5", 3, optional=())
    fr = _frame(np.random.default_rng(0), 3, 0)
    w.write_frame(**fr)
    w.close()
    with Trajectory(tmp_path / "t.h5") as t:
        assert not t.has("nonaffine_displacement")
        assert t.nonaffine_displacement(0) is None and t.fluctuating_velocity(0) is None


def test_missing_optional_field_is_an_error(tmp_path):
    w = _writer(tmp_path / "t.h5", 3)
    fr = _frame(np.random.default_rng(0), 3, 0)
    fr["nonaffine_displacement"] = None
    with pytest.raises(ValueError, match="nonaffine_displacement"):
        w.write_frame(**fr)
    w.abandon()


def test_h5md_layout(tmp_path):
    w = _writer(tmp_path / "t.h5", 4)
    w.write_frame(**_frame(np.random.default_rng(1), 4, 0))
    w.close()
    with h5py.File(tmp_path / "t.h5") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/creator"].attrs["name"] == "reference"
        for name in ("position", "velocity", "angular_velocity", "box/edges"):
            g = f["particles/discs"][name]
            assert set(g) == {"step", "time", "value"}
        assert f["particles/discs/box"].attrs["dimension"] == 2
        assert f["particles/discs/position/value"].shape == (1, 4, 2)


def test_resume_truncates_to_checkpoint(tmp_path):
    rng = np.random.default_rng(5)
    path = tmp_path / "t.h5"
    frames = [_frame(rng, 5, 10 * k) for k in range(6)]
    w = _writer(path, 5)
    for fr in frames[:2]:
        w.write_frame(**fr)
    w.flush()  # the checkpoint at step 10 flushes the frames so far
    for fr in frames[2:4]:
        w.write_frame(**fr)
    w.flush()  # a later block reached the file ...
    w.write_frame(**frames[4])
    w.abandon()  # ... and the run was interrupted after step 40
    w = _writer(path, 5, resume_after_step=10)
    assert w.n_frames == 2
    for fr in frames[2:]:
        w.write_frame(**fr)
    w.close()
    ref_path = tmp_path / "ref.h5"
    w = _writer(ref_path, 5)
    for fr in frames:
        w.write_frame(**fr)
    w.close()
    with Trajectory(path) as a, Trajectory(ref_path) as b:
        np.testing.assert_array_equal(a.step, b.step)
        for k in range(6):
            np.testing.assert_array_equal(a.position(k), b.position(k))
            np.testing.assert_array_equal(a.contacts(k).pairs, b.contacts(k).pairs)
        assert a._offsets.tolist() == b._offsets.tolist()


def test_refuses_other_version(tmp_path):
    w = _writer(tmp_path / "t.h5", 2)
    w.close()
    with h5py.File(tmp_path / "t.h5", "r+") as f:
        f["parameters"].attrs["format_version"] = FORMAT_VERSION + 1
    with pytest.raises(TrajectoryFormatError, match="format version 2, this harness reads version 1"):
        Trajectory(tmp_path / "t.h5")


def test_refuses_foreign_files(tmp_path):
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.create_dataset("x", data=[1])
    with pytest.raises(TrajectoryFormatError, match="not a granulence.trajectory file"):
        Trajectory(tmp_path / "other.h5")
    (tmp_path / "text.h5").write_text("hello")
    with pytest.raises(TrajectoryFormatError, match="cannot open as HDF5"):
        Trajectory(tmp_path / "text.h5")
