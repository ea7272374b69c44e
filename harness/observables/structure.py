"""Structure and stress: solid fraction, coordination, rattlers, stress ratio (docs/observables.md §3.1-§3.3).

* ``phi = sum(pi r^2)/det(H)`` on every steady-state frame.
* ``Z = 2 Nc/N`` over the stored contacts of each steady-state contact frame (every stored
  contact is real: overlap >= 0).
* ``Z_m = 2 Nc'/N'`` after removing rattlers iteratively: particles with fewer than
  ``min_contacts`` (2) contacts are removed with their contacts, until none is left.
* The contact-number histogram ``P(n)``: fraction of particles with n contacts (all particles),
  averaged over contact frames.
* ``mu = sigma_xy/(-sigma_yy)`` per steady-state frame (stress tension-positive).
Each scalar is a block mean over strain (:func:`harness.stats.block_mean`).
"""
from __future__ import annotations

from typing import Any, Optional

import numpy as np

from harness.observables._base import Observable, SummaryPart, result, settings_or_default
from harness.observables.frames import (resolve_steady, solid_fraction_series,
                                        stress_ratio_series)
from harness.stats import Estimate, block_mean, block_mean_auto
from harness.trajectory import Trajectory


def remove_rattlers(pairs: np.ndarray, n: int, min_contacts: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Iterative rattler removal. Returns (mask of kept particles [n], mask of kept contacts)."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    keep_p = np.ones(n, bool)
    keep_c = np.ones(pairs.shape[0], bool)
    while True:
        cnt = np.bincount(pairs[keep_c].ravel(), minlength=n)
        drop = keep_p & (cnt < min_contacts)
        if not drop.any():
            return keep_p, keep_c
        keep_p &= ~drop
        keep_c &= keep_p[pairs[:, 0]] & keep_p[pairs[:, 1]]


def _mean(x: np.ndarray, strain: np.ndarray, errors: str, n_blocks: int) -> Estimate:
    """Block mean with the error policy: 'auto' (block length from the measured correlation
    time, :func:`harness.stats.block_mean_auto`) or 'fixed' (``n_blocks`` equal blocks)."""
    if errors == "fixed":
        return block_mean(x, n_blocks, strain=strain)
    return block_mean_auto(x, strain=strain)


class PackingStructure(Observable):
    """Solid fraction, coordination ``Z``, non-rattler coordination ``Z_m``, contact histogram.

    Parameters: ``n_blocks`` (blocks over strain for the errors), ``steady`` (None: detect, a
    strain, or a :class:`SteadyState`), ``min_contacts`` (rattler threshold, 2).
    Results (:class:`harness.stats.Estimate`): ``solid_fraction``, ``coordination``,
    ``coordination_nonrattler``, ``rattler_fraction``; arrays ``contact_histogram``
    (n, fraction), ``phi_series``, ``z_series``, ``zm_series``, ``contact_strain``, ``reason``.
    """

    #: summary.json ``observables`` entries (to_dict) and the results they come from
    SUMMARY = ("solid_fraction", "coordination", "coordination_nonrattler", "rattler_fraction")

    def __init__(self, n_blocks: int = 8, steady: Any = None, min_contacts: int = 2,
                 errors: str = "auto"):
        self.n_blocks = int(n_blocks)
        self.steady = steady
        self.min_contacts = int(min_contacts)
        self.errors = errors        # 'auto': from the correlation time; 'fixed': n_blocks blocks

    @classmethod
    def from_settings(cls, settings: Any = None, steady: Any = None) -> "PackingStructure":
        return cls(settings_or_default(settings).n_blocks, steady)

    def compute(self, traj: Trajectory) -> "PackingStructure":
        st = resolve_steady(self.steady, traj)
        self._steady = st
        frames = st.frames
        n = traj.n_particles
        self._phi_strain = traj.strain[frames]
        self._phi = solid_fraction_series(traj, frames) if frames.size else np.zeros(0)
        steps = traj.step[frames]
        cidx = np.flatnonzero(np.isin(traj.contact_step, steps))
        z, zm, rat, cstrain = [], [], [], []
        hist = np.zeros(1)
        for c in cidx:
            cf = traj.contacts(int(c))
            pairs = np.asarray(cf.pairs, dtype=np.int64).reshape(-1, 2)
            cnt = np.bincount(pairs.ravel(), minlength=n)
            h = np.bincount(cnt, minlength=1).astype(np.float64) / n
            if h.size > hist.size:
                hist = np.pad(hist, (0, h.size - hist.size))
            hist[: h.size] += h
            z.append(2.0 * pairs.shape[0] / n)
            kp, kc = remove_rattlers(pairs, n, self.min_contacts)
            nk = int(kp.sum())
            zm.append(2.0 * int(kc.sum()) / nk if nk else np.nan)
            rat.append(1.0 - nk / n)
            cstrain.append(float(traj.strain[frames[np.searchsorted(steps, traj.contact_step[c])]]))
        self._z = np.asarray(z)
        self._zm = np.asarray(zm)
        self._rat = np.asarray(rat)
        self._cstrain = np.asarray(cstrain)
        self._hist = hist / max(1, len(cidx)) if len(cidx) else np.zeros(0)
        return self._done()

    def _est(self, x: np.ndarray, strain: np.ndarray, what: str) -> Estimate:
        if self._steady.reason:
            return Estimate.missing(self._steady.reason)
        if x.size == 0 or not np.isfinite(x).any():
            return Estimate.missing(f"no {what} in the steady state")
        return _mean(x, strain, self.errors, self.n_blocks)

    @result
    def solid_fraction(self) -> Estimate:
        return self._est(self._phi, self._phi_strain, "frames")

    @result
    def coordination(self) -> Estimate:
        return self._est(self._z, self._cstrain, "contact frames")

    @result
    def coordination_nonrattler(self) -> Estimate:
        return self._est(self._zm, self._cstrain, "contact frames with non-rattlers")

    @result
    def rattler_fraction(self) -> Estimate:
        return self._est(self._rat, self._cstrain, "contact frames")

    @result
    def contact_histogram(self) -> tuple[np.ndarray, np.ndarray]:
        return np.arange(self._hist.size), self._hist.copy()

    @result
    def phi_series(self) -> np.ndarray:
        return self._phi

    @result
    def z_series(self) -> np.ndarray:
        return self._z

    @result
    def zm_series(self) -> np.ndarray:
        return self._zm

    @result
    def rattler_series(self) -> np.ndarray:
        return self._rat

    @result
    def contact_strain(self) -> np.ndarray:
        return self._cstrain

    @result
    def reason(self) -> Optional[str]:
        return self._steady.reason

    def to_dict(self) -> dict:
        """The ``solid_fraction``, ``coordination``, ``coordination_nonrattler`` and
        ``rattler_fraction`` entries of summary.json."""
        return {name: getattr(self, name).to_dict() for name in self.SUMMARY}

    def summary_part(self) -> SummaryPart:
        n, p = self.contact_histogram
        return SummaryPart(observables=self.to_dict(),
                           curves={"contact_number_histogram": {"n": n, "fraction": p}})

    def _nothing_to_plot(self) -> Optional[str]:
        if self._steady.reason:
            return self._steady.reason
        return None if self._hist.size else "no contact frames in the steady state"

    def _plot(self, ax: Any) -> Any:
        n, p = self.contact_histogram
        ax.bar(n, p, width=0.8)
        ax.set_xlabel("contacts per particle n")
        ax.set_ylabel("P(n)")
        z = self.coordination
        if z.ok:
            ax.set_title(f"Z = {z.value:.3f}", fontsize="small")
        return ax


class StressRatio(Observable):
    """Macroscopic friction coefficient ``mu = sigma_xy/(-sigma_yy)`` (block mean over strain)."""

    def __init__(self, n_blocks: int = 8, steady: Any = None, errors: str = "auto"):
        self.n_blocks = int(n_blocks)
        self.steady = steady
        self.errors = errors

    @classmethod
    def from_settings(cls, settings: Any = None, steady: Any = None) -> "StressRatio":
        return cls(settings_or_default(settings).n_blocks, steady)

    def compute(self, traj: Trajectory) -> "StressRatio":
        st = resolve_steady(self.steady, traj)
        self._steady = st
        self._strain = traj.strain[st.frames]
        self._mu = stress_ratio_series(traj, st.frames) if st.frames.size else np.zeros(0)
        return self._done()

    @result
    def friction_coefficient(self) -> Estimate:
        if self._steady.reason:
            return Estimate.missing(self._steady.reason)
        if not np.isfinite(self._mu).any():
            return Estimate.missing("sigma_yy is zero on every steady-state frame")
        return _mean(self._mu, self._strain, self.errors, self.n_blocks)

    @result
    def series(self) -> tuple[np.ndarray, np.ndarray]:
        return self._strain, self._mu

    @result
    def reason(self) -> Optional[str]:
        return self._steady.reason

    def to_dict(self) -> dict:
        """The ``friction_coefficient`` entry of summary.json."""
        return self.friction_coefficient.to_dict()

    def summary_part(self) -> SummaryPart:
        return SummaryPart(observables={"friction_coefficient": self.to_dict()})

    def _nothing_to_plot(self) -> Optional[str]:
        return self._steady.reason or self.friction_coefficient.reason

    def _plot(self, ax: Any) -> Any:
        ax.plot(self._strain, self._mu, lw=0.8)
        ax.set_xlabel("shear strain")
        ax.set_ylabel(r"$\sigma_{xy}/(-\sigma_{yy})$")
        return ax
