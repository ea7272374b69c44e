"""The initial state both engines start from, made once per case by the reference engine.

Stored as ``DIR/_initial_states/<key>.npz``, keyed by what it is made from
(:func:`harness.run_plan.preparation_key`): a case whose packing, material or preparation changed
gets a new one, any other change (the shear, the output, the checks) reuses it.
"""
from __future__ import annotations

import fcntl
import hashlib
import json
from pathlib import Path

import numpy as np

from harness.atomic import write_json_atomic
from harness.case import ExplicitPacking, GeneratedPacking, radius_bounds, time_step
from harness.caseio import LoadedCase
from harness.run_plan import preparation_key


def _key_hash(loaded: LoadedCase) -> str:
    text = json.dumps(preparation_key(loaded.case), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def engine_params_for(loaded: LoadedCase, *, variant: str = "exact", threads: int = 1):
    """The reference engine's fixed parameters for this case (the same values as the plan)."""
    from harness.run_plan import make_plan
    from reference_engine.simulate import EngineParams

    plan = make_plan(loaded.case, loaded.hash)
    m = plan.material
    return EngineParams(dt=plan.dt, young=m.young, poisson=m.poisson, friction_angle=m.friction_angle,
                        rotation=m.rotation, lz=plan.lz, skin=plan.skin, variant=variant,
                        threads=threads)


def build_initial_state(loaded: LoadedCase, *, quiet: bool = False):
    """Make the initial state of a case (explicit bodies, or a compacted random packing)."""
    from reference_engine.prepare import CompactionSpec, PackingSpec, compact, loose_packing
    from reference_engine.state import InitialState, disc_inertia, disc_mass

    case = loaded.case
    mat = case.material
    p = case.packing
    if isinstance(p, ExplicitPacking):
        r = np.array([b.radius for b in p.bodies], dtype=np.float64)
        mass = disc_mass(r, mat.density, mat.thickness)
        return InitialState(radius=r, mass=mass, inertia=disc_inertia(mass, r),
                            position=np.array([b.position for b in p.bodies], dtype=np.float64),
                            velocity=np.array([b.velocity for b in p.bodies], dtype=np.float64),
                            angular_velocity=np.array([b.angular_velocity for b in p.bodies], dtype=np.float64),
                            cell=np.array([[p.cell[0], 0.0], [0.0, p.cell[1]]]),
                            meta={"kind": "explicit"})
    assert isinstance(p, GeneratedPacking)
    prep = case.protocol.preparation
    assert prep is not None and case.protocol.pressure is not None
    loose = loose_packing(PackingSpec(n=p.n_particles, d_min=p.diameter.d_min, d_max=p.diameter.d_max,
                                      seed=p.seed, loose_solid_fraction=p.loose_solid_fraction,
                                      aspect_ratio=p.aspect_ratio, density=mat.density,
                                      thickness=mat.thickness))
    from harness.progress import bar

    # the compaction stops at convergence: a step counter with the servo's state, no total
    prep_bar = bar(None, f"preparing {case.name}", "step", quiet=quiet)

    def progress(step: int, pressure: float, unbalanced: float) -> None:
        if step % 10_000 == 0:
            prep_bar.update(step - prep_bar.n)
            prep_bar.set_postfix_str(f"P = {pressure:.4g}, unbalanced = {unbalanced:.3g}",
                                     refresh=False)

    state = compact(loose, engine_params_for(loaded, threads=case.numerics.threads),
                    CompactionSpec(pressure=float(case.protocol.pressure),
                                   strain_rate_max=prep.strain_rate_max, gain=prep.gain,
                                   damping=prep.damping, pressure_tolerance=prep.pressure_tolerance,
                                   unbalanced_force=prep.unbalanced_force, max_steps=prep.max_steps),
                    progress=progress)
    prep_bar.close()
    state.meta["dt"] = time_step(case)
    state.meta["radius_bounds"] = list(radius_bounds(case))
    return state


def ensure_initial_state(loaded: LoadedCase, case_dir: Path) -> Path:
    """Path of the case's initial state, made if missing.

    Initial states are shared by every case of the output folder with the same preparation key
    (``DIR/_initial_states/<key>.npz``: the points of a sweep that only change the shear reuse
    one packing); ``DIR/<case>/initial_state.json`` records which one a case used.
    """
    from reference_engine.state import save_initial_state

    case_dir = Path(case_dir)
    key = _key_hash(loaded)
    path = case_dir.parent / "_initial_states" / f"{key[:24]}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    # One maker per packing: parallel sweep points with the same packing wait for it.
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not path.exists():
            state = build_initial_state(loaded)
            save_initial_state(path, state)
            write_json_atomic(path.with_suffix(".json"), {"key": key, "made_for": loaded.case.name,
                                                          "meta": state.meta})
    write_json_atomic(case_dir / "initial_state.json", {"key": key, "path": str(path)})
    return path
