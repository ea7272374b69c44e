"""Is the flow homogeneous? Profiles of the mean non-affine velocity and a localization index.

The paper's bi-periodic cell is meant to shear homogeneously ("a homogeneous steady state is
reached"); a shear band shows as a mean profile ``u_x(y)`` of the non-affine (fluctuating)
velocity: part of the cell moves faster than the imposed ``gdot y``, part slower. Its
signatures elsewhere are a box-scale mode in the single-particle dispersion
(``lambda_x >> lambda_y``) and a flatness near a sinusoid's -1.5 at long windows.

Per window (consecutive, non-overlapping stretches of ``window`` strain of the steady state;
the last partial one is dropped):

* ``u_i = (s_i(t1) - s_i(t0)) / (t1 - t0)``: the mean non-affine velocity of disc ``i`` over
  the window (``s`` from :class:`NonAffineDisplacement`, D, particle mean removed), in
  ``gdot D``, at the disc's height ``y_i`` at ``t0`` as a fraction of the cell height
  (``s1 = (H^-1 x)_1 mod 1``: Cartesian y / height, exact in the sheared cell).
* Profiles: the mean of ``u_x`` and ``u_y`` in ``n_bins`` bins of ``y`` (across the flow) and
  of the fractional coordinate along the flow ``s0`` (x at fixed y, period ``l0``).
* Profile modes ``a_m = (1/N) sum_i u_x,i exp(-2 pi i m y_i)``, ``m = 1..M`` (``M = n_bins / 2``;
  a direct sum over the discs, no binning bias).
* Localization index ``I = |a_1|^2 / sum_{m=1..M} |a_m|^2``: the share of the fluctuation
  energy of the mean ``u_x(y)`` profile in the lowest mode across the flow. A band across the
  whole cell (one fast and one slow layer: the lowest mode the periodic cell allows) gives
  ``I -> 1``; also reported: the band amplitude ``2 |a_1|`` and the share of the variance of
  ``u_x`` it carries, ``2 |a_1|^2 / var(u_x)``.

Null model and threshold: in a homogeneous flow whose disc velocities are independent of their
height (same N, same velocities, heights at random), the ``a_m`` are sums of N independent
terms: complex Gaussian with the same variance ``var(u_x) / N`` for every ``m``, so
``|a_m|^2`` are independent exponentials and ``I ~ Beta(1, M - 1)``:
``P(I > t) = (1 - t)^(M - 1)``. A window is flagged when ``I`` exceeds the ``1 - alpha /
n_windows`` quantile of that law (``alpha = 0.01``, Bonferroni over the windows): a homogeneous
run is flagged anywhere with probability <= 1 %. Correlated homogeneous fluctuations (the
paper's k^-1.24 spectrum) put more energy in low modes than this null; over windows of
``window = 0.5`` strain they average out, while a band's profile persists and grows with the
window; the threshold is therefore a conservative test of "not homogeneous", and the profiles
in the report show what was flagged.

Persistence: a correlated homogeneous flow also puts most of the profile's energy in its
lowest mode over a window (the committed paper runs: index 0.86 to 0.96 in every window), but
there the fast layer wanders, while a band keeps its place. Each window is cut into ``parts``
equal stretches of frames (10; at least 3, each at least one frame interval) and the phase
``arg a_1`` of every part is tested with Rayleigh's test: ``R = |mean exp(i phi)|``, ``p`` the
probability of an ``R`` this large for independent uniform phases (Zar's approximation). The
mode *persists* when ``p < alpha / n_windows``.

Flag: a window is flagged as localized (a shear band) when its index exceeds the threshold
*and* its mode persists; a window whose index alone exceeds it has a box-scale mode that moves
(``energetic`` but not ``persistent``), said in a note but not flagged. A window too short for 3
parts is judged by its index alone (the conservative side) and says so. Also reported: ``R`` and
``p`` over all the parts of the steady state (does the mode keep one place across windows?).

Headline: the mean index over the windows, standard error the scatter over windows / sqrt(n)
(windows are independent stretches of strain). "not computed: why" when there is no window.
"""
from __future__ import annotations

from functools import lru_cache
from typing import Any, Optional

import numpy as np

from harness.observables._base import Observable, SummaryPart, result, settings_or_default
from harness.observables.frames import mean_diameter
from harness.observables.nonaffine import resolve_nonaffine
from harness.stats import Estimate
from harness.trajectory import Trajectory

ALPHA = 0.01
SUMMARY_WINDOW = 0.5        # strain per window of the summary's homogeneity check
PARTS = 10                  # parts per window for the phase test of the lowest mode
MIN_PARTS = 3


def rayleigh_p(n: int, r: float) -> float:
    """P(R >= r) for the mean resultant length R of n independent uniform phases (Zar 1999,
    eq. 27.4; within 0.01 of a Monte Carlo of the law at n = 10, tests/test_homogeneity.py)."""
    nr = n * r
    return float(min(1.0, np.exp(np.sqrt(1 + 4 * n + 4 * (n * n - nr * nr)) - (1 + 2 * n))))


def profile_modes(y: np.ndarray, u: np.ndarray, m_max: int) -> np.ndarray:
    """``a_m = mean_i u_i exp(-2 pi i m y_i)`` for m = 1..m_max (``y`` in cell heights)."""
    m = np.arange(1, m_max + 1)
    return np.exp(-2j * np.pi * np.outer(m, y)) @ u / y.size


def binned_profile(coord: np.ndarray, u: np.ndarray, n_bins: int) -> np.ndarray:
    """Mean of ``u`` [N, C] in ``n_bins`` equal bins of ``coord`` in [0, 1): [n_bins, C]
    (NaN-free: an empty bin gets 0 and is not expected with ~N / n_bins >> 1 discs per bin)."""
    b = np.minimum((np.mod(coord, 1.0) * n_bins).astype(np.int64), n_bins - 1)
    cnt = np.bincount(b, minlength=n_bins).astype(np.float64)
    out = np.stack([np.bincount(b, u[:, c], minlength=n_bins) for c in range(u.shape[1])], axis=1)
    return out / np.maximum(cnt, 1.0)[:, None]


def threshold(m_max: int, n_windows: int, alpha: float = ALPHA) -> float:
    """The ``1 - alpha / n_windows`` quantile of Beta(1, m_max - 1)."""
    return float(1.0 - (alpha / max(1, n_windows)) ** (1.0 / (m_max - 1)))


class Homogeneity(Observable):
    """Mean non-affine velocity profiles per strain window and the localization index.

    Parameters: ``window`` (strain per window), ``n_bins`` (profile bins; ``M = n_bins / 2``
    modes), ``alpha`` (false-alarm probability of the whole run), ``nonaffine``, ``steady``,
    ``parts`` (parts per window for the phase test).
    Results: ``windows`` [W, 2] (strain ranges), ``index`` [W], ``amplitude`` [W] (``2 |a_1|``,
    gdot D), ``variance_share`` [W], ``profiles_y`` [W, n_bins, 2] and ``profiles_x``
    [W, n_bins, 2] (gdot D), ``bin_centres`` (fraction of the cell height / length),
    ``threshold``, ``energetic`` [W] bool (index above it), ``phase_coherence`` and ``phase_p``
    [W] (Rayleigh R and p of the lowest mode's phase over the parts), ``part_phases`` (per
    window, the phases of its parts, rad), ``phase_coherence_all``, ``persistent`` [W] bool,
    ``flagged`` [W] bool (energetic and persistent), ``flagged_ranges`` (merged strain ranges),
    ``localization`` (Estimate: mean index), ``reason``.
    """

    def __init__(self, window: float = 0.5, n_bins: int = 16, alpha: float = ALPHA,
                 nonaffine: Any = None, steady: Any = None, parts: int = PARTS):
        if n_bins < 4 or n_bins % 2:
            raise ValueError("n_bins must be even and >= 4")
        if not window > 0:
            raise ValueError("window must be > 0")
        if parts < MIN_PARTS:
            raise ValueError(f"parts must be >= {MIN_PARTS}")
        self.window, self.n_bins, self.alpha = float(window), int(n_bins), float(alpha)
        self.parts = int(parts)
        self.nonaffine, self.steady = nonaffine, steady

    @classmethod
    def from_settings(cls, settings: Any = None, steady: Any = None,
                      nonaffine: Any = None) -> "Homogeneity":
        """Windows of ``SUMMARY_WINDOW`` strain (not a case setting); ``settings`` only for the
        steady state when neither ``steady`` nor ``nonaffine`` is given."""
        if steady is None and nonaffine is None:
            steady = settings_or_default(settings).steady_state_strain
        return cls(window=SUMMARY_WINDOW, nonaffine=nonaffine, steady=steady)

    def compute(self, traj: Trajectory) -> "Homogeneity":
        na = resolve_nonaffine(self.nonaffine, traj, self.steady)
        self._reason: Optional[str] = na.steady_state.reason
        frames, strain = na.frames, na.strain
        m_max = self.n_bins // 2
        d = mean_diameter(traj)
        starts: list[int] = []
        if self._reason is None and frames.size >= 2:
            span = float(strain[-1] - strain[0])
            n_w = int(np.floor(span / self.window + 1e-9))
            for w in range(n_w):
                starts.append(int(np.argmin(np.abs(strain - (strain[0] + w * self.window)))))
            if n_w == 0:
                self._reason = (f"not computed: the steady state spans {span:.3g} strain, less "
                                f"than one window of {self.window:g}")
        elif self._reason is None:
            self._reason = "not computed: fewer than 2 steady-state frames"
        W = len(starts)
        self._windows = np.zeros((W, 2))
        self._index = np.zeros(W)
        self._amp = np.zeros(W)
        self._share = np.zeros(W)
        self._py = np.zeros((W, self.n_bins, 2))
        self._px = np.zeros((W, self.n_bins, 2))
        self._R = np.full(W, np.nan)
        self._p = np.full(W, np.nan)
        self._nparts = np.zeros(W, np.int64)
        self._phases: list[np.ndarray] = []
        ds = na.displacement

        @lru_cache(maxsize=2)   # a window's start is also its first part's: read it once
        def heights(k: int) -> np.ndarray:
            x = np.asarray(traj.position(k), dtype=np.float64) / d
            return x @ np.linalg.inv(traj.box[k] / d).T

        def lowest_mode(j0: int, j1: int) -> complex:
            """a_1 of the mean u_x(y) over frames j0 -> j1 (heights at j0)."""
            u = (ds[j1, :, 0] - ds[j0, :, 0]) / float(strain[j1] - strain[j0])
            return complex(profile_modes(np.mod(heights(int(frames[j0]))[:, 1], 1.0), u, 1)[0])

        for w, i0 in enumerate(starts):
            i1 = int(np.argmin(np.abs(strain - (strain[i0] + self.window))))
            dt = float(strain[i1] - strain[i0])
            u = (ds[i1] - ds[i0]) / dt                       # gdot D
            s = heights(int(frames[i0]))
            y, xf = np.mod(s[:, 1], 1.0), np.mod(s[:, 0], 1.0)
            a = profile_modes(y, u[:, 0], m_max)
            n_p = min(self.parts, i1 - i0)
            if n_p >= MIN_PARTS:
                cuts = np.round(np.linspace(i0, i1, n_p + 1)).astype(np.int64)
                ph = np.angle([lowest_mode(int(cuts[q]), int(cuts[q + 1])) for q in range(n_p)])
                self._phases.append(ph)
                self._R[w] = float(np.abs(np.mean(np.exp(1j * ph))))
                self._p[w] = rayleigh_p(n_p, self._R[w])
                self._nparts[w] = n_p
            p = np.abs(a) ** 2
            var = float(np.var(u[:, 0]))
            self._windows[w] = (strain[i0], strain[i1])
            self._index[w] = float(p[0] / p.sum()) if p.sum() > 0 else 0.0
            self._amp[w] = 2.0 * float(np.abs(a[0]))
            self._share[w] = 2.0 * float(p[0]) / var if var > 0 else 0.0
            self._py[w] = binned_profile(y, u, self.n_bins)
            self._px[w] = binned_profile(xf, u, self.n_bins)
        self._threshold = threshold(m_max, W, self.alpha) if W else float("nan")
        self._energetic = self._index > self._threshold if W else np.zeros(0, bool)
        decided = self._nparts >= MIN_PARTS
        # a window too short for the phase test is judged by its index alone
        self._persistent = np.where(decided, self._p < self.alpha / max(1, W), True)
        self._flagged = self._energetic & self._persistent
        return self._done()

    # -- results ---------------------------------------------------------------------------------
    @result
    def windows(self) -> np.ndarray:
        return self._windows

    @result
    def index(self) -> np.ndarray:
        return self._index

    @result
    def amplitude(self) -> np.ndarray:
        return self._amp

    @result
    def variance_share(self) -> np.ndarray:
        return self._share

    @result
    def profiles_y(self) -> np.ndarray:
        return self._py

    @result
    def profiles_x(self) -> np.ndarray:
        return self._px

    @result
    def bin_centres(self) -> np.ndarray:
        return (np.arange(self.n_bins) + 0.5) / self.n_bins

    @result
    def threshold(self) -> float:
        return self._threshold

    @result
    def flagged(self) -> np.ndarray:
        return self._flagged

    @result
    def energetic(self) -> np.ndarray:
        """[W] bool: the index alone exceeds the threshold."""
        return self._energetic

    @result
    def persistent(self) -> np.ndarray:
        """[W] bool: the lowest mode keeps its phase over the window (True where undecided)."""
        return self._persistent

    @result
    def phase_coherence(self) -> np.ndarray:
        """[W] Rayleigh R of the phases of a_1 over the window's parts (NaN: too few parts)."""
        return self._R

    @result
    def phase_p(self) -> np.ndarray:
        """[W] Rayleigh p of those phases (NaN: too few parts)."""
        return self._p

    @result
    def part_phases(self) -> list[np.ndarray]:
        """Per window with a phase test, the phase arg(a_1) of each part (rad)."""
        return list(self._phases)

    @result
    def phase_coherence_all(self) -> tuple[Optional[float], Optional[float], int]:
        """(R, p, number of parts) over all the parts of the steady state."""
        if not self._phases:
            return None, None, 0
        ph = np.concatenate(self._phases)
        r = float(np.abs(np.mean(np.exp(1j * ph))))
        return r, rayleigh_p(ph.size, r), int(ph.size)

    @result
    def flagged_ranges(self) -> list[list[float]]:
        out: list[list[float]] = []
        for (a, b), f in zip(self._windows, self._flagged):
            if not f:
                continue
            if out and abs(out[-1][1] - a) < 1e-9:
                out[-1][1] = float(b)
            else:
                out.append([float(a), float(b)])
        return out

    @result
    def reason(self) -> Optional[str]:
        return self._reason

    @result
    def localization(self) -> Estimate:
        W = self._index.size
        if self._reason is not None or W == 0:
            return Estimate.missing(self._reason or "not computed: no window")
        se = float(np.std(self._index, ddof=1) / np.sqrt(W)) if W >= 2 else None
        return Estimate(float(np.mean(self._index)), se, n_blocks=W, n_samples=W,
                        block_strain=self.window, method="scatter over independent strain windows",
                        reason=None if se is not None else "one window: no standard error")

    def to_dict(self) -> dict:
        """The ``homogeneity`` entry of ``summary.json`` (observables)."""
        est = self.localization
        d = est.to_dict()
        r_all, p_all, n_all = self.phase_coherence_all

        def num(v: float) -> Optional[float]:
            return float(v) if np.isfinite(v) else None

        d.update({"flagged": bool(np.any(self._flagged)), "flagged_strain_ranges": self.flagged_ranges,
                  "threshold": self._threshold, "alpha": self.alpha, "window_strain": self.window,
                  "n_windows": int(self._index.size), "n_modes": self.n_bins // 2,
                  "null": "Beta(1, M-1): heights independent of the velocities (homogeneous)",
                  "definition": "share of the energy of the mean u_x(y) non-affine velocity profile "
                                "in the lowest mode across the flow, per strain window",
                  "flag": "index above the threshold and the lowest mode's phase persistent over "
                          "the window (Rayleigh p < alpha / n_windows over its parts)",
                  "n_parts": self.parts,
                  "phase_coherence_all": {"R": r_all, "p": p_all, "n_parts": n_all},
                  "per_window": [{"strain": [float(a), float(b)], "index": float(i),
                                  "amplitude": float(am), "variance_share": float(sh),
                                  "energetic": bool(en), "phase_coherence": num(r),
                                  "phase_p": num(pp), "n_parts": int(n_p),
                                  "persistent": bool(pe), "flagged": bool(f)}
                                 for (a, b), i, am, sh, en, r, pp, n_p, pe, f in zip(
                                     self._windows, self._index, self._amp, self._share,
                                     self._energetic, self._R, self._p, self._nparts,
                                     self._persistent, self._flagged)]})
        return d

    def curve(self) -> dict:
        """The ``homogeneity`` entry of ``summary.json`` (curves): profiles per window."""
        out = {"y": self.bin_centres, "x": self.bin_centres, "unit_u": "gdot D",
               "coordinate": "fraction of the cell height (y) / length along the flow (x)",
               "windows": [[float(a), float(b)] for a, b in self._windows],
               "u_x_of_y": self._py[:, :, 0], "u_y_of_y": self._py[:, :, 1],
               "u_x_of_x": self._px[:, :, 0], "u_y_of_x": self._px[:, :, 1],
               "flagged": self._flagged, "energetic": self._energetic}
        if self._reason:
            out["reason"] = self._reason
        return out

    def summary_part(self) -> SummaryPart:
        notes = []
        if self.flagged_ranges:
            notes.append("homogeneity: the mean non-affine velocity profile u_x(y) is localized "
                         "(index above the homogeneous-flow threshold, lowest mode persistent) "
                         "over strain "
                         + ", ".join(f"{lo:.3g}-{hi:.3g}" for lo, hi in self.flagged_ranges))
        undecided = self._energetic & (self._nparts < MIN_PARTS)
        if np.any(undecided):
            notes.append("homogeneity: windows shorter than 3 frame intervals have no phase test "
                         "and are judged by their index alone")
        moving = self._energetic & ~self._flagged
        if np.any(moving):
            r = ", ".join(f"{a:.3g}-{b:.3g} (R = {rr:.2f})"
                          for (a, b), rr in zip(self._windows[moving], self._R[moving]))
            notes.append("homogeneity: a box-scale mode holds most of the u_x(y) profile's energy "
                         "but its phase wanders (not a band; not flagged) over strain " + r)
        return SummaryPart(observables={"homogeneity": self.to_dict()},
                           curves={"homogeneity": self.curve()}, notes=notes)

    def _nothing_to_plot(self) -> Optional[str]:
        return self._reason or (None if self._index.size else "not computed: no window")

    def _plot(self, ax: Any) -> Any:
        yc = self.bin_centres
        for w in range(self._index.size):
            ax.plot(self._py[w, :, 0], yc, "-" if self._flagged[w] else ":", lw=0.8,
                    label=f"{self._windows[w, 0]:.2f}-{self._windows[w, 1]:.2f}")
        ax.set_xlabel(r"$\langle u_x \rangle (y)$ $(\dot\gamma D)$")
        ax.set_ylabel("y / cell height")
        return ax
