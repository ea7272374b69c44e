"""The velocity spectrum (paper Fig. 4) against known answers, on disordered sheared packings.

The discs sit on a jittered polydisperse packing (~1 disc per D^2, like a dense DEM packing)
in a cell sheared through flips, and their velocities are drawn per frame: uncorrelated
(white: beta = 0) or sampled from a Gaussian random field with a known power law (beta = 1.0,
1.24; ``harness.observables.synthetic.power_law_field``). The spectrum sees only the disc
velocities, exactly as it sees an engine's trajectory.
"""
from __future__ import annotations

import numpy as np
import pytest

from harness.observables import NonAffineDisplacement, VelocitySpectrum
from harness.observables._fourier import binned_loglog_slope
from harness.observables.spectrum import fourier_window
from harness.observables.synthetic import (jittered_packing, power_law_field,
                                           power_law_line_spectra, write_synthetic)
from harness.trajectory import Trajectory

N, FRAMES = 2000, 30


def _file(tmp_path, beta, n=N, frames=FRAMES, seed=5):
    rng = np.random.default_rng(seed)
    radius, s0, l0, h0 = jittered_packing(rng, n)
    if beta is None:
        fl = lambda k, x, c: rng.normal(size=x.shape)              # noqa: E731
    else:
        fl = lambda k, x, c: power_law_field(rng, x, c, beta)      # noqa: E731
    return write_synthetic(tmp_path / f"f_{beta}.h5", radius=radius, s0=s0, l0=l0, h0=h0,
                           n_frames=frames, interval=0.05, tilt0=0.2, fluctuation=fl)


def test_fourier_window_is_the_direct_sum():
    rng = np.random.default_rng(0)
    s = rng.uniform(-2, 3, size=(50, 2))           # unwrapped fractional coordinates
    u = rng.normal(size=(50, 2))
    tilt = 0.37
    c = fourier_window(s, u, 4, 3, tilt)
    for n0 in (0, 1, 4):
        for j in (-3, 0, 2):
            n1 = round(n0 * tilt) + j
            want = np.mean(u * np.exp(-2j * np.pi * (n0 * s[:, 0] + n1 * s[:, 1]))[:, None], axis=0)
            assert np.allclose(c[n0, j + 3], want)


@pytest.mark.parametrize("beta", [None, 1.0, 1.24])
def test_spectrum_recovers_the_exponent_on_disordered_discs(tmp_path, beta):
    """White disc velocities: beta = 0 +- 0.05 for every line and fit range; power-law fields:
    beta within 0.05 on the paper's range [D/L, 0.5], along x and across (Cartesian y)."""
    path = _file(tmp_path, beta)
    with Trajectory(path) as traj:
        assert np.count_nonzero(np.abs(np.diff(traj.box[:, 0, 1])) > 10) >= 1   # flips inside
        vs = VelocitySpectrum(steady=0.0).compute(traj)
    want = 0.0 if beta is None else beta
    v = vs.variants["step"]
    for variant, d in v.items():
        print(f"beta {want} {variant}: " + ", ".join(f"{k} {e.value:.3f}+-{e.stderr:.3f}"
                                                     for k, e in d.items()))
    assert vs.k_along[0] == pytest.approx(1 / traj_l0(path), rel=1e-6)
    assert vs.beta.extra["k_min"] == pytest.approx(vs.k_along[0])
    assert vs.beta is not None and vs.beta.value == v["with_lowest_mode"]["along"].value
    keys = ("along", "across", "along_x", "along_y", "across_x", "across_y")
    variants = ("with_lowest_mode", "without_lowest_mode") if beta is None else ("with_lowest_mode",)
    for variant in variants:
        for key in keys:
            e = v[variant][key]
            assert abs(e.value - want) < 0.05, (variant, key)
            assert e.stderr < 0.03, (variant, key)
    if beta is not None:
        # Against the exact exponent of the test field's own line spectra, binned as the
        # estimator bins them: every line, both fit ranges. Without the lowest mode the field's
        # across-flow spectrum is not a pure power law (its |q| < 1 plateau enters the first
        # bins through the sheared modes' k_y), so the nominal beta is not the answer there.
        with Trajectory(path) as traj:
            cells = np.asarray(traj.box[:]) / np.mean(2 * traj.radius)
        ka, ea, kc, ec = power_law_line_spectra(cells, beta, vs.k_max)
        assert ka == pytest.approx(vs.k_along) and kc == pytest.approx(vs.k_across)
        for variant in ("with_lowest_mode", "without_lowest_mode"):
            for key in keys:
                k, e = (ka, ea) if key.startswith("along") else (kc, ec)
                kmin = v[variant][key].extra["k_min"]
                exact = binned_loglog_slope(k, e, kmin, vs.k_max, vs.bins_per_decade)[0]
                e_ = v[variant][key]
                print(f"  {variant} {key}: exact {exact:.3f}, measured {e_.value:.3f} +- {e_.stderr:.3f}")
                # the lines' spectra (x and y averaged, the values reported) within 0.05; each
                # component alone is one realization of the field: within 3 standard errors
                tol = 0.05 if key in ("along", "across") else 3.0 * e_.stderr
                assert abs(e_.value - exact) < tol, (variant, key)
        # the x lines' spectrum is |k_x|^-beta exactly, with or without the lowest mode
        assert abs(v["without_lowest_mode"]["along"].value - want) < 0.05


def traj_l0(path):
    with Trajectory(path) as traj:
        return float(traj.box[0, 0, 0] / np.mean(2 * traj.radius))


def test_white_noise_normalisation(tmp_path):
    """Flat spectra at var/N per mode: sum E dk along x = var * (modes with n0 != 0) / N."""
    path = _file(tmp_path, None, frames=10)
    with Trajectory(path) as traj:
        vs = VelocitySpectrum(steady=0.0).compute(traj)
        n = traj.n_particles
    mx, my = vs.window_modes
    total = np.sum(vs.E["along_x"]) * vs.k_along[0]
    assert total == pytest.approx(2 * mx * (2 * my + 1) / n, rel=0.05)
    # across: bins 1/c apart, 2 mx + 1 rows of modes, both signs of k_y
    assert np.mean(vs.E["across_x"]) * vs.k_across[0] == pytest.approx(2 * (2 * mx + 1) / n, rel=0.05)


def test_tracer_windows_and_reasons(tmp_path):
    """Tracer-window fields: velocities from the non-affine displacement over tau; a window
    below one frame interval is 'not computed' with the reason, never NaN."""
    rng = np.random.default_rng(2)
    radius, s0, l0, h0 = jittered_packing(rng, 600)
    # 1.2 strain: four independent blocks of twice the 0.1 window fit (errors from the data)
    path = write_synthetic(tmp_path / "w.h5", radius=radius, s0=s0, l0=l0, h0=h0, n_frames=121,
                           interval=0.01, increments=lambda k: 0.01 * rng.normal(size=(600, 2)),
                           fluctuation=lambda k, x, c: rng.normal(size=x.shape))
    with Trajectory(path) as traj:
        na = NonAffineDisplacement(steady=0.0).compute(traj)
        vs = VelocitySpectrum(steady=0.0, taus=(1e-3, 0.1), nonaffine=na).compute(traj)
    assert "tau=0.001" in vs.field_reasons and "not computed" in vs.field_reasons["tau=0.001"]
    e = vs.variants["tau=0.1"]["with_lowest_mode"]["along"]
    assert e.stderr is not None and e.n_blocks >= 4
    assert abs(e.value) < 4 * e.stderr + 0.05          # independent increments: white
    assert vs.spectra["tau=0.1"]["tau"] == pytest.approx(0.1)
