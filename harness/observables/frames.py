"""Which frames are analysed, and the geometry every analysis shares.

* Units: lengths in mean diameters ``D = mean(2 r)`` (:func:`mean_diameter`), times in shear
  strain (the ``strain`` observable of each frame).
* Steady state (:class:`SteadyState`): frames with ``phase == 2`` (shear) and
  ``strain >= start``. ``start`` is ``analysis.steady_state_strain`` when the case gives it;
  otherwise it is detected: MSER-5 (:func:`harness.stats.mser`) on the shear-phase series of the
  solid fraction ``phi`` and of the stress ratio ``sigma_xy/(-sigma_yy)``, and the later of the two
  truncation points is taken. When a minimum sits at the largest truncation MSER allows (half the
  shear frames) the run is flagged as possibly not steady (``detail['at_limit']``).
  Lags are whole frames, so the analysed frames must be equally spaced in strain: the longest run
  of frames whose strain step is within 0.1 % of the median step is kept (in practice this drops
  the last frame of the shear phase, written after its last step whatever the interval).
* Cells (:func:`unflip_cells`): the engines flip the cell (column 1 jumps by an integer multiple
  of column 0 when ``|H01/H00| >= 1/2``); the affine map between frames needs the continuous cell.
"""
from __future__ import annotations

from typing import Any, Optional

import numpy as np

from harness.observables._base import Observable, SummaryPart, result, settings_or_default
from harness.stats import finite_or_none, mser
from harness.trajectory import PHASES, Trajectory

SHEAR = PHASES["shear"]
SPACING_RTOL = 1e-3


def mean_diameter(traj: Trajectory) -> float:
    """Mean disc diameter D [length] (the unit of every length of the observables)."""
    return float(np.mean(2.0 * traj.radius))


def solid_fraction_series(traj: Trajectory, frames: Optional[np.ndarray] = None) -> np.ndarray:
    """``sum(pi r^2)/det(H)`` per frame."""
    box = traj.box if frames is None else traj.box[frames]
    area = float(np.sum(np.pi * traj.radius ** 2))
    return area / np.abs(np.linalg.det(box))


def stress_ratio_series(traj: Trajectory, frames: Optional[np.ndarray] = None) -> np.ndarray:
    """``sigma_xy/(-sigma_yy)`` per frame (stress tension-positive; NaN where sigma_yy = 0)."""
    st = traj.stress if frames is None else traj.stress[frames]
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = st[:, 0, 1] / (-st[:, 1, 1])
    return np.where(np.isfinite(mu), mu, np.nan)


def unflip_cells(box: np.ndarray) -> np.ndarray:
    """Continuous cells from flipped ones: ``H[:,1] += m H[:,0]``,
    ``m = round((H01_prev_unflipped - H01)/H00)``, frame by frame from the first (kept as is).

    Correct as long as the genuine change of ``H01`` between consecutive frames is below
    ``H00/2`` (a strain step below ~1/2 per frame).
    """
    box = np.asarray(box, dtype=np.float64)
    out = box.copy()
    for k in range(1, box.shape[0]):
        h = box[k]
        m = np.round((out[k - 1, 0, 1] - h[0, 1]) / h[0, 0])
        out[k, :, 1] = h[:, 1] + m * h[:, 0]
    return out


def _longest_regular_run(strain: np.ndarray) -> tuple[int, int, float]:
    """(start, stop) of the longest run of equal strain steps and the step."""
    if strain.size < 2:
        return 0, strain.size, float("nan")
    d = np.diff(strain)
    step = float(np.median(d))
    if not step > 0:
        return 0, 1, step
    ok = np.abs(d - step) <= SPACING_RTOL * step
    best, best_a, a = 0, 0, 0
    for i in range(d.size + 1):
        if i == d.size or not ok[i]:
            if i - a > best:
                best, best_a = i - a, a
            a = i + 1
    if best == 0:
        return 0, 1, step
    seg = d[best_a:best_a + best]
    return best_a, best_a + best + 1, float(np.mean(seg))


class SteadyState(Observable):
    """Steady-state frames of a sheared trajectory.

    Parameters: ``steady_state_strain`` (None: detect, see the module docstring), ``batch`` (MSER
    batch size, 5). Results: ``frames`` (frame indices, equally spaced), ``strain`` (their
    strains), ``interval`` (strain between frames), ``start_strain``, ``method``
    ('case' or 'mser5'), ``detail``, ``reason`` (None, or why there is nothing to analyse).
    """

    def __init__(self, steady_state_strain: Optional[float] = None, batch: int = 5):
        self.steady_state_strain = steady_state_strain
        self.batch = int(batch)

    @classmethod
    def from_settings(cls, settings: Any = None) -> "SteadyState":
        """From the case's analysis settings (``steady_state_strain``)."""
        return cls(settings_or_default(settings).steady_state_strain)

    def compute(self, traj: Trajectory) -> "SteadyState":
        self._find(traj)
        f = self._frames
        self._strain_range = ([float(traj.strain[f[0]]), float(traj.strain[f[-1]])]
                              if f.size else None)
        return self._done()

    def _find(self, traj: Trajectory) -> None:
        self._reason: Optional[str] = None
        self._detail: dict[str, Any] = {}
        self._start: Optional[float] = None
        self._frames = np.zeros(0, np.int64)
        self._interval = float("nan")
        shear = np.flatnonzero(traj.phase == SHEAR)
        self._shear = shear
        self._shear_strain = traj.strain[shear]
        if shear.size == 0:
            self._reason = "no shear-phase frames (phase == 2) in the trajectory"
            self._method = "case" if self.steady_state_strain is not None else "mser5"
            return
        if self.steady_state_strain is not None:
            self._method = "case"
            self._start = float(self.steady_state_strain)
        else:
            self._method = "mser5"
            phi = solid_fraction_series(traj, shear)
            mu = stress_ratio_series(traj, shear)
            starts, at_limit = {}, False
            for name, series in (("solid_fraction", phi), ("stress_ratio", mu)):
                good = np.isfinite(series)
                idx = np.flatnonzero(good)
                if idx.size < 2 * self.batch:
                    continue
                r = mser(series[idx], batch=self.batch)
                starts[name] = float(self._shear_strain[idx[min(r.index, idx.size - 1)]])
                at_limit = at_limit or r.at_limit
            self._detail = {"mser_start_strain": starts, "at_limit": bool(at_limit),
                            "rule": "MSER-5 on solid fraction and sigma_xy/(-sigma_yy) of the "
                                    "shear frames; the later truncation"}
            self._start = max(starts.values()) if starts else float(self._shear_strain[0])
        tol = 1e-9 * max(1.0, abs(self._start))
        sel = shear[self._shear_strain >= self._start - tol]
        if sel.size < 2:
            self._reason = (f"fewer than 2 shear frames at strain >= {self._start:.6g} "
                            f"(shear reaches {float(self._shear_strain[-1]):.6g})")
            self._frames = sel
            return
        a, b, step = _longest_regular_run(traj.strain[sel])
        dropped = int(sel.size - (b - a))
        self._detail["dropped_irregular_frames"] = dropped
        self._frames = sel[a:b]
        self._interval = step
        if not (step > 0) or self._frames.size < 2:
            self._reason = "the strain does not advance between the steady-state frames"

    # -- results ---------------------------------------------------------------------------------
    @result
    def frames(self) -> np.ndarray:
        return self._frames

    @result
    def n_frames(self) -> int:
        return int(self._frames.size)

    @result
    def start_strain(self) -> Optional[float]:
        return self._start

    @result
    def interval(self) -> float:
        return self._interval

    @result
    def method(self) -> str:
        return self._method

    @result
    def detail(self) -> dict:
        return dict(self._detail)

    @result
    def reason(self) -> Optional[str]:
        return self._reason

    @result
    def ok(self) -> bool:
        return self._reason is None

    @result
    def shear_frames(self) -> np.ndarray:
        return self._shear

    def strain_of(self, traj: Trajectory) -> np.ndarray:
        return traj.strain[self.frames]

    def to_dict(self, traj: Optional[Trajectory] = None) -> dict:
        """The ``analysis.steady_state`` entry of summary.json (``traj``: unused, kept for
        callers that pass it; the strain range is kept by ``compute``)."""
        d: dict[str, Any] = {"method": self.method, "start_strain": finite_or_none(self._start),
                             "n_frames": self.n_frames,
                             "frame_interval_strain": finite_or_none(self._interval),
                             "detail": self.detail}
        if self._strain_range is not None:
            d["strain_range"] = list(self._strain_range)
        if self._reason:
            d["reason"] = self._reason
        return d

    def summary_part(self) -> SummaryPart:
        notes = []
        if self.reason:
            notes.append(f"steady state: {self.reason}")
        elif self.detail.get("at_limit"):
            notes.append("steady state: MSER minimum at the largest truncation allowed (half the "
                         "shear frames); the run may not have reached a steady state")
        return SummaryPart(analysis={"steady_state": self.to_dict()}, notes=notes)

    def _nothing_to_plot(self) -> Optional[str]:
        return self._reason if self._shear.size == 0 else None

    def _plot(self, ax: Any, traj: Optional[Trajectory] = None) -> Any:
        if traj is not None and self._shear.size:
            ax.plot(self._shear_strain, solid_fraction_series(traj, self._shear), lw=0.8,
                    label="solid fraction")
        if self._start is not None:
            ax.axvline(self._start, color="k", ls="--", lw=0.8, label="steady-state start")
        ax.set_xlabel("shear strain")
        ax.legend(fontsize="small")
        return ax


def resolve_steady(steady: Any, traj: Trajectory) -> SteadyState:
    """A computed :class:`SteadyState` from None (detect), a strain, or a SteadyState."""
    if steady is None or isinstance(steady, (int, float)):
        steady = SteadyState(None if steady is None else float(steady))
    if not isinstance(steady, SteadyState):
        raise TypeError("steady must be None, a strain or a SteadyState")
    if not steady.computed:
        steady.compute(traj)
    return steady
