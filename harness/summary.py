"""``summary.json``: one engine run reduced to the observables, from ``trajectory.h5`` alone.

Layout (docs/architecture.md §4.4; every scalar is ``{"value", "stderr", ...}`` or, when it cannot be
computed, ``{"value": null, "stderr": null, "reason": "..."}``; no NaN anywhere)::

    {"schema": "harness.summary/1", "case", "engine", "engine_version", "n_particles", "steps",
     "strain", "wall_time_s", "ns_per_particle_step",
     "analysis": {"units", "mean_diameter", "steady_state": {method, start_strain, ...},
                  "errors": {method, n_blocks, interval}, "nonaffine_source", "settings", ...},
     "observables": {
        "solid_fraction", "coordination", "coordination_nonrattler", "rattler_fraction",
        "friction_coefficient":        {value, stderr, error_method, n_blocks, dof,
                                        block_strain, ci95, n_samples},
        "flatness":                    {tau: [..] (one step to tau_max), x: [..], y: [..],
                                        x_stderr, y_stderr, source: ['bursts'|'step'|'frames'], ...},
        "flatness_short", "flatness_long", "flatness_step":
                                       {value (F of v_y), stderr, tau, x, y, x_stderr, y_stderr,
                                        mean, mean_stderr, source, ...},
        "spectral_exponent":           {value, stderr, k_min, k_max, components: {...},
                                        without_lowest_mode, variants: {step | tau=..: {...}}},
        "homogeneity":                 {value, stderr, flagged, flagged_strain_ranges,
                                        threshold, per_window: [..]},
        "diffusion_exponent",
        "diffusion_exponent_single":   {value, stderr, tau_min, tau_max, x: {..}, y: {..},
                                        per_decade: [{tau_min, tau_max, value, stderr | reason}]}},
     "curves": {"contact_number_histogram", "spectrum", "homogeneity",
                "pair_dispersion", "single_dispersion": {tau, x, y, x_stderr, y_stderr, source,
                        local_slope: {tau, slope, stderr}},
                "pdf": {"short", "long"}  (at analysis.pdf_taus),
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
from harness.models import SUMMARY_SCHEMA, checked
from harness.stats import AUTO_BLOCKS, MIN_BLOCKS, Estimate

SCHEMA = SUMMARY_SCHEMA              # the model: harness.models.Summary
#: Version of the analysis (the observables and their errors); a cached summary with another
#: version is re-analysed from its trajectory (:func:`harness.compare.cached_summary`).
ANALYSIS_VERSION = 3          # 2: errors from the measured correlation time (harness.stats);
                              # 3: bursts, direct-sum spectrum, homogeneity (issue 12)
# fixed analysis windows (not case settings: a new case field changes every case hash):
SPECTRUM_TAUS = (1e-3, 1e-1)        # tracer windows of the spectrum [strain] (paper Fig. 4: any tau)
HOMOGENEITY_WINDOW = 0.5            # strain per window of the homogeneity check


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
    from harness.observables.homogeneity import Homogeneity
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
                               extra_taus=(a.flatness_short_tau, a.flatness_long_tau, *a.pdf_taus),
                               n_blocks=nb, nonaffine=na).compute(traj)
    clock.lap("tracer_velocities")
    notes += [f"tracer velocities: {n}" for n in tracers.notes]
    bursts = tracers.bursts
    fit_lo = a.diffusion_tau_min if a.diffusion_tau_min is not None else a.tau_min
    fit_hi = a.diffusion_tau_max if a.diffusion_tau_max is not None else a.tau_max
    pairs = PairDispersion(a.tau_min, a.tau_max, a.n_tau, fit_lo, fit_hi, nb,
                           nonaffine=na, bursts=bursts).compute(traj)
    clock.lap("pair_dispersion")
    notes += [f"pair dispersion: {n}" for n in pairs.notes]
    single = SingleParticleDispersion(a.tau_min, a.tau_max, a.n_tau, fit_lo, fit_hi, nb,
                                      nonaffine=na, tracers=tracers).compute(traj)
    clock.lap("single_dispersion")
    spectrum = VelocitySpectrum(k_min=a.spectrum_k_min, k_max=a.spectrum_k_max,
                                taus=getattr(a, "spectrum_taus", SPECTRUM_TAUS), n_blocks=nb,
                                steady=steady, nonaffine=na).compute(traj)
    clock.lap("spectrum")
    homog = Homogeneity(window=getattr(a, "homogeneity_window", HOMOGENEITY_WINDOW),
                        nonaffine=na).compute(traj)
    clock.lap("homogeneity")
    if homog.flagged_ranges:
        notes.append("homogeneity: the mean non-affine velocity profile u_x(y) is localized "
                     "(index above the homogeneous-flow threshold) over strain "
                     + ", ".join(f"{lo:.3g}-{hi:.3g}" for lo, hi in homog.flagged_ranges))

    fl = tracers.flatness
    fse = tracers.flatness_stderr
    flatness = {"tau": tracers.tau, "x": fl["x"], "y": fl["y"], "x_stderr": fse["x"],
                "y_stderr": fse["y"], "mean": fl["mean"], "mean_stderr": fse["mean"],
                "source": [str(x) for x in tracers.source],
                "n_origins": tracers.n_origins, "block_strain": tracers.block_strain,
                "error_method": AUTO_BLOCKS, "n_blocks": tracers.n_independent_blocks,
                "tau_int_strain": tracers.tau_int_strain}
    if tracers.reason:
        flatness["reason"] = tracers.reason
    spec_beta = spectrum.beta.to_dict()
    spec_beta.setdefault("k_min", spectrum.beta.extra.get("k_min"))
    spec_beta.setdefault("k_max", a.spectrum_k_max)
    spec_beta["components"] = {k: _short(v) for k, v in spectrum.betas.items()}
    spec_beta["definition"] = ("one-step fluctuating velocities, 1D sections along the flow, x and "
                               "y spectra averaged, fit [D/L, k_max] with the lowest mode (the "
                               "paper's Fig. 4); direct Fourier sum over the discs, sampling "
                               "leakage removed")
    spec_beta["window_modes"] = list(spectrum.window_modes)
    spec_beta["n_frames"] = spectrum.n_frames
    # every field (one step, tracer windows) with and without the lowest mode
    variants = {}
    for lab, per in spectrum.variants.items():
        variants[lab] = {var: {k: _short(v) for k, v in d.items()} for var, d in per.items()}
    for lab, why in spectrum.field_reasons.items():
        variants.setdefault(lab, {})["reason"] = why
    spec_beta["variants"] = variants
    wl = spectrum.variants.get("step", {}).get("without_lowest_mode", {})
    if "along" in wl:
        spec_beta["without_lowest_mode"] = _short(wl["along"])

    def alpha_dict(disp) -> dict:
        d = disp.alpha.to_dict()
        d.setdefault("tau_min", disp.fit_range[0])
        d.setdefault("tau_max", disp.fit_range[1])
        d["x"] = _short(disp.alpha_x)
        d["y"] = _short(disp.alpha_y)
        d["per_decade"] = disp.alpha_per_decade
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
        "homogeneity": homog.to_dict(),
    }
    # the first point of the flatness curve: one time step (bursts' first lag, else the stored
    # one-step velocities)
    step = _est_dict(tracers.flatness_at(None))
    step["window"] = "one time step"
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
        if i is None or not np.all(np.isfinite(tracers.pdf[i])):
            why = (tracers.flatness_at(tau).reason if i is None else
                   "not computed: no histogram of the one-step window without bursts")
            return {"reason": why, "tau": tau}
        return {"tau": float(tracers.tau[i]), "v_over_rms": tracers.pdf_centers,
                "x": tracers.pdf[i, :, 0], "y": tracers.pdf[i, :, 1],
                "v_rms": tracers.v_rms[i], "flatness_y": float(tracers.flatness["y"][i]),
                "flatness_y_stderr": float(tracers.flatness_stderr["y"][i])}

    def disp_curve(disp) -> dict:
        return {"tau": disp.tau, "x": disp.lam[:, 0], "y": disp.lam[:, 1],
                "x_stderr": disp.lam_stderr[:, 0], "y_stderr": disp.lam_stderr[:, 1],
                "n_origins": disp.n_origins, "unit": "D", "source": [str(x) for x in disp.source],
                "local_slope": disp.local_slope}

    curves = {
        "contact_number_histogram": {"n": n_hist, "fraction": p_hist},
        "spectrum": {"k_along": spectrum.k_along, "k_across": spectrum.k_across, **E,
                     "unit_k": "1/D", "unit_E": "(gdot D)^2 D",
                     "fields": {lab: {"k_along": f["k_along"], "k_across": f["k_across"],
                                      "along": f["E"].get("along"), "across": f["E"].get("across"),
                                      "tau": f["tau"], "n_frames": f["n_frames"]}
                                for lab, f in spectrum.spectra.items() if lab != "step"}},
        "homogeneity": homog.curve(),
        "pair_dispersion": {**disp_curve(pairs), "mean_pairs_per_origin": pairs.n_pairs},
        "single_dispersion": disp_curve(single),
        "pdf": {"short": pdf_at(a.pdf_taus[0]), "long": pdf_at(a.pdf_taus[1])},
    }
    from harness.observables import figure_data

    short_i = tracers.index_of(a.flatness_short_tau)
    short_lag = max(1, int(round(tracers.lags[short_i]))) if short_i is not None else 1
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
    """Write ``summary`` atomically (sorted keys; NaN refused), once it validates as
    :class:`harness.models.Summary` (written as it is: the model changes no byte)."""
    write_json_atomic(path, checked(_clean(summary), "summary", path))
