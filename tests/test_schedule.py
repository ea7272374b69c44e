"""The frame schedule shared by the run plan and yade_scripts/shear.py, the numpy-only helpers of
shear.py (yade_scripts/plan_io.py, without YADE) and the code hashes in the engine versions."""
from __future__ import annotations

import ast
import dataclasses
import json
import math
import shutil
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference_engine
import yade_scripts.plan_io as plan_io
import yade_scripts.schedule as schedule
from harness.engines import yade as yade_engine
from harness.run_plan import MaterialPlan, PhasePlan, RunPlan

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "yade_scripts"


def _plan(phases, **kw) -> RunPlan:
    return RunPlan(case="t", case_hash="h", dt=1e-3, material=MaterialPlan(1.0, 1.0, 1e4, 0.5, 0.4),
                   phases=tuple(phases), contacts_every=2, skin=0.1, verlet_dist=0.25, lz=6.0,
                   initial_state="init.npz", frames_dir="frames", **kw)


PHASE = st.builds(lambda kind, steps, every: PhasePlan(kind, steps, every, 0.0, pressure=1.0),
                  st.sampled_from(["compaction", "shear", "free"]),
                  st.integers(1, 400), st.integers(1, 60))


def _listed(phases):
    """The schedule as shear.py built it before it was shared: a list, step by step."""
    out = [(0, 0, "start")]
    step = 0
    for p in phases:
        for k in range(1, p.steps + 1):
            if k % p.frame_every == 0 or k == p.steps:
                out.append((step + k, len(out), p.kind))
        step += p.steps
    return out


# --------------------------------------------------------------------------- one implementation
def test_plan_and_shear_py_use_the_one_schedule():
    """RunPlan.frame_steps() is yade_scripts.schedule.FrameSchedule, plan_io (shear.py's reader)
    builds the same class, and shear.py has no schedule of its own."""
    plan = _plan([PhasePlan("compaction", 30, 7, 0.2, 1.0), PhasePlan("shear", 50, 10, 0.0, 1.0)])
    sched = plan.frame_steps()
    assert type(sched) is schedule.FrameSchedule
    read = plan_io.Plan(json.loads(plan.to_json()))
    assert type(read.schedule) is schedule.FrameSchedule and read.schedule == sched
    assert list(read.schedule) == list(sched)
    # shear.py (under YADE, imported by name from its own folder) gets the same file
    tree = ast.parse((SCRIPTS / "shear.py").read_text(encoding="utf-8"))
    defs = {n.name for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    assert not defs & {"frame_steps", "FrameSchedule"}
    names = {(n.module, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
             for a in n.names}
    assert ("plan_io", "read_plan") in names
    assert "plan.schedule" in (SCRIPTS / "shear.py").read_text(encoding="utf-8")
    old_path = list(sys.path)
    saved = {k: sys.modules.pop(k) for k in ("schedule", "plan_io") if k in sys.modules}
    try:
        sys.path.insert(0, str(SCRIPTS))  # what launch.py does for shear.py
        import plan_io as by_name  # noqa: PLC0415
        assert Path(by_name.__file__).resolve() == Path(plan_io.__file__).resolve()
        assert Path(sys.modules["schedule"].__file__).resolve() == Path(schedule.__file__).resolve()
        assert list(by_name.Plan(json.loads(plan.to_json())).schedule) == list(sched)
    finally:
        sys.path[:] = old_path
        for k in ("schedule", "plan_io"):
            sys.modules.pop(k, None)
        sys.modules.update(saved)
    src = (SCRIPTS / "launch.py").read_text(encoding="utf-8")
    assert "sys.path.insert(0, os.path.dirname(script))" in src


# --------------------------------------------------------------------------- schedule properties
@settings(max_examples=200, deadline=None)
@given(st.lists(PHASE, min_size=0, max_size=4))
def test_schedule_properties(phases):
    sched = _plan(phases).frame_steps()
    items = list(sched)
    # the rule, item by item, as shear.py once listed it
    assert items == _listed(phases)
    # length: frame 0 plus ceil(steps / frame_every) per phase
    assert len(sched) == 1 + sum(math.ceil(p.steps / p.frame_every) for p in phases)
    assert items[0] == (0, 0, "start")
    assert [no for _, no, _ in items] == list(range(len(sched)))
    steps = [s for s, _, _ in items]
    assert steps == sorted(set(steps))                      # strictly increasing
    start = 0
    for p in phases:
        mine = [s - start for s, _, kind in items[1:] if start < s <= start + p.steps]
        assert {kind for s, _, kind in items[1:] if start < s <= start + p.steps} <= {p.kind}
        assert mine[-1] == p.steps                           # the phase's last step
        assert all(m % p.frame_every == 0 for m in mine[:-1])   # every frame_every steps
        assert mine[:-1] == list(range(p.frame_every, p.steps, p.frame_every))
        start += p.steps
    # random access agrees with iteration, negative indices and slices included
    for i in range(len(sched)):
        assert sched[i] == items[i] and sched[i - len(sched)] == items[i]
    assert list(sched[1::3]) == items[1::3]
    with pytest.raises(IndexError):
        sched[len(sched)]


def test_schedule_from_dicts_equals_schedule_from_phase_plans():
    phases = [PhasePlan("compaction", 5, 2, 0.1, 1.0), PhasePlan("free", 9, 4, 0.0)]
    dicts = [dataclasses.asdict(p) for p in phases]
    assert schedule.FrameSchedule(dicts) == schedule.FrameSchedule(phases)
    assert schedule.FrameSchedule(dicts) != schedule.FrameSchedule(phases[:1])
    assert list(schedule.FrameSchedule(dicts)) == [(0, 0, "start"), (2, 1, "compaction"),
                                                   (4, 2, "compaction"), (5, 3, "compaction"),
                                                   (9, 4, "free"), (13, 5, "free"), (14, 6, "free")]


# --------------------------------------------------------------------------- plan_io without YADE
def test_read_plan_checks(tmp_path):
    plan = _plan([PhasePlan("shear", 20, 5, 0.0, 1.0, 0.02, 1.0, 0.1, "servo"),
                  PhasePlan("shear", 20, 5, 0.0, 0.0, 0.0, 1.0, 0.1, "fixed")],
                 burst_lags=(1, 2), burst_origins=(1, 3))
    path = tmp_path / "plan.json"
    path.write_text(plan.to_json())
    got = plan_io.read_plan(str(path))
    assert got.dt == plan.dt and got.lz == plan.lz and got.contacts_every == 2
    assert got.burst_lags == [1, 2] and got.burst_origins == {1, 3}
    assert [p["servo"] for p in got.phases] == [True, False]
    assert list(got.schedule) == list(plan.frame_steps())
    d = json.loads(plan.to_json())
    for change, message in [({"schema": "x"}, "not a harness.runplan/1 plan"),
                            ({"frames_dir": ""}, "no frames_dir"),
                            ({"dt": float("nan")}, "dt must be a positive"),
                            ({"contacts_every": 0}, "contacts_every must be >= 1")]:
        with pytest.raises(ValueError, match=message):
            plan_io.Plan(dict(d, **change))
    bad = json.loads(json.dumps(d))
    bad["phases"][0]["pressure"] = 0.0
    with pytest.raises(ValueError, match="the servo needs pressure > 0"):
        plan_io.Plan(bad)
    bad["phases"][0].update(pressure=1.0, frame_every=0)
    with pytest.raises(ValueError, match="steps and frame_every must be >= 1"):
        plan_io.Plan(bad)


def test_initial_state_and_lz(tmp_path):
    from reference_engine.state import InitialState, save_initial_state

    r = np.array([0.5, 0.7])
    st0 = InitialState(radius=r, mass=r * r, inertia=0.5 * r ** 4,
                       position=np.array([[1.0, 2.0], [3.0, 4.0]]), velocity=np.zeros((2, 2)),
                       angular_velocity=np.array([0.1, -0.2]), cell=np.eye(2) * 10.0, meta={})
    save_initial_state(tmp_path / "s.npz", st0)
    got = plan_io.load_initial_state(str(tmp_path / "s.npz"))
    assert got.n == 2 and np.array_equal(got.position, st0.position)
    assert np.array_equal(got.spin, st0.angular_velocity) and np.array_equal(got.cell, st0.cell)
    assert plan_io.check_lz(r, 0.25, 6.0) == pytest.approx(1.9)
    with pytest.raises(ValueError, match="lz = 2 is too small"):
        plan_io.check_lz(r, 0.25, 2.0)
    assert plan_io.check_lz(r, -0.5, 6.0) == pytest.approx(1.4 + 0.5)  # relative: 0.5 r_min
    with pytest.raises(ValueError, match="inconsistent array shapes"):
        plan_io.InitialState(r, r, r, np.zeros((2, 3)), np.zeros((2, 2)), r, np.eye(2))


def test_synced_box_is_the_pending_prologue():
    """H + (dt L) H in plain floats, the x-y block, from anything indexed [i, j]."""
    H = np.array([[10.0, 1.5, 0.0], [0.0, 9.0, 0.0], [0.0, 0.0, 6.0]])
    L = np.array([[0.01, 0.3, 0.0], [0.0, -0.02, 0.0], [0.0, 0.0, 0.0]])
    dt = 1e-3
    box = plan_io.synced_box(H, L, dt)
    want = H[:2, :2] + np.array([[dt * L[i, 0] * H[0, j] + dt * L[i, 1] * H[1, j] for j in range(2)]
                                 for i in range(2)])
    assert box.dtype == np.float64 and np.array_equal(box, want)
    assert np.array_equal(plan_io.top_left(L), L[:2, :2])


def test_bodies_contacts_and_atomic_files(tmp_path):
    def body(i, x, y):
        return SimpleNamespace(id=i, state=SimpleNamespace(pos=(x, y, 3.0), vel=(2 * x, 2 * y, 0.0),
                                                           angVel=(0.0, 0.0, -x)))

    bodies = [body(1, 3.0, 4.0), body(0, 1.0, 2.0)]
    pos, vel, omega = plan_io.read_bodies(bodies, 2)
    assert pos.tolist() == [[1.0, 2.0], [3.0, 4.0]] and vel.tolist() == [[2.0, 4.0], [6.0, 8.0]]
    assert omega.tolist() == [-1.0, -3.0]
    assert plan_io.read_bodies(bodies, 2, velocities=False)[1:] == (None, None)

    def inter(i, j, c, fn, fs, real=True):
        return SimpleNamespace(isReal=real, id1=i, id2=j, cellDist=c,
                               phys=SimpleNamespace(normalForce=fn, shearForce=fs))

    pairs, image, fn, fs = plan_io.read_contacts([
        inter(2, 3, (0, 1, 0), (1.0, 0.0, 0.0), (0.0, 0.5, 0.0)),
        inter(1, 0, (1, 0, 0), (2.0, 1.0, 0.0), (0.1, 0.2, 0.0)),   # swapped: on the other body
        inter(0, 2, (0, 0, 0), (9.0, 9.0, 0.0), (9.0, 9.0, 0.0), real=False)])
    assert pairs.tolist() == [[0, 1], [2, 3]] and image.tolist() == [[-1, 0], [0, 1]]
    assert fn.tolist() == [[-2.0, -1.0], [1.0, 0.0]] and fs.tolist() == [[-0.1, -0.2], [0.0, 0.5]]
    assert pairs.dtype == np.int32 and image.dtype == np.int32

    eye3 = np.eye(3)
    arrays = plan_io.frame_arrays(7, 0.007, 0.5, "shear", pos, vel, omega, np.eye(2), eye3, eye3,
                                  (pairs, image, fn, fs))
    path = plan_io.frame_path(str(tmp_path), 3)
    plan_io.write_npz(path, arrays)
    assert Path(path).name == "frame_000003.npz" and not Path(path + ".partial").exists()
    with np.load(path) as z:
        assert int(z["step"]) == 7 and int(z["phase"]) == plan_io.PHASE_CODE["shear"] == 2
        assert np.array_equal(z["pairs"], pairs) and np.array_equal(z["stress"], np.eye(2))
    assert "pairs" not in plan_io.frame_arrays(0, 0.0, 0.0, "start", pos, vel, omega, np.eye(2),
                                               eye3, eye3)
    assert Path(plan_io.burst_path(str(tmp_path), 12)).name == "burst_000012.npz"
    plan_io.write_json(str(tmp_path / "done.json"), {"b": 1, "a": 2})
    assert (tmp_path / "done.json").read_text() == '{\n "a": 2,\n "b": 1\n}\n'


def test_plan_io_and_schedule_import_nothing_of_the_harness():
    for name in ("plan_io.py", "schedule.py"):
        tree = ast.parse((SCRIPTS / name).read_text(encoding="utf-8"))
        mods = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)} | \
               {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        allowed = {"json", "math", "os", "numpy", "bisect", "collections.abc", "schedule", None}
        assert mods <= allowed, (name, mods - allowed)


# --------------------------------------------------------------------------- code hashes
def _copy(src_dir: Path, dst: Path) -> Path:
    dst.mkdir()
    for p in src_dir.glob("*.py"):
        shutil.copy(p, dst / p.name)
    return dst


@pytest.mark.parametrize("pkg, module", [("reference_engine", "contact.py"),
                                         ("yade_scripts", "shear.py")])
def test_code_hash_ignores_comments_and_docstrings(tmp_path, pkg, module):
    src = ROOT / pkg
    base = reference_engine.code_digest(_copy(src, tmp_path / "a").glob("*.py"))
    assert base == reference_engine.code_digest(src.glob("*.py"))
    text = (src / module).read_text(encoding="utf-8")
    tree = ast.parse(text)
    func = next(n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))
                and ast.get_docstring(n))
    lines = text.splitlines(keepends=True)
    doc_line = func.body[0].lineno - 1

    def variant(name, new_text):
        d = _copy(src, tmp_path / name)
        (d / module).write_text(new_text, encoding="utf-8")
        return reference_engine.code_digest(d.glob("*.py"))

    # comments, docstrings (module and function), blank lines and wrapping: the same code
    commented = "# a new comment\n" + text.replace("\n\n\n", "\n\n\n# another comment\n\n", 1)
    assert variant("comment", commented) == base
    redoc = "".join(lines[:doc_line]) + lines[doc_line].replace('"""', '"""Docs moved. ', 1) \
        + "".join(lines[doc_line + 1:])
    assert redoc != text and variant("docstring", redoc) == base
    assert variant("moduledoc", text.replace('"""', '"""A new module docstring line.\n', 1)) == base
    assert variant("blank", text.replace("\n\n", "\n\n\n\n", 3)) == base
    # one token of code: another engine (edits placed by the AST, never inside a docstring)
    assign = next(n for n in ast.walk(tree) if isinstance(n, ast.Assign))
    number = next(n for n in ast.walk(tree) if isinstance(n, ast.Constant)
                  and isinstance(n.value, float))
    func_line = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)).lineno - 1
    assert variant("code", _edit(lines, assign.value, lambda seg: "1 + " + seg)) != base
    assert variant("number", _edit(lines, number, lambda seg: repr(number.value + 1.0))) != base
    renamed = lines[:func_line] + [lines[func_line].replace("def ", "def x", 1)] + lines[func_line + 1:]
    assert variant("renamed", "".join(renamed)) != base


def _edit(lines, node, how):
    """The source with the (one-line) segment of ``node`` replaced by ``how(segment)``."""
    k = node.lineno - 1
    raw = lines[k].encode("utf-8")   # AST column offsets count UTF-8 bytes
    a = node.col_offset
    b = node.end_col_offset if node.end_lineno == node.lineno else len(raw.rstrip(b"\n"))
    new = raw[:a] + how(raw[a:b].decode("utf-8")).encode("utf-8") + raw[b:]
    return "".join(lines[:k]) + new.decode("utf-8") + "".join(lines[k + 1:])


def test_engine_versions_use_the_code_hash():
    assert yade_engine.scripts_hash() == reference_engine.code_digest(SCRIPTS.glob("*.py"))[:12]
    assert len(yade_engine.scripts_hash()) == 12
    assert yade_engine.scripts_hash() in yade_engine.engine_version("2023.02a")
    here = Path(reference_engine.__file__).parent
    assert reference_engine._source_hash() == reference_engine.code_digest(here.glob("*.py"))[:16]
    text = "x = 1  # one\n"
    assert reference_engine.code_text(b"x = 1\n") == reference_engine.code_text(text.encode())
    assert reference_engine.code_text(b"def f(:\n").startswith("unparsed:")
    # a docstring-only body equals 'pass'; a string that is not first in the body is code
    assert reference_engine.code_text(b'def f():\n    """doc"""\n') == \
        reference_engine.code_text(b"def f():\n    pass\n")
    assert reference_engine.code_text(b'def f():\n    x = 1\n    "s"\n') != \
        reference_engine.code_text(b"def f():\n    x = 1\n")
