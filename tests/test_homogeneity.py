"""The homogeneity check on synthetic sheared trajectories: an imposed band is flagged, a
homogeneous flow is not, and a run too short for one window says why."""
from __future__ import annotations

import numpy as np
import pytest

from harness.observables import Homogeneity, NonAffineDisplacement
from harness.observables.homogeneity import profile_modes, rayleigh_p, threshold
from harness.observables.synthetic import jittered_packing, write_synthetic
from harness.trajectory import Trajectory

N, FRAMES, INTERVAL = 800, 101, 0.02            # strain 2: four windows of 0.5


def _file(tmp_path, band_amplitude, seed=1, frames=FRAMES, band_from=0.0):
    """Random-walk non-affine increments (0.05 D per frame, rms) plus, from strain
    ``band_from``, a mean profile u_x(y) = A sin(2 pi y / height) (gdot D), the lowest mode."""
    rng = np.random.default_rng(seed)
    radius, s0, l0, h0 = jittered_packing(rng, N)

    def band(k, x, cell):
        out = np.zeros_like(x)
        if k * INTERVAL >= band_from - 1e-12:
            y = (x @ np.linalg.inv(cell).T)[:, 1]
            out[:, 0] = band_amplitude * np.sin(2 * np.pi * y) * INTERVAL
        return out

    return write_synthetic(tmp_path / f"band_{band_amplitude}_{band_from}.h5", radius=radius, s0=s0,
                           l0=l0, h0=h0, n_frames=frames, interval=INTERVAL, tilt0=0.1,
                           increments=lambda k: 0.05 * rng.normal(size=(N, 2)),
                           increments_at=band)


def test_threshold_is_the_null_quantile():
    """Monte Carlo of the null: heights independent of the velocities."""
    rng = np.random.default_rng(0)
    m = 8
    idx = []
    for _ in range(4000):
        a = np.abs(profile_modes(rng.uniform(size=300), rng.normal(size=300), m)) ** 2
        idx.append(a[0] / a.sum())
    idx = np.asarray(idx)
    t = threshold(m, 1, alpha=0.05)
    assert np.mean(idx > t) == pytest.approx(0.05, abs=0.012)
    assert np.mean(idx) == pytest.approx(1 / m, abs=0.01)


def test_band_is_flagged_and_homogeneous_flow_is_not(tmp_path):
    with Trajectory(_file(tmp_path, 0.0)) as traj:
        hom = Homogeneity(nonaffine=NonAffineDisplacement(steady=0.0)).compute(traj)
    with Trajectory(_file(tmp_path, 0.3, band_from=1.0)) as traj:
        band = Homogeneity(nonaffine=NonAffineDisplacement(steady=0.0)).compute(traj)
    print("homogeneous index", np.round(hom.index, 3), "threshold", round(hom.threshold, 3))
    print("band index", np.round(band.index, 3), "ranges", band.flagged_ranges,
          "amplitude", np.round(band.amplitude, 3))
    assert hom.windows.shape == (4, 2) and not np.any(hom.flagged)
    assert hom.to_dict()["flagged"] is False and hom.flagged_ranges == []
    # the band starts at strain 1: windows [1, 1.5] and [1.5, 2] flagged, merged into one range
    assert band.flagged.tolist() == [False, False, True, True]
    assert band.energetic.tolist() == [False, False, True, True]
    assert np.all(band.phase_coherence[2:] > 0.9) and np.all(band.phase_p[2:] < 0.01 / 4)
    assert not np.any(hom.persistent & hom.energetic)
    assert band.flagged_ranges == [[pytest.approx(1.0), pytest.approx(2.0)]]
    assert band.amplitude[2:] == pytest.approx(0.3, abs=0.1)       # 2|a_1| noise ~0.025
    # the profile u_x(y) shows the band: + in the lower half, - in the upper
    py = band.profiles_y[3, :, 0]
    assert py[:8].mean() > 0.1 and py[8:].mean() < -0.1
    loc = band.localization
    assert loc.value == pytest.approx(np.mean(band.index)) and loc.stderr > 0
    d = band.to_dict()
    assert d["flagged"] is True and len(d["per_window"]) == 4


def test_rayleigh_p_is_the_null_law():
    """Monte Carlo of R for 10 uniform phases: P(R >= r) against rayleigh_p."""
    rng = np.random.default_rng(3)
    r = np.abs(np.mean(np.exp(1j * rng.uniform(0, 2 * np.pi, size=(20000, 10))), axis=1))
    for q in (0.3, 0.5, 0.7):
        assert np.mean(r >= q) == pytest.approx(rayleigh_p(10, q), abs=0.01)


def test_a_box_scale_mode_that_wanders_is_not_a_band(tmp_path):
    """A strong lowest mode u_x(y) = A sin(2 pi y + phi) whose phase jumps to a new random
    value every 0.1 strain: the index is far above the threshold (energetic), but the phase
    test over the parts of each window finds no persistence, so nothing is flagged and a
    note says why; the same mode with a fixed phase is flagged."""
    def run(jumps: bool):
        rng = np.random.default_rng(7)
        radius, s0, l0, h0 = jittered_packing(rng, N)
        phase = rng.uniform(0, 2 * np.pi, size=FRAMES)

        def mode(k, x, cell):
            y = (x @ np.linalg.inv(cell).T)[:, 1]
            ph = phase[k // 5] if jumps else 0.0
            out = np.zeros_like(x)
            out[:, 0] = 1.0 * np.sin(2 * np.pi * y + ph) * INTERVAL
            return out

        path = write_synthetic(tmp_path / f"mode_{jumps}.h5", radius=radius, s0=s0, l0=l0,
                               h0=h0, n_frames=FRAMES, interval=INTERVAL, tilt0=0.1,
                               increments=lambda k: 0.05 * rng.normal(size=(N, 2)),
                               increments_at=mode)
        with Trajectory(path) as traj:
            return Homogeneity(nonaffine=NonAffineDisplacement(steady=0.0)).compute(traj)

    moving, fixed = run(True), run(False)
    print("moving: index", np.round(moving.index, 3), "R", np.round(moving.phase_coherence, 2),
          "p", np.round(moving.phase_p, 3), "threshold", round(moving.threshold, 3))
    print("fixed: R", np.round(fixed.phase_coherence, 2), "p", fixed.phase_p)
    assert np.all(moving.energetic) and not np.any(moving.persistent)
    assert not np.any(moving.flagged) and moving.flagged_ranges == []
    notes = moving.summary_part().notes
    assert len(notes) == 1 and "wanders" in notes[0]
    d = moving.to_dict()
    assert d["flagged"] is False and all(w["energetic"] and not w["persistent"]
                                         for w in d["per_window"])
    assert all(w["n_parts"] == 10 for w in d["per_window"])
    # over the whole steady state the jumps leave no common phase either
    r_all, p_all, n_all = moving.phase_coherence_all
    assert n_all == 40 and p_all > 0.01
    assert np.all(fixed.flagged) and np.all(fixed.phase_coherence > 0.95)
    assert fixed.phase_coherence_all[1] < 1e-6
    assert [len(p) for p in fixed.part_phases] == [10, 10, 10, 10]


def test_too_short_a_run_is_not_computed(tmp_path):
    with Trajectory(_file(tmp_path, 0.0, frames=11)) as traj:
        h = Homogeneity(nonaffine=NonAffineDisplacement(steady=0.0)).compute(traj)
    d = h.to_dict()
    assert d["value"] is None and "not computed" in d["reason"] and d["flagged"] is False


def test_report_warns_about_a_localized_run(tmp_path):
    """Through the real analysis and report: a banded run gets the warning banner with its strain
    range and the profile figure; the homogeneous one gets the figure and no banner."""
    from harness.atomic import write_json_atomic
    from harness.case import Analysis
    from harness.report import write_case_report
    from harness.summary import _clean, analyse_trajectory

    pages = {}
    for name, amp in (("banded", 0.3), ("homogeneous", 0.0)):
        with Trajectory(_file(tmp_path, amp, band_from=1.0)) as traj:
            body = analyse_trajectory(traj, Analysis(steady_state_strain=0.0, tau_max=0.5, n_tau=6))
        s = _clean({"schema": "harness.summary/1", "case": name, "engine": "reference",
                    "engine_version": "test", "n_particles": N, "steps": 1000, "strain": 2.0,
                    "wall_time_s": 1.0, "ns_per_particle_step": 1.0, **body})
        assert s["observables"]["homogeneity"]["flagged"] is (amp > 0)
        write_json_atomic(tmp_path / "out" / name / "reference" / "summary.json", s)
        pages[name] = write_case_report(tmp_path / "out", name).read_text()
    assert 'id="localization-warning-1"' in pages["banded"]
    assert "strain 1–2" in pages["banded"]
    assert 'id="fig-homogeneity"' in pages["banded"] and 'id="fig-homogeneity"' in pages["homogeneous"]
    assert "localization-warning" not in pages["homogeneous"]


def test_warning_says_which_flag_a_summary_used():
    """A summary analysed before the phase test (no "flag" rule in it) was flagged by its index
    alone, and the banner says so; a current one names the phase test."""
    from harness.report import localization_warnings

    old = {"flagged": True, "flagged_strain_ranges": [[1.0, 2.0]], "threshold": 0.575}
    new = {**old, "flag": "index above the threshold and the lowest mode's phase persistent"}
    (w_old,) = localization_warnings({"reference": {"observables": {"homogeneity": old}}})
    (w_new,) = localization_warnings({"reference": {"observables": {"homogeneity": new}}})
    assert "analysed before the phase test" in w_old and "1–2" in w_old
    assert "keeps its place over the window (phase test)" in w_new
    assert localization_warnings({"reference": {"observables": {"homogeneity": {**new, "flagged": False}}}}) == []


def test_reanalysis_replaces_the_old_homogeneity_notes(tmp_path):
    """A summary of an older analysis is re-analysed from its trajectory: the analysis's notes
    (homogeneity included) are replaced, the run's own notes kept."""
    import json
    from types import SimpleNamespace

    from harness.case import Analysis
    from harness.compare import reanalyse_summary
    from harness.summary import ANALYSIS_VERSION, _clean, analyse_trajectory

    run = tmp_path / "run"
    run.mkdir()
    traj = _file(run, 0.0)
    traj.rename(run / "trajectory.h5")
    analysis = Analysis(steady_state_strain=0.0, tau_max=0.5, n_tau=6)
    with Trajectory(run / "trajectory.h5") as t:
        body = analyse_trajectory(t, analysis)
    old = _clean({"schema": "harness.summary/1", "case": "h", "engine": "reference",
                  "engine_version": "test", "n_particles": N, "steps": 1000, "strain": 2.0,
                  "wall_time_s": 1.0, "ns_per_particle_step": 1.0, **body})
    old["analysis"]["version"] = ANALYSIS_VERSION - 1
    old["notes"] = ["homogeneity: localized over strain 0-2 (an older analysis)", "run: kept"]
    (run / "summary.json").write_text(json.dumps(old))
    new = reanalyse_summary(SimpleNamespace(case=SimpleNamespace(analysis=analysis)),
                            run / "summary.json", old)
    assert new["analysis"]["version"] == ANALYSIS_VERSION
    assert "run: kept" in new["notes"]
    assert not any("an older analysis" in n for n in new["notes"])
