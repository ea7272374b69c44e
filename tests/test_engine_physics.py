"""Reference engine physics: closed forms, conservation laws, symmetries, determinism.

The two-body closed forms (impact duration, restitution with damping, sliding at mu Fn, sticking,
spin-up) run through the analytic cases on both engines (tests/test_cases.py); here are the
engine-only properties.
"""
from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from reference_engine import contact
from reference_engine.prepare import CompactionSpec, PackingSpec, compact, loose_packing
from reference_engine.simulate import MODE_FIXED, MODE_SHEAR, BlowUp, EngineParams, Simulation
from reference_engine.space import advanced_cell, minimum_image
from reference_engine.state import InitialState, disc_inertia, disc_mass

E = 1.0e4
R_MIN, R_MAX = 0.5, 1.5


def params(**kw) -> EngineParams:
    dt = 0.1 * math.sqrt(disc_mass(np.array([R_MIN]), 1.0, 1.0)[0] / (E * R_MAX))
    base = dict(dt=dt, young=E, poisson=0.5, friction_angle=math.atan(0.5), lz=10.0, skin=0.3)
    base.update(kw)
    return EngineParams(**base)


@pytest.fixture(scope="module")
def packing() -> InitialState:
    """200 discs, diameters in [1, 3], compacted to P0 = 10 (at rest, no history)."""
    loose = loose_packing(PackingSpec(n=200, d_min=1.0, d_max=3.0, seed=11))
    return compact(loose, params(), CompactionSpec(pressure=10.0, strain_rate_max=0.05))


def with_velocities(state: InitialState, scale: float, seed: int = 0) -> InitialState:
    rng = np.random.default_rng(seed)
    v = rng.normal(0, scale, state.position.shape)
    v -= np.average(v, axis=0, weights=state.mass)  # zero total momentum
    return InitialState(state.radius, state.mass, state.inertia, state.position.copy(), v,
                        rng.normal(0, scale, state.n), state.cell.copy())


def total_energy(sim: Simulation, v_mid: np.ndarray, w_mid: np.ndarray) -> float:
    """Kinetic energy at the whole step (mean of the two half-step velocities) + normal springs."""
    ke = 0.5 * np.sum(sim.mass * np.einsum("ij,ij->i", v_mid, v_mid)) + 0.5 * np.sum(sim.inertia * w_mid ** 2)
    return float(ke + sim.elastic_energy())


def energy_drift(state: InitialState, dt: float, duration: float) -> tuple[float, float]:
    sim = Simulation(state, params(dt=dt, friction_angle=0.0), track_nonaffine=False)
    nsteps = int(round(duration / dt))
    v_prev, w_prev = sim.vel.copy(), sim.omega.copy()
    sim.run(1, mode=MODE_FIXED)
    e0 = None
    worst = 0.0
    momentum0 = (sim.mass[:, None] * sim.vel).sum(axis=0)
    for _ in range(nsteps):
        v_prev, w_prev = sim.vel.copy(), sim.omega.copy()
        sim.run(1, mode=MODE_FIXED)
        # elastic energy and positions of the force evaluation of this step: x_n; velocities
        # around it: (v_{n-1/2} + v_{n+1/2})/2
        e = total_energy(sim, 0.5 * (v_prev + sim.vel), 0.5 * (w_prev + sim.omega))
        e0 = e if e0 is None else e0
        worst = max(worst, abs(e - e0) / e0)
    momentum = (sim.mass[:, None] * sim.vel).sum(axis=0)
    return worst, float(np.abs(momentum - momentum0).max())


def test_energy_drift_is_bounded_and_second_order(packing):
    """Undamped frictionless dense packing in a fixed cell: leapfrog's energy error is bounded
    and shrinks like dt^2."""
    state = with_velocities(packing, 0.05)
    dt = params().dt
    d1, p1 = energy_drift(state, dt, 400 * dt)
    d2, p2 = energy_drift(state, dt / 2, 400 * dt)
    assert d1 < 1e-2
    assert 3.0 < d1 / d2 < 5.5, (d1, d2)  # O(dt^2): a factor of 4 for half the step
    # total momentum of the free packing is conserved to round-off
    assert p1 < 1e-12 and p2 < 1e-12


def test_same_seed_same_result_bitwise(packing):
    a = Simulation(with_velocities(packing, 0.02), params())
    b = Simulation(with_velocities(packing, 0.02), params())
    for sim in (a, b):
        sim.run(500, mode=MODE_SHEAR, damping=0.1, p0=10.0, gain=1.0, rate_max=0.02, shear_rate=0.05)
    for name in ("pos", "vel", "omega", "nonaffine", "fs"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(a.stress, b.stress)


def test_threads_give_the_serial_bits(packing):
    """Two threads always threaded ('fixed'), and 'adaptive' with a chooser that switches
    between the serial and threaded flavours at every chunk of a few steps, end on the serial
    run's bits."""
    from reference_engine.threads import ThreadChooser

    runs = []
    for kw in ({"threads": 1}, {"threads": 2, "thread_policy": "fixed"}, {"threads": 2}):
        sim = Simulation(with_velocities(packing, 0.02), params(**kw))
        if sim.thread_chooser is not None:
            sim.thread_chooser = ThreadChooser(chunk_seconds=1e-9, probe_interval=1, max_interval=1)
        sim.run(300, mode=MODE_SHEAR, damping=0.1, p0=10.0, gain=1.0, rate_max=0.02, shear_rate=0.05)
        runs.append(sim)
    ran = runs[2].thread_chooser.steps_run
    assert ran[True] > 0 and ran[False] > 0
    for other in runs[1:]:
        for name in ("pos", "vel", "omega", "nonaffine", "fs"):
            assert np.array_equal(getattr(runs[0], name), getattr(other, name)), name
        assert np.array_equal(runs[0].stress, other.stress)


def test_seeded_packing_is_reproducible():
    a = loose_packing(PackingSpec(n=50, d_min=1.0, d_max=3.0, seed=5))
    b = loose_packing(PackingSpec(n=50, d_min=1.0, d_max=3.0, seed=5))
    c = loose_packing(PackingSpec(n=50, d_min=1.0, d_max=3.0, seed=6))
    assert np.array_equal(a.position, b.position) and np.array_equal(a.radius, b.radius)
    assert not np.array_equal(a.radius, c.radius)
    assert a.radius.min() >= 0.5 and a.radius.max() <= 1.5


def test_affine_start_stays_affine():
    """Bodies that move with the mean flow and never touch feel no force and keep zero
    non-affine displacement through the mean-field impulse and the convective term."""
    r = np.full(4, 0.5)
    m = disc_mass(r, 1.0, 1.0)
    pos = np.array([[2.0, 2.0], [7.0, 3.0], [3.0, 7.5], [8.0, 8.0]])
    st = InitialState(r, m, disc_inertia(m, r), pos, np.zeros((4, 2)), np.zeros(4), np.diag([10.0, 10.0]))
    sim = Simulation(st, params())
    sim.run(2000, mode=MODE_FIXED, fixed_gradient=np.array([[0.0, 0.2], [0.0, 0.0]]))
    assert sim.n_contacts == 0
    assert np.abs(sim.nonaffine).max() < 1e-14
    # absolute velocities are the affine field L x (x at the previous step)
    assert np.allclose(sim.vel[:, 0], 0.2 * sim.pos[:, 1], atol=1e-12)
    assert np.allclose(sim.omega, -0.1, atol=1e-15)


def test_blow_up_stops_with_a_clear_message_and_keeps_the_last_good_state(packing):
    state = with_velocities(packing, 0.01)
    sim = Simulation(state, params(dt=params().dt * 25, friction_angle=0.0))
    before = sim.pos.copy()
    with pytest.raises(BlowUp) as info:
        for _ in range(200):
            sim.run(20, mode=MODE_FIXED)
            before = sim.pos.copy()
    msg = str(info.value)
    assert "blow-up at step" in msg and "shear strain" in msg and "dt_factor" in msg
    assert info.value.step >= 0 and info.value.quantity
    assert np.array_equal(sim.pos, before) and np.all(np.isfinite(sim.pos))


# --------------------------------------------------------------------- periodic images, one pair
_pair_forces = numba.njit(contact.pair_forces)


def _one_pair_step(pos, vel, omega, radius, H, K, cimg, hist, dt):
    """One call of the contact kernel for slot 0 = pair (0, 1); returns forces and history."""
    act, nold, fs, knks = hist
    out_f, out_t, out_fn = np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2))
    force, torque = np.zeros((2, 2)), np.zeros(2)
    _pair_forces(1, np.array([0], np.int32), np.array([1], np.int32), cimg, pos, vel, omega, radius,
                 H[0, 0], H[0, 1], H[1, 0], H[1, 1], K[0, 0], K[0, 1], K[1, 0], K[1, 1], dt, E, 0.5,
                 0.25, act, nold, fs, knks, out_f, out_t, out_fn, 0.5, force, torque, True, True,
                 np.zeros((2, 2)), np.zeros((1, 4)), 1.0, 1, *contact.scratch(1))
    return force, torque, fs.copy()


def test_contact_across_the_sheared_image_equals_an_explicit_moving_image():
    """Lees-Edwards equivalence: a pair in contact through the image c of a sheared cell gives
    the same force, torque and shear history as the pair in a large free cell with the partner
    placed at x_j + H c moving at v_j + L H_prev c."""
    gdot, dt = 0.3, 1e-3
    L = np.array([[0.0, gdot], [0.0, 0.0]])
    radius = np.array([0.5, 0.6])
    H = np.array([[10.0, 3.0], [0.0, 10.0]])
    c = np.array([[0, -1]], np.int32)
    # j lies above the cell's top; its image x_j + H c (c = (0, -1)) overlaps i from above
    pos = np.array([[4.0, 0.2], [4.2 + 3.0, 1.25 + 10.0]])
    vel = np.array([[0.01, 0.0], [0.0, -0.02]])
    omega = np.array([0.1, -0.05])
    hp = [np.zeros(1, np.uint8), np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2))]
    he = [np.zeros(1, np.uint8), np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2))]
    for _ in range(30):
        Hprev = H.copy()
        H = H + (dt * L) @ H
        K = L @ Hprev
        shift, shift_vel = H @ c[0], K @ c[0]
        pos_e = np.array([pos[0], pos[1] + shift])
        vel_e = np.array([vel[0], vel[1] + shift_vel])
        fp, tp, sp = _one_pair_step(pos, vel, omega, radius, H, K, c, hp, dt)
        fe, te, se = _one_pair_step(pos_e, vel_e, omega, radius, np.diag([100.0, 100.0]),
                                    np.zeros((2, 2)), np.zeros((1, 2), np.int32), he, dt)
        assert hp[0][0] == 1 and he[0][0] == 1
        np.testing.assert_allclose(fp, fe, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(tp, te, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(sp, se, rtol=1e-12, atol=1e-12)
        # prescribed relative motion: the image approaches and slides
        pos = pos + dt * vel
        vel = vel + dt * np.array([[0.0, 0.0], [0.05, 0.0]])
    assert np.abs(sp).max() > 0  # the history really built up


def test_minimum_image_in_a_sheared_cell():
    rng = np.random.default_rng(3)
    for _ in range(200):
        H = np.array([[10.0, rng.uniform(-5, 5)], [0.0, rng.uniform(9, 12)]])
        xi, xj = rng.uniform(-30, 30, 2), rng.uniform(-30, 30, 2)
        c, d = minimum_image(H, xi, xj)
        best = min(np.linalg.norm(xj + H @ np.array([a, b]) - xi)
                   for a in range(-8, 9) for b in range(-8, 9))
        assert math.isclose(np.linalg.norm(d), best, rel_tol=1e-12)


def test_synced_cell_is_the_next_prologue():
    H = np.array([[10.0, 4.9], [0.0, 9.5]])
    L = np.array([[0.0, 0.3], [0.0, -0.01]])
    out = advanced_cell(H, L, 1e-3)
    assert np.array_equal(out, H + (1e-3 * L) @ H) or np.allclose(out, H + (1e-3 * L) @ H, rtol=0, atol=1e-15)


def test_only_the_exact_variant_switches_between_serial_and_threaded(packing):
    """The fast (fastmath) serial and threaded loops differ in their last bits, so a fast run
    on two threads stays threaded: its result never depends on the machine's load."""
    assert Simulation(packing, params(threads=2)).thread_chooser is not None
    assert Simulation(packing, params(threads=2, variant="fast")).thread_chooser is None
    assert Simulation(packing, params(threads=2, thread_policy="fixed")).thread_chooser is None
    assert Simulation(packing, params(threads=1)).thread_chooser is None
