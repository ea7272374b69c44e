"""Compact data for the report's pictures of one run (paper Figs. 1 and 5), kept in summary.json.

The report must draw every figure from ``summary.json`` alone (reduced results are committed
without their trajectories), so the two figures that need particle-level data get a small,
bounded extract here, stored under ``summary["curves"]``:

``snapshot`` (paper Fig. 1, "a snapshot of particle displacements delta s with respect to the mean
background flow")::

    {"strain": f,              strain of the frame the window starts at (middle of the steady state)
     "tau": f,                 window length (strain): the short flatness window, else one frame
     "window_frames": int,
     "cell": [[H00, H01], [H10, H11]],   cell at that frame, columns = cell vectors (D)
     "x": [..], "y": [..],               centres wrapped into the cell (D)
     "radius": [..],                     (D)
     "dx": [..], "dy": [..],             delta s over the window, particle mean removed (D)
     "rms_displacement": f,              over all particles (D)
     "n_particles": int, "n_shown": int, "particle_ids": [..] (only when subsampled),
     "unit": "D", "nonaffine_source": "stored"|"frames"}

``particle_path`` (paper Fig. 5, "diffusive trajectory of one particle with respect to the mean
background flow")::

    {"particle": int,          the particle nearest the cell centre at the first steady frame
     "strain": [..], "x": [..], "y": [..],   accumulated delta s from the first steady frame (D)
     "n_points": int, "n_frames": int, "unit": "D"}

Either is ``{"reason": "..."}`` when it cannot be made (no steady-state frames). Sizes are
bounded: at most ``MAX_ARROWS`` particles in the snapshot (an even subsample) and
``MAX_PATH_POINTS`` points on the path (every k-th frame, the last one kept); values are rounded
to about five significant digits of the array's largest magnitude, and per-particle arrays are
flat columns (summary.json is indented, one number a line: ~0.3 MB for 4000 discs).
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

MAX_ARROWS = 5000
MAX_PATH_POINTS = 2000
SIGNIFICANT = 5


def _round(a: Any, significant: int = SIGNIFICANT) -> list:
    """``a`` as nested lists, rounded to ``significant`` digits of its largest |value|."""
    a = np.asarray(a, dtype=np.float64)
    finite = a[np.isfinite(a)]
    big = float(np.max(np.abs(finite))) if finite.size else 0.0
    if big > 0:
        decimals = int(significant - math.ceil(math.log10(big)))
        a = np.round(a, decimals)
    return a.tolist()


def wrap_into_cell(x: np.ndarray, cell: np.ndarray) -> np.ndarray:
    """Positions ``x`` [N,2] mapped into the parallelogram spanned by the columns of ``cell``."""
    s = np.asarray(x, dtype=np.float64) @ np.linalg.inv(cell).T
    s -= np.floor(s)
    return s @ np.asarray(cell).T


def _steady_frames(nonaffine) -> np.ndarray:
    return np.asarray(nonaffine.frames, dtype=np.int64)


def snapshot(traj, nonaffine, window_frames: Optional[int] = None, max_arrows: int = MAX_ARROWS) -> dict:
    """Non-affine displacements over a short window starting at the middle steady frame (Fig. 1).

    ``nonaffine``: a computed :class:`~harness.observables.NonAffineDisplacement`;
    ``window_frames``: window length in frame intervals (default 1)."""
    frames = _steady_frames(nonaffine)
    if frames.size < 2:
        reason = getattr(nonaffine.steady_state, "reason", None) or "fewer than 2 steady-state frames"
        return {"reason": reason}
    lag = max(1, int(window_frames or 1))
    lag = min(lag, frames.size - 1)
    i0 = (frames.size - 1 - lag) // 2
    ds = nonaffine.displacement
    d = float(nonaffine.mean_diameter)
    disp = ds[i0 + lag] - ds[i0]
    disp = disp - disp.mean(axis=0)
    k = int(frames[i0])
    cell = np.asarray(traj.box[k], dtype=np.float64)
    pos = wrap_into_cell(np.asarray(traj.position(k), dtype=np.float64), cell) / d
    radius = np.asarray(traj.radius, dtype=np.float64) / d
    n = pos.shape[0]
    out: dict[str, Any] = {
        "strain": float(traj.strain[k]),
        "tau": float(traj.strain[int(frames[i0 + lag])] - traj.strain[k]),
        "window_frames": int(lag),
        "cell": _round(cell / d),
        "rms_displacement": float(np.sqrt(np.mean(np.sum(disp * disp, axis=1)))),
        "n_particles": int(n),
        "unit": "D",
        "nonaffine_source": nonaffine.source_used,
    }
    ids = np.arange(n)
    if n > max_arrows:
        ids = np.unique(np.round(np.linspace(0, n - 1, int(max_arrows))).astype(np.int64))
        out["particle_ids"] = ids.tolist()
    out["n_shown"] = int(ids.size)
    out["x"] = _round(pos[ids, 0])
    out["y"] = _round(pos[ids, 1])
    out["radius"] = _round(radius[ids])
    out["dx"] = _round(disp[ids, 0])
    out["dy"] = _round(disp[ids, 1])
    return out


def central_particle(traj, frame: int) -> int:
    """Index of the particle nearest the centre of the cell at ``frame``."""
    cell = np.asarray(traj.box[frame], dtype=np.float64)
    pos = wrap_into_cell(np.asarray(traj.position(int(frame)), dtype=np.float64), cell)
    centre = cell @ np.array([0.5, 0.5])
    return int(np.argmin(np.sum((pos - centre) ** 2, axis=1)))


def particle_path(traj, nonaffine, particle: Optional[int] = None,
                  max_points: int = MAX_PATH_POINTS) -> dict:
    """Accumulated non-affine displacement of one particle over the steady state (Fig. 5)."""
    frames = _steady_frames(nonaffine)
    if frames.size < 2:
        reason = getattr(nonaffine.steady_state, "reason", None) or "fewer than 2 steady-state frames"
        return {"reason": reason}
    p = central_particle(traj, int(frames[0])) if particle is None else int(particle)
    ds = nonaffine.displacement[:, p, :]
    ds = ds - ds[0]
    strain = np.asarray(nonaffine.strain, dtype=np.float64)
    nf = frames.size
    step = max(1, int(math.ceil(nf / max(2, int(max_points) - 1))))
    sel = np.arange(0, nf, step)
    if sel[-1] != nf - 1:
        sel = np.append(sel, nf - 1)
    return {"particle": p, "strain": _round(strain[sel], 7), "x": _round(ds[sel, 0]),
            "y": _round(ds[sel, 1]), "n_points": int(sel.size), "n_frames": int(nf), "unit": "D",
            "nonaffine_source": nonaffine.source_used}
