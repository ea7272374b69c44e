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
from harness.stats import AUTO_BLOCKS, MIN_BLOCKS

SCHEMA = SUMMARY_SCHEMA              # the model: harness.models.Summary
#: Version of the analysis (the observables and their errors); a cached summary with another
#: version is re-analysed from its trajectory (:func:`harness.compare.cached_summary`).
ANALYSIS_VERSION = 4          # 2: errors from the measured correlation time (harness.stats);
                              # 3: bursts, direct-sum spectrum, homogeneity (issue 12)
                              # 4: homogeneity flags a band only when its lowest mode persists
# The fixed analysis windows (not case settings: a new case field changes every case hash) live
# with their observables: harness.observables.spectrum.SUMMARY_TAUS, .homogeneity.SUMMARY_WINDOW.
ERRORS = {"method": AUTO_BLOCKS, "n_blocks": None, "min_blocks": MIN_BLOCKS,
          "interval": "value +- t_{0.975, n_blocks-1} * stderr (ci95)",
          "blocks": "per estimate: its influence series over frames (or fine blocks of window "
                    "origins), tau_int from it; n_blocks independent blocks of block_strain = "
                    "max(2 tau_int, 2 x longest window); the analysis setting n_blocks is the "
                    "fewest window origins a window needs"}
UNITS = {"length": "mean diameter D", "time": "shear strain", "velocity": "gdot D"}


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
    """The ``analysis``, ``observables``, ``curves`` and ``notes`` of a summary: each observable
    configured from ``settings`` (:meth:`from_settings`), computed, and its
    :meth:`summary_part` merged (harness.observables._base).

    ``timings``: a dict that receives the wall time of each stage [s] (benchmarks)."""
    from harness.observables import (Homogeneity, NonAffineDisplacement, PackingStructure,
                                     PairDispersion, SingleParticleDispersion, SteadyState,
                                     StressRatio, SummaryPart, TracerVelocities, VelocitySpectrum)

    a = settings or AnalysisSettings()
    clock = _Clock(timings)
    steady = SteadyState.from_settings(a).compute(traj)
    clock.lap("steady_state")
    structure = PackingStructure.from_settings(a, steady).compute(traj)
    stress = StressRatio.from_settings(a, steady).compute(traj)
    clock.lap("structure_and_stress")
    na = NonAffineDisplacement.from_settings(a, steady).compute(traj)
    clock.lap("nonaffine_displacement")
    tracers = TracerVelocities.from_settings(a, nonaffine=na).compute(traj)
    clock.lap("tracer_velocities")
    pairs = PairDispersion.from_settings(a, nonaffine=na, bursts=tracers.bursts).compute(traj)
    clock.lap("pair_dispersion")
    single = SingleParticleDispersion.from_settings(a, nonaffine=na, tracers=tracers).compute(traj)
    clock.lap("single_dispersion")
    spectrum = VelocitySpectrum.from_settings(a, steady, nonaffine=na).compute(traj)
    clock.lap("spectrum")
    homog = Homogeneity.from_settings(a, nonaffine=na).compute(traj)
    clock.lap("homogeneity")
    # in this order the notes are steady state, tracers, pairs, homogeneity
    part = SummaryPart.merge([o.summary_part() for o in (steady, structure, stress, tracers,
                                                         spectrum, pairs, single, homog, na)])
    # listed last, as it always was (harness analyse prints the observables in this order)
    part.observables["flatness_step"] = part.observables.pop("flatness_step")
    part.curves.update(na.figure_curves(traj, tracers.window_frames(a.flatness_short_tau)))
    clock.lap("figure_data")
    analysis = {"version": ANALYSIS_VERSION, "units": dict(UNITS),
                "mean_diameter": na.mean_diameter, **part.analysis,
                "errors": {**ERRORS, "n_blocks": a.n_blocks},
                "settings": a.model_dump(mode="json")}
    rec = na.reconstruction(traj)
    if rec is not None:
        analysis["nonaffine_reconstruction"] = rec
        clock.lap("reconstruction_error")
    return {**part.to_dict(), "analysis": analysis}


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
