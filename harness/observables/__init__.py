"""Engine-agnostic observables of a sheared packing, from ``trajectory.h5`` alone (docs/observables.md).

Both engines pass through exactly this analysis. Lengths are in mean diameters ``D``, times in
shear strain; only steady-state frames (``phase == 2`` and ``strain >=`` the steady-state start)
are analysed. Every observable follows one pattern (:mod:`harness.observables._base`): it is
configured at construction or by ``Cls.from_settings(settings, **inputs)`` from the case's
analysis settings (:class:`harness.case.Analysis`), ``compute(traj)`` returns it, results are
properties that raise :class:`NotComputedError` before ``compute`` (and never raise after it:
what cannot be computed is ``value=None`` with a ``reason``), ``to_dict()`` is its JSON as
``summary.json`` holds it, ``summary_part()`` all it adds to ``summary.json``
(:class:`SummaryPart`), and ``plot(ax)`` draws it (or a note saying why there is nothing to
draw)::

    from harness.trajectory import Trajectory
    from harness.observables import SteadyState, NonAffineDisplacement, TracerVelocities

    with Trajectory("trajectory.h5") as traj:
        steady = SteadyState(steady_state_strain=0.5).compute(traj)
        ds = NonAffineDisplacement(steady=steady).compute(traj)
        tv = TracerVelocities(tau_max=1.0, n_tau=20, nonaffine=ds).compute(traj)
        print(tv.tau, tv.flatness["y"], tv.to_dict()["flatness_long"])

=================================  ==========================================================
:class:`SteadyState`               steady-state frames (case value or MSER-5 detection)
:class:`PackingStructure`          solid fraction, Z, Z_m (rattlers removed), P(n)
:class:`StressRatio`               sigma_xy/(-sigma_yy)
:class:`NonAffineDisplacement`     ds_i(t) (stored per-step sum, or from frames through flips)
:class:`TracerVelocities`          v(t, t+tau) pdfs and flatness F(tau), one step to tau_max
:class:`BurstWindows`              moments of the bursts (windows below one frame)
:class:`StepFlatness`              flatness of the one-step window (files without bursts)
:class:`VelocitySpectrum`          E(k) along/across the flow and beta
:class:`PairDispersion`            lambda(tau) of pairs in contact, alpha, local slopes
:class:`SingleParticleDispersion`  lambda(tau) of single particles, alpha, local slopes
:class:`Homogeneity`               mean u_x(y) profiles per strain window, localization index
=================================  ==========================================================

:func:`reconstruction_error` measures the frame reconstruction of ``ds`` against the stored
per-step sum (command line: ``python -m harness.observables reconstruction-error TRAJ``);
:func:`unflip_cells` restores continuous cells. Errors: :mod:`harness.stats`. Synthetic
trajectories with known answers: :mod:`harness.observables.synthetic`.
"""
from harness.observables._base import NotComputedError, Observable, SummaryPart
from harness.observables.bursts import BurstWindows
from harness.observables.diffusion import PairDispersion, SingleParticleDispersion
from harness.observables.frames import SteadyState, mean_diameter, unflip_cells
from harness.observables.homogeneity import Homogeneity
from harness.observables.nonaffine import (NonAffineDisplacement, affine_maps, frame_increments,
                                           reconstruction_error)
from harness.observables.spectrum import VelocitySpectrum, fourier_window
from harness.observables.step_flatness import StepFlatness
from harness.observables.structure import PackingStructure, StressRatio, remove_rattlers
from harness.observables.tracers import TracerVelocities

#: every observable class, in the order the summary computes them (tests/test_observables.py)
OBSERVABLES = (SteadyState, PackingStructure, StressRatio, NonAffineDisplacement, BurstWindows,
               StepFlatness, TracerVelocities, PairDispersion, SingleParticleDispersion,
               VelocitySpectrum, Homogeneity)

__all__ = [
    "NotComputedError", "Observable", "SummaryPart", "OBSERVABLES",
    "SteadyState", "PackingStructure", "StressRatio", "NonAffineDisplacement", "BurstWindows",
    "StepFlatness", "TracerVelocities", "PairDispersion", "SingleParticleDispersion",
    "VelocitySpectrum", "Homogeneity",
    "reconstruction_error", "unflip_cells", "mean_diameter", "affine_maps", "frame_increments",
    "fourier_window", "remove_rattlers",
]
