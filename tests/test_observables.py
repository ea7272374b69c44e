"""Observables against known answers, on synthetic trajectories written by the real writer.

Every trajectory here is written through ``harness.trajectory.TrajectoryWriter`` (via
``harness.observables.synthetic``) into ``tmp_path`` and read back through ``Trajectory``, so
the whole path from the file to the numbers is exercised. Statistical checks use the
analysis' own block-jackknife standard error (``se``): |measured - expected| < 3 se (4 se when
a check runs over every window at once), and the error is asserted to be small enough for the
check to mean something.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial import cKDTree

from harness.observables import (NonAffineDisplacement, NotComputedError, PackingStructure,
                                 PairDispersion, SingleParticleDispersion, SteadyState,
                                 StressRatio, TracerVelocities, VelocitySpectrum,
                                 reconstruction_error, unflip_cells)
from harness.observables.synthetic import (contacts_from_pairs, flip, sheared_cells,
                                           write_synthetic)
from harness.trajectory import ContactFrame, Trajectory, TrajectoryWriter


def _random_pairs(rng, n, m):
    p = np.stack([rng.integers(0, n, m), rng.integers(0, n, m)], axis=1)
    return p[p[:, 0] != p[:, 1]]


def _walk_file(tmp_path, name, n, frames, interval, draw, *, contacts_every=5, seed=0, **kw):
    """Particles whose non-affine increments per frame are ``draw(rng, (n, 2))``."""
    rng = np.random.default_rng(seed)
    pairs = _random_pairs(rng, n, 2 * n)
    radius = rng.uniform(0.25, 0.75, n)
    radius *= 0.5 / radius.mean()                       # D = 1 exactly
    return write_synthetic(
        tmp_path / name, radius=radius, s0=rng.uniform(size=(n, 2)), l0=30.0, h0=30.0,
        n_frames=frames, interval=interval, tilt0=0.1,
        increments=lambda k: draw(rng, (n, 2)),
        contacts=lambda k, x, c: contacts_from_pairs(pairs) if k % contacts_every == 0 else None,
        fluctuation=lambda k, x, c: rng.normal(size=x.shape), **kw)


# ----------------------------------------------------------------------------- tracer velocities
def test_gaussian_tracer_velocities_have_zero_flatness(tmp_path):
    path = _walk_file(tmp_path, "gauss.h5", 500, 401, 0.01, lambda r, s: 0.05 * r.normal(size=s))
    with Trajectory(path) as traj:
        tv = TracerVelocities(tau_max=1.0, n_tau=12, steady=0.0).compute(traj)
    F, se = tv.flatness, tv.flatness_stderr
    print("Gaussian F_x:", np.round(F["x"], 3), "\n           se:", np.round(se["x"], 3))
    # no bursts in this file: the one-step window (stored fluctuating velocities) comes first
    fr = tv.source == "frames"
    assert list(tv.source[:1]) == ["step"] and fr[1:].all()
    assert tv.lags[fr][0] == 1 and tv.tau[-1] == pytest.approx(1.0)
    # windows with four independent blocks of twice the window (4 strain of steady state) have
    # an error; the longer ones say why they have none
    has_error = 4 * 2 * tv.tau <= 4.0 + 1e-9
    for c in ("x", "y"):
        assert np.all(np.abs(F[c][has_error]) < 4 * se[c][has_error]), c
        assert np.all(np.isnan(se[c][~has_error])), c
    assert has_error.sum() >= 6 and (~has_error).sum() >= 1
    longest = tv.flatness_at(1.0)
    assert longest.value is not None and longest.stderr is None
    assert "blocks < 4" in longest.to_dict()["stderr_reason"]
    short = tv.flatness_at(None)
    assert short.extra["source"] == "step" and short.extra["component"] == "y"
    assert abs(short.value) < 3 * short.stderr and short.stderr < 0.02
    # rms of v/v_rms is 1 and the pdf at 0 is the Gaussian's 1/sqrt(2 pi)
    pdf = tv.pdf[fr]
    p0 = pdf[0, pdf.shape[1] // 2, :]
    assert np.allclose(p0, 1 / math.sqrt(2 * math.pi), rtol=0.03)
    w = tv.pdf_centers[1] - tv.pdf_centers[0]
    assert np.allclose(pdf.sum(axis=1) * w, 1.0, atol=1e-3)   # mass beyond 8 rms ~ 1e-15


def test_laplace_tracer_velocities_have_flatness_3_over_lag(tmp_path):
    """i.i.d. Laplace increments: F = 3 over one frame and, for a sum of m of them, 3/m
    (fourth cumulant adds, variance adds). Removing the particle mean at each time multiplies it
    by ((1-1/N)^4 + (N-1)/N^4)/(1-1/N)^2 (0.996 for N = 1000)."""
    n = 1000
    path = _walk_file(tmp_path, "laplace.h5", n, 301, 0.01, lambda r, s: 0.05 * r.laplace(size=s))
    with Trajectory(path) as traj:
        tv = TracerVelocities(tau_max=1.0, n_tau=12, steady=0.0).compute(traj)
    c_n = ((1 - 1 / n) ** 4 + (n - 1) / n ** 4) / (1 - 1 / n) ** 2
    fr = tv.source == "frames"
    expected = 3.0 / tv.lags[fr] * c_n
    F, se = tv.flatness, tv.flatness_stderr
    print("Laplace F_y:", np.round(F["y"][fr], 3), "\nexpected:   ", np.round(expected, 3),
          "\nse:         ", np.round(se["y"][fr], 3))
    has_error = np.isfinite(se["y"][fr])
    assert has_error.sum() >= 6
    for c in ("x", "y"):
        assert np.all(np.abs(F[c][fr] - expected)[has_error] < 4 * se[c][fr][has_error]), c
    one = tv.flatness_at(0.01)   # one frame: F of v_y, x beside
    assert abs(one.value - expected[0]) < 3 * one.stderr and one.stderr < 0.1
    assert one.extra["x"] == pytest.approx(F["x"][fr][0])


# ------------------------------------------------------------------------------------ dispersion
def test_random_walks_give_alpha_one_half(tmp_path):
    path = _walk_file(tmp_path, "walk.h5", 500, 401, 0.005, lambda r, s: 0.03 * r.normal(size=s))
    with Trajectory(path) as traj:
        pd = PairDispersion(tau_max=0.2, n_tau=15, steady=0.0).compute(traj)
        sd = SingleParticleDispersion(tau_max=0.2, n_tau=15, steady=0.0).compute(traj)
        # windows up to 1 strain in 2 strain of steady state: no four independent blocks of
        # twice the longest window, so no error (the value is still there)
        long = PairDispersion(tau_max=1.0, n_tau=15, steady=0.0).compute(traj).alpha
    assert abs(long.value - 0.5) < 0.03 and long.stderr is None and "blocks < 4" in long.reason
    print(f"random walk: alpha pairs {pd.alpha.value:.4f} +- {pd.alpha.stderr:.4f}, "
          f"single {sd.alpha.value:.4f} +- {sd.alpha.stderr:.4f}")
    for est in (pd.alpha, pd.alpha_x, pd.alpha_y, sd.alpha, sd.alpha_x, sd.alpha_y):
        assert abs(est.value - 0.5) < 0.03
        assert est.stderr < 0.03
    # pairs of independent walkers: <r^2> = 2 <d^2>; lambda in D: sqrt(2 * 0.03^2 * m)
    m = np.round(pd.tau / 0.005)
    assert np.allclose(pd.lam, np.sqrt(2 * 0.03 ** 2 * m)[:, None], rtol=0.1)


def test_single_particle_dispersion_reuses_tracer_sums(tmp_path):
    path = _walk_file(tmp_path, "reuse.h5", 100, 120, 0.01, lambda r, s: 0.03 * r.normal(size=s))
    with Trajectory(path) as traj:
        na = NonAffineDisplacement(steady=0.0).compute(traj)
        tv = TracerVelocities(tau_max=1.0, n_tau=8, nonaffine=na).compute(traj)
        a = SingleParticleDispersion(tau_max=1.0, n_tau=8, nonaffine=na, tracers=tv).compute(traj)
        b = SingleParticleDispersion(tau_max=1.0, n_tau=8, nonaffine=na).compute(traj)
    assert np.allclose(a.lam, b.lam, rtol=1e-12) and a.alpha.value == pytest.approx(b.alpha.value)
    # lambda is tau times the rms tracer velocity (the frame windows; no bursts in this file)
    fr = tv.source == "frames"
    assert np.allclose(a.lam, tv.v_rms[fr] * tv.tau[fr, None], rtol=1e-12)


def test_ballistic_motion_gives_alpha_one(tmp_path):
    rng = np.random.default_rng(4)
    vel = rng.normal(size=(300, 2)) * 0.01
    path = _walk_file(tmp_path, "ballistic.h5", 300, 201, 0.005, lambda r, s: vel)
    with Trajectory(path) as traj:
        na = NonAffineDisplacement(steady=0.0).compute(traj)
        pd = PairDispersion(tau_max=1.0, n_tau=15, nonaffine=na).compute(traj)
        sd = SingleParticleDispersion(tau_max=1.0, n_tau=15, nonaffine=na).compute(traj)
    print(f"ballistic: alpha pairs {pd.alpha.value:.6f}, single {sd.alpha.value:.6f}")
    for est in (pd.alpha_x, pd.alpha_y, pd.alpha, sd.alpha):
        assert abs(est.value - 1.0) < 0.03


def test_too_short_run_gives_missing_exponent_with_reason(tmp_path):
    """12 frames: windows need 8 origins, so only lags up to 4 frames exist; a fit on
    [0.5, 1] strain has no window and must be null with a reason, not a number."""
    path = _walk_file(tmp_path, "short.h5", 50, 12, 0.01, lambda r, s: 0.03 * r.normal(size=s),
                      contacts_every=1)
    with Trajectory(path) as traj:
        pd = PairDispersion(tau_max=1.0, steady=0.0, fit_tau_min=0.5).compute(traj)
        few = PairDispersion(tau_max=1.0, steady=0.0, n_blocks=20).compute(traj)
    assert pd.tau.size and pd.tau.max() <= 0.04 + 1e-12
    assert pd.alpha.value is None and "fit range" in pd.alpha.reason
    assert few.alpha.value is None and "contact frames" in few.alpha.reason


# ----------------------------------------------------------------------- non-affine displacement
def test_affine_motion_through_flips_has_zero_nonaffine_displacement(tmp_path):
    """Particles fixed in fractional coordinates of a cell sheared to strain 5 (5 flips) and
    dilated (servo-like eps): the frame reconstruction gives zero, to round-off."""
    rng = np.random.default_rng(1)
    n = 200
    path = write_synthetic(tmp_path / "affine.h5", radius=np.full(n, 0.5), s0=rng.uniform(size=(n, 2)),
                           l0=10.0, h0=10.0, n_frames=101, interval=0.05, eps_per_strain=0.02)
    with Trajectory(path) as traj:
        raw = traj.box
        jumps = np.count_nonzero(np.abs(np.diff(raw[:, 0, 1])) > 0.5 * raw[0, 0, 0])
        assert jumps >= 4                                      # the stored cell did flip
        cont = sheared_cells(10.0, 10.0, traj.strain, 0.0, 0.02)
        assert np.allclose(unflip_cells(raw), cont, atol=1e-12, rtol=0)
        na = NonAffineDisplacement(source="frames", steady=0.0).compute(traj)
        assert na.source_used == "frames"
        err = float(np.max(np.abs(na.displacement)))
        print(f"max |ds| of pure affine motion through {jumps} flips: {err:.2e} D")
        assert err < 1e-10
        # without unflipping, the same reconstruction is wrong by whole cell lengths
        x0, x1 = traj.position(9), traj.position(10)
        if abs(raw[10, 0, 1] - raw[9, 0, 1]) < 0.5 * raw[0, 0, 0]:
            k = int(np.flatnonzero(np.abs(np.diff(raw[:, 0, 1])) > 0.5 * raw[0, 0, 0])[0])
            x0, x1 = traj.position(k), traj.position(k + 1)
        else:
            k = 9
        wrong = x1 - x0 @ (raw[k + 1] @ np.linalg.inv(raw[k])).T
        assert np.max(np.abs(wrong)) > 1.0


def test_stored_and_frame_sources_agree_when_they_must(tmp_path):
    path = _walk_file(tmp_path, "both.h5", 100, 60, 0.02, lambda r, s: 0.05 * r.normal(size=s),
                      store_optional=True)
    with Trajectory(path) as traj:
        a = NonAffineDisplacement("stored", steady=0.0).compute(traj)
        b = NonAffineDisplacement("frames", steady=0.0).compute(traj)
        assert a.source_used == "stored" and b.source_used == "frames"
        assert np.allclose(a.displacement - a.displacement[0], b.displacement, atol=1e-11)
        assert np.allclose(a.displacement.mean(axis=1), 0.0, atol=1e-12)


def _per_step_file(path, n, frames, steps, dt, rng):
    """Engine-like per-step integration under simple shear (gdot = 1): v = L x + u,
    x += dt v, H = (I + dt L) H, nad += dt (v - L x). Returns the expected frame-reconstruction
    error of each interval: sum_j (n-1-j) dt^2 L u_j (exact, L^2 = 0)."""
    L = np.array([[0.0, 1.0], [0.0, 0.0]])
    radius = np.full(n, 0.5)
    w = TrajectoryWriter(path, n_particles=n, radius=radius, mass=radius, inertia=radius,
                         case_text="x", case_hash="0" * 64, engine="synthetic", engine_version="0",
                         dt=dt, optional_fields=("nonaffine_displacement",))
    cell = np.array([[8.0, 3.6], [0.0, 8.0]])
    x = rng.uniform(size=(n, 2)) @ cell.T
    nad = np.zeros((n, 2))
    expected = []
    step = 0
    for k in range(frames):
        w.write_frame(step=step, time=step * dt, strain=step * dt, phase=2, position=x,
                      velocity=x @ L.T, angular_velocity=np.zeros(n), box=flip(cell),
                      velocity_gradient=L, stress=-np.eye(2), nonaffine_displacement=nad)
        if k + 1 == frames:
            break
        e = np.zeros((n, 2))
        for j in range(steps):
            u = rng.normal(size=(n, 2)) * 0.2
            v = x @ L.T + u
            nad = nad + dt * (v - x @ L.T)
            x = x + dt * v
            cell = cell + dt * (L @ cell)
            e += (steps - 1 - j) * dt * dt * (u @ L.T)
            step += 1
        expected.append(e)
    w.close()
    return np.array(expected)


def test_reconstruction_error_measures_the_second_order_difference(tmp_path):
    rng = np.random.default_rng(2)
    expected = _per_step_file(tmp_path / "steps.h5", 40, 25, 20, 2e-3, rng)
    with Trajectory(tmp_path / "steps.h5") as traj:
        assert np.count_nonzero(np.abs(np.diff(traj.box[:, 0, 1])) > 4.0) >= 1   # a flip inside
        rep = reconstruction_error(traj, return_arrays=True)
    # D = 1: the error is in length units
    assert np.allclose(rep["error"], expected, atol=1e-12, rtol=0)
    assert rep["max_abs_error"] == pytest.approx(np.max(np.abs(expected)), rel=1e-6)
    print("reconstruction error on the synthetic per-step run:",
          {k: rep[k] for k in ("rms_error", "rms_increment", "relative_rms_error",
                                "cumulative_relative_rms_error")})
    # second order: e_x = dt^2 sum_j (n-1-j) u_jy has rms dt^2 sigma n^1.5/sqrt(3) against an
    # increment of rms dt sigma sqrt(n) per component; with e_y = 0 the rms over both components
    # relative to the increment is (n dt)/sqrt(6) = 0.04/sqrt(6) = 0.0163 (statistically)
    assert rep["relative_rms_error"] == pytest.approx(0.04 / math.sqrt(6), rel=0.1)


# -------------------------------------------------------------------------------------- structure
def _hex(n0, n1):
    """Touching equal discs (r = 1/2) on a hexagonal lattice in an n0 x n1*sqrt(3)/2 cell."""
    i, j = np.meshgrid(np.arange(n0), np.arange(n1), indexing="ij")
    x = np.stack([(i + 0.5 * (j % 2)).ravel(), (j * math.sqrt(3) / 2).ravel()], axis=1)
    l0, h0 = float(n0), n1 * math.sqrt(3) / 2
    tree = cKDTree(np.mod(x, [l0, h0]), boxsize=[l0, h0])
    pairs = np.array(sorted(tree.query_pairs(1.0 + 1e-9)))
    return x, l0, h0, pairs


def _contact_frame(pairs, x, cell):
    d = x[pairs[:, 1]] - x[pairs[:, 0]]
    img = -np.round(d @ np.linalg.inv(cell).T).astype(np.int32)
    m = pairs.shape[0]
    return ContactFrame(pairs.astype(np.int32), img, np.ones((m, 2)), np.zeros((m, 2)))


def test_hexagonal_packing(tmp_path):
    x, l0, h0, pairs = _hex(12, 14)
    n = x.shape[0]
    cell0 = np.array([[l0, 0.0], [0.0, h0]])
    path = write_synthetic(tmp_path / "hex.h5", radius=np.full(n, 0.5),
                           s0=x @ np.linalg.inv(cell0).T, l0=l0, h0=h0, n_frames=5, interval=1e-9,
                           contacts=lambda k, xx, c: _contact_frame(pairs, xx, c))
    with Trajectory(path) as traj:
        ps = PackingStructure(n_blocks=2, steady=0.0).compute(traj)
        # stored images are consistent: every branch vector has length 1
        cf = traj.contacts(0)
        br = traj.position(0)[cf.pairs[:, 1]] + cf.image @ traj.box[0].T - traj.position(0)[cf.pairs[:, 0]]
        assert np.allclose(np.linalg.norm(br, axis=1), 1.0, atol=1e-6)
    assert ps.solid_fraction.value == pytest.approx(math.pi / math.sqrt(12), abs=1e-12)
    assert ps.coordination.value == pytest.approx(6.0, abs=1e-12)
    assert ps.coordination_nonrattler.value == pytest.approx(6.0, abs=1e-12)
    assert ps.rattler_fraction.value == 0.0
    nn, p = ps.contact_histogram
    assert p[6] == pytest.approx(1.0) and p.sum() == pytest.approx(1.0)


def test_rattlers_are_removed_iteratively(tmp_path):
    """Hex lattice (Z = 6) plus: one disc with 1 contact, one with none, a dangling chain
    (lattice - a - b: b has 1 contact, then a has 1 once b is gone) and a closed triangle whose
    three discs keep 2 contacts each (not rattlers under the < 2 rule)."""
    x, l0, h0, pairs = _hex(10, 10)
    nh = x.shape[0]
    a, c, t0 = nh, nh + 2, nh + 4                  # nh + 1: no contact at all
    extra = [(0, a), (5, c), (c, c + 1), (t0, t0 + 1), (t0 + 1, t0 + 2), (t0, t0 + 2)]
    allp = np.concatenate([pairs, np.sort(np.array(extra), axis=1)])
    n = nh + 7
    rng = np.random.default_rng(0)
    pos = np.concatenate([x, rng.uniform(0, 5, (7, 2))])
    cell0 = np.array([[l0, 0.0], [0.0, h0]])
    path = write_synthetic(tmp_path / "rattlers.h5", radius=np.full(n, 0.5),
                           s0=pos @ np.linalg.inv(cell0).T, l0=l0, h0=h0, n_frames=4, interval=1e-9,
                           contacts=lambda k, xx, cc: contacts_from_pairs(allp))
    with Trajectory(path) as traj:
        ps = PackingStructure(n_blocks=2, steady=0.0).compute(traj)
    n_contacts = 3 * nh + len(extra)
    assert ps.coordination.value == pytest.approx(2 * n_contacts / n, abs=1e-12)
    kept_p, kept_c = nh + 3, 3 * nh + 3
    assert ps.coordination_nonrattler.value == pytest.approx(2 * kept_c / kept_p, abs=1e-12)
    assert ps.rattler_fraction.value == pytest.approx(4 / n, abs=1e-12)


def test_stress_ratio_and_steady_state_detection(tmp_path):
    """Compaction frames first, then shear with a decaying transient of sigma_xy: MSER puts the
    start after the transient; a case value is used as given."""
    rng = np.random.default_rng(8)
    n, frames, interval = 50, 400, 0.01

    def stress(k):
        g = max(0.0, (k - 20) * interval)
        mu = 0.3 + (0.4 * math.exp(-g / 0.1) if k >= 20 else 0.0) + 0.01 * rng.normal()
        return np.array([[-1.0, mu], [mu, -1.0]])

    path = write_synthetic(tmp_path / "transient.h5", radius=np.full(n, 0.5),
                           s0=rng.uniform(size=(n, 2)), l0=10.0, h0=10.0, n_frames=frames,
                           interval=interval, stress=stress, phase=lambda k: 1 if k < 20 else 2)
    with Trajectory(path) as traj:
        st = SteadyState().compute(traj)
        # transient amplitude 0.4 exp(-g/0.1) falls below the noise (0.01) at g ~ 0.37
        # (strain 0.2 + 0.37); MSER cuts around there and keeps most of the run
        print("MSER start strain:", st.start_strain, st.detail)
        assert 0.45 <= st.start_strain <= 0.9 and not st.detail["at_limit"]
        assert np.all(traj.phase[st.frames] == 2)
        mu = StressRatio(n_blocks=8, steady=st).compute(traj).friction_coefficient
        assert abs(mu.value - 0.3) < 3 * mu.stderr + 0.002
        given = SteadyState(1.0).compute(traj)
        assert given.method == "case" and traj.strain[given.frames[0]] >= 1.0 - 1e-9
        assert given.frames.size == np.count_nonzero(traj.strain >= 1.0 - 1e-9)
        late = SteadyState(100.0).compute(traj)
        assert late.reason and "fewer than 2" in late.reason


def test_irregular_last_frame_is_dropped():
    """The engines write the last frame of a phase after its last step, whatever the interval:
    lags need equal spacing, so that frame is left out."""
    from harness.observables.frames import _longest_regular_run

    strain = np.r_[np.arange(50) * 0.01, 0.493]
    a, b, step = _longest_regular_run(strain)
    assert (a, b) == (0, 50) and step == pytest.approx(0.01)


# spectrum: tests/test_spectrum.py; homogeneity: tests/test_homogeneity.py


# ------------------------------------------------------------------------------ API and summary
def test_results_raise_before_compute():
    for obj, name in ((TracerVelocities(), "flatness"), (VelocitySpectrum(), "beta"),
                      (PairDispersion(), "alpha"), (PackingStructure(), "solid_fraction"),
                      (SteadyState(), "frames"), (NonAffineDisplacement(), "displacement")):
        with pytest.raises(NotComputedError, match="compute"):
            getattr(obj, name)


def test_plots_draw(tmp_path):
    path = _walk_file(tmp_path, "plot.h5", 100, 80, 0.01, lambda r, s: 0.05 * r.normal(size=s),
                      store_optional=True)
    with Trajectory(path) as traj:
        st = SteadyState(0.0).compute(traj)
        na = NonAffineDisplacement(steady=st).compute(traj)
        objs = [PackingStructure(steady=st), StressRatio(steady=st),
                TracerVelocities(nonaffine=na), PairDispersion(nonaffine=na),
                SingleParticleDispersion(nonaffine=na), VelocitySpectrum(steady=st)]
        for o in objs:
            ax = o.compute(traj).plot()
            assert ax.has_data()
        assert objs[2].plot_pdf(taus=(None, 0.2)).has_data()
        assert na.plot().has_data() and st.plot(traj=traj).has_data()


def _loaded_case():
    from harness.caseio import parse_case

    root = Path(__file__).resolve().parent.parent
    data = yaml.safe_load((root / "cases" / "ci_small.yaml").read_text())
    data["analysis"] = {"steady_state_strain": 0.2, "tau_max": 0.5, "n_tau": 10,
                        "flatness_long_tau": 0.2, "n_blocks": 8}
    return parse_case(yaml.safe_dump(data, sort_keys=False), "ci_small.yaml")


def _info(path, n, steps=1000):
    from harness.engines import RunInfo

    return RunInfo(engine="reference", engine_version="0.1.0", n_particles=n, steps=steps,
                   strain=2.0, wall_time_s=12.5, loop_time_s=10.0, trajectory=Path(path))


def test_summary_layout_and_json(tmp_path):
    from harness.summary import build_summary, write_summary

    path = _walk_file(tmp_path, "run.h5", 200, 201, 0.005, lambda r, s: 0.03 * r.laplace(size=s),
                      contacts_every=5)
    loaded = _loaded_case()
    s = build_summary(path, loaded, _info(path, 200))
    out = tmp_path / "summary.json"
    write_summary(out, s)
    d = json.loads(out.read_text())
    assert d["schema"] == "harness.summary/1" and d["case"] == "ci_small"
    assert d["engine"] == "reference" and d["n_particles"] == 200 and d["steps"] == 1000
    assert d["ns_per_particle_step"] == pytest.approx(1e9 * 10.0 / (200 * 1000))
    o = d["observables"]
    for key in ("solid_fraction", "coordination", "coordination_nonrattler", "friction_coefficient",
                "flatness_short", "flatness_long", "spectral_exponent", "diffusion_exponent",
                "diffusion_exponent_single"):
        assert isinstance(o[key]["value"], float), key
        # an error, or a reason for its absence (windows too long for 4 independent blocks)
        assert isinstance(o[key]["stderr"], float) or "blocks < 4" in o[key]["stderr_reason"], key
        assert o[key]["error_method"] and "tau_int" in o[key] and "n_blocks" in o[key], key
    for key in ("solid_fraction", "friction_coefficient", "flatness_short"):
        assert isinstance(o[key]["stderr"], float), key
    assert set(o["spectral_exponent"]) >= {"k_min", "k_max", "variants", "without_lowest_mode"}
    # tracer windows of the spectrum: 1e-3 is below this run's frame interval (0.005): a reason
    assert "not computed" in o["spectral_exponent"]["variants"]["tau=0.001"]["reason"]
    assert isinstance(o["spectral_exponent"]["variants"]["tau=0.1"]["with_lowest_mode"]["along"]["value"], float)
    h = o["homogeneity"]
    assert isinstance(h["value"], float) and h["flagged"] is False and h["n_windows"] == 1
    assert h["stderr"] is None and "one window" in h["stderr_reason"]
    assert len(d["curves"]["homogeneity"]["u_x_of_y"][0]) == 16
    assert set(o["diffusion_exponent"]) >= {"tau_min", "tau_max"}
    assert len(o["flatness"]["tau"]) == len(o["flatness"]["x"]) == len(o["flatness"]["y"]) >= 5
    assert o["flatness_long"]["tau"] == pytest.approx(0.2)
    assert d["analysis"]["steady_state"]["method"] == "case"
    assert d["analysis"]["steady_state"]["start_strain"] == 0.2
    assert d["analysis"]["errors"]["n_blocks"] == 8
    assert d["analysis"]["nonaffine_source"] == "frames"
    assert o["coordination"]["value"] == pytest.approx(2 * 2 * 200 / 200, rel=0.05)
    c = d["curves"]
    assert len(c["spectrum"]["k_along"]) == len(c["spectrum"]["along_x"])
    # Fig. 2 at the paper's 1e-3 and 1e-1: 1e-3 is below this file's frame (0.005) and it has
    # no bursts, so that pdf is "not computed" with the reason, never a silent gap
    assert c["pdf"]["short"]["tau"] == pytest.approx(1e-3) and "y" not in c["pdf"]["short"]
    assert c["pdf"]["short"]["reason"].startswith("not computed:")
    assert c["pdf"]["long"]["tau"] == pytest.approx(0.1) and len(c["pdf"]["long"]["y"]) == 81
    # the one-step window is the first point of the flatness curve, F of v_y headlines
    assert o["flatness"]["source"][0] == "step" and o["flatness"]["tau"][0] == o["flatness_step"]["tau"]
    assert o["flatness_step"]["value"] == o["flatness"]["y"][0] == o["flatness_short"]["value"]
    assert o["flatness_long"]["value"] == o["flatness_long"]["y"]
    assert "NaN" not in out.read_text()


def test_summary_of_a_run_without_steady_state_has_reasons(tmp_path):
    from harness.summary import build_summary, write_summary

    rng = np.random.default_rng(0)
    path = write_synthetic(tmp_path / "compaction.h5", radius=np.full(20, 0.5),
                           s0=rng.uniform(size=(20, 2)), l0=6.0, h0=6.0, n_frames=10,
                           interval=0.01, phase=lambda k: 1)
    s = build_summary(path, _loaded_case(), _info(path, 20))
    write_summary(tmp_path / "s.json", s)
    d = json.loads((tmp_path / "s.json").read_text())
    for key in ("solid_fraction", "coordination", "flatness_short", "spectral_exponent",
                "diffusion_exponent", "diffusion_exponent_single", "friction_coefficient"):
        assert d["observables"][key]["value"] is None, key
        assert "shear" in d["observables"][key]["reason"], key
    assert d["observables"]["flatness"]["tau"] == []
