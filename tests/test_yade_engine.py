"""The YADE adapter and scripts against closed forms, and their failure modes.

Every test that runs the real YADE is marked ``@pytest.mark.yade`` (skipped without YADE, failed
under CI). Each one runs a few seconds at most: YADE starts in ~1 s, and the scenes are tiny.
"""
from __future__ import annotations

import math
import os
import socket
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from harness.engines import EngineError
from harness.engines import yade as yade_engine
from harness.engines.yade import exit_error, run_yade
from harness.run_plan import MaterialPlan, PhasePlan, RunPlan
from harness.trajectory import PHASES, Trajectory
from reference_engine.state import InitialState, disc_inertia, disc_mass, save_initial_state

E = 1.0e4
RHO = 1.0
THICK = 1.0


def _loaded(name: str) -> SimpleNamespace:
    """What run_yade reads from a LoadedCase: the case text, its hash and name."""
    text = f"# test scene {name}\nname: {name}\n"
    return SimpleNamespace(text=text, hash="test-" + name, case=SimpleNamespace(name=name))


def _plan(name: str, dt: float, phases, *, friction_angle: float = 0.0, contacts_every: int = 1,
          verlet_dist: float = 0.25, lz: float = 6.0, poisson: float = 0.5) -> RunPlan:
    return RunPlan(case=name, case_hash="test-" + name, dt=dt,
                   material=MaterialPlan(RHO, THICK, E, poisson, friction_angle),
                   phases=tuple(phases), contacts_every=contacts_every, skin=0.1,
                   verlet_dist=verlet_dist, lz=lz)


def _state(radius, position, velocity, cell, spin=None) -> InitialState:
    r = np.asarray(radius, np.float64)
    m = disc_mass(r, RHO, THICK)
    return InitialState(radius=r, mass=m, inertia=disc_inertia(m, r),
                        position=np.asarray(position, np.float64),
                        velocity=np.asarray(velocity, np.float64),
                        angular_velocity=np.zeros(r.shape[0]) if spin is None else np.asarray(spin, np.float64),
                        cell=np.asarray(cell, np.float64), meta={"test": True})


# ------------------------------------------------------------------------- (a) two-disc impact
R1, R2 = 0.5, 0.7
V_IMPACT = 1.0
STEPS_PER_CONTACT = 200


def _two_disc(tmp_path: Path, damping: float, steps: int = 270, frame_every: int = 1):
    """Head-on impact along x, zero total momentum (so that per-body damping acts on the relative
    motion alone), no friction, in a 20 x 20 periodic cell."""
    r = np.array([R1, R2])
    m = disc_mass(r, RHO, THICK)
    v = np.array([[V_IMPACT * m[1] / (m[0] + m[1]), 0.0], [-V_IMPACT * m[0] / (m[0] + m[1]), 0.0]])
    gap = 0.002
    pos = np.array([[10.0 - 0.6 - gap / 2, 10.0], [10.0 + 0.6 + gap / 2, 10.0]])
    init = tmp_path / "two.npz"
    save_initial_state(init, _state(r, pos, v, [[20.0, 0.0], [0.0, 20.0]]))
    m_star = m[0] * m[1] / (m[0] + m[1])
    kn = 2.0 * E * R1 * R2 / (R1 + R2)
    t_contact = math.pi * math.sqrt(m_star / kn)
    dt = t_contact / STEPS_PER_CONTACT
    plan = _plan("two_discs", dt, [PhasePlan("free", steps, frame_every, damping)])
    return plan, init, m, m_star, kn


@pytest.mark.yade
@pytest.mark.parametrize("damping", [0.0, 0.2, 0.5])
def test_two_disc_impact_duration_and_rebound(tmp_path, damping):
    """Linear spring, Cundall non-viscous damping.

    Relative coordinate (overlap u, reduced mass m*): YADE scales each body's acceleration by
    1 - lam*sgn(a.v) (docs/yade_step.md §2). With zero total momentum both bodies have the same sign
    pattern: while compressing a opposes v (factor 1+lam), while restituting a and v agree
    (factor 1-lam). So m* u'' = -(1+lam) kn u, then -(1-lam) kn u:
        u_max = V/w_c,  V_out = w_r u_max  ->  e = V_out/V = sqrt((1-lam)/(1+lam)),
        duration = pi/2 (1/w_c + 1/w_r),  w_c,r = sqrt((1 -+ lam) kn/m*)  (= pi sqrt(m*/kn) at lam=0).
    """
    plan, init, m, m_star, kn = _two_disc(tmp_path, damping)
    info = run_yade(_loaded("two_discs"), plan, init, tmp_path / "run")
    assert info.trajectory.exists() and not (tmp_path / "run" / "frames").exists()
    w_c = math.sqrt((1.0 + damping) * kn / m_star)
    w_r = math.sqrt((1.0 - damping) * kn / m_star)
    duration = 0.5 * math.pi * (1.0 / w_c + 1.0 / w_r)
    e_closed = math.sqrt((1.0 - damping) / (1.0 + damping))
    with Trajectory(info.trajectory) as tr:
        assert tr.n_frames == plan.total_steps + 1
        in_contact = np.array([tr.contacts(c).n for c in range(tr.contact_step.shape[0])])
        assert set(in_contact.tolist()) <= {0, 1}
        assert in_contact[0] == 0 and in_contact[-1] == 0  # free before and after
        measured = in_contact.sum() * plan.dt
        v0, v1 = tr.velocity(0), tr.velocity(tr.n_frames - 1)
        # the contact: pair (0, 1), no image, normal force on body 1 pushes it along +x
        k = int(np.argmax(in_contact))
        c = tr.contacts(k)
        assert c.pairs.tolist() == [[0, 1]] and c.image.tolist() == [[0, 0]]
        assert c.normal_force[0, 0] > 0.0 and c.normal_force[0, 1] == 0.0
        assert np.all(c.shear_force == 0.0)
    v_in = v0[1, 0] - v0[0, 0]
    v_out = v1[1, 0] - v1[0, 0]
    ratio = -v_out / v_in
    print(f"lam={damping}: duration {measured / plan.dt:.0f} steps (closed form "
          f"{duration / plan.dt:.2f}), rebound ratio {ratio:.9f} (closed form {e_closed:.9f}, "
          f"rel. error {abs(ratio - e_closed) / e_closed:.1e})")
    assert abs(measured - duration) <= 2.0 * plan.dt
    assert abs(ratio - e_closed) < 1e-3 * e_closed
    # momentum stays zero, y stays zero
    p_out = m @ v1
    assert abs(p_out[0]) < 1e-12 and p_out[1] == 0.0
    assert np.all(v1[:, 1] == 0.0)


# --------------------------------------------------------------------------- (b) no listen socket
def _listening_inodes() -> dict[int, str]:
    """inode -> description of every socket in LISTEN state in this network namespace."""
    out: dict[int, str] = {}
    for name in ("tcp", "tcp6"):
        try:
            lines = Path(f"/proc/net/{name}").read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            parts = line.split()
            if len(parts) > 9 and parts[3] == "0A":  # TCP_LISTEN
                out[int(parts[9])] = f"{name} {parts[1]}"
    try:
        lines = Path("/proc/net/unix").read_text().splitlines()[1:]
    except OSError:
        lines = []
    for line in lines:
        parts = line.split()
        if len(parts) >= 7 and int(parts[3], 16) & 0x10000:  # __SO_ACCEPTCON: listening
            out[int(parts[6])] = "unix " + (parts[7] if len(parts) > 7 else "(anonymous)")
    return out


def _descendants(root: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    out: set[int] = set()
    todo = [root]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def _socket_inodes(pid: int) -> set[int]:
    out: set[int] = set()
    try:
        fds = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return out
    for fd in fds:
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            out.add(int(target[8:-1]))
    return out


def test_socket_probe_sees_a_listening_socket():
    """The probe used below finds a listening socket of a process (here: this one)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        mine = _socket_inodes(os.getpid())
        assert mine & set(_listening_inodes())
    finally:
        s.close()


@pytest.mark.yade
def test_no_listening_socket_during_a_run(tmp_path):
    plan, init, *_ = _two_disc(tmp_path, 0.0, steps=150_000, frame_every=50_000)
    before = set(_listening_inodes())
    box: dict = {}

    def work():
        try:
            box["info"] = run_yade(_loaded("two_discs"), plan, init, tmp_path / "run")
        except BaseException as exc:  # pragma: no cover - reported below
            box["error"] = exc

    th = threading.Thread(target=work)
    th.start()
    samples = 0
    seen_pids: set[int] = set()
    offending: dict[int, str] = {}
    new_listeners: set[int] = set()
    while th.is_alive():
        pids = _descendants(os.getpid())
        listening = _listening_inodes()
        new_listeners |= set(listening) - before
        for pid in pids:
            seen_pids.add(pid)
            for inode in _socket_inodes(pid) & set(listening):
                offending[inode] = listening[inode]
        if pids and (tmp_path / "run" / "frames" / "frame_000001.npz").exists():
            samples += 1  # YADE is imported and stepping
        time.sleep(0.02)
    th.join()
    assert "error" not in box, box.get("error")
    assert seen_pids, "never saw the YADE process"
    print(f"{samples} samples of {sorted(seen_pids)} while YADE was stepping; no listening socket")
    assert samples >= 3, f"only {samples} samples while YADE was stepping"
    assert not offending, f"YADE listens on {offending}"
    # Whatever started listening meanwhile belongs to other processes, not to the run.
    own = set().union(*(_socket_inodes(p) for p in seen_pids)) if seen_pids else set()
    assert not (new_listeners & own)


# --------------------------------------------------------------------------- (c) failure modes
@pytest.mark.parametrize("rc, expect", [
    (134, "failed C++ assertion (exit 134)"),
    (-6, "failed C++ assertion (exit 134)"),
    (-9, "SIGKILL"),
    (139, "segmentation fault"),
    (-15, "SIGTERM"),
    (3, "exited with code 3"),
])
def test_exit_code_messages(tmp_path, rc, expect):
    log = tmp_path / "run.log"
    log.write_text("Using python version: 3.11\nsomething went wrong\n")
    err = exit_error(rc, log, 3, 10)
    msg = str(err)
    assert expect in msg and "\n" not in msg
    assert "frame 3/10" in msg
    assert "something went wrong" in msg


def test_exit_code_1_names_the_python_error(tmp_path):
    log = tmp_path / "run.log"
    log.write_text("Traceback (most recent call last):\n  File \"x.py\", line 1, in <module>\n"
                   "    f()\nValueError: lz = 1 is too small\n")
    msg = str(exit_error(1, log, 0, 5))
    assert msg.startswith("YADE script failed (Python error): ValueError: lz = 1 is too small")
    assert "run.log" in msg and "\n" not in msg


def test_missing_yade_is_one_line_with_the_install_hint(tmp_path, monkeypatch):
    from harness.engines.yade_locate import INSTALL_HINT, YadeNotFound

    def missing():
        raise YadeNotFound(f"YADE not found on PATH; {INSTALL_HINT}")

    monkeypatch.setattr(yade_engine, "find_yade", missing)
    plan = _plan("x", 1e-3, [PhasePlan("free", 1, 1, 0.0)])
    with pytest.raises(EngineError) as exc:
        run_yade(_loaded("x"), plan, tmp_path / "none.npz", tmp_path / "run")
    assert "apt-get install -y yade" in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.yade
def test_python_error_in_the_script(tmp_path):
    """lz below YADE's collider requirement: shear.py refuses with a Python exception (exit 1)."""
    plan, init, *_ = _two_disc(tmp_path, 0.0, steps=10, frame_every=5)
    bad = RunPlan.from_json(plan.to_json())
    import dataclasses

    bad = dataclasses.replace(bad, lz=2.0)
    run = tmp_path / "run"
    with pytest.raises(EngineError) as exc:
        run_yade(_loaded("two_discs"), bad, init, run)
    msg = str(exc.value)
    assert "Python error" in msg and "ValueError: lz = 2 is too small" in msg
    assert "\n" not in msg
    assert not (run / "trajectory.h5").exists() and not (run / "trajectory.h5.partial").exists()
    assert (run / "run.log").exists() and not (run / "frames").exists()


@pytest.mark.yade
def test_body_spanning_the_cell_aborts_with_134(tmp_path):
    """A disc (plus its sweep) wider than 0.99 of the cell: YADE's collider assert aborts (rc 134)."""
    init = tmp_path / "big.npz"
    save_initial_state(init, _state([0.45, 0.3], [[0.5, 0.5], [0.9, 0.1]], np.zeros((2, 2)),
                                    [[1.0, 0.0], [0.0, 1.0]]))
    plan = _plan("big", 1e-3, [PhasePlan("free", 10, 5, 0.0)], verlet_dist=0.1, lz=10.0)
    run = tmp_path / "run"
    with pytest.raises(EngineError) as exc:
        run_yade(_loaded("big"), plan, init, run)
    msg = str(exc.value)
    assert "failed C++ assertion (exit 134)" in msg and "Assertion" in msg and "\n" not in msg
    assert not (run / "trajectory.h5").exists()


@pytest.mark.yade
def test_timeout_kills_the_run(tmp_path):
    plan, init, *_ = _two_disc(tmp_path, 0.0, steps=2_000_000, frame_every=100_000)
    run = tmp_path / "run"
    # Earlier tests may leave long-lived children of pytest itself (multiprocessing's resource
    # tracker after a spawn pool): only processes that appear during this run count.
    before = _descendants(os.getpid())
    t0 = time.perf_counter()
    with pytest.raises(EngineError) as exc:
        run_yade(_loaded("two_discs"), plan, init, run, timeout_s=2.5)
    assert time.perf_counter() - t0 < 10.0
    assert "YADE ran past the 2.5 s timeout at frame" in str(exc.value)
    assert not (run / "trajectory.h5").exists() and not (run / "frames").exists()
    left = _descendants(os.getpid()) - before
    assert not left, f"processes left behind by the killed YADE run: {sorted(left)}"


# ---------------------------------------------------------------------- (d) sheared dense packing
def _dense_packing(path: Path, n_side: int = 10, seed: int = 11, phi: float = 0.86) -> InitialState:
    """~100 discs, radii U[0.5, 1.5], on a jittered lattice in a square cell of solid fraction
    ``phi`` (above jamming), relaxed by overlap descent until the overlaps are small (~1e-3)."""
    rng = np.random.default_rng(seed)
    n = n_side * n_side
    r = rng.uniform(0.5, 1.5, n)
    side = math.sqrt(np.sum(np.pi * r * r) / phi)
    a = side / n_side
    ii, jj = np.meshgrid(np.arange(n_side), np.arange(n_side), indexing="ij")
    x = np.stack([(jj + 0.5 * (ii % 2) + 0.25) * a, (ii + 0.5) * a], axis=-1).reshape(n, 2)
    x += rng.uniform(-0.05, 0.05, x.shape) * a
    rr = r[:, None] + r[None, :]
    for _ in range(400):
        d = x[None, :, :] - x[:, None, :]            # x_j - x_i
        d -= side * np.round(d / side)
        dist = np.sqrt(np.sum(d * d, axis=-1))
        np.fill_diagonal(dist, np.inf)
        u = np.clip(rr - dist, 0.0, None)
        push = -(0.25 * u / dist)[:, :, None] * d    # move i away from j
        x = (x + push.sum(axis=1)) % side
    state = _state(r, x, np.zeros((n, 2)), [[side, 0.0], [0.0, side]])
    save_initial_state(path, state)
    return state


def _shear_plan(state: InitialState) -> RunPlan:
    r_min, r_max = float(state.radius.min()), float(state.radius.max())
    m_min = RHO * math.pi * r_min * r_min * THICK
    dt = 0.1 * math.sqrt(m_min / (E * r_max))
    verlet = 0.5 * r_min
    gdot = 0.3  # strain 3000*dt*gdot ~ 0.65: the cell flips at H01/H00 = 0.5
    return _plan("dense", dt, [
        PhasePlan("compaction", 200, 50, 0.2, pressure=10.0, strain_rate_max=0.05, gain=1.0),
        PhasePlan("shear", 3000, 100, 0.0, pressure=10.0, strain_rate_max=0.02, gain=1.0,
                  shear_rate=gdot, volume="servo"),
    ], friction_angle=math.atan(0.5), contacts_every=2, verlet_dist=verlet,
        lz=3.0 * (2.0 * r_max + 2.0 * verlet))


@pytest.mark.yade
def test_sheared_packing_frames_flip_and_determinism(tmp_path):
    init = tmp_path / "dense.npz"
    state = _dense_packing(init)
    plan = _shear_plan(state)
    info = run_yade(_loaded("dense"), plan, init, tmp_path / "a")
    info2 = run_yade(_loaded("dense"), plan, init, tmp_path / "b")
    assert info.engine == "yade" and info.engine_version.startswith("yade 2023")
    assert info.steps == plan.total_steps and info.n_particles == state.n
    assert info.extra["flips"] >= 1, "the cell never flipped"
    assert info.loop_time_s > 0 and info.wall_time_s >= info.loop_time_s
    print(f"dense N={state.n}: {plan.total_steps} steps, loop {info.loop_time_s:.2f} s "
          f"({info.ns_per_particle_step:.0f} ns/particle/step), wall {info.wall_time_s:.2f} s, "
          f"collider runs {info.extra['collider_runs']}, flips {info.extra['flips']}")
    sched = plan.frame_steps()
    gdot, dt = plan.phases[1].shear_rate, plan.dt
    with Trajectory(info.trajectory) as tr, Trajectory(info2.trajectory) as tr2:
        assert tr.engine == "yade" and tr.case_hash == "test-dense" and tr.dt == dt and tr.lz == plan.lz
        assert tr.step.tolist() == [s for s, _, _ in sched]
        assert tr.phase.tolist() == [PHASES[k] for _, _, k in sched]
        assert tr.contact_step.tolist() == [s for s, f, _ in sched if f % plan.contacts_every == 0]
        np.testing.assert_allclose(tr.time, tr.step * dt, rtol=1e-12)
        # frame 0 is the initial state, bit for bit
        assert np.array_equal(tr.position(0), state.position)
        assert np.array_equal(tr.velocity(0), state.velocity)
        assert np.array_equal(tr.box[0], state.cell)
        assert np.all(tr.stress[0] == 0.0) and tr.strain[0] == 0.0
        # the cell: H10 stays 0, |H01/H00| <= 1/2 up to the one step that follows the flip check
        assert np.all(tr.box[:, 1, 0] == 0.0)
        tilt = tr.box[:, 0, 1] / tr.box[:, 0, 0]
        assert np.all(np.abs(tilt) <= 0.5 + dt * gdot * tr.box[:, 1, 1] / tr.box[:, 0, 0] + 1e-12)
        assert np.any(np.diff(tilt) < -0.5), "no flip seen in the box"
        # the strain is sum(gdot*dt) over the shear steps; it passed 0.5
        shear = tr.phase == PHASES["shear"]
        n_shear = tr.step[shear] - plan.phases[0].steps
        np.testing.assert_allclose(tr.strain[shear], n_shear * gdot * dt, rtol=1e-12)
        assert tr.strain[-1] > 0.5 and info.strain == tr.strain[-1]
        # velocity gradient: compaction diag(e, e), shear [[0, gdot], [0, e]]
        L = tr.velocity_gradient
        comp = tr.phase == PHASES["compaction"]
        assert np.all(L[comp, 0, 0] == L[comp, 1, 1]) and np.all(L[comp, 0, 1] == 0.0)
        assert np.all(L[shear, 0, 1] == gdot) and np.all(L[shear, 0, 0] == 0.0)
        assert np.all(L[:, 1, 0] == 0.0)
        # compressive stress; contacts well formed
        assert np.all(tr.stress[1:, 1, 1] < 0.0)
        for c in range(tr.contact_step.shape[0]):
            cf = tr.contacts(c)
            if tr.contact_step[c] == 0:
                assert cf.n == 0  # contact-free history: nothing before the first step
                continue
            assert cf.n > state.n // 2  # dense: Z = 2 Nc/N > 1
            assert np.all(cf.pairs[:, 0] < cf.pairs[:, 1])
            keys = cf.pairs[:, 0].astype(np.int64) * state.n + cf.pairs[:, 1]
            assert np.all(np.diff(keys) > 0)
            assert np.all(np.abs(cf.image) <= 2)
        # bitwise deterministic from run to run
        assert np.array_equal(tr.position(slice(None)), tr2.position(slice(None)))
        assert np.array_equal(tr.velocity(slice(None)), tr2.velocity(slice(None)))
        assert np.array_equal(tr.box, tr2.box) and np.array_equal(tr.stress, tr2.stress)
    plan_json = RunPlan.from_json((tmp_path / "a" / "plan.json").read_text())
    assert plan_json.initial_state == str(init.resolve())
    assert plan_json.frames_dir == str((tmp_path / "a" / "frames").resolve())
    assert (tmp_path / "a" / "run.log").exists() and not (tmp_path / "a" / "frames").exists()
