"""``summary.json``: one engine run reduced to the observables, from ``trajectory.h5`` alone.

Layout (DESIGN 4, extended; every scalar is ``{"value", "stderr", ...}`` or, when it cannot be
computed, ``{"value": null, "stderr": null, "reason": "..."}``; no NaN anywhere)::

    {"schema": "harness.summary/1", "case", "engine", "engine_version", "n_particles", "steps",
     "strain", "wall_time_s", "ns_per_particle_step",
     "analysis": {"units", "mean_diameter", "steady_state": {method, start_strain, ...},
                  "errors": {method, n_blocks, interval}, "nonaffine_source", "settings", ...},
     "observables": {
        "solid_fraction", "coordination", "coordination_nonrattler", "rattler_fraction",
        "friction_coefficient":        {value, stderr, error_method, n_blocks, dof,
                                        block_strain, ci95, n_samples},
        "flatness":                    {tau: [..], x: [..], y: [..], x_stderr, y_stderr, ...},
        "flatness_short", "flatness_long": {value, stderr, tau, x, y, ...},
        "spectral_exponent":           {value, stderr, k_min, k_max, components: {...}},
        "diffusion_exponent",
        "diffusion_exponent_single":   {value, stderr, tau_min, tau_max, x: {..}, y: {..}}},
     "curves": {"contact_number_histogram", "spectrum", "pair_dispersion",
                "single_dispersion", "pdf": {"short", "long"},
                "snapshot", "particle_path"  (report Figs. 1 and 5: harness.observables.figure_data)},
     "notes": [..]}
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from harness.atomic import write_json_atomic
from harness.case import Analysis as AnalysisSettings
from harness.observables.step_flatness import StepFlatness
from harness.stats import AUTO_BLOCKS, MIN_BLOCKS, Estimate

SCHEMA = "harness.summary/1"
#: Version of the analysis (the observables and their errors); a cached summary with another
#: version is re-analysed from its trajectory (:func:`harness.compare.cached_summary`).
ANALYSIS_VERSION = 2          # 2: errors from the measured correlation time (harness.stats)


def _clean(obj: Any) -> Any:
    """JSON-ready copy: numpy to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _est_dict(est: Estimate) -> dict:
    return est.to_dict()


def _short(est: Estimate) -> dict:
    d = {"value": est.value, "stderr": est.stderr}
    if est.value is None:
        d["reason"] = est.reason
    return d


class _Clock:
    def __init__(self, timings: Optional[dict]):
        self.timings = timings
        self.t = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        if self.timings is not None:
            self.timings[name] = self.timings.get(name, 0.0) + now - self.t
        self.t = now


def analyse_trajectory(traj, settings: Optional[AnalysisSettings] = None,
                       timings: Optional[dict] = None) -> dict:
    """The ``analysis``, ``observables``, ``curves`` and ``notes`` of a summary.

    ``timings``: a dict that receives the wall time of each stage [s] (benchmarks)."""
    from harness.observables import (NonAffineDisplacement, PackingStructure, PairDispersion,
                                     SingleParticleDispersion, SteadyState, StressRatio,
                                     TracerVelocities, VelocitySpectrum, reconstruction_error)
    from harness.observables.frames import mean_diameter

    a = settings or AnalysisSettings()
    nb = a.n_blocks
    notes: list[str] = []
    clock = _Clock(timings)
    steady = SteadyState(a.steady_state_strain).compute(traj)
    clock.lap("steady_state")
    if steady.reason:
        notes.append(f"steady state: {steady.reason}")
    elif steady.detail.get("at_limit"):
        notes.append("steady state: MSER minimum at the largest truncation allowed (half the shear "
                     "frames); the run may not have reached a steady state")
    structure = PackingStructure(nb, steady).compute(traj)
    stress = StressRatio(nb, steady).compute(traj)
    clock.lap("structure_and_stress")
    na = NonAffineDisplacement("auto", steady).compute(traj)
    clock.lap("nonaffine_displacement")
    tracers = TracerVelocities(a.tau_min, a.tau_max, a.n_tau,
                               extra_taus=(a.flatness_short_tau, a.flatness_long_tau),
                               n_blocks=nb, nonaffine=na).compute(traj)
    clock.lap("tracer_velocities")
    notes += [f"tracer velocities: {n}" for n in tracers.notes]
    step_flat = StepFlatness(nb, steady).compute(traj)
    clock.lap("step_flatness")
    fit_lo = a.diffusion_tau_min if a.diffusion_tau_min is not None else a.tau_min
    fit_hi = a.diffusion_tau_max if a.diffusion_tau_max is not None else a.tau_max
    pairs = PairDispersion(a.tau_min, a.tau_max, a.n_tau, fit_lo, fit_hi, nb,
                           nonaffine=na).compute(traj)
    clock.lap("pair_dispersion")
    notes += [f"pair dispersion: {n}" for n in pairs.notes]
    single = SingleParticleDispersion(a.tau_min, a.tau_max, a.n_tau, fit_lo, fit_hi, nb,
                                      nonaffine=na, tracers=tracers).compute(traj)
    clock.lap("single_dispersion")
    spectrum = VelocitySpectrum(a.spectrum_grid, a.spectrum_k_min, a.spectrum_k_max,
                                n_blocks=nb, steady=steady).compute(traj)
    clock.lap("spectrum")

    fl = tracers.flatness
    fse = tracers.flatness_stderr
    flatness = {"tau": tracers.tau, "x": fl["x"], "y": fl["y"], "x_stderr": fse["x"],
                "y_stderr": fse["y"], "mean": fl["mean"], "mean_stderr": fse["mean"],
                "n_origins": tracers.n_origins, "block_strain": tracers.block_strain,
                "error_method": AUTO_BLOCKS, "n_blocks": tracers.n_independent_blocks,
                "tau_int_strain": tracers.tau_int_strain}
    if tracers.reason:
        flatness["reason"] = tracers.reason
    spec_beta = spectrum.beta.to_dict()
    spec_beta.setdefault("k_min", spectrum.beta.extra.get("k_min"))
    spec_beta.setdefault("k_max", a.spectrum_k_max)
    spec_beta["components"] = {k: _short(v) for k, v in spectrum.betas.items()}
    spec_beta["grid_shape"] = list(spectrum.grid_shape)
    spec_beta["n_frames"] = spectrum.n_frames

    def alpha_dict(disp) -> dict:
        d = disp.alpha.to_dict()
        d.setdefault("tau_min", disp.fit_range[0])
        d.setdefault("tau_max", disp.fit_range[1])
        d["x"] = _short(disp.alpha_x)
        d["y"] = _short(disp.alpha_y)
        return d

    observables = {
        "solid_fraction": _est_dict(structure.solid_fraction),
        "coordination": _est_dict(structure.coordination),
        "coordination_nonrattler": _est_dict(structure.coordination_nonrattler),
        "rattler_fraction": _est_dict(structure.rattler_fraction),
        "friction_coefficient": _est_dict(stress.friction_coefficient),
        "flatness": flatness,
        "flatness_short": _est_dict(tracers.flatness_at(a.flatness_short_tau)),
        "flatness_long": _est_dict(tracers.flatness_at(a.flatness_long_tau)),
        "spectral_exponent": spec_beta,
        "diffusion_exponent": alpha_dict(pairs),
        "diffusion_exponent_single": alpha_dict(single),
    }
    step = _est_dict(step_flat.flatness)
    step.update({"tau": step_flat.tau, "x": step_flat.flatness_x.value, "y": step_flat.flatness_y.value,
                 "x_stderr": step_flat.flatness_x.stderr, "y_stderr": step_flat.flatness_y.stderr,
                 "source": step_flat.source, "window": "one time step"})
    observables["flatness_step"] = step
    if a.flatness_short_tau is None:
        # the paper's finest resolution is one time step (tau = 1e-7): so is ours by default
        observables["flatness_short"] = dict(step)
    for key in ("flatness_short", "flatness_long"):
        observables[key].setdefault("tau", None)

    n_hist, p_hist = structure.contact_histogram
    E = spectrum.E

    def pdf_at(tau: Optional[float]) -> Optional[dict]:
        i = tracers.index_of(tau)
        if i is None:
            return {"reason": f"window {tau} not available", "tau": tau}
        return {"tau": float(tracers.tau[i]), "v_over_rms": tracers.pdf_centers,
                "x": tracers.pdf[i, :, 0], "y": tracers.pdf[i, :, 1],
                "v_rms": tracers.v_rms[i], "flatness_y": float(tracers.flatness["y"][i]),
                "flatness_y_stderr": float(tracers.flatness_stderr["y"][i])}

    def disp_curve(disp) -> dict:
        return {"tau": disp.tau, "x": disp.lam[:, 0], "y": disp.lam[:, 1],
                "x_stderr": disp.lam_stderr[:, 0], "y_stderr": disp.lam_stderr[:, 1],
                "n_origins": disp.n_origins, "unit": "D"}

    curves = {
        "contact_number_histogram": {"n": n_hist, "fraction": p_hist},
        "spectrum": {"k_along": spectrum.k_along, "k_across": spectrum.k_across, **E,
                     "unit_k": "1/D", "unit_E": "(gdot D)^2 D"},
        "pair_dispersion": {**disp_curve(pairs), "mean_pairs_per_origin": pairs.n_pairs},
        "single_dispersion": disp_curve(single),
        "pdf": {"short": pdf_at(a.flatness_short_tau), "long": pdf_at(a.flatness_long_tau)},
    }
    from harness.observables import figure_data

    short_i = tracers.index_of(a.flatness_short_tau)
    short_lag = int(tracers.lags[short_i]) if short_i is not None else 1
    curves["snapshot"] = figure_data.snapshot(traj, na, window_frames=short_lag)
    curves["particle_path"] = figure_data.particle_path(traj, na)
    clock.lap("figure_data")
    if spectrum.reason:
        curves["spectrum"]["reason"] = spectrum.reason
    if pairs.reason:
        curves["pair_dispersion"]["reason"] = pairs.reason
    analysis = {
        "version": ANALYSIS_VERSION,
        "units": {"length": "mean diameter D", "time": "shear strain",
                  "velocity": "gdot D"},
        "mean_diameter": mean_diameter(traj),
        "steady_state": steady.to_dict(traj),
        "errors": {"method": AUTO_BLOCKS, "n_blocks": nb, "min_blocks": MIN_BLOCKS,
                   "interval": "value +- t_{0.975, n_blocks-1} * stderr (ci95)",
                   "blocks": "per estimate: its influence series over frames (or fine blocks "
                             "of window origins), tau_int from it; n_blocks independent blocks "
                             "of block_strain = max(2 tau_int, 2 x longest window); the "
                             "analysis setting n_blocks is the fewest window origins a window "
                             "needs"},
        "nonaffine_source": na.source_used,
        "spectrum_source": spectrum.source_used,
        "settings": a.model_dump(mode="json"),
    }
    if traj.has("nonaffine_displacement") and steady.n_frames >= 2:
        rec = reconstruction_error(traj, steady.frames)
        rec.pop("rms_error_per_interval", None)
        analysis["nonaffine_reconstruction"] = rec
        clock.lap("reconstruction_error")
    return {"analysis": analysis, "observables": observables, "curves": curves, "notes": notes}


def build_summary(traj_path: Union[str, Path], loaded, info) -> dict:
    """The summary of one engine run (see the module docstring); JSON-ready, no NaN."""
    from harness.trajectory import Trajectory

    with Trajectory(traj_path) as traj:
        body = analyse_trajectory(traj, loaded.case.analysis)
        if traj.case_hash != loaded.hash:
            body["notes"].append(f"trajectory case_hash {traj.case_hash[:12]} differs from the "
                                 f"case's {loaded.hash[:12]}")
    out = {
        "schema": SCHEMA,
        "case": loaded.case.name,
        "engine": info.engine,
        "engine_version": info.engine_version,
        "n_particles": int(info.n_particles),
        "steps": int(info.steps),
        "strain": float(info.strain),
        "wall_time_s": float(info.wall_time_s),
        "ns_per_particle_step": float(info.ns_per_particle_step),
        "trajectory": str(traj_path),
        **body,
    }
    return _clean(out)


def write_summary(path: Union[str, Path], summary: dict) -> None:
    """Write ``summary`` atomically (sorted keys; NaN refused)."""
    write_json_atomic(path, _clean(summary))
