"""Step-by-step agreement of the reference engine with YADE (the core cross-check).

Both engines start from the same dense, sheared packing at rest (contact-free history) and run
the same plan with a frame every step: a short isotropic servo phase, then simple shear under the
sigma_yy servo, through a cell flip. The divergence curve is the largest position difference in
units of the smallest diameter against the step. YADE is also run against itself with a different
``verletDist`` (which changes its contact order, hence its summation order): that curve is the
floor of round-off chaos the reference curve should look like.

``python -m harness.agreement CASE [--out DIR]`` writes ``DIR/<case>/divergence.json``, which the
report plots.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Optional

import numpy as np

from harness.atomic import write_json_atomic
from harness.caseio import LoadedCase, load_case
from harness.run_plan import PhasePlan, make_plan
from harness.trajectory import Trajectory

#: The cell is pre-sheared to this H_xy/H_xx so that the flip (at 1/2) comes early in the run.
PRESHEAR = 0.493


@dataclasses.dataclass(frozen=True)
class AgreementSetup:
    compaction_steps: int = 50
    total_steps: int = 5000
    shear_rate: float = 0.25
    strain_rate_max: float = 0.02
    gain: float = 1.0
    dampings: tuple[float, ...] = (0.2, 0.0)


def sheared_initial_state(loaded: LoadedCase, path: Path) -> Path:
    """The case's compacted packing sheared (reference engine) to H_xy/H_xx = PRESHEAR, at rest."""
    from harness.engines.initial import build_initial_state, engine_params_for
    from reference_engine.simulate import MODE_SHEAR, Simulation
    from reference_engine.state import save_initial_state

    if path.exists():
        return path
    case = loaded.case
    p0 = float(case.protocol.pressure or 0.0)
    rate = float(case.protocol.shear.strain_rate_max or 0.02) if case.protocol.shear else 0.02
    sim = Simulation(build_initial_state(loaded, quiet=True), engine_params_for(loaded), track_nonaffine=False)
    while True:
        H = sim.synced_cell()
        left = PRESHEAR - H[0, 1] / H[0, 0]
        if left <= 0:
            break
        gdot = 0.05
        steps = max(1, min(500, int(left * H[0, 0] / H[1, 1] / (gdot * sim.params.dt))))
        sim.run(steps, mode=MODE_SHEAR, damping=0.2, p0=p0, gain=1.0, rate_max=rate, shear_rate=gdot)
    save_initial_state(path, sim.to_initial_state({"presheared": PRESHEAR}))
    return path


def _load(path: Path):
    with Trajectory(path) as t:
        pos = t.position(slice(None))
        vel = t.velocity(slice(None))
        contacts = [frozenset(map(tuple, t.contacts(c).pairs.tolist())) for c in range(t.contact_step.shape[0])]
        return {"pos": pos, "vel": vel, "contacts": contacts, "box": t.box.copy(), "radius": t.radius.copy(),
                "phase": t.phase.copy()}


def compare_runs(a: dict, b: dict) -> dict:
    """Per-step differences of two every-step trajectories of the same plan."""
    d_min = 2.0 * float(a["radius"].min())
    n = min(a["pos"].shape[0], b["pos"].shape[0])
    dx = np.abs(a["pos"][:n] - b["pos"][:n]).max(axis=(1, 2)) / d_min
    vmax = np.abs(b["vel"][:n]).max(axis=(1, 2))
    dv = np.abs(a["vel"][:n] - b["vel"][:n]).max(axis=(1, 2)) / np.where(vmax > 0, vmax, 1.0)
    mism = [k for k in range(min(len(a["contacts"]), len(b["contacts"])))
            if a["contacts"][k] != b["contacts"][k]]
    return {"dx_over_dmin": dx.tolist(), "dv_over_vmax": dv.tolist(),
            "first_contact_mismatch_step": mism[0] if mism else None, "steps": n - 1}


def flip_steps(box: np.ndarray) -> list[int]:
    return (np.nonzero(np.abs(np.diff(box[:, 0, 1])) > 0.25 * box[0, 0, 0])[0] + 1).tolist()


def run_agreement(loaded: LoadedCase, out: Path, setup: AgreementSetup = AgreementSetup()) -> dict:
    """Run reference, YADE and YADE' for each damping; write and return divergence.json's content."""
    from harness.engines.reference import run_reference
    from harness.engines.yade import run_yade

    case_dir = Path(out) / loaded.case.name / "agreement"
    case_dir.mkdir(parents=True, exist_ok=True)
    init = sheared_initial_state(loaded, case_dir / "initial_state.npz")
    base = make_plan(loaded.case, loaded.hash)
    p0 = float(loaded.case.protocol.pressure or 0.0)
    result = {"schema": "harness.divergence/1", "case": loaded.case.name, "runs": []}
    for lam in setup.dampings:
        plan = dataclasses.replace(base, phases=(
            PhasePlan("compaction", setup.compaction_steps, 1, lam, p0, setup.strain_rate_max, setup.gain),
            PhasePlan("shear", setup.total_steps - setup.compaction_steps, 1, lam, p0, setup.strain_rate_max,
                      setup.gain, setup.shear_rate, "servo")), contacts_every=1, variant="exact", threads=1)
        tag = f"damping_{lam:g}"
        ref = run_reference(loaded, plan, init, case_dir / f"reference_{tag}")
        yade = run_yade(loaded, plan, init, case_dir / f"yade_{tag}")
        yade2 = run_yade(loaded, dataclasses.replace(plan, verlet_dist=0.0), init, case_dir / f"yade_verlet0_{tag}")
        a, b, c = _load(ref.trajectory), _load(yade.trajectory), _load(yade2.trajectory)
        result["runs"].append({
            "damping": lam, "compaction_steps": setup.compaction_steps, "shear_rate": setup.shear_rate,
            "flips_reference": flip_steps(a["box"]), "flips_yade": flip_steps(b["box"]),
            "reference_vs_yade": compare_runs(a, b),
            "yade_vs_yade_verlet0": compare_runs(b, c),
            "verlet_dist": [plan.verlet_dist, 0.0],
            "wall_time_s": {"reference": ref.wall_time_s, "yade": yade.wall_time_s},
        })
        for t in (ref.trajectory, yade.trajectory, yade2.trajectory):
            Path(t).unlink()  # every-step trajectories are large; the curves are what we keep
    write_json_atomic(Path(out) / loaded.case.name / "divergence.json", result)
    return result


# ------------------------------------------------------------- the regimes the cases use
def _every_step(plan, phases, contacts_every: int = 1, threads: int = 1):
    return dataclasses.replace(plan, phases=tuple(phases), contacts_every=contacts_every,
                               variant="exact", threads=threads)


def compare_pair(loaded: LoadedCase, plan, init: Path, out_dir: Path, tag: str,
                 keep: bool = False) -> dict:
    """Reference and YADE on one plan from one initial state: the divergence curves."""
    from harness.engines.reference import run_reference
    from harness.engines.yade import run_yade

    ref = run_reference(loaded, plan, init, out_dir / f"reference_{tag}")
    yade = run_yade(loaded, plan, init, out_dir / f"yade_{tag}")
    a, b = _load(ref.trajectory), _load(yade.trajectory)
    n = min(a["box"].shape[0], b["box"].shape[0])
    ha, hb = a["box"][:n], b["box"][:n]
    # the same lattice when the second cell vectors differ by whole first ones
    k = np.round((ha[:, 0, 1] - hb[:, 0, 1]) / ha[:, 0, 0])
    shifted = hb.copy()
    shifted[:, :, 1] += k[:, None] * hb[:, :, 0]
    out = {"reference_vs_yade": compare_runs(a, b), "flips_reference": flip_steps(a["box"]),
           "flips_yade": flip_steps(b["box"]),
           "cell_representation_differs_at": np.flatnonzero(k != 0).tolist(),
           "max_cell_difference_same_lattice": float(np.abs(ha - shifted).max() / ha[0, 0, 0]),
           "wall_time_s": {"reference": ref.wall_time_s, "yade": yade.wall_time_s}}
    if not keep:
        for t in (ref.trajectory, yade.trajectory):
            Path(t).unlink()
    return out


def demo_shear_agreement(loaded: LoadedCase, out: Path, steps: int = 2000) -> dict:
    """The case's own shear phase (its inertial number, servo, ramps and damping) from its own
    compacted packing (e.g. the demo: 1000 discs, I = 1e-2), ``steps`` steps with a frame each."""
    from harness.engines.initial import ensure_initial_state

    case_dir = Path(out) / loaded.case.name / "agreement"
    init = ensure_initial_state(loaded, case_dir)
    base = make_plan(loaded.case, loaded.hash)
    shear = next(ph for ph in base.phases if ph.kind == "shear")
    plan = _every_step(base, [dataclasses.replace(shear, steps=int(steps), frame_every=1)],
                       contacts_every=10)
    res = compare_pair(loaded, plan, init, case_dir, "case_shear")
    res.update({"scenario": "the case's shear phase from its compacted packing", "steps": steps,
                "shear_rate": shear.shear_rate, "damping": shear.damping})
    return res


def prologue_flip_state(presheared: Path, path: Path) -> Path:
    """The presheared state with H01 moved by one whole H00 (the same lattice, H01/H00 beyond
    1/2): the first step's cell prologue must flip it back, before any force is computed."""
    from reference_engine.state import load_initial_state, save_initial_state

    st = load_initial_state(presheared)
    cell = st.cell.copy()
    cell[0, 1] += cell[0, 0] if cell[0, 1] / cell[0, 0] < 0 else -cell[0, 0]
    st = dataclasses.replace(st, cell=cell, meta={**st.meta, "prologue_flip": True})
    save_initial_state(path, st)
    return path


def prologue_flip_agreement(loaded: LoadedCase, out: Path, steps: int = 1000,
                            setup: AgreementSetup = AgreementSetup()) -> dict:
    """The agreement scenario (iso servo, then shear under the sigma_yy servo) started from a
    cell whose H01/H00 is beyond 1/2, so that the very first prologue flips it."""
    case_dir = Path(out) / loaded.case.name / "agreement"
    case_dir.mkdir(parents=True, exist_ok=True)
    pre = sheared_initial_state(loaded, case_dir / "initial_state.npz")
    init = prologue_flip_state(pre, case_dir / "initial_state_prologue_flip.npz")
    base = make_plan(loaded.case, loaded.hash)
    p0 = float(loaded.case.protocol.pressure or 0.0)
    lam = setup.dampings[0]
    plan = _every_step(base, [
        PhasePlan("compaction", setup.compaction_steps, 1, lam, p0, setup.strain_rate_max, setup.gain),
        PhasePlan("shear", steps - setup.compaction_steps, 1, lam, p0, setup.strain_rate_max,
                  setup.gain, setup.shear_rate, "servo")])
    res = compare_pair(loaded, plan, init, case_dir, "prologue_flip")
    res.update({"scenario": "first step flips the cell in its prologue", "steps": steps})
    return res


def threaded_against_serial(loaded: LoadedCase, out: Path, steps: int = 400,
                            threads: int = 2) -> dict:
    """The reference engine's threaded flavour against its serial one on the agreement
    scenario: the largest position and velocity differences (0 when bitwise equal)."""
    from harness.engines.reference import run_reference

    case_dir = Path(out) / loaded.case.name / "agreement"
    case_dir.mkdir(parents=True, exist_ok=True)
    init = sheared_initial_state(loaded, case_dir / "initial_state.npz")
    base = make_plan(loaded.case, loaded.hash)
    setup = AgreementSetup()
    p0 = float(loaded.case.protocol.pressure or 0.0)
    phases = [PhasePlan("compaction", setup.compaction_steps, 1, 0.2, p0, setup.strain_rate_max, setup.gain),
              PhasePlan("shear", steps - setup.compaction_steps, 1, 0.2, p0, setup.strain_rate_max,
                        setup.gain, setup.shear_rate, "servo")]
    runs = {}
    for t in (1, threads):
        r = run_reference(loaded, _every_step(base, phases, threads=t), init,
                          case_dir / f"reference_threads_{t}")
        runs[t] = _load(r.trajectory)
        Path(r.trajectory).unlink()
    a, b = runs[1], runs[threads]
    return {"threads": threads, "steps": steps,
            "max_abs_dx": float(np.abs(a["pos"] - b["pos"]).max()),
            "max_abs_dv": float(np.abs(a["vel"] - b["vel"]).max()),
            "same_contacts": a["contacts"] == b["contacts"],
            "same_cells": bool(np.array_equal(a["box"], b["box"])),
            "flips": flip_steps(a["box"])}


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m harness.agreement", description=__doc__.splitlines()[0])
    ap.add_argument("case")
    ap.add_argument("--out", default="reports")
    args = ap.parse_args(argv)
    res = run_agreement(load_case(args.case), Path(args.out))
    for run in res["runs"]:
        r, y = run["reference_vs_yade"], run["yade_vs_yade_verlet0"]
        print(f"damping {run['damping']}: flips at {run['flips_reference']} (YADE {run['flips_yade']})")
        for s in (1, 10, 100, 500, 1000, 2000, 3000, 4000, 5000):
            if s <= r["steps"]:
                print(f"  step {s:5d}  ref-yade dx/Dmin {r['dx_over_dmin'][s]:.2e}  "
                      f"yade-yade' {y['dx_over_dmin'][s]:.2e}")
        print(f"  first contact-set difference: ref-yade step {r['first_contact_mismatch_step']}, "
              f"yade-yade' step {y['first_contact_mismatch_step']}")
    print(json.dumps({"written": str(Path(args.out) / res["case"] / "divergence.json")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
