"""Spatial power spectrum ``E(k)`` of the fluctuating velocity field (paper Fig. 4).

The paper: "the Fourier transform was performed over the fluctuating velocity field defined on a
fine grid by interpolating the velocities from particle centers"; 1D cross sections along the
flow (and perpendicular to it), x and y components averaged, ``E ~ k^-beta`` "from the smallest
wavenumber k = D/L up to a cut-off around k = 0.5", beta = 1.24, "quite similar ... at different
times".

Estimator: a direct Fourier sum over the disc centres, no grid
----------------------------------------------------------------
Any grid interpolation filters the field with its own kernel: the nearest-disc (Laguerre cell)
field used before gave beta = 0.24 on spatially uncorrelated disc velocities (a white field),
from the roll-off of the cell form factor. Here the Fourier coefficients of the field are summed
over the discs themselves, on the reciprocal lattice of the frame's cell ``H = [h0 h1]``::

    c(n0, n1) = (1/N) sum_i (u_i - <u>) exp(-2 pi i (n0 s0_i + n1 s1_i)),   s = H^-1 x,

with ``x`` the *unwrapped* centre: ``exp(2 pi i n.s)`` is periodic under every lattice
translation, so the Lees-Edwards-like image shift of the sheared cell (the image above a disc is
shifted by ``h1``, not by ``(0, c)``) is built in and unwrapping needs no care. The physical wave
vector of ``(n0, n1)`` is ``k = H^-T n``: ``k_x = n0 / l0`` and
``k_y = (n1 - n0 b / l0) / c`` (``l0 = H00``, ``b = H01``, ``c = H11``, all in D; ``k`` in 1/D).

* Along the flow (lines of constant y, Cartesian x; period ``l0`` exactly):
  ``E_along(k_x = n0/l0) = 2 l0 sum_j |c(n0, r + j)|^2``, ``|j| <= My``, ``r = round(n0 b/l0)``:
  the mean 1D spectrum of all such lines after a low-pass ``|k_y| <= My/c`` (about ``k_max``)
  across them; the window is centred on ``k_y = 0`` for every ``n0`` (within ``1/(2c)``).
* Across the flow (Cartesian y, *not* along ``h1``): a y line is not periodic over ``c`` in a
  sheared cell (its continuation is the line shifted by ``b``), so its spectrum is taken from the
  same 2D coefficients: the power of mode ``(n0, n1)`` sits at ``|k_y| = |n1 - n0 b/l0| / c``,
  summed over ``|n0| <= Mx`` (the low-pass along x) and shared linearly between the two nearest
  bins ``m/c`` (which keeps the total power and a flat spectrum flat). This is the spectrum of
  infinitely long Cartesian-y lines, binned at ``1/c``; at zero tilt it is the usual periodic one.
* ``Mx = floor(k_max l0)``, ``My = floor(k_max c)`` (first frame): the 2D window of modes ``R``.

Bias, measured and removed (``benchmarks/bench_observables.py`` prints it):
* Uncorrelated disc velocities: every ``|c|^2`` has the expectation ``var(u)/N``, so both line
  spectra are flat for any disc positions: beta = 0 without any correction (the grid's 0.24 is
  gone).
* A smooth field ``u(x)`` sampled at the discs: ``<|c(G)|^2> = sum_q P(q) S(G - q)``, ``P`` the
  field's spectrum and ``S(p) = |(1/N) sum_i exp(-i p x_i)|^2`` the structure factor of the disc
  centres (``S(0) = 1``). The ``q != G`` terms leak power from the strong low-k modes into every
  ``G``, a floor ``~ var S(G)`` that rises with ``k`` (``S`` of a dense packing grows towards
  its peak at ``k ~ 1/D``) and flattens the spectrum: beta = 1.24 was measured as 1.00 on a
  jittered dense packing and 0.62 on Poisson points without correction. The leakage is removed
  by solving the linear model on the window::

      <|c(G)|^2> = sum_{q in R} P(q) S(G - q) + (V - sum_R P) / N,     G in R,

  ``V`` the variance of the disc velocities (so the last term is the flat floor of what is not
  in ``R``: uncorrelated disc noise, power beyond the window), ``S`` the mean structure factor
  of ``STRUCTURE_FRAMES`` frames on the doubled window (its expectation; exact for the pooled
  spectrum when the field is independent of the positions). The real field gives
  ``P(-G) = P(G)``: half the window is solved, one LU factorisation (~2000 unknowns at
  N = 4000) for all fields and jackknife blocks. The spectrum reported is the measured one
  less the leakage, ``P(G) + (V - sum_R P) / N``: uncorrelated velocities stay flat (beta = 0),
  a field band-limited to ``R`` gives its own spectrum. Measured (tests/test_spectrum.py,
  ``--spectrum-bias`` of the benchmark): |beta - beta_true| <= 0.03 for beta = 0, 1.0, 1.24 on
  the paper's range ``[D/L, 0.5]``. Without the lowest mode the test field itself departs from
  the power law across the flow (its exact binned exponent, ``synthetic.power_law_line_spectra``,
  is 1.02 and 1.264 for 1.0 and 1.24: the ``|q| < 1`` plateau of its sheared modes); against
  that exact value the error is within 0.01 along x and +0.00 to +0.05 across y (mean +0.02,
  five fields).
  The ``k_y`` of a mode is taken as ``j / c`` in the leakage model (the tilt offset of at most
  half a mode, ``phi``, is kept only in the across-flow binning).
* Not removable: power beyond ``R`` (wavelengths below ~2 D, shorter than the disc spacing) folds
  into a flat floor that no estimator can tell from uncorrelated disc noise with ~1 disc per D^2
  (the Nyquist limit of the discs); it is counted as such and lowers beta of a field whose power
  law goes on past ``k = 0.5`` (measured in the benchmark).
The estimator assumes ``u`` independent of the local disc density.

Velocity fields analysed
------------------------
* ``step``: the one-step fluctuating velocities of the frames (``fluctuating_velocity`` when
  stored, else ``v - L x``), in ``gdot D``: the paper's Fig. 4.
* ``tau = ...`` (``taus``, strain): tracer-window velocities ``(s(t+tau) - s(t)) / tau`` from the
  non-affine displacement ``s`` (:class:`NonAffineDisplacement`), at the discs' positions at
  ``t``; needs a window of at least one frame interval, else "not computed: ...".

Fit: least squares of ``log E`` on ``log k`` after averaging both logs in bins of
1/``bins_per_decade`` decade on ``[k_min, k_max]``, ``k_min`` = ``D/l`` (the paper's range,
with the single lowest mode) and, as a variant, the second mode (without it). Headline
``beta``: one-step field, along the flow, x and y spectra averaged, ``[D/L, k_max]``: the
paper's definition. Error (``errors='auto'``, the default): the delete-one-frame jackknife
influence series and its integrated autocorrelation time (harness.stats.auto_jackknife), with
independent blocks of at least twice the field's window; fewer than MIN_BLOCKS such blocks: no
error, and a reason. ``errors='fixed'``: block jackknife over ``n_blocks`` contiguous blocks of
frames (time origins) in strain. Either way the leakage is removed from the pooled sums, inside
the jackknife, and the value is that of the pooled sums.
Cost: one ``(Mx+1) x N x (2My+5)`` product per frame and field, ``max_frames`` (32) time origins
per field, plus the structure factor of 4 frames and one LU factorisation.
"""
from __future__ import annotations

import math
from typing import Any, Optional, Sequence

import numpy as np

from harness.observables._base import Observable, SummaryPart, result, settings_or_default
from harness.observables._fourier import (EXTRA_ROWS, MIN_FIT_BINS, Deconvolution,  # noqa: F401
                                          across_weights, binned_loglog_slope, fourier_window,
                                          frame_power, structure_factor)
from harness.observables.frames import mean_diameter, resolve_steady
from harness.stats import (Estimate, auto_jackknife, block_edges, estimate_from_choice,
                           estimate_from_jackknife, jackknife)
from harness.trajectory import Trajectory

SUMMARY_TAUS = (1e-3, 1e-1)  # tracer windows of the summary's spectra [strain] (paper Fig. 4: any tau)
DEFINITION = ("one-step fluctuating velocities, 1D sections along the flow, x and y spectra "
              "averaged, fit [D/L, k_max] with the lowest mode (the paper's Fig. 4); direct "
              "Fourier sum over the discs, sampling leakage removed")
STRUCTURE_FRAMES = 4        # frames whose disc positions give the mean structure factor
NAMES = ("along_x", "along_y", "along", "across_x", "across_y", "across")


class _FieldSet:
    """Per-frame power of one velocity field (one-step or one tracer window), then the fit."""

    def __init__(self, label: str, shared: dict):
        self.label = label
        self.shared = shared                  # the structure factor, common to all fields
        self.power: list[np.ndarray] = []
        self.var: list[np.ndarray] = []
        self.strain: list[float] = []
        self.l0: list[float] = []
        self.c: list[float] = []
        self.wsum: Optional[np.ndarray] = None
        self.reason: Optional[str] = None

    def add(self, x: np.ndarray, u: np.ndarray, cell: np.ndarray, strain: float, mx: int,
            my: int, structure: bool = False) -> None:
        s = x @ np.linalg.inv(cell).T
        l0 = float(cell[0, 0])
        tilt = float(cell[0, 1]) / l0
        jy = my + EXTRA_ROWS
        p, v = frame_power(s, u, tilt, mx, jy)
        self.power.append(p)
        self.var.append(v)
        w = across_weights(tilt, mx, jy, my + 1)
        self.wsum = w if self.wsum is None else self.wsum + w
        sh = self.shared
        if structure or not sh.get("count"):     # at least one frame, whatever was asked
            sf = structure_factor(s, tilt, 2 * mx, 2 * jy)
            sh["sum"] = sf if "sum" not in sh else sh["sum"] + sf
            sh["count"] = sh.get("count", 0) + 1
            sh["n"] = s.shape[0]
        self.strain.append(strain)
        self.l0.append(l0)
        self.c.append(abs(float(np.linalg.det(cell))) / l0)

    def finish(self, n_blocks: int, k_min: Optional[float], k_max: float, bpd: float,
               errors: str = "auto", window: float = 0.0) -> None:
        """The spectra and the fits. ``errors='auto'``: one sample per frame, the error from
        their correlation time with independent blocks of at least ``2 window`` [strain];
        'fixed': ``n_blocks`` contiguous blocks of frames. The values are the same."""
        nf = len(self.power)
        self.n_frames = nf
        self.estimates: dict[str, dict[str, Estimate]] = {}
        if nf == 0:
            self.reason = self.reason or "no frame to analyse"
            self.k0 = self.k1 = np.zeros(0)
            self.E = {k: np.zeros(0) for k in NAMES}
            return
        sh = self.shared
        if "deconv" not in sh:
            mx, jy = self.power[0].shape[0] - 1, (self.power[0].shape[1] - 1) // 2
            sh["deconv"] = Deconvolution(sh["sum"] / sh["count"], mx, jy, sh["n"])
        dec: Deconvolution = sh["deconv"]
        l0, c = float(np.mean(self.l0)), float(np.mean(self.c))
        ma1, nj = self.power[0].shape[0], self.power[0].shape[1]
        jy = (nj - 1) // 2
        my = jy - EXTRA_ROWS
        wacross = (self.wsum / nf)[1:]                    # bins 1..my: [my, mx+1, 2jy+1]
        mid = np.abs(np.arange(-jy, jy + 1)) <= my
        self.k0 = np.arange(1, ma1) / l0
        self.k1 = np.arange(1, my + 1) / c
        flat = np.stack([np.concatenate([p.ravel(), v, [1.0]]) for p, v in zip(self.power, self.var)])
        edges = block_edges(nf, n_blocks)
        nb = edges.size - 1
        sums = np.add.reduceat(flat, edges[:-1], axis=0)
        npw = ma1 * nj * 2
        k0, k1 = self.k0, self.k1
        kmins = {"with_lowest_mode": (k_min if k_min is not None else k0[0],
                                      k_min if k_min is not None else k1[0]),
                 "without_lowest_mode": (k0[1] if k0.size > 1 else np.inf,
                                         k1[1] if k1.size > 1 else np.inf)}

        def spectra(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            n = t[-1]
            pbar = t[:npw].reshape(ma1, nj, 2) / n
            var = t[npw:npw + 2] / n
            ea = np.empty((ma1 - 1, 2))
            ec = np.empty((my, 2))
            for comp in range(2):
                ps = dec.solve(pbar[:, :, comp], var[comp])
                ps[0] *= 2.0                              # n0 = 0: j and -j, only j > 0 solved
                ea[:, comp] = 2.0 * l0 * ps[1:, mid].sum(axis=1)
                ec[:, comp] = c * np.einsum("mab,ab->m", wacross, ps)
            return ea, ec

        def betas(t: np.ndarray) -> np.ndarray:
            ea, ec = spectra(t)
            out = []
            for kmin0, kmin1 in kmins.values():
                for spec, k, kmin in ((ea, k0, kmin0), (ec, k1, kmin1)):
                    for col in (spec[:, 0], spec[:, 1], spec.mean(axis=1)):
                        out.append(binned_loglog_slope(k, col, kmin, k_max, bpd)[0])
            return np.array(out)

        tot = sums.sum(axis=0)
        ea, ec = spectra(tot)
        self.E = {"along_x": ea[:, 0], "along_y": ea[:, 1], "along": ea.mean(axis=1),
                  "across_x": ec[:, 0], "across_y": ec[:, 1], "across": ec.mean(axis=1)}
        st = np.asarray(self.strain)
        bstrain = float((st[-1] - st[0]) * nf / max(1, nf - 1) / nb) if nf > 1 else None
        choices = None
        if errors != "fixed":
            # frames are not evenly spaced after thinning only at the ends: the mean spacing
            unit = float((st[-1] - st[0]) / (nf - 1)) if nf > 1 and st[-1] > st[0] else None
            _, se, choices = auto_jackknife(flat, betas, unit_strain=unit,
                                            min_block=2.0 * window / unit if unit else 0.0)
            theta = betas(tot)          # the value from the same pooled sums as 'fixed'
        else:
            theta, se, _ = jackknife(sums, betas)
        i = 0
        for variant, (kmin0, kmin1) in kmins.items():
            self.estimates[variant] = {}
            for name in NAMES:
                kmin = kmin0 if name.startswith("along") else kmin1
                k = k0 if name.startswith("along") else k1
                nbins = binned_loglog_slope(k, self.E[name], kmin, k_max, bpd)[1]
                extra = {"k_min": float(kmin), "k_max": float(k_max), "n_bins": int(nbins),
                         "field": self.label}
                if not np.isfinite(theta[i]):
                    self.estimates[variant][name] = Estimate.missing(
                        f"not computed: fewer than {MIN_FIT_BINS} log-k bins, or a spectrum value "
                        f"<= 0 after the floor correction, in [{kmin:.4g}, {k_max:.4g}] 1/D "
                        f"({nf} frames; cell {l0:.3g} x {c:.3g} D)", **extra)
                elif choices is not None:
                    self.estimates[variant][name] = estimate_from_choice(
                        theta[i], se[i], choices[i], n_samples=nf, extra=extra)
                else:
                    self.estimates[variant][name] = estimate_from_jackknife(
                        theta[i], se[i], n_blocks=nb, n_samples=nf, block_strain=bstrain,
                        extra=extra)
                i += 1


def _thin(idx: np.ndarray, n: int) -> np.ndarray:
    if idx.size <= n:
        return idx
    return idx[np.unique(np.round(np.linspace(0, idx.size - 1, n)).astype(np.int64))]


class VelocitySpectrum(Observable):
    """``E(k)`` along and across the flow and the exponent ``beta`` (see the module docstring).

    Parameters: ``k_min`` (None: D/l), ``k_max`` (1/D), ``taus`` (tracer windows [strain] also
    analysed; needs ``nonaffine``), ``max_frames`` (time origins per field, evenly thinned),
    ``n_blocks``, ``bins_per_decade``, ``source`` ('auto': ``fluctuating_velocity`` when stored,
    'frames': ``v - L x``), ``steady``, ``nonaffine`` (a :class:`NonAffineDisplacement`).
    Results: ``k_along`` [M0], ``k_across`` [M1] (1/D), ``E`` {'along_x', ..., 'across'}
    ((gdot D)^2 D, one-step field, floor-corrected), ``beta`` (headline Estimate), ``betas``
    (one-step, with the lowest mode, by name), ``variants`` ({field: {'with_lowest_mode' |
    'without_lowest_mode': {name: Estimate}}}, fields 'step' and 'tau=...'), ``spectra``
    ({field: {'k_along', 'k_across', 'E': {...}}}), ``field_reasons``, ``n_frames``, ``reason``.
    In summary.json: ``spectral_exponent`` (``to_dict``), ``curves.spectrum`` (``curve``).
    """

    def __init__(self, k_min: Optional[float] = None, k_max: float = 0.5,
                 taus: Sequence[float] = (), max_frames: int = 32, n_blocks: int = 8,
                 bins_per_decade: float = 10.0, source: str = "auto", steady: Any = None,
                 nonaffine: Any = None, errors: str = "auto"):
        if source not in ("auto", "stored", "frames"):
            raise ValueError("source must be 'auto', 'stored' or 'frames'")
        self.k_min, self.k_max = k_min, float(k_max)
        self.taus = tuple(float(t) for t in taus)
        self.max_frames, self.n_blocks = int(max_frames), int(n_blocks)
        self.bins_per_decade = float(bins_per_decade)
        self.source, self.steady, self.nonaffine = source, steady, nonaffine
        self.errors = errors        # 'auto': from the correlation time; 'fixed': n_blocks blocks

    @classmethod
    def from_settings(cls, settings: Any = None, steady: Any = None,
                      nonaffine: Any = None) -> "VelocitySpectrum":
        """The fit range of the settings (``spectrum_k_min``, ``spectrum_k_max``) and the
        tracer windows ``SUMMARY_TAUS``."""
        a = settings_or_default(settings)
        return cls(k_min=a.spectrum_k_min, k_max=a.spectrum_k_max, taus=SUMMARY_TAUS,
                   n_blocks=a.n_blocks, steady=steady, nonaffine=nonaffine)

    @staticmethod
    def label(tau: Optional[float]) -> str:
        return "step" if tau is None else f"tau={tau:g}"

    def compute(self, traj: Trajectory) -> "VelocitySpectrum":
        st = resolve_steady(self.steady, traj)
        self._steady = st
        self._reason = st.reason
        d = mean_diameter(traj)
        stored = traj.has("fluctuating_velocity")
        if self.source == "stored" and not stored:
            raise ValueError(f"{traj.path}: no stored fluctuating_velocity; use source='frames'")
        self._used = "stored" if (stored and self.source != "frames") else "frames"
        shared: dict = {}
        sets = {"step": _FieldSet("step", shared)}
        frames = st.frames
        self._mxy: Optional[tuple[int, int]] = None

        def window(cell: np.ndarray) -> tuple[int, int]:
            if self._mxy is None:
                l0 = float(cell[0, 0])
                c = abs(float(np.linalg.det(cell))) / l0
                self._mxy = (int(math.floor(self.k_max * l0 + 1e-9)),
                             int(math.floor(self.k_max * c + 1e-9)))
            return self._mxy

        if self._reason is None:
            sel = _thin(frames, self.max_frames)
            sfr = set(_thin(sel, STRUCTURE_FRAMES).tolist())
            for k in sel:
                L = traj.velocity_gradient[k]
                gdot = float(L[0, 1])
                if gdot == 0.0:
                    continue
                x = np.asarray(traj.position(int(k)), dtype=np.float64)
                if self._used == "stored":
                    u = np.asarray(traj.fluctuating_velocity(int(k)), dtype=np.float64)
                else:
                    u = np.asarray(traj.velocity(int(k)), dtype=np.float64) - x @ L.T
                cell = traj.box[k] / d
                sets["step"].add(x / d, u / (gdot * d), cell, float(traj.strain[k]), *window(cell),
                                 structure=int(k) in sfr)
            if not sets["step"].power:
                sets["step"].reason = "no steady-state frame with a non-zero shear rate"
        for tau in self.taus:
            fs = sets.setdefault(self.label(tau), _FieldSet(self.label(tau), shared))
            if self._reason is not None:
                fs.reason = self._reason
                continue
            self._tau_field(traj, fs, tau, d, window)
        for fs in sets.values():
            if fs.reason is None or not fs.power:
                fs.finish(self.n_blocks, self.k_min, self.k_max, self.bins_per_decade,
                          errors=self.errors, window=float(getattr(fs, "tau_actual", 0.0)))
        self._sets = sets
        step = sets["step"]
        self._k0, self._k1, self._E = step.k0, step.k1, step.E
        if self._reason is None and step.reason:
            self._reason = step.reason
        return self._done()

    def _tau_field(self, traj: Trajectory, fs: _FieldSet, tau: float, d: float, window) -> None:
        na = self.nonaffine
        if na is None:
            fs.reason = "not computed: no non-affine displacement given for tracer windows"
            return
        if not na.computed:
            na.compute(traj)
        frames, strain = na.frames, na.strain
        if frames.size < 2:
            fs.reason = "not computed: fewer than 2 steady-state frames"
            return
        interval = float(np.median(np.diff(strain)))
        lag = int(round(tau / interval))
        if lag < 1 or abs(lag * interval - tau) > 0.5 * interval or lag >= frames.size:
            fs.reason = (f"not computed: window tau = {tau:g} is not a whole number of frame "
                         f"intervals ({interval:.4g} strain) within the {frames.size} steady "
                         f"frames")
            return
        ds = na.displacement
        sel = _thin(np.arange(frames.size - lag), self.max_frames)
        sfr = set(_thin(sel, STRUCTURE_FRAMES).tolist()) if not fs.shared.get("count") else set()
        for i in sel:
            t = float(strain[i + lag] - strain[i])
            u = (ds[i + lag] - ds[i]) / t                 # D per strain = gdot D
            k = int(frames[i])
            cell = traj.box[k] / d
            fs.add(np.asarray(traj.position(k), dtype=np.float64) / d, u, cell, float(strain[i]),
                   *window(cell), structure=int(i) in sfr)
        fs.tau_actual = float(lag * interval)

    # -- results ---------------------------------------------------------------------------------
    @result
    def k_along(self) -> np.ndarray:
        return self._k0

    @result
    def k_across(self) -> np.ndarray:
        return self._k1

    @result
    def E(self) -> dict:
        return dict(self._E)

    @result
    def beta(self) -> Estimate:
        if self._reason is not None:
            return Estimate.missing(self._reason, k_min=self.k_min, k_max=self.k_max)
        return self._sets["step"].estimates["with_lowest_mode"]["along"]

    @result
    def betas(self) -> dict:
        if self._reason is not None:
            return {}
        return dict(self._sets["step"].estimates["with_lowest_mode"])

    @result
    def variants(self) -> dict:
        return {lab: dict(fs.estimates) for lab, fs in self._sets.items()
                if getattr(fs, "estimates", None)}

    @result
    def field_reasons(self) -> dict:
        return {lab: fs.reason for lab, fs in self._sets.items() if fs.reason}

    @result
    def spectra(self) -> dict:
        return {lab: {"k_along": fs.k0, "k_across": fs.k1, "E": dict(fs.E),
                      "n_frames": fs.n_frames, "tau": getattr(fs, "tau_actual", None)}
                for lab, fs in self._sets.items() if hasattr(fs, "k0")}

    @result
    def window_modes(self) -> tuple[int, int]:
        """(Mx, My): the 2D window of modes (along x, across y)."""
        return self._mxy or (0, 0)

    @result
    def n_frames(self) -> int:
        return getattr(self._sets["step"], "n_frames", 0)

    @result
    def source_used(self) -> str:
        return self._used

    @result
    def reason(self) -> Optional[str]:
        return self._reason

    def to_dict(self) -> dict:
        """The ``spectral_exponent`` entry of summary.json: the headline beta, its components,
        and every field (one step, tracer windows) with and without the lowest mode."""
        d = self.beta.to_dict()
        d.setdefault("k_min", self.beta.extra.get("k_min"))
        d.setdefault("k_max", self.k_max)
        d["components"] = {k: v.brief() for k, v in self.betas.items()}
        d["definition"] = DEFINITION
        d["window_modes"] = list(self.window_modes)
        d["n_frames"] = self.n_frames
        variants: dict = {}
        for lab, per in self.variants.items():
            variants[lab] = {var: {k: v.brief() for k, v in e.items()} for var, e in per.items()}
        for lab, why in self.field_reasons.items():
            variants.setdefault(lab, {})["reason"] = why
        d["variants"] = variants
        wl = self.variants.get("step", {}).get("without_lowest_mode", {})
        if "along" in wl:
            d["without_lowest_mode"] = wl["along"].brief()
        return d

    def curve(self) -> dict:
        """The ``spectrum`` curve of summary.json: E(k) of the one-step field and the others."""
        d = {"k_along": self._k0, "k_across": self._k1, **self.E,
             "unit_k": "1/D", "unit_E": "(gdot D)^2 D",
             "fields": {lab: {"k_along": f["k_along"], "k_across": f["k_across"],
                              "along": f["E"].get("along"), "across": f["E"].get("across"),
                              "tau": f["tau"], "n_frames": f["n_frames"]}
                        for lab, f in self.spectra.items() if lab != "step"}}
        if self._reason:
            d["reason"] = self._reason
        return d

    def summary_part(self) -> SummaryPart:
        return SummaryPart(observables={"spectral_exponent": self.to_dict()},
                           curves={"spectrum": self.curve()},
                           analysis={"spectrum_source": self._used})

    def _nothing_to_plot(self) -> Optional[str]:
        return self._reason or (None if self._k0.size else "no spectrum")

    def _plot(self, ax: Any) -> Any:
        E = self.E
        for key, k, ls in (("along_x", self._k0, "-"), ("along_y", self._k0, "-"),
                           ("across_x", self._k1, "--"), ("across_y", self._k1, "--")):
            if k.size and np.any(E[key] > 0):
                ax.loglog(k, np.where(E[key] > 0, E[key], np.nan), ls, lw=0.8,
                          label=key.replace("_", " "))
        b = self.beta
        if b.ok and self._k0.size:
            kmin = b.extra.get("k_min") or self._k0[0]
            sel = (self._k0 >= kmin * (1 - 1e-9)) & (self._k0 <= self.k_max)
            kk = self._k0[sel]
            ee = E["along"][sel]
            cst = math.exp(float(np.mean(np.log(ee) + b.value * np.log(kk))))
            ax.loglog(kk, cst * kk ** -b.value, "k-", lw=1.0, label=rf"$\beta$ = {b.value:.3f}")
        ax.axvline(self.k_max, color="grey", lw=0.5)
        ax.set_xlabel(r"$k$ (1/D)")
        ax.set_ylabel(r"$E(k)$ $((\dot\gamma D)^2 D)$")
        ax.legend(fontsize="small")
        return ax
