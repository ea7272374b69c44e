"""Dispersion: ``lambda(tau)`` of pairs in contact and of single particles (paper Fig. 6).

* Pairs: for every steady-state window start with stored contacts and every pair (i, j) in
  contact there, the relative non-affine displacement over the window
  ``r_ij = [ds_j(t+tau) - ds_j(t)] - [ds_i(t+tau) - ds_i(t)]``; ``lambda_c = sqrt(<r_c^2>)``
  per component (in D), pooled over pairs and origins.
* Single particles: ``lambda_c = sqrt(<[ds_i(t+tau) - ds_i(t)]_c^2>)`` over particles and every
  time origin.
* Windows: from the finest resolution the file holds to ``tau_max``: the bursts below one frame
  (harness.observables.bursts; one step, 2, 3, 4, 6, 10, ... steps), else for single particles
  the one-step window, then whole frame lags (log spaced, as for the tracer velocities).
* The exponent ``alpha`` of ``lambda ~ tau^alpha``: least squares of ``log lambda`` on
  ``log tau`` over the windows in ``[fit_tau_min, fit_tau_max]`` (fixed in the case before the
  run), for x, y and for ``lambda = sqrt((lambda_x^2 + lambda_y^2)/2)`` (the headline value),
  with the jackknife error over blocks of time origins (block ``b`` of the burst origins and of
  the frame origins span about the same strain, so one jackknife runs over windows of both kinds).
  ``errors='auto'`` (the default): fine blocks of origins (at most FINE_BLOCKS) and the error from
  the integrated autocorrelation time of the jackknife influence series
  (harness.stats.auto_jackknife), with independent blocks of at least twice the longest window
  involved; fewer than MIN_BLOCKS such blocks: no error, and a reason. ``errors='fixed'``:
  ``n_blocks`` contiguous blocks. The values do not depend on the blocks.
  Also per decade (``alpha_per_decade``: each decade ``[10^k, 10^(k+1)]`` with at least
  ``MIN_FIT_POINTS`` windows) and the local slope ``d ln lambda / d ln tau`` between windows at
  least ``SLOPE_DECADES`` apart (``local_slope``), each with its jackknife error.
A range the data cannot support gives a reason ("not computed: ..."), never a NaN value.
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from harness.observables._base import Observable, SummaryPart, result, settings_or_default
from harness.observables._moments import choose_lags, displacement_moments, pair_moments
from harness.observables.bursts import BurstWindows
from harness.observables.nonaffine import resolve_nonaffine
from harness.observables.tracers import merge_block_axis, usable_bursts
from harness.stats import (FINE_BLOCKS, Estimate, auto_jackknife, estimate_from_choice,
                           estimate_from_jackknife, jackknife, loglog_slope)
from harness.trajectory import Trajectory

MIN_FIT_POINTS = 3
SLOPE_DECADES = 0.19   # local slopes between windows about 0.2 decade apart (the burst spacing)
_TOL = 1e-9


def _lam_xy(t: np.ndarray) -> np.ndarray:
    """[lambda_x, lambda_y, lambda_xy] from pooled [.., 3] sums (sx, sy, count)."""
    return np.stack([np.sqrt(t[..., 0] / t[..., 2]), np.sqrt(t[..., 1] / t[..., 2]),
                     np.sqrt(0.5 * (t[..., 0] + t[..., 1]) / t[..., 2])], axis=-1)


class _Dispersion(Observable):
    _label = "dispersion"
    #: summary.json names: the ``observables`` entry of alpha, the ``curves`` entry of lambda
    _summary_keys = ("", "")

    def __init__(self, tau_min: Optional[float] = None, tau_max: float = 1.0, n_tau: int = 20,
                 fit_tau_min: Optional[float] = None, fit_tau_max: Optional[float] = None,
                 n_blocks: int = 8, steady: Any = None, nonaffine: Any = None, bursts: Any = None,
                 errors: str = "auto"):
        self.tau_min, self.tau_max, self.n_tau = tau_min, float(tau_max), int(n_tau)
        self.fit_tau_min, self.fit_tau_max = fit_tau_min, fit_tau_max
        self.n_blocks = int(n_blocks)
        self.steady, self.nonaffine, self.bursts = steady, nonaffine, bursts
        self.errors = errors        # 'auto': from the correlation time; 'fixed': n_blocks blocks

    @classmethod
    def from_settings(cls, settings: Any = None, steady: Any = None, nonaffine: Any = None,
                      **inputs) -> "_Dispersion":
        """The windows of the settings and the fit range ``diffusion_tau_min`` ..
        ``diffusion_tau_max`` (each None: the window range); ``inputs``: ``bursts``, and for
        single particles ``tracers``."""
        a = settings_or_default(settings)
        lo = a.diffusion_tau_min if a.diffusion_tau_min is not None else a.tau_min
        hi = a.diffusion_tau_max if a.diffusion_tau_max is not None else a.tau_max
        return cls(a.tau_min, a.tau_max, a.n_tau, lo, hi, a.n_blocks, steady=steady,
                   nonaffine=nonaffine, **inputs)

    def _start(self, traj: Trajectory):
        """(non-affine displacement, steady state, ds [F,N,2], F) of ``compute``."""
        na = resolve_nonaffine(self.nonaffine, traj, self.steady)
        self.nonaffine = na
        self._reason = na.steady_state.reason
        return na, na.steady_state, na.displacement, na.displacement.shape[0]

    @property
    def _auto(self) -> bool:
        return self.errors != "fixed"

    def _n_sum_blocks(self, traj: Trajectory, st, n_origins_longest: int) -> int:
        """Blocks of origins the sums are kept for ('auto': fine blocks, the same for the frame
        and the burst windows, none empty; 'fixed': n_blocks)."""
        if not self._auto:
            return self.n_blocks
        cands = [FINE_BLOCKS, int(n_origins_longest)]
        if isinstance(self.bursts, BurstWindows) and self.bursts.computed:
            cands.append(self.bursts.n_blocks)
        elif st.reason is None:
            n_bursts = usable_bursts(traj, st)
            if n_bursts >= self.n_blocks:
                cands.append(n_bursts)
        return max(self.n_blocks, min(cands))

    def _bursts(self, traj: Trajectory, st, n_blocks: Optional[int] = None) -> BurstWindows:
        nb = self.n_blocks if n_blocks is None else n_blocks
        bw = self.bursts if isinstance(self.bursts, BurstWindows) else BurstWindows(nb, None, st)
        if not bw.computed:
            bw.compute(traj)
        self.bursts = bw
        return bw

    # subclasses fill self._tau [T], self._sums [T, nb, 3] (sx, sy, count), self._n_orig [T],
    # self._reason, self._notes, self._origin_strain
    def _finish(self) -> None:
        tau = self._tau
        nl = tau.size
        tot = self._sums.sum(axis=1) if nl else np.zeros((0, 3))
        with np.errstate(divide="ignore", invalid="ignore"):
            self._lam = np.sqrt(tot[:, 0:2] / tot[:, 2:3])
        self._lam_se = np.full((nl, 2), np.nan)
        unit = self._unit
        for li in range(nl):
            s = self._sums[li]
            s = s[s[:, 2] > 0]
            if self._auto and s.shape[0] >= 2:
                _, self._lam_se[li], _ = auto_jackknife(
                    s, lambda t: np.sqrt(t[0:2] / t[2]), unit_strain=unit,
                    min_block=self._min_block(float(tau[li])))
            else:
                _, self._lam_se[li], _ = jackknife(s, lambda t: np.sqrt(t[0:2] / t[2]))
        lo = self.fit_tau_min if self.fit_tau_min is not None else self.tau_min
        lo = float(lo) if lo is not None else (float(tau[0]) if nl else 0.0)
        hi = float(self.tau_max if self.fit_tau_max is None else self.fit_tau_max)
        self._fit_range = (lo, hi)
        self._fit_sel = (tau >= lo * (1 - _TOL)) & (tau <= hi * (1 + _TOL))
        fit, self._fit_reason = self._fit(lo, hi)
        self._alpha = fit
        self._per_decade = self._decades()
        self._slope = self._local_slopes()

    @property
    def _unit(self) -> Optional[float]:
        """Strain spanned by one block of origins of the sums."""
        return float(self._origin_strain) if self._origin_strain > 0 else None

    def _min_block(self, window: float) -> float:
        """Twice the window [strain] in blocks of origins (0 when the block strain is unknown)."""
        return 2.0 * window / self._origin_strain if self._origin_strain > 0 else 0.0

    def _fit(self, lo: float, hi: float) -> tuple[dict, Optional[str]]:
        """Estimates of alpha (keys x, y, xy) over [lo, hi], or a reason."""
        if self._reason is not None:
            return {}, self._reason
        sel = (self._tau >= lo * (1 - _TOL)) & (self._tau <= hi * (1 + _TOL))
        if np.count_nonzero(sel) < MIN_FIT_POINTS:
            have = ", ".join(f"{t:.3g}" for t in self._tau) or "none"
            return {}, (f"fewer than {MIN_FIT_POINTS} windows in the fit range [{lo:.4g}, {hi:.4g}] "
                        f"strain (measured windows: {have})")
        taus = self._tau[sel]
        sums = self._sums[sel]
        good = np.all(sums[:, :, 2] > 0, axis=0)       # blocks present at every fitted window
        sums = sums[:, good]

        def slopes(t: np.ndarray) -> np.ndarray:       # t: [Tf, 3] pooled
            lam = _lam_xy(t)
            return np.array([loglog_slope(taus, lam[:, c]) for c in range(3)])

        n_samp = int(sums[:, :, 2].sum())
        bstrain = float(self._origin_strain)
        base = {"tau_min": lo, "tau_max": hi, "fit_taus": [float(t) for t in taus]}
        if self._auto:
            # independent blocks of at least twice the longest fitted window
            a, se, ch = auto_jackknife(np.moveaxis(sums, 1, 0), slopes, unit_strain=self._unit,
                                       min_block=self._min_block(float(taus.max())))
            out = {key: estimate_from_choice(a[i], se[i], ch[i], n_samples=n_samp, extra=dict(base))
                   for i, key in enumerate(("x", "y", "xy"))}
        else:
            a, se, _ = jackknife(np.moveaxis(sums, 1, 0), slopes)
            out = {key: estimate_from_jackknife(a[i], se[i], n_blocks=int(good.sum()),
                                                n_samples=n_samp, block_strain=bstrain,
                                                extra=dict(base))
                   for i, key in enumerate(("x", "y", "xy"))}
        if not np.isfinite(a[2]):
            return {}, f"the fit over [{lo:.4g}, {hi:.4g}] strain is not finite (empty windows)"
        return out, None

    def _decades(self) -> list[dict]:
        """alpha (x/y mean) per decade [10^k, 10^(k+1)] of the measured windows."""
        if self._reason is not None or self._tau.size == 0:
            return []
        out = []
        k0 = math.floor(math.log10(self._tau[0]) + _TOL)
        k1 = math.ceil(math.log10(self._tau[-1]) - _TOL)
        for k in range(k0, k1):
            lo, hi = 10.0 ** k, 10.0 ** (k + 1)
            fit, why = self._fit(lo, hi)
            row = {"tau_min": lo, "tau_max": hi}
            if why is None:
                e = fit["xy"]
                row.update(value=e.value, stderr=e.stderr, n_windows=len(e.extra["fit_taus"]),
                           n_blocks=int(e.n_blocks))
                if e.stderr is None:
                    row["stderr_reason"] = e.reason or "standard error not computable"
                if "tau_int_strain" in e.extra:
                    row["tau_int_strain"] = e.extra["tau_int_strain"]
            else:
                row.update(value=None, stderr=None, reason=f"not computed: {why}")
            out.append(row)
        return out

    def _local_slopes(self) -> dict:
        """d ln lambda / d ln tau between window i and the first window >= SLOPE_DECADES above."""
        tau, sums = self._tau, self._sums
        mids, vals, ses, nbs = [], [], [], []
        if self._reason is None:
            last = -np.inf
            for i in range(tau.size):
                if math.log10(tau[i]) - last < 0.25 * SLOPE_DECADES:
                    continue    # a window next to the last start (an extra window of a check)
                j = np.flatnonzero(np.log10(tau / tau[i]) >= SLOPE_DECADES - _TOL)
                if j.size == 0:
                    break
                j = int(j[0])
                last = math.log10(tau[i])
                pair = sums[[i, j]]
                good = np.all(pair[:, :, 2] > 0, axis=0)
                dl = math.log(tau[j] / tau[i])

                def slope(t: np.ndarray) -> np.ndarray:    # t: [2, 3]
                    lam = _lam_xy(t)[:, 2]
                    return np.array([math.log(lam[1] / lam[0]) / dl if np.all(lam > 0) else np.nan])

                if self._auto:
                    # independent blocks of at least twice the longer window
                    v, se, ch = auto_jackknife(np.moveaxis(pair[:, good], 1, 0), slope,
                                               unit_strain=self._unit,
                                               min_block=self._min_block(float(tau[j])))
                    nbs.append(int(ch[0].n_blocks))
                else:
                    v, se, _ = jackknife(np.moveaxis(pair[:, good], 1, 0), slope)
                    nbs.append(int(np.count_nonzero(good)))
                mids.append(math.sqrt(tau[i] * tau[j]))
                vals.append(float(v[0]))
                ses.append(float(se[0]))
        return {"tau": np.array(mids), "slope": np.array(vals), "stderr": np.array(ses),
                "n_blocks": np.array(nbs, np.int64)}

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

    @result
    def source(self) -> np.ndarray:
        """'bursts', 'step' or 'frames' per window."""
        return self._source

    @result
    def local_slope(self) -> dict:
        """{'tau' (geometric mid-points), 'slope', 'stderr' (NaN: fewer than MIN_BLOCKS
        independent blocks), 'n_blocks'} of d ln lambda / d ln tau (x/y mean)."""
        return self._slope

    @result
    def alpha_per_decade(self) -> list:
        """[{tau_min, tau_max, value, stderr, n_windows, n_blocks, [stderr_reason] | reason}]
        per decade of the windows."""
        return list(self._per_decade)

    def _alpha_est(self, key: str) -> Estimate:
        if self._fit_reason is not None:
            return Estimate.missing(f"not computed: {self._fit_reason}", tau_min=self._fit_range[0],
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

    def to_dict(self) -> dict:
        """The ``diffusion_exponent`` (pairs) / ``diffusion_exponent_single`` entry of
        summary.json: alpha of the x/y mean, of x and y, per decade."""
        d = self.alpha.to_dict()
        d.setdefault("tau_min", self._fit_range[0])
        d.setdefault("tau_max", self._fit_range[1])
        d["x"] = self.alpha_x.brief()
        d["y"] = self.alpha_y.brief()
        d["per_decade"] = self.alpha_per_decade
        return d

    def curve(self) -> dict:
        """The ``pair_dispersion`` / ``single_dispersion`` curve of summary.json."""
        return {"tau": self._tau, "x": self._lam[:, 0], "y": self._lam[:, 1],
                "x_stderr": self._lam_se[:, 0], "y_stderr": self._lam_se[:, 1],
                "n_origins": self._n_orig, "unit": "D", "source": [str(x) for x in self._source],
                "local_slope": self._slope}

    def summary_part(self) -> SummaryPart:
        alpha, curve = self._summary_keys
        return SummaryPart(observables={alpha: self.to_dict()}, curves={curve: self.curve()})

    def _nothing_to_plot(self) -> Optional[str]:
        return self._reason or (None if self._tau.size else "no window measured")

    def _plot(self, ax: Any) -> Any:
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

    Parameters: ``tau_min``/``tau_max``/``n_tau`` (frame windows), ``fit_tau_min``/``fit_tau_max``
    (fit range; default the window range), ``n_blocks``, ``steady``, ``nonaffine``, ``bursts``
    (a :class:`BurstWindows` to reuse). Results: ``tau``, ``lam`` [T,2], ``lam_stderr``,
    ``alpha`` / ``alpha_x`` / ``alpha_y`` (:class:`harness.stats.Estimate`), ``alpha_per_decade``,
    ``local_slope``, ``n_origins``, ``n_pairs`` (mean pairs per frame origin), ``source``.
    """

    _label = "pairs in contact at the window start"
    _summary_keys = ("diffusion_exponent", "pair_dispersion")

    def compute(self, traj: Trajectory) -> "PairDispersion":
        na, st, ds, nf = self._start(traj)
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
        n_long = int(np.count_nonzero(origins + lags.max() <= nf - 1)) if lags.size else 1
        n_sum = self._n_sum_blocks(traj, st, n_long) if self._reason is None else self.n_blocks
        mom = pair_moments(ds, origins, pairs, lags, n_sum)
        tau, sums, n_orig = [lags * interval if lags.size else np.zeros(0)], [mom["sums"]], [mom["n_origins"]]
        source = ["frames"] * lags.size
        if self._reason is None:
            bw = self._bursts(traj, st, n_sum)
            if bw.available and bw.n_pairs > 0:
                keep = bw.tau < interval * (1 - _TOL)
                tau.insert(0, bw.tau[keep])
                sums.insert(0, bw.pair_sums[keep])
                n_orig.insert(0, np.full(int(keep.sum()), bw.n_origins))
                source = ["bursts"] * int(keep.sum()) + source
            else:
                self._notes.append(f"windows below one frame not measured: {bw.reason or 'no contacts at the burst origins'}")
        self._tau = np.concatenate(tau)
        nb_common = min(p.shape[1] for p in sums)     # a reused BurstWindows may have other blocks
        self._sums = np.concatenate([merge_block_axis(p, nb_common) for p in sums], axis=0)
        self._n_orig = np.concatenate(n_orig).astype(np.int64)
        self._source = np.array(source, dtype=object)
        strain = traj.strain[frames] if frames.size else np.zeros(1)
        self._origin_strain = float(strain[-1] - strain[0]) / nb_common if strain.size > 1 else 0.0
        self._finish()
        return self._done()

    @result
    def n_pairs(self) -> float:
        return self._n_pairs

    def curve(self) -> dict:
        d = {**super().curve(), "mean_pairs_per_origin": self._n_pairs}
        if self._reason:
            d["reason"] = self._reason
        return d

    def summary_part(self) -> SummaryPart:
        part = super().summary_part()
        part.notes = [f"pair dispersion: {n}" for n in self._notes]
        return part


class SingleParticleDispersion(_Dispersion):
    """``lambda(tau)`` of single particles (rms non-affine displacement) and its exponent.

    Same parameters as :class:`PairDispersion`, plus ``tracers``: a computed
    :class:`harness.observables.TracerVelocities` whose windows (one step to ``tau_max``) and
    sums are reused; without it the frame windows and the bursts are computed here.
    """

    _label = "single particles"
    _summary_keys = ("diffusion_exponent_single", "single_dispersion")

    def __init__(self, *args, tracers: Any = None, **kw):
        super().__init__(*args, **kw)
        self.tracers = tracers

    def compute(self, traj: Trajectory) -> "SingleParticleDispersion":
        na, st, ds, nf = self._start(traj)
        tr = self.tracers
        self._notes = []
        if (tr is not None and tr.computed and tr.nonaffine is na
                and getattr(tr, "errors", "auto") == self.errors):
            # displacement windows only: the one-step window of a file without bursts is built
            # from velocities, not from s (the dispersion starts at the bursts, else at one frame)
            keep = tr.source != "step"
            self._tau = tr.tau[keep]
            s5 = tr.block_sums[keep]
            self._n_orig = tr.n_origins[keep]
            self._source = tr.source[keep]
            if self._reason is None and tr.reason:
                self._reason = tr.reason
        else:
            lags, notes = choose_lags(st.interval, nf, lambda m: nf - m, tau_min=self.tau_min,
                                      tau_max=self.tau_max, n_tau=self.n_tau, n_blocks=self.n_blocks)
            self._notes = notes
            n_sum = (self._n_sum_blocks(traj, st, int(nf - lags.max())) if lags.size
                     and self._reason is None else self.n_blocks)
            mom = displacement_moments(ds, lags, n_sum, fourth=False)
            tau, s5, n_orig = [lags * st.interval], [mom["sums"]], [mom["n_origins"]]
            source = ["frames"] * lags.size
            if self._reason is None:
                bw = self._bursts(traj, st, n_sum)
                if bw.available:
                    keep = bw.tau < st.interval * (1 - _TOL)
                    tau.insert(0, bw.tau[keep])
                    s5.insert(0, bw.sums[keep])
                    n_orig.insert(0, np.full(int(keep.sum()), bw.n_origins))
                    source = ["bursts"] * int(keep.sum()) + source
            self._tau = np.concatenate(tau)
            nb_common = min(p.shape[1] for p in s5)
            s5 = np.concatenate([merge_block_axis(p, nb_common) for p in s5], axis=0)
            self._n_orig = np.concatenate(n_orig).astype(np.int64)
            self._source = np.array(source, dtype=object)
        if self._reason is None and self._tau.size == 0:
            self._reason = "no window fits in the steady state with enough time origins"
        self._sums = s5[:, :, [0, 1, 4]] if s5.shape[0] else np.zeros((0, self.n_blocks, 3))
        strain = traj.strain[st.frames] if st.frames.size else np.zeros(1)
        nb_sums = self._sums.shape[1] if self._sums.ndim == 3 else self.n_blocks
        self._origin_strain = float(strain[-1] - strain[0]) / nb_sums if strain.size > 1 else 0.0
        self._finish()
        return self._done()
