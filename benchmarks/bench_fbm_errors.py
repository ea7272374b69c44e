"""Are the claimed errors right on trajectories with a known answer? Fractional Brownian motion.

    .venv/bin/python benchmarks/bench_fbm_errors.py [--realizations 12] [--n 2000]
        [--frames 1000] [--hurst 0.9] [--window 100] [--fit-frames 50] [--dir /tmp/fbm]

Each realization is a synthetic trajectory (harness.observables.synthetic, the real
``TrajectoryWriter``) of ``--n`` discs whose non-affine displacements are independent fBm paths
with Hurst exponent H (exact, circulant embedding), in a cell in simple shear, one frame every
0.005 strain. Single-particle dispersion gives lambda ~ tau^H (alpha = H); the tracer flatness
is 0 at every window (Gaussian). Over fresh realizations the script reports, for alpha (fit
over windows up to ``--fit-frames`` frames) and for the flatness at ``--window`` frames, the mean,
the sd across realizations and the rms of the claimed standard errors, with the errors of
this harness ('auto': from the measured correlation time, blocks >= 2 windows) and with the
former fixed eight blocks ('fixed'). A ratio sd/rms(se) near 1 means honest errors.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np


def fgn(rng: np.random.Generator, n: int, hurst: float, size: int) -> np.ndarray:
    """``size`` independent fractional Gaussian noise series of length ``n`` (unit variance):
    Davies-Harte circulant embedding (exact)."""
    k = np.arange(n + 1, dtype=np.float64)
    gamma = 0.5 * (np.abs(k + 1) ** (2 * hurst) - 2 * np.abs(k) ** (2 * hurst)
                   + np.abs(k - 1) ** (2 * hurst))
    row = np.concatenate([gamma, gamma[-2:0:-1]])           # circulant first row, length 2n
    lam = np.fft.fft(row).real
    if lam.min() < -1e-9 * lam.max():
        raise ValueError("circulant embedding not positive")
    lam = np.clip(lam, 0.0, None)
    m = row.size
    z = rng.normal(size=(size, m)) + 1j * rng.normal(size=(size, m))
    w = np.fft.fft(np.sqrt(lam / m) * z, axis=1)
    return w.real[:, :n]


def realization(path: Path, rng, n: int, frames: int, hurst: float, step: float = 0.02) -> Path:
    from harness.observables.synthetic import write_synthetic

    inc = fgn(rng, frames - 1, hurst, 2 * n).reshape(n, 2, frames - 1).transpose(2, 0, 1) * step
    radius = rng.uniform(0.25, 0.75, n)
    radius *= 0.5 / radius.mean()
    side = math.sqrt(n * math.pi * 0.25 / 0.8)
    return write_synthetic(path, radius=radius, s0=rng.uniform(size=(n, 2)), l0=side, h0=side,
                           n_frames=frames, interval=0.005, increments=lambda k: inc[k])


def analyse(path: Path, window: int, fit_frames: int, errors: str) -> dict:
    from harness.observables import (NonAffineDisplacement, SingleParticleDispersion,
                                     TracerVelocities)
    from harness.trajectory import Trajectory

    tau_w, tau_fit = window * 0.005, fit_frames * 0.005
    with Trajectory(path) as traj:
        na = NonAffineDisplacement(steady=0.0).compute(traj)
        tv = TracerVelocities(tau_max=tau_fit, n_tau=12, extra_taus=(tau_w,), nonaffine=na,
                              errors=errors).compute(traj)
        sp = SingleParticleDispersion(tau_max=tau_fit, n_tau=12, nonaffine=na, tracers=tv,
                                      errors=errors).compute(traj)
    f = tv.flatness_at(tau_w)
    return {"alpha": [sp.alpha.value, sp.alpha.stderr], "flatness": [f.value, f.stderr],
            "alpha_reason": sp.alpha.reason, "flatness_reason": f.reason,
            "flatness_tau_int_strain": f.extra.get("tau_int_strain"),
            "alpha_tau_int_strain": sp.alpha.extra.get("tau_int_strain")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realizations", type=int, default=12)
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--hurst", type=float, default=0.9)
    ap.add_argument("--window", type=int, default=100)
    ap.add_argument("--fit-frames", type=int, default=50)
    ap.add_argument("--seed", type=int, default=20021)
    ap.add_argument("--dir", default="/tmp/fbm")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    d = Path(args.dir)
    d.mkdir(parents=True, exist_ok=True)
    rows = {"auto": [], "fixed": []}
    for r in range(args.realizations):
        path = realization(d / f"fbm_{r}.h5", rng, args.n, args.frames, args.hurst)
        for errors in rows:
            rows[errors].append(analyse(path, args.window, args.fit_frames, errors))
        path.unlink()
        a = rows["auto"][-1]
        print(f"realization {r + 1}/{args.realizations}: alpha {a['alpha'][0]:.4f} "
              f"(se auto {a['alpha'][1]}, fixed {rows['fixed'][-1]['alpha'][1]:.2g}); F({args.window} "
              f"frames) {a['flatness'][0]:.4f} (se auto {a['flatness'][1]}, fixed "
              f"{rows['fixed'][-1]['flatness'][1]:.2g})", flush=True)
    out = {"settings": vars(args), "results": {}}
    for what, truth in (("alpha", args.hurst), ("flatness", 0.0)):
        v = np.array([x[what][0] for x in rows["auto"]], float)
        res = {"truth": truth, "mean": float(v.mean()), "sd_across_realizations": float(v.std(ddof=1))}
        for errors, rr in rows.items():
            se = np.array([np.nan if x[what][1] is None else x[what][1] for x in rr], float)
            rms = float(np.sqrt(np.nanmean(se ** 2))) if np.isfinite(se).any() else None
            res[errors] = {"rms_claimed_stderr": rms, "n_with_stderr": int(np.isfinite(se).sum()),
                           "sd_over_rms_stderr": (res["sd_across_realizations"] / rms) if rms else None}
        out["results"][what] = res
        print(f"{what:9s} truth {truth:g}: mean {res['mean']:.4f}, sd {res['sd_across_realizations']:.3g}; "
              f"auto rms(se) {res['auto']['rms_claimed_stderr']} ratio {res['auto']['sd_over_rms_stderr']}; "
              f"fixed rms(se) {res['fixed']['rms_claimed_stderr']:.3g} ratio {res['fixed']['sd_over_rms_stderr']:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
