"""Dispersion: ``lambda(tau)`` of pairs in contact and of single particles (paper Fig. 6).

* Pairs: for every steady-state contact frame (the window start) and every pair (i, j) in
  contact there, the relative non-affine displacement over the window
  ``r_ij = [ds_j(t+tau) - ds_j(t)] - [ds_i(t+tau) - ds_i(t)]``; ``lambda_c = sqrt(<r_c^2>)``
  per component (in D), pooled over pairs and origins.
* Single particles: ``lambda_c = sqrt(<[ds_i(t+tau) - ds_i(t)]_c^2>)`` over particles and every
  time origin.
* The exponent ``alpha`` of ``lambda ~ tau^alpha``: least squares of ``log lambda`` on
  ``log tau`` over the windows in ``[fit_tau_min, fit_tau_max]``, for x, y and for
  ``lambda = sqrt((lambda_x^2 + lambda_y^2)/2)`` (the headline value), with the block jackknife
  error over time origins (the same blocks at every window).
Windows: as for the tracer velocities (log spaced whole-frame lags).
"""
from __future__ import annotations

from typing import Any, Optional

import numpy as np

from harness.observables._base import Analysis, result
from harness.observables._moments import choose_lags, displacement_moments, pair_moments
from harness.observables.nonaffine import resolve_nonaffine
from harness.stats import (FINE_BLOCKS, Estimate, auto_jackknife, estimate_from_choice,
                           estimate_from_jackknife, jackknife, loglog_slope)
from harness.trajectory import Trajectory

MIN_FIT_POINTS = 3


class _Dispersion(Analysis):
    _count_col = 2
    _label = "dispersion"

    def __init__(self, tau_min: Optional[float] = None, tau_max: float = 1.0, n_tau: int = 20,
                 fit_tau_min: Optional[float] = None, fit_tau_max: Optional[float] = None,
                 n_blocks: int = 8, steady: Any = None, nonaffine: Any = None,
                 errors: str = "auto"):
        self.tau_min, self.tau_max, self.n_tau = tau_min, float(tau_max), int(n_tau)
        self.fit_tau_min, self.fit_tau_max = fit_tau_min, fit_tau_max
        self.n_blocks = int(n_blocks)
        self.steady, self.nonaffine = steady, nonaffine
        self.errors = errors        # 'auto': from the correlation time; 'fixed': n_blocks blocks

    def _n_sum_blocks(self, n_origins_longest: int) -> int:
        """Blocks of origins the moment sums are kept for ('auto': fine blocks, as many at every
        window, so that none is empty and the pooled value is the same as with n_blocks)."""
        if self.errors == "fixed":
            return self.n_blocks
        return max(self.n_blocks, min(FINE_BLOCKS, int(n_origins_longest)))

    # subclasses fill self._sums [T, nb, 3] (sx, sy, count) and self._lags
    def _finish(self, interval: float) -> None:
        lags = self._lags
        self._tau = lags * interval if lags.size else np.zeros(0)
        tot = self._sums.sum(axis=1) if lags.size else np.zeros((0, 3))
        with np.errstate(divide="ignore", invalid="ignore"):
            self._lam = np.sqrt(tot[:, 0:2] / tot[:, 2:3])
        nl = lags.size
        self._lam_se = np.full((nl, 2), np.nan)
        auto = self.errors != "fixed"
        for li in range(nl):
            s = self._sums[li]
            s = s[s[:, 2] > 0]
            if auto and s.shape[0] >= 2:
                unit = float(self._n_orig[li]) / s.shape[0] * self._origin_strain
                _, self._lam_se[li], _ = auto_jackknife(
                    s, lambda t: np.sqrt(t[0:2] / t[2]), unit_strain=unit,
                    min_block=2.0 * float(lags[li]) * interval / unit if unit > 0 else 0.0)
            else:
                _, self._lam_se[li], _ = jackknife(s, lambda t: np.sqrt(t[0:2] / t[2]))
        lo = self.tau_min if self.fit_tau_min is None else self.fit_tau_min
        lo = interval if lo is None else lo
        hi = self.tau_max if self.fit_tau_max is None else self.fit_tau_max
        self._fit_range = (float(lo), float(hi))
        tol = 1e-9
        sel = (self._tau >= lo * (1 - tol)) & (self._tau <= hi * (1 + tol))
        self._fit_sel = sel
        self._alpha = {}
        if self._reason is None and np.count_nonzero(sel) < MIN_FIT_POINTS:
            self._fit_reason = (f"fewer than {MIN_FIT_POINTS} windows in the fit range "
                                f"[{lo:.4g}, {hi:.4g}] strain (available: "
                                f"{', '.join(f'{t:.3g}' for t in self._tau) or 'none'})")
        else:
            self._fit_reason = self._reason
        if self._fit_reason is None:
            taus = self._tau[sel]
            sums = self._sums[sel]                      # [Tf, nb, 3]
            good = np.all(sums[:, :, 2] > 0, axis=0)    # blocks present at every fitted window
            sums = sums[:, good]

            def slopes(t: np.ndarray) -> np.ndarray:   # t: [Tf, 3] pooled
                lx = np.sqrt(t[:, 0] / t[:, 2])
                ly = np.sqrt(t[:, 1] / t[:, 2])
                lxy = np.sqrt(0.5 * (t[:, 0] + t[:, 1]) / t[:, 2])
                return np.array([loglog_slope(taus, lx), loglog_slope(taus, ly),
                                 loglog_slope(taus, lxy)])

            per_block = np.moveaxis(sums, 1, 0)         # [nb', Tf, 3]
            n_samp = int(sums[:, :, 2].sum())
            bstrain = float(np.mean(self._n_orig[sel] / max(1, good.sum())) * self._origin_strain)
            if auto:
                # fine blocks of origins; independent blocks span twice the longest fitted window
                a, se, choices = auto_jackknife(
                    per_block, slopes, unit_strain=bstrain,
                    min_block=2.0 * float(taus.max()) / bstrain if bstrain > 0 else 0.0)
                base = {"tau_min": self._fit_range[0], "tau_max": self._fit_range[1],
                        "fit_taus": [float(t) for t in taus]}
                for i, key in enumerate(("x", "y", "xy")):
                    self._alpha[key] = estimate_from_choice(a[i], se[i], choices[i],
                                                            n_samples=n_samp, extra=dict(base))
                return
            a, se, _ = jackknife(per_block, slopes)
            base = {"tau_min": self._fit_range[0], "tau_max": self._fit_range[1],
                    "fit_taus": [float(t) for t in taus]}
            for i, key in enumerate(("x", "y", "xy")):
                self._alpha[key] = estimate_from_jackknife(
                    a[i], se[i], n_blocks=int(good.sum()), n_samples=n_samp, block_strain=bstrain,
                    extra=dict(base))

    # -- results ---------------------------------------------------------------------------------
    @result
    def tau(self) -> np.ndarray:
        return self._tau

    @result
    def lam(self) -> np.ndarray:
        """lambda [T,2] (D), columns x, y."""
        return self._lam

    @result
    def lam_stderr(self) -> np.ndarray:
        return self._lam_se

    @result
    def n_origins(self) -> np.ndarray:
        return self._n_orig

    def _alpha_est(self, key: str) -> Estimate:
        if self._fit_reason is not None:
            return Estimate.missing(self._fit_reason, tau_min=self._fit_range[0],
                                    tau_max=self._fit_range[1])
        return self._alpha[key]

    @result
    def alpha(self) -> Estimate:
        """Exponent of sqrt((lambda_x^2 + lambda_y^2)/2)."""
        return self._alpha_est("xy")

    @result
    def alpha_x(self) -> Estimate:
        return self._alpha_est("x")

    @result
    def alpha_y(self) -> Estimate:
        return self._alpha_est("y")

    @result
    def fit_range(self) -> tuple[float, float]:
        return self._fit_range

    @result
    def notes(self) -> list:
        return list(self._notes)

    @result
    def reason(self) -> Optional[str]:
        return self._reason

    def plot(self, ax: Any = None) -> Any:
        ax = self._axes(ax)
        for c, name in enumerate("xy"):
            ax.errorbar(self._tau, self._lam[:, c], yerr=self._lam_se[:, c], marker="o", ms=3,
                        lw=0.8, label=rf"$\lambda_{name}$")
        a = self.alpha
        if a.ok and np.any(self._fit_sel):
            t = self._tau[self._fit_sel]
            l0 = np.sqrt(np.mean(self._lam[self._fit_sel] ** 2, axis=1))
            c = np.exp(np.mean(np.log(l0) - a.value * np.log(t)))
            ax.plot(t, c * t ** a.value, "k-", lw=0.8, label=rf"$\alpha$ = {a.value:.3f}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$\tau$ (strain)")
        ax.set_ylabel(r"$\lambda / D$")
        ax.set_title(self._label, fontsize="small")
        ax.legend(fontsize="small")
        return ax


class PairDispersion(_Dispersion):
    """``lambda(tau)`` of pairs in contact at the window start, and its exponent ``alpha``.

    Parameters: ``tau_min``/``tau_max``/``n_tau`` (windows), ``fit_tau_min``/``fit_tau_max``
    (fit range; default the window range), ``n_blocks``, ``steady``, ``nonaffine``.
    Results: ``tau``, ``lam`` [T,2], ``lam_stderr``, ``alpha`` / ``alpha_x`` / ``alpha_y``
    (:class:`harness.stats.Estimate`), ``n_origins``, ``n_pairs`` (mean pairs per origin).
    """

    _label = "pairs in contact at the window start"

    def compute(self, traj: Trajectory) -> "PairDispersion":
        na = resolve_nonaffine(self.nonaffine, traj, self.steady)
        self.nonaffine = na
        st = na.steady_state
        ds = na.displacement
        nf = ds.shape[0]
        self._reason = st.reason
        frames = na.frames
        steps = traj.step[frames] if frames.size else np.zeros(0, np.int64)
        origins, pairs = [], []
        for o, s in enumerate(steps):
            cf = traj.contacts_at_step(int(s))
            if cf is not None:
                origins.append(o)
                pairs.append(np.asarray(cf.pairs, dtype=np.int64).reshape(-1, 2))
        origins = np.asarray(origins, np.int64)
        self._n_pairs = float(np.mean([p.shape[0] for p in pairs])) if pairs else 0.0
        if self._reason is None and origins.size == 0:
            self._reason = "no contact frames in the steady state"
        interval = st.interval
        if self._reason is None:
            lags, notes = choose_lags(interval, nf, lambda m: int(np.count_nonzero(origins + m <= nf - 1)),
                                      tau_min=self.tau_min, tau_max=self.tau_max, n_tau=self.n_tau,
                                      n_blocks=self.n_blocks)
        else:
            lags, notes = np.zeros(0, np.int64), []
        if self._reason is None and lags.size == 0:
            self._reason = f"fewer than {self.n_blocks} contact frames usable as window starts"
        self._notes = notes
        self._lags = lags
        n_long = int(np.count_nonzero(origins + lags.max() <= nf - 1)) if lags.size else 1
        mom = pair_moments(ds, origins, pairs, lags, self._n_sum_blocks(n_long))
        self._sums = mom["sums"]
        self._n_orig = mom["n_origins"]
        gaps = np.diff(origins)
        self._origin_strain = float(np.mean(gaps) * interval) if gaps.size else float(interval or 0)
        self._finish(interval if interval == interval else 0.0)
        return self._done()

    @result
    def n_pairs(self) -> float:
        return self._n_pairs


class SingleParticleDispersion(_Dispersion):
    """``lambda(tau)`` of single particles (rms non-affine displacement) and its exponent.

    Same parameters as :class:`PairDispersion`, plus ``tracers``: a computed
    :class:`harness.observables.TracerVelocities` on the same windows whose sums are reused.
    """

    _label = "single particles"

    def __init__(self, *args, tracers: Any = None, **kw):
        super().__init__(*args, **kw)
        self.tracers = tracers

    def compute(self, traj: Trajectory) -> "SingleParticleDispersion":
        na = resolve_nonaffine(self.nonaffine, traj, self.steady)
        self.nonaffine = na
        st = na.steady_state
        ds = na.displacement
        nf = ds.shape[0]
        self._reason = st.reason
        lags, notes = choose_lags(st.interval, nf, lambda m: nf - m, tau_min=self.tau_min,
                                  tau_max=self.tau_max, n_tau=self.n_tau, n_blocks=self.n_blocks)
        if self._reason is None and lags.size == 0:
            self._reason = "no window fits in the steady state with enough time origins"
        self._notes = notes
        self._lags = lags
        tr = self.tracers
        if (tr is not None and tr.computed and tr.nonaffine is na and lags.size
                and getattr(tr, "errors", "auto") == self.errors
                and np.all(np.isin(lags, tr.lags))):
            idx = np.searchsorted(tr.lags, lags)
            s5 = tr.block_sums[idx]
            n_orig = tr.n_origins[idx]
        else:
            n_long = int(nf - lags.max()) if lags.size else 1
            mom = displacement_moments(ds, lags, self._n_sum_blocks(n_long), fourth=False)
            s5, n_orig = mom["sums"], mom["n_origins"]
        self._sums = s5[:, :, [0, 1, 4]]
        self._n_orig = n_orig
        self._origin_strain = float(st.interval) if st.interval == st.interval else 0.0
        self._finish(st.interval if st.interval == st.interval else 0.0)
        return self._done()
