"""The summary of a small synthetic run is what the analysis gave before its observables were
put on one pattern (issue 15): every key, every string, every missing value and every number
(to float32-product rounding: the spectrum's sums are float32 BLAS products).

``tests/data/summary_golden.json`` was written by the analysis as it was before that change
(``python tests/test_summary_identity.py`` rewrites it: only for a deliberate change of the
analysis, with ``ANALYSIS_VERSION`` raised). Real runs: ``benchmarks/summary_identity.py``
compares the bytes of whole ``summary.json`` files.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from harness.case import Analysis
from harness.observables.synthetic import contacts_from_pairs, write_synthetic
from harness.trajectory import Trajectory

GOLDEN = Path(__file__).resolve().parent / "data" / "summary_golden.json"
REL, ABS = 1e-5, 1e-9
#: The spectral exponent is a slope fitted to log E(k) values of order 1 summed in float32
#: (BLAS): its rounding is absolute, ~1e-7 of those values, however near zero the slope is.
#: OpenBLAS picks its kernels (and so its summation order) by CPU: the synthetic spectrum's
#: slope of 6.2e-4 came out 0.00062286148 on the Xeon that wrote the golden file,
#: 0.00062288932 with OPENBLAS_CORETYPE=Haswell (an AMD EPYC) and 0.00062287267 with
#: Sandybridge, so its fields are compared to 1e-6 absolute.
ABS_FLOAT32_SLOPE = 1e-6
#: fixture name -> (store the optional per-step fields, analysis settings)
FIXTURES = {
    "stored_mser": (True, {"tau_max": 0.5, "n_tau": 8}),
    "frames_case": (False, {"steady_state_strain": 0.3, "tau_max": 0.4, "n_tau": 6,
                            "flatness_short_tau": 0.02, "diffusion_tau_min": 0.02}),
    "too_short": (True, {"steady_state_strain": 1.95}),
}


def _fixture(path: Path, store: bool) -> Path:
    n, frames = 80, 201
    rng = np.random.default_rng(15)
    pairs = np.stack([rng.integers(0, n, 2 * n), rng.integers(0, n, 2 * n)], axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    radius = rng.uniform(0.25, 0.75, n)
    radius *= 0.5 / radius.mean()
    # a relaxation then a steady state, so that MSER has something to truncate
    mu = 0.3 + 0.2 * np.exp(-np.arange(frames) / 15.0) + 0.01 * rng.normal(size=frames)
    return write_synthetic(
        path, radius=radius, s0=rng.uniform(size=(n, 2)), l0=9.0, h0=9.0, n_frames=frames,
        interval=0.01, tilt0=0.1, store_optional=store,
        increments=lambda k: 0.05 * rng.standard_t(5, size=(n, 2)),
        fluctuation=lambda k, x, c: rng.laplace(size=x.shape),
        contacts=lambda k, x, c: contacts_from_pairs(pairs) if k % 4 == 0 else None,
        stress=lambda k: np.array([[-1.0, mu[k]], [mu[k], -1.0]]))


def summaries(tmp: Path) -> dict:
    from harness.summary import _clean, analyse_trajectory

    out = {}
    for name, (store, settings) in FIXTURES.items():
        with Trajectory(_fixture(tmp / f"{name}.h5", store)) as traj:
            out[name] = _clean(analyse_trajectory(traj, Analysis(**settings)))
    return out


def _differences(a, b, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{path}: keys {sorted(set(a) ^ set(b))}"]
        return [d for k in a for d in _differences(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _differences(x, y, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        abs_tol = ABS_FLOAT32_SLOPE if ".spectral_exponent." in path else ABS
        return [] if math.isclose(a, b, rel_tol=REL, abs_tol=abs_tol) else [f"{path}: {a} != {b}"]
    return [] if (type(a) is type(b) and a == b) else [f"{path}: {a!r:.80} != {b!r:.80}"]


def test_summary_is_unchanged(tmp_path):
    golden = json.loads(GOLDEN.read_text())
    got = json.loads(json.dumps(summaries(tmp_path)))      # tuples to lists, as in the file
    diffs = _differences(golden, got)
    assert not diffs, f"{len(diffs)} differences, first: {diffs[:10]}"


if __name__ == "__main__":
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        GOLDEN.write_text(json.dumps(summaries(Path(tmp)), sort_keys=True, allow_nan=False,
                                     separators=(",", ":")) + "\n")
    print(f"wrote {GOLDEN} ({GOLDEN.stat().st_size} bytes)")
