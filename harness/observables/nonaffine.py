"""Non-affine (fluctuating) displacements ``ds_i`` along the path (docs/observables.md §3.4; paper: delta s).

Two sources, same result in mean diameters with the particle mean removed at every frame
(the paper's ``<delta s> = 0``):

* ``stored``: the engine's per-step sum ``sum dt (v - L x)`` (``nonaffine_displacement``).
* ``frames``: integrated from the frames alone (YADE trajectories store nothing else). Over a
  frame interval the non-affine displacement is ``x_{k+1} - A_k x_k`` with the affine map
  ``A_k = H_{k+1} H_k^{-1}`` of the *unflipped* cells (:func:`unflip_cells`); the increments are
  summed from the first analysed frame.

The two differ by second-order terms (the affine map of a displacement made during the
interval); :func:`reconstruction_error` measures that difference on a trajectory that has both.
``source='auto'`` uses the stored field when present.
"""
from __future__ import annotations

from typing import Any, Iterator, Optional

import numpy as np

from harness.observables._base import Observable, SummaryPart, result, settings_or_default
from harness.observables.frames import mean_diameter, resolve_steady, unflip_cells
from harness.trajectory import Trajectory

CHUNK = 64


def _read_frames(traj: Trajectory, name: str, frames: np.ndarray) -> Iterator[tuple[int, np.ndarray]]:
    """(position in ``frames``, [n,N,2] block) for consecutive runs of ``frames``, CHUNK at a time."""
    reader = getattr(traj, name)
    i = 0
    while i < frames.size:
        j = i + 1
        while j < frames.size and j - i < CHUNK and frames[j] == frames[j - 1] + 1:
            j += 1
        yield i, np.asarray(reader(slice(int(frames[i]), int(frames[j - 1]) + 1)), dtype=np.float64)
        i = j


def affine_maps(cells: np.ndarray) -> np.ndarray:
    """``A_k = H_{k+1} H_k^{-1}`` of consecutive (unflipped) cells: ``[F-1,2,2]``."""
    return np.einsum("kij,kjl->kil", cells[1:], np.linalg.inv(cells[:-1]))


def frame_increments(traj: Trajectory, frames: np.ndarray) -> Iterator[tuple[int, np.ndarray]]:
    """Non-affine increments ``x_{k+1} - A_k x_k`` [N,2] (length units) for k = 0..F-2 of ``frames``."""
    frames = np.asarray(frames, dtype=np.int64)
    cells = unflip_cells(traj.box[frames])
    amap = affine_maps(cells)
    prev: Optional[np.ndarray] = None
    for i0, block in _read_frames(traj, "position", frames):
        for j in range(block.shape[0]):
            k = i0 + j
            x = block[j]
            if prev is not None:
                yield k - 1, x - prev @ amap[k - 1].T
            prev = x


class NonAffineDisplacement(Observable):
    """``ds_i`` at every steady-state frame, in D, particle mean removed.

    Parameters: ``source`` ('auto', 'stored', 'frames'), ``steady`` (None: detect, a strain or a
    :class:`SteadyState`). Results: ``displacement`` [F,N,2] (D, zero at the first frame for the
    'frames' source), ``strain`` [F], ``frames``, ``source_used``, ``mean_diameter``,
    ``steady_state``, ``reason``. In summary.json: ``analysis.nonaffine_source``, and the
    report's pictures ``curves.snapshot`` / ``curves.particle_path``
    (:mod:`harness.observables.figure_data`) and ``analysis.nonaffine_reconstruction``
    (:func:`reconstruction_error`) when ``summary_part`` is given the trajectory.
    """

    def __init__(self, source: str = "auto", steady: Any = None):
        if source not in ("auto", "stored", "frames"):
            raise ValueError("source must be 'auto', 'stored' or 'frames'")
        self.source = source
        self.steady = steady

    @classmethod
    def from_settings(cls, settings: Any = None, steady: Any = None) -> "NonAffineDisplacement":
        """The source the summary uses ('auto'); ``settings`` (steady_state_strain) when no
        ``steady`` is given."""
        if steady is None:
            steady = settings_or_default(settings).steady_state_strain
        return cls("auto", steady)

    def compute(self, traj: Trajectory) -> "NonAffineDisplacement":
        st = resolve_steady(self.steady, traj)
        self._steady = st
        frames = st.frames
        self._frames = frames
        self._d = mean_diameter(traj)
        stored = traj.has("nonaffine_displacement")
        if self.source == "stored" and not stored:
            raise ValueError(f"{traj.path}: no stored nonaffine_displacement; use source='frames'")
        used = "stored" if (self.source == "stored" or (self.source == "auto" and stored)) else "frames"
        self._used = used
        n = traj.n_particles
        ds = np.zeros((frames.size, n, 2), np.float64)
        if frames.size:
            if used == "stored":
                for i0, block in _read_frames(traj, "nonaffine_displacement", frames):
                    ds[i0:i0 + block.shape[0]] = block
                ds -= ds.mean(axis=1, keepdims=True)
            else:
                for k, inc in frame_increments(traj, frames):
                    ds[k + 1] = ds[k] + (inc - inc.mean(axis=0))
            ds /= self._d
        self._ds = ds
        self._strain = traj.strain[frames]
        return self._done()

    @result
    def displacement(self) -> np.ndarray:
        return self._ds

    @result
    def strain(self) -> np.ndarray:
        return self._strain

    @result
    def frames(self) -> np.ndarray:
        return self._frames

    @result
    def source_used(self) -> str:
        return self._used

    @result
    def mean_diameter(self) -> float:
        return self._d

    @result
    def steady_state(self):
        return self._steady

    @result
    def reason(self) -> Optional[str]:
        return self._steady.reason

    def to_dict(self) -> dict:
        """The ``analysis.nonaffine_source`` entry of summary.json, by name."""
        return {"nonaffine_source": self._used}

    def figure_curves(self, traj: Trajectory, window_frames: Optional[int] = None) -> dict:
        """The ``snapshot`` (over ``window_frames`` frames) and ``particle_path`` curves."""
        from harness.observables import figure_data

        return {"snapshot": figure_data.snapshot(traj, self, window_frames=window_frames),
                "particle_path": figure_data.particle_path(traj, self)}

    def reconstruction(self, traj: Trajectory) -> Optional[dict]:
        """``analysis.nonaffine_reconstruction``: the frame reconstruction against the stored
        per-step sum over the steady frames (None without the stored field or 2 frames)."""
        if not (traj.has("nonaffine_displacement") and self._steady.n_frames >= 2):
            return None
        rec = reconstruction_error(traj, self._steady.frames)
        rec.pop("rms_error_per_interval", None)
        return rec

    def summary_part(self, traj: Optional[Trajectory] = None,
                     window_frames: Optional[int] = None) -> SummaryPart:
        """``to_dict`` in ``analysis``; with ``traj`` also :meth:`figure_curves` and
        :meth:`reconstruction`."""
        part = SummaryPart(analysis=self.to_dict())
        if traj is not None:
            part.curves.update(self.figure_curves(traj, window_frames))
            rec = self.reconstruction(traj)
            if rec is not None:
                part.analysis["nonaffine_reconstruction"] = rec
        return part

    def _nothing_to_plot(self) -> Optional[str]:
        if self._steady.reason:
            return self._steady.reason
        return None if self._ds.shape[0] else "no steady-state frames"

    def _plot(self, ax: Any, particles: int = 5) -> Any:
        """Trajectories of a few particles in the non-affine frame (paper Fig. 5)."""
        for i in range(min(particles, self._ds.shape[1])):
            ax.plot(self._ds[:, i, 0], self._ds[:, i, 1], lw=0.7)
        ax.set_xlabel(r"$\delta s_x / D$")
        ax.set_ylabel(r"$\delta s_y / D$")
        ax.set_aspect("equal", adjustable="datalim")
        return ax


def resolve_nonaffine(nonaffine: Any, traj: Trajectory, steady: Any) -> NonAffineDisplacement:
    if nonaffine is None:
        nonaffine = NonAffineDisplacement(steady=steady)
    if not nonaffine.computed:
        nonaffine.compute(traj)
    return nonaffine


def reconstruction_error(traj: Trajectory, frames: Optional[np.ndarray] = None,
                         return_arrays: bool = False) -> dict:
    """Error of the frame reconstruction against the stored per-step sum (both in D).

    Per frame interval: ``e = (x_{k+1} - A_k x_k) - (nad_{k+1} - nad_k)``. Reported: the largest
    and the rms |e| component, the rms stored increment, their ratio, and the same for the
    accumulated displacement over the whole range (particle mean removed from both). ``frames``:
    consecutive frame indices (default: every frame). ``return_arrays`` adds ``error`` [F-1,N,2].
    """
    if not traj.has("nonaffine_displacement"):
        raise ValueError(f"{traj.path}: no stored nonaffine_displacement to compare with")
    frames = np.arange(traj.n_frames) if frames is None else np.asarray(frames, dtype=np.int64)
    if frames.size < 2:
        raise ValueError("need at least two frames")
    d = mean_diameter(traj)
    n = traj.n_particles
    nad = np.empty((frames.size, n, 2))
    for i0, block in _read_frames(traj, "nonaffine_displacement", frames):
        nad[i0:i0 + block.shape[0]] = block
    nad /= d
    errs = np.empty((frames.size - 1, n, 2)) if return_arrays else None
    sq_err = sq_inc = 0.0
    max_err = 0.0
    cum = np.zeros((n, 2))
    per_interval = np.empty(frames.size - 1)
    for k, inc in frame_increments(traj, frames):
        inc = inc / d
        ref = nad[k + 1] - nad[k]
        e = inc - ref
        cum += inc
        if errs is not None:
            errs[k] = e
        sq_err += float(np.sum(e * e))
        sq_inc += float(np.sum(ref * ref))
        max_err = max(max_err, float(np.max(np.abs(e))))
        per_interval[k] = float(np.sqrt(np.mean(e * e)))
    m = 2 * n * (frames.size - 1)
    cum_ref = nad[-1] - nad[0]
    cum_ref = cum_ref - cum_ref.mean(axis=0)
    cum = cum - cum.mean(axis=0)
    cum_err = cum - cum_ref
    rms_inc = np.sqrt(sq_inc / m)
    out = {
        "unit": "mean diameter D",
        "n_intervals": int(frames.size - 1),
        "frame_interval_strain": float(np.median(np.diff(traj.strain[frames]))),
        "max_abs_error": max_err,
        "rms_error": float(np.sqrt(sq_err / m)),
        "rms_increment": float(rms_inc),
        "relative_rms_error": float(np.sqrt(sq_err / m) / rms_inc) if rms_inc > 0 else None,
        "rms_error_per_interval": per_interval,
        "cumulative_rms_error": float(np.sqrt(np.mean(cum_err ** 2))),
        "cumulative_rms": float(np.sqrt(np.mean(cum_ref ** 2))),
    }
    c = out["cumulative_rms"]
    out["cumulative_relative_rms_error"] = out["cumulative_rms_error"] / c if c > 0 else None
    if errs is not None:
        out["error"] = errs
    return out

