"""Flatness at the finest time resolution: the one-step window (the paper's tau = 10^-7).

For a window of one time step the tracer velocity ``v(t, t + dt) = ds/dt`` is the fluctuating
velocity of that step, ``v - L x``. It is stored per frame by the reference engine
(``fluctuating_velocity``); for a trajectory without it (YADE) it is the frame's absolute
half-step velocity minus ``L x`` at the frame's positions (those are one step later than the
positions the velocity belongs to: the difference, ``L v dt``, is of order ``gdot dt`` relative
to the fluctuation and negligible). The particle mean is removed per frame (the paper's
``<ds> = 0``) and ``F = <v^4>/<v^2>^2 - 3`` is pooled over particles and steady frames, per
component. Error (``errors='auto'``, the default): from the integrated autocorrelation time of
the jackknife influence series of the frames (harness.stats.auto_jackknife); ``'fixed'``: the
block jackknife over ``n_blocks`` contiguous blocks of frames. The window in strain units is
``gdot dt`` (``gdot`` the mean shear rate of the steady frames).

This is the one-step window of trajectories without bursts; where bursts exist the one-step
window is their first lag (harness.observables.bursts). Either way it is the first point of the
tracer flatness curve (:class:`harness.observables.tracers.TracerVelocities`), whose block sums
(``block_sums``, ``frame_sums``) it hands over; the summary's ``flatness_step`` is that first point.
"""
from __future__ import annotations

from typing import Any, Optional

import numpy as np

from harness.observables._base import Observable, result, settings_or_default
from harness.observables.frames import resolve_steady
from harness.observables._moments import flatness_from_sums
from harness.stats import (FINE_BLOCKS, Estimate, auto_jackknife, block_edges,
                           estimate_from_choice, estimate_from_jackknife, jackknife, merge_blocks)
from harness.trajectory import Trajectory


class StepFlatness(Observable):
    """Flatness of the one-step fluctuating velocities in steady shear.

    Parameters: ``n_blocks``, ``steady`` (a :class:`SteadyState`, computed or not; None: detect),
    ``errors`` ('auto': from the measured correlation time; 'fixed': ``n_blocks`` blocks).
    Results: ``tau`` (strain per step), ``flatness`` (Estimate of the x/y mean), ``flatness_x``,
    ``flatness_y``, ``source`` ('stored' or 'frames'), ``n_frames``, ``block_sums``,
    ``frame_sums``, ``reason``. In summary.json through :class:`TracerVelocities` (the first
    window of its curve, ``flatness_step``); ``to_dict`` gives this window alone.
    """

    def __init__(self, n_blocks: int = 8, steady: Any = None, errors: str = "auto"):
        self.n_blocks = int(n_blocks)
        self.steady = steady
        self.errors = errors        # 'auto': from the correlation time; 'fixed': n_blocks blocks

    @classmethod
    def from_settings(cls, settings: Any = None, steady: Any = None) -> "StepFlatness":
        a = settings_or_default(settings)
        return cls(a.n_blocks, a.steady_state_strain if steady is None else steady)

    def compute(self, traj: Trajectory) -> "StepFlatness":
        st = resolve_steady(self.steady, traj)
        self.steady = st
        frames = st.frames
        self._source = "stored" if traj.has("fluctuating_velocity") else "frames"
        self._n = int(frames.size)
        self._tau: Optional[float] = None
        self._sums = np.zeros((0, 5))
        self._rows = np.zeros((0, 5))
        missing = st.reason or (None if frames.size >= 2 else "fewer than 2 steady frames")
        if missing:
            self._est = self._ex = self._ey = Estimate.missing(missing)
            return self._done()
        gdot = float(np.mean(traj.velocity_gradient[frames, 0, 1]))
        self._tau = gdot * traj.dt
        rows = np.empty((frames.size, 5))
        for r, k in enumerate(frames):
            if self._source == "stored":
                v = traj.fluctuating_velocity(int(k))
            else:
                x = traj.position(int(k))
                v = traj.velocity(int(k)) - x @ traj.velocity_gradient[k].T
            v = v - v.mean(axis=0)
            v2 = v * v
            rows[r] = (v2[:, 0].sum(), v2[:, 1].sum(), (v2[:, 0] ** 2).sum(), (v2[:, 1] ** 2).sum(), v.shape[0])
        self._rows = rows
        strain = traj.strain[frames]
        if self.errors != "fixed":
            # the value from the pooled sums (as 'fixed'); the error from the frames' correlation
            # time; the fine blocks handed over let the tracer curve do the same per window
            self._sums = merge_blocks(rows, max(self.n_blocks, min(FINE_BLOCKS, frames.size)))
            unit = float((strain[-1] - strain[0]) / (frames.size - 1))
            theta, se, ch = auto_jackknife(rows, flatness_from_sums, unit_strain=unit)
            n_samp = int(rows[:, 4].sum())
            extra = {"tau": self._tau, "source": self._source}
            self._ex, self._ey, self._est = (
                estimate_from_choice(theta[i], se[i], ch[i], n_samples=n_samp, extra=extra)
                for i in range(3))
            return self._done()
        nb = int(min(self.n_blocks, frames.size))
        edges = block_edges(frames.size, nb)
        sums = np.add.reduceat(rows, edges[:-1], axis=0)
        self._sums = sums
        theta, se, _ = jackknife(sums, flatness_from_sums)
        block_strain = float((strain[-1] - strain[0]) / nb) if frames.size > 1 else None
        kw = dict(n_blocks=nb, n_samples=int(rows[:, 4].sum()), block_strain=block_strain,
                  extra={"tau": self._tau, "source": self._source})
        self._ex = estimate_from_jackknife(theta[0], se[0], **kw)
        self._ey = estimate_from_jackknife(theta[1], se[1], **kw)
        self._est = estimate_from_jackknife(theta[2], se[2], **kw)
        return self._done()

    @result
    def block_sums(self) -> np.ndarray:
        """[nb, 5] sums (v_x^2, v_y^2, v_x^4, v_y^4, count) per block of frames (empty if missing;
        'auto': min(FINE_BLOCKS, frames) fine blocks, 'fixed': ``n_blocks``)."""
        return self._sums

    @result
    def frame_sums(self) -> np.ndarray:
        """[n_frames, 5] sums (v_x^2, v_y^2, v_x^4, v_y^4, count) per steady frame."""
        return self._rows

    @result
    def tau(self) -> Optional[float]:
        return self._tau

    @result
    def flatness(self) -> Estimate:
        return self._est

    @result
    def flatness_x(self) -> Estimate:
        return self._ex

    @result
    def flatness_y(self) -> Estimate:
        return self._ey

    @result
    def source(self) -> str:
        return self._source

    @result
    def n_frames(self) -> int:
        return self._n

    @result
    def reason(self) -> Optional[str]:
        return self._est.reason if self._est.value is None else None

    def to_dict(self) -> dict:
        """F of the one-step window (x/y mean), with F of x and of y beside."""
        d = self._est.to_dict()
        d["x"] = self._ex.brief()
        d["y"] = self._ey.brief()
        return d

    def _nothing_to_plot(self) -> Optional[str]:
        return self.reason

    def _plot(self, ax: Any) -> Any:
        for c, (name, e) in enumerate((("x", self._ex), ("y", self._ey), ("mean", self._est))):
            if e.ok:
                ax.errorbar([c], [e.value], yerr=[e.stderr or 0.0], marker="o", ls="none")
        ax.set_xticks([0, 1, 2], ["$F_x$", "$F_y$", "mean"])
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel(f"flatness, one step (tau = {self._tau:.3g} strain)")
        return ax
