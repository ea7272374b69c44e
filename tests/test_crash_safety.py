"""Crash-safe runs and clean failures (issue 16), on real files and real processes.

* a ``harness run`` killed with a real SIGKILL at any moment (from outside, halfway through a
  block of frames, between the checkpoint renames, before and after the publish) resumes to
  bitwise the same trajectory as an uninterrupted run;
* truncated or garbage checkpoints and partial files fall back to an older consistent state;
* one run directory, one writer ("already running (pid N)"), a dead holder's lock is taken over;
* ``harness compare`` does not reuse a summary whose trajectory is truncated, and says when the
  engine-against-engine checks were left out;
* failed attempts are recorded and marked in the report; internal errors exit 3.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from harness import cli
from harness.caseio import parse_case
from harness.engines.initial import ensure_initial_state
from harness.engines.reference import run_reference
from harness.run_plan import make_plan
from harness.trajectory import Trajectory
from tests.test_resume import CASE, Interrupt, _fields

ROOT = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, CI="true")


def _harness(*args: str, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness", *args], capture_output=True, text=True,
                          cwd=ROOT, env=env or ENV, timeout=300, **kw)


def _same_trajectory(a: Path, b: Path) -> int:
    """Assert two trajectories hold the same bits in every dataset; returns the number compared."""
    with Trajectory(a) as ta, Trajectory(b) as tb:
        fa, fb = _fields(ta), _fields(tb)
        assert fa.keys() == fb.keys()
        for key in fa:
            va, vb = fa[key], fb[key]
            if isinstance(va, tuple):
                assert all(np.array_equal(x, y) for x, y in zip(va, vb)), key
            else:
                assert np.array_equal(va, vb), key
        return len(fa)


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """An uninterrupted ``harness run`` of the small resume case (and its initial state)."""
    base = tmp_path_factory.mktemp("crash")
    case_file = base / "resume_small.yaml"
    case_file.write_text(CASE)
    run = _harness("run", str(case_file), "--engine", "reference", "--out", str(base / "whole"))
    assert run.returncode == 0, run.stderr
    return base, case_file, base / "whole" / "resume_small" / "reference"


def _fresh_out(base: Path, name: str) -> Path:
    """An output folder that shares the initial state of the uninterrupted run."""
    out = base / name
    shutil.copytree(base / "whole" / "_initial_states", out / "_initial_states")
    return out


def test_resume_after_kill_9_at_every_moment_is_bitwise_identical(whole):
    base, case_file, whole_dir = whole
    out = _fresh_out(base, "killed")
    rdir = out / "resume_small" / "reference"
    args = ["run", str(case_file), "--engine", "reference", "--out", str(out)]
    # 1. SIGTERM (what `timeout` sends), then a kill -9, from outside, once a checkpoint exists
    for sig, extra in ((signal.SIGTERM, []), (signal.SIGKILL, ["--resume"])):
        proc = subprocess.Popen([sys.executable, "-m", "harness", *args, *extra], cwd=ROOT, env=ENV,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        t0 = time.monotonic()

        def started() -> bool:  # a checkpoint of this attempt is on disk (the loop is running)
            if sig == signal.SIGTERM:
                return (rdir / "checkpoint.npz").exists()
            log = rdir / "run.log"
            return log.exists() and "resumed at step" in log.read_text()

        while not started() and proc.poll() is None and time.monotonic() - t0 < 120:
            time.sleep(0.005)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        if sig == signal.SIGTERM:
            assert proc.returncode == 143 and err.strip() == "harness: stopped (SIGTERM)", err
            assert json.loads((rdir / "last_attempt.json").read_text())["status"] == "failed"
        else:
            assert proc.returncode == -signal.SIGKILL
        assert not (rdir / "trajectory.h5").exists()
    # 2.-5. resumes, each killed at a precise point of a write (a real SIGKILL sent by the
    # process to itself), the last one let run to the end
    for fault in ("frame_write:4", "checkpoint_write:3", "publish:1", "after_publish:1", None):
        env = dict(ENV, HARNESS_FAULT=fault) if fault else ENV
        run = _harness(*args, "--resume", env=env)
        if fault:
            assert run.returncode == -signal.SIGKILL, (fault, run.returncode, run.stderr)
        else:
            assert run.returncode == 0, run.stderr
        assert "Traceback" not in run.stderr, run.stderr
    log = (rdir / "run.log").read_text()
    assert log.count("resumed at step") >= 3, log
    assert "is complete" in log  # the kill after the publish: the published file is reused
    assert not list(rdir.glob("checkpoint*")) and not (rdir / "trajectory.h5.partial").exists()
    n = _same_trajectory(whole_dir / "trajectory.h5", rdir / "trajectory.h5")
    assert n > 40
    a = json.loads((whole_dir / "summary.json").read_text())["observables"]
    b = json.loads((rdir / "summary.json").read_text())["observables"]
    assert a == b
    assert json.loads((rdir / "last_attempt.json").read_text())["status"] == "ok"


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """An in-process run stopped after frame 7 (several checkpoints written) and a whole one."""
    out = tmp_path_factory.mktemp("ckpt")
    loaded = parse_case(CASE, "resume_small.yaml")
    init = ensure_initial_state(loaded, out / loaded.case.name)
    plan = make_plan(loaded.case, loaded.hash)
    whole = run_reference(loaded, plan, init, out / "whole")

    def stop(sim, frame_no):
        if frame_no == 7:
            raise Interrupt()

    with pytest.raises(Interrupt):
        run_reference(loaded, plan, init, out / "cut", on_frame=stop)
    return loaded, plan, init, out, whole.trajectory


def _copy_cut(out: Path, name: str) -> Path:
    dst = out / name
    shutil.copytree(out / "cut", dst)
    return dst


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty"])
def test_damaged_checkpoint_falls_back_to_the_previous_one(interrupted, damage, capsys):
    loaded, plan, init, out, whole = interrupted
    rdir = _copy_cut(out, f"ckpt_{damage}")
    ckpt = rdir / "checkpoint.npz"
    assert (rdir / "checkpoint.prev.npz").exists()
    data = ckpt.read_bytes()
    ckpt.write_bytes({"truncated": data[: len(data) // 2], "garbage": os.urandom(len(data)),
                      "empty": b""}[damage])
    # what a kill -9 while the next checkpoint was written leaves
    (rdir / "checkpoint.new.npz.partial").write_bytes(b"PK\x03\x04 half a zip")
    info = run_reference(loaded, plan, init, rdir, resume=True)
    log = (rdir / "run.log").read_text()
    assert "checkpoint.npz: unreadable" in log and "resumed at step" in log
    _same_trajectory(whole, info.trajectory)
    assert "starting the run over" not in capsys.readouterr().err
    assert not list(rdir.glob("checkpoint*"))


def test_damaged_partial_trajectory_starts_over_with_one_line(interrupted, capsys):
    loaded, plan, init, out, whole = interrupted
    rdir = _copy_cut(out, "partial_garbage")
    part = rdir / "trajectory.h5.partial"
    part.write_bytes(part.read_bytes()[:2000])
    info = run_reference(loaded, plan, init, rdir, resume=True)
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "starting the run over" in err[0] and str(rdir) in err[0], err
    _same_trajectory(whole, info.trajectory)


def test_checkpoint_whose_frames_differ_from_the_file_is_not_used(interrupted, capsys):
    """A partial file that opens but holds other bits than the checkpoint recorded (what a crash
    in the middle of HDF5's metadata writes can leave) is detected by the frame digests."""
    import h5py

    loaded, plan, init, out, whole = interrupted
    rdir = _copy_cut(out, "partial_bits")
    with h5py.File(rdir / "trajectory.h5.partial", "r+") as f:
        f["particles/discs/position/value"][1, 0, 0] += 1e-9
    info = run_reference(loaded, plan, init, rdir, resume=True)
    assert "differ from those the checkpoint recorded" in (rdir / "run.log").read_text()
    assert "starting the run over" in capsys.readouterr().err
    _same_trajectory(whole, info.trajectory)


def test_second_run_into_the_same_directory_is_refused_and_a_dead_lock_taken_over(whole):
    base, case_file, _ = whole
    out = _fresh_out(base, "locked")
    rdir = out / "resume_small" / "reference"
    args = ["run", str(case_file), "--engine", "reference", "--out", str(out)]
    # the first run stops itself (SIGSTOP) halfway through writing frames, lock held
    first = subprocess.Popen([sys.executable, "-m", "harness", *args], cwd=ROOT,
                             env=dict(ENV, HARNESS_FAULT="frame_write:2:stop"),
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 120:
            stat = Path(f"/proc/{first.pid}/stat").read_text().split()
            if stat[2] == "T":
                break
            time.sleep(0.02)
        second = _harness(*args)
        assert second.returncode == 2, second.stderr
        lines = [ln for ln in second.stderr.splitlines() if ln.strip()]
        assert lines == [f"harness run: {rdir}: already running (pid {first.pid}); wait for it "
                         "to end or stop it, or use another --out"], lines
        assert (rdir / "trajectory.h5.partial").exists()
    finally:
        first.kill()
        first.wait()
    assert (rdir / "run.lock").read_text().strip() == str(first.pid)  # its lock file stays
    third = _harness(*args, "--resume")
    assert third.returncode == 0, third.stderr
    assert (rdir / "trajectory.h5").exists()


def test_compare_reruns_over_a_truncated_trajectory_and_says_checks_were_left_out(tmp_path, capsys):
    case = CASE.replace("engines: [reference]", "engines: [reference, yade]") + \
        "checks:\n  engines:\n    - {observable: solid_fraction}\n    - {observable: coordination}\n" \
        "  paper:\n    - {observable: solid_fraction, band: 0.5, reason: a wide band (test)}\n"
    case_file = tmp_path / "resume_small.yaml"
    case_file.write_text(case)
    out = tmp_path / "out"
    argv = ["compare", str(case_file), "--out", str(out), "--engines", "reference"]
    assert cli.main(argv) == 0
    verdict = capsys.readouterr().out.strip().splitlines()[-1]
    assert verdict.startswith("resume_small: PASS (1 checks") and \
        verdict.endswith("; 2 engine-against-engine checks left out (only reference ran))"), verdict
    comp = json.loads((out / "resume_small" / "comparison.json").read_text())
    assert comp["left_out"]["engine_checks"] == ["solid_fraction", "coordination"]
    traj = out / "resume_small" / "reference" / "trajectory.h5"
    traj.write_bytes(traj.read_bytes()[: traj.stat().st_size // 2])
    assert cli.main(argv) == 0
    captured = capsys.readouterr()
    assert "reference: running resume_small" in captured.out and "Traceback" not in captured.err
    with Trajectory(traj) as t:
        assert t.n_frames > 10


def test_unwritable_output_is_one_line_exit_2(tmp_path, capsys):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        if os.access(out, os.W_OK):  # root writes anywhere; sysfs refuses new folders even to root
            out = Path("/sys/harness-test-out")
        rc = cli.main(["run", str(ROOT / "cases" / "analytic_normal_impact.yaml"), "--engine",
                       "reference", "--out", str(out)])
    finally:
        (tmp_path / "ro").chmod(0o700)
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and str(out) in err[0] and \
        ("Permission denied" in err[0] or "Operation not permitted" in err[0]), err


def test_internal_error_exits_3_with_the_traceback_in_a_log(tmp_path, capsys, monkeypatch):
    import harness.compare

    def broken(*a, **k):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(harness.compare, "compare_case_cli", broken)
    out = tmp_path / "out"
    out.mkdir()
    rc = cli.main(["compare", str(ROOT / "cases" / "ci_small.yaml"), "--out", str(out)])
    assert rc == cli.EXIT_INTERNAL == 3
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "internal error (ZeroDivisionError: a bug)" in err[0], err
    log = (out / cli.ERROR_LOG).read_text()
    assert str(out / cli.ERROR_LOG) in err[0] and "Traceback" in log and "def broken" not in err[0]


@pytest.mark.parametrize("value", ["nan", "-5", "0", "inf"])
def test_timeout_must_be_a_positive_number(value, capsys):
    rc = cli.main(["run", str(ROOT / "cases" / "ci_small.yaml"), "--engine", "yade", "--timeout", value])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and "--timeout must be a positive number" in err[0], err


@pytest.mark.parametrize("value, kind", [("/nonexistent/yade", "does not exist"), ("DIR", "is a directory"),
                                         ("FILE", "is not a YADE launcher")])
def test_bad_harness_yade_is_one_line(value, kind, tmp_path, monkeypatch):
    from harness.engines.yade_locate import YadeNotFound, find_yade

    garbage = tmp_path / "garbage"
    garbage.write_bytes(os.urandom(3000))
    value = {"DIR": str(tmp_path), "FILE": str(garbage)}.get(value, value)
    monkeypatch.setenv("HARNESS_YADE", value)
    find_yade.cache_clear()
    try:
        with pytest.raises(YadeNotFound) as exc:
            find_yade()
    finally:
        find_yade.cache_clear()
    msg = str(exc.value)
    assert "\n" not in msg and f"HARNESS_YADE={value}" in msg and kind in msg and "unset it" in msg


# ------------------------------------------------------------------------------- the real YADE
YADE_CASE = CASE.replace("engines: [reference]", "engines: [reference, yade]")


def _yade_pids(marker: str) -> list[int]:
    """Live (not zombie) processes whose command line names ``marker`` (the run's plan.json)."""
    pids = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = (proc / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if marker in cmd and "launch.py" in cmd and state != "Z":
            pids.append(int(proc.name))
    return pids


@pytest.fixture(scope="module")
def yade_base(tmp_path_factory, whole):
    base, _, _ = whole
    out = tmp_path_factory.mktemp("yade")
    shutil.copytree(base / "whole" / "_initial_states", out / "_initial_states")
    return out


@pytest.mark.yade
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_yade_dies_with_the_harness(sig, yade_base):
    out = yade_base / f"kill_{sig.name}"
    shutil.copytree(yade_base / "_initial_states", out / "_initial_states")
    case_file = out / "resume_small.yaml"
    case_file.write_text(YADE_CASE.replace("strain: 0.04", "strain: 3.0"))  # ~100k steps in YADE
    rdir = out / "resume_small" / "yade"
    proc = subprocess.Popen([sys.executable, "-m", "harness", "run", str(case_file), "--engine", "yade",
                             "--out", str(out)], cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    marker = str((rdir / "plan.json").resolve())
    while time.monotonic() - t0 < 120:
        if (rdir / "frames" / "frame_000002.npz").exists() and _yade_pids(marker):
            break
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    yade = _yade_pids(marker)
    assert len(yade) == 1, yade
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    t1 = time.monotonic()
    while _yade_pids(marker) and time.monotonic() - t1 < 10:
        time.sleep(0.05)
    assert _yade_pids(marker) == [], f"YADE (pid {yade[0]}) outlived the harness ({sig.name})"
    n_frames = len(list((rdir / "frames").glob("frame_*.npz"))) if (rdir / "frames").exists() else 0
    time.sleep(0.5)
    n_later = len(list((rdir / "frames").glob("frame_*.npz"))) if (rdir / "frames").exists() else 0
    assert n_later == n_frames  # nothing writes frames any more
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == {signal.SIGTERM: 143, signal.SIGINT: 130}[sig], err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
        rec = json.loads((rdir / "last_attempt.json").read_text())
        assert rec["status"] == "failed"
        assert not (rdir / "frames").exists()  # cleaned up by the harness on its way out


@pytest.mark.yade
def test_failed_yade_rerun_over_a_good_run_is_marked(yade_base):
    out = yade_base / "stale"
    shutil.copytree(yade_base / "_initial_states", out / "_initial_states")
    case_file = out / "resume_small.yaml"
    case_file.write_text(YADE_CASE)
    args = ["run", str(case_file), "--engine", "yade", "--out", str(out)]
    good = _harness(*args)
    assert good.returncode == 0, good.stderr
    rdir = out / "resume_small" / "yade"
    assert json.loads((rdir / "last_attempt.json").read_text())["status"] == "ok"
    from harness.report import write_reports

    write_reports(out)
    assert "Last attempt failed" not in (out / "resume_small" / "report.html").read_text()
    bad = _harness(*args, "--timeout", "0.2")
    assert bad.returncode == 2 and "timeout" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    assert (rdir / "summary.json").exists()  # the old numbers are still there ...
    rec = json.loads((rdir / "last_attempt.json").read_text())
    assert rec["status"] == "failed" and "timeout" in rec["error"]
    write_reports(out)
    page = (out / "resume_small" / "report.html").read_text()
    assert "Last attempt failed" in page and "numbers and checks shown are from an earlier run" in page
    assert "last attempt failed: yade" in (out / "index.html").read_text()
    # ... and compare does not reuse them
    from harness.caseio import load_case
    from harness.compare import cached_summary

    assert cached_summary(load_case(case_file), "yade", out) is None


@pytest.mark.yade
def test_yade_resume_converts_a_finished_run_without_running_yade_again(yade_base):
    """The harness killed after YADE finished (before the conversion) leaves the frames; a
    ``--resume`` converts them without starting YADE, and a second one reuses the published file,
    both bitwise equal to an uninterrupted run."""
    out = yade_base / "convert"
    shutil.copytree(yade_base / "_initial_states", out / "_initial_states")
    case_file = out / "resume_small.yaml"
    case_file.write_text(YADE_CASE)
    args = ["run", str(case_file), "--engine", "yade", "--out", str(out)]
    rdir = out / "resume_small" / "yade"
    r = _harness(*args, env=dict(ENV, HARNESS_FAULT="yade_convert:1"))
    assert r.returncode == -signal.SIGKILL
    assert (rdir / "frames" / "done.json").is_file() and not (rdir / "trajectory.h5").exists()
    r = _harness(*args, "--resume")
    assert r.returncode == 0, r.stderr
    log = (rdir / "run.log").read_text()
    assert log.count("launch.py") == 1, "YADE was started again"
    assert "holds the finished run of this plan; converting it" in log
    assert not (rdir / "frames").exists()
    first = out / "first.h5"
    shutil.copy(rdir / "trajectory.h5", first)
    r = _harness(*args, "--resume")
    assert r.returncode == 0, r.stderr
    assert "trajectory.h5 is complete; reusing it" in (rdir / "run.log").read_text()
    assert json.loads((rdir / "last_attempt.json").read_text())["status"] == "ok"
    whole = out / "whole"
    shutil.copytree(yade_base / "_initial_states", whole / "_initial_states")
    r = _harness("run", str(case_file), "--engine", "yade", "--out", str(whole))
    assert r.returncode == 0, r.stderr
    assert _same_trajectory(first, whole / "resume_small" / "yade" / "trajectory.h5") > 5
    assert _same_trajectory(rdir / "trajectory.h5", first) > 5
