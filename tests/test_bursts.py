"""Bursts: the non-affine displacement at log-spaced steps after sparse shear frames.

They come from the same steps the run takes anyway (more compiled calls, same dynamics) and hold
exactly ``s(origin + m) - s(origin)`` (to float32 rounding)."""
from __future__ import annotations

import numpy as np
import pytest

from harness.caseio import parse_case
from harness.engines.initial import ensure_initial_state
from harness.engines.reference import run_reference
from harness.run_plan import burst_lags, make_plan
from harness.trajectory import Trajectory

CASE = """\
name: bursts_small
tier: ci
engines: [reference]
packing: {kind: generated, n_particles: 150, diameter: {d_min: 1.0, d_max: 3.0}, seed: 9}
material: {density: 1.0, young: 1.0e4, poisson: 0.5, friction_coefficient: 0.5}
protocol:
  pressure: 10.0
  preparation: {strain_rate_max: 0.05}
  compaction: {steps: 200, strain_rate_max: 0.02, damping: 0.1}
  shear: {shear_rate: 0.05, strain: 0.02, strain_rate_max: 0.02}
numerics:
  dt_factor: 0.1
  output: {frame_steps: FRAMES, contacts_every: 2, bursts_every: BURSTS}
"""


def _case(frames: int, bursts: int):
    return parse_case(CASE.replace("FRAMES", str(frames)).replace("BURSTS", str(bursts)), "bursts_small.yaml")


def test_burst_lags_are_log_spaced_below_one_frame():
    lags = burst_lags(2778)
    assert lags[:6] == (1, 2, 3, 4, 6, 10) and lags[-1] < 2778
    assert np.max(np.diff(np.log10(lags))) <= 0.5  # no gap wider than half a decade
    assert burst_lags(1) == ()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("bursts")
    with_b = _case(60, 2)
    init = ensure_initial_state(with_b, out / "init")
    plan = make_plan(with_b.case, with_b.hash)
    assert plan.burst_lags and plan.burst_origins
    a = run_reference(with_b, plan, init, out / "with")
    fine = _case(1, 0)
    b = run_reference(fine, make_plan(fine.case, fine.hash), init, out / "fine")
    return plan, a.trajectory, b.trajectory


def test_bursts_leave_the_dynamics_bitwise_unchanged_and_hold_the_increments(runs):
    plan, with_path, fine_path = runs
    with Trajectory(with_path) as a, Trajectory(fine_path) as b:
        assert a.has_bursts and not b.has_bursts
        assert list(a.burst_lags) == list(plan.burst_lags)
        steps_b = {int(s): k for k, s in enumerate(b.step)}
        for k, s in enumerate(a.step):   # every frame of the burst run, bitwise in the fine run
            kb = steps_b[int(s)]
            assert np.array_equal(a.position(k), b.position(kb))
            assert np.array_equal(a.nonaffine_displacement(k), b.nonaffine_displacement(kb))
        origins = a.burst_origin_step
        assert origins.size == len(plan.burst_origins)
        for i, o in enumerate(origins):
            inc = a.burst_increment(i)
            s0 = b.nonaffine_displacement(steps_b[int(o)])
            for j, m in enumerate(a.burst_lags):
                want = b.nonaffine_displacement(steps_b[int(o + m)]) - s0
                np.testing.assert_allclose(inc[j], want, rtol=1e-6, atol=1e-7 * np.abs(want).max())


# --------------------------------------------------------------------- analysis of the bursts
def _laplace_steps_file(path, n=800, frames=161, steps_per_frame=10, b=0.01, seed=3):
    """i.i.d. Laplace non-affine steps (scale ``b`` D per step), stored s, bursts after every frame.

    Over m steps F = 3/m and <d^2> = 2 b^2 m per component, for bursts and frames alike."""
    from harness.trajectory import ContactFrame, TrajectoryWriter

    rng = np.random.default_rng(seed)
    radius = np.full(n, 0.5)                     # D = 1
    interval = 0.01                              # strain per frame, gdot = 1
    dt = interval / steps_per_frame
    lags = (1, 2, 3, 4, 6)
    pairs = np.stack([np.arange(0, n - 1, 2), np.arange(1, n, 2)], axis=1).astype(np.int32)
    cf = ContactFrame(pairs, np.zeros_like(pairs), np.zeros(pairs.shape), np.zeros(pairs.shape))
    w = TrajectoryWriter(path, n_particles=n, radius=radius, mass=np.ones(n), inertia=np.ones(n),
                         case_text="name: synthetic\n", case_hash="0" * 64, engine="synthetic",
                         engine_version="0", dt=dt, burst_lags=lags)
    L = np.array([[0.0, 1.0], [0.0, 0.0]])
    box = np.array([[40.0, 0.0], [0.0, 40.0]])
    s = np.zeros((n, 2))
    for k in range(frames):
        steps = b * rng.laplace(size=(steps_per_frame, n, 2))
        w.write_frame(step=k * steps_per_frame, time=k * interval, strain=k * interval, phase=2,
                      position=s, velocity=np.zeros((n, 2)), angular_velocity=np.zeros(n), box=box,
                      velocity_gradient=L, stress=-np.eye(2), nonaffine_displacement=s,
                      fluctuating_velocity=steps[0] / dt, contacts=cf)
        if k + 1 < frames:
            path_s = np.cumsum(steps, axis=0)
            w.write_burst(origin_step=k * steps_per_frame, origin_time=k * interval,
                          increments=np.stack([path_s[m - 1] for m in lags]))
            s = s + path_s[-1]
    return w.close(), lags, interval / steps_per_frame, b


def test_burst_and_frame_windows_form_one_flatness_and_dispersion_curve(tmp_path):
    from harness.observables import PairDispersion, SingleParticleDispersion, TracerVelocities

    path, lags, tau_step, b = _laplace_steps_file(tmp_path / "laplace_steps.h5")
    with Trajectory(path) as traj:
        tv = TracerVelocities(tau_max=1.0, n_tau=10, steady=0.0).compute(traj)
        pd = PairDispersion(tau_max=1.0, n_tau=10, steady=0.0, nonaffine=tv.nonaffine,
                            bursts=tv.bursts, fit_tau_min=tau_step, fit_tau_max=0.1).compute(traj)
        sd = SingleParticleDispersion(tau_max=1.0, n_tau=10, nonaffine=tv.nonaffine,
                                      tracers=tv, fit_tau_min=tau_step, fit_tau_max=0.1).compute(traj)
        # a fit up to 0.3 strain in 1.6 strain of steady state: no four independent blocks of
        # twice the longest window, so no error (the value is still there)
        long = PairDispersion(tau_max=1.0, n_tau=10, steady=0.0, nonaffine=tv.nonaffine,
                              bursts=tv.bursts, fit_tau_min=tau_step, fit_tau_max=0.3).compute(traj)
    src = list(tv.source)
    assert src[:len(lags)] == ["bursts"] * len(lags) and set(src[len(lags):]) == {"frames"}
    np.testing.assert_allclose(tv.tau[:len(lags)], np.array(lags) * tau_step)
    m = tv.tau / tau_step                        # window in steps
    n = traj_n = 800
    c_n = ((1 - 1 / n) ** 4 + (n - 1) / n ** 4) / (1 - 1 / n) ** 2
    assert abs(long.alpha.value - 0.5) < 0.02 and long.alpha.stderr is None
    assert "blocks < 4" in long.alpha.reason
    for c in ("x", "y"):
        F, se = tv.flatness[c], tv.flatness_stderr[c]
        # an error where 4 independent blocks of twice the window fit in 1.6 strain
        has_error = np.isfinite(se)
        assert has_error.sum() >= 8 and not has_error[tv.tau > 0.2 + 1e-9].any(), (c, se)
        assert np.all(np.abs(F - 3.0 / m * c_n)[has_error] < 4 * se[has_error]), (c, F, 3.0 / m)
    assert tv.flatness_at(None).extra["source"] == "bursts" and tv.flatness_at(None).extra["tau"] == tau_step
    # <d^2> = 2 b^2 m (Laplace variance), particle mean removed: * (1 - 1/N)
    short = tv.tau <= 0.1                        # longer windows: few independent origins
    want = 2 * b * b * m[short] * (1 - 1 / traj_n)
    np.testing.assert_allclose(tv.mean_square_displacement[short],
                               np.broadcast_to(want[:, None], (want.size, 2)), rtol=0.05)
    for disp in (pd, sd):
        assert disp.source[0] == "bursts" and disp.tau[0] == pytest.approx(tau_step)
        assert abs(disp.alpha.value - 0.5) < 3 * disp.alpha.stderr + 0.01
        sl = disp.local_slope
        ok = np.isfinite(sl["stderr"])
        assert sl["tau"].size >= 8 and ok.sum() >= 6
        assert np.all(np.abs(sl["slope"] - 0.5)[ok] < 4 * sl["stderr"][ok] + 0.02)
        rows = [r for r in disp.alpha_per_decade if r["value"] is not None]
        with_error = [r for r in rows if r["stderr"] is not None]
        assert len(with_error) >= 2
        assert all(abs(r["value"] - 0.5) < 4 * r["stderr"] + 0.02 for r in with_error)
        assert all(abs(r["value"] - 0.5) < 0.05 and "blocks < 4" in r["stderr_reason"]
                   for r in rows if r["stderr"] is None)
        assert all(r["reason"].startswith("not computed:") for r in disp.alpha_per_decade
                   if r["value"] is None)


@pytest.mark.yade
def test_yade_bursts_match_the_reference_engine(tmp_path):
    """YADE records positions and cells at the burst steps; the adapter turns them into
    ``x_k - H_k H_0^-1 x_0``. The engines step the same arithmetic, so after one step the
    increments agree to rounding, and later they differ only by the second-order term between
    that reconstruction and the reference's stored sum of dt (v - L x) (about strain x
    displacement: 1e-3 of the increment at 40 steps here)."""
    from harness.engines.yade import run_yade

    case = _case(60, 2)
    init = ensure_initial_state(case, tmp_path / "init")
    plan = make_plan(case.case, case.hash)
    ref = run_reference(case, plan, init, tmp_path / "ref")
    yade = run_yade(case, plan, init, tmp_path / "yade")
    with Trajectory(ref.trajectory) as a, Trajectory(yade.trajectory) as b:
        assert b.has_bursts and np.array_equal(a.burst_origin_step, b.burst_origin_step)
        assert np.array_equal(a.burst_lags, b.burst_lags) and "burst_time_s" in b.attrs
        for i in range(a.burst_origin_step.size):
            ia, ib = a.burst_increment(i), b.burst_increment(i)
            scale = np.abs(ia).max()
            assert np.abs(ia[0] - ib[0]).max() <= 1e-9 * np.abs(ia[0]).max()
            assert np.abs(ia - ib).max() <= 3e-3 * scale


# ----------------------------------------------------------------------------------- validation
def _shear_case(extra_analysis: str, bursts: int = 10) -> str:
    return f"""\
name: windows
tier: ci
engines: [reference]
packing: {{kind: generated, n_particles: 300, diameter: {{d_min: 1.0, d_max: 3.0}}, seed: 1}}
material: {{density: 1.0, young: 1.0e4, poisson: 0.5, friction_coefficient: 0.5}}
protocol:
  pressure: 10.0
  preparation: {{strain_rate_max: 0.05}}
  shear: {{inertial_number: 1.0e-2, strain: 2.0, strain_rate_max: 0.02}}
numerics:
  dt_factor: 0.1
  output: {{frame_strain: 0.005, bursts_every: {bursts}}}
analysis:
{extra_analysis}"""


@pytest.mark.parametrize("analysis, bursts, field, words", [
    ("  diffusion_tau_min: 1.0e-4\n  diffusion_tau_max: 0.1\n  pdf_taus: [0.01, 0.1]\n", 0,
     "diffusion_tau_min", "below the finest window"),
    ("  diffusion_tau_min: 0.5\n  diffusion_tau_max: 0.6\n", 10, "diffusion_tau_min", "holds 1 window(s)"),
    ("  pdf_taus: [1.0e-3, 0.1]\n", 0, "pdf_taus", "shorter than one frame"),
    ("  diffusion_tau_max: 0.01\n", 0, "diffusion_tau_max", "holds 2 window(s)"),
    ("  flatness_long_tau: 5.0\n", 10, "flatness_long_tau", "longer than the longest window"),
])
def test_validate_refuses_windows_the_data_cannot_support(analysis, bursts, field, words):
    from harness.caseio import CaseError

    with pytest.raises(CaseError) as exc:
        parse_case(_shear_case(analysis, bursts), "windows.yaml")
    msg = str(exc.value)
    assert field in msg and words in msg and msg.count("\n") == 0, msg


def test_validate_accepts_the_paper_window_with_bursts():
    parse_case(_shear_case("  diffusion_tau_min: 1.0e-4\n  diffusion_tau_max: 0.1\n"), "windows.yaml")


def test_resumed_run_has_the_same_bursts(tmp_path):
    """A run stopped after a burst origin and resumed from its last checkpoint writes the same
    bursts (a burst recorded after the checkpoint is dropped and redone)."""
    text = CASE.replace("FRAMES", "60").replace("BURSTS", "2").replace(
        "  dt_factor: 0.1\n", "  dt_factor: 0.1\n  checkpoint_every_s: 1.0e-9\n")
    case = parse_case(text, "bursts_small.yaml")
    init = ensure_initial_state(case, tmp_path / "init")
    plan = make_plan(case.case, case.hash)
    stop = plan.burst_origins[1] + 1     # the frame after the second burst: written, then stopped

    class Stop(Exception):
        pass

    def stop_at(sim, frame_no):
        if frame_no == stop:
            raise Stop()

    whole = run_reference(case, plan, init, tmp_path / "whole")
    with pytest.raises(Stop):
        run_reference(case, plan, init, tmp_path / "cut", on_frame=stop_at)
    resumed = run_reference(case, plan, init, tmp_path / "cut", resume=True)
    with Trajectory(whole.trajectory) as a, Trajectory(resumed.trajectory) as b:
        assert np.array_equal(a.burst_origin_step, b.burst_origin_step)
        for i in range(a.burst_origin_step.size):
            assert np.array_equal(a.burst_increment(i), b.burst_increment(i))


def test_fig6_draws_local_slopes_and_alpha_per_decade():
    from harness import report as R

    tau = [1e-5, 1e-4, 1e-3, 1e-2, 1e-1]
    lam = [t ** 0.9 for t in tau]
    curve = {"tau": tau, "x": lam, "y": lam, "x_stderr": [0.0] * 5, "y_stderr": [0.0] * 5,
             "local_slope": {"tau": [3e-5, 3e-4], "slope": [0.95, 0.9], "stderr": [0.01, 0.02]}}
    alpha = {"value": 0.9, "stderr": 0.01, "tau_min": 1e-4, "tau_max": 0.1,
             "per_decade": [{"tau_min": 1e-4, "tau_max": 1e-3, "value": 0.91, "stderr": 0.02},
                            {"tau_min": 1e-3, "tau_max": 1e-2, "value": None, "stderr": None,
                             "reason": "not computed: fewer than 3 windows"}]}
    s = {"observables": {"diffusion_exponent": alpha, "diffusion_exponent_single": alpha},
         "curves": {"pair_dispersion": curve, "single_dispersion": curve}}
    f = R.fig_dispersion({"reference": s})
    text = " ".join(f.notes)
    assert "α per decade (pairs)" in text and "0.91 ± 0.02" in text and "not computed: fewer" in text
    assert not f.missing
