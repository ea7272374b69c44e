"""An engine adapter for granulence-harness, written the way a user adapts their own DEM code.

The "DEM code" here is the harness's own reference engine in its fast arithmetic flavour
(``fastmath``), so the example runs anywhere the harness does; replace the three marked places
(start, advance, read state) with calls into your code. What an adapter must do:

1. read the run plan (``req.plan``: time step, phases with their step counts, the frame
   schedule, burst lags) and the initial state every engine starts from (``req.initial_state``);
2. run the phases in order, writing one frame at each step of ``plan.frame_steps()`` and, after
   each burst origin, the accumulated non-affine displacement at the burst lags;
3. write ``req.run_dir / "trajectory.h5"`` with :class:`harness.trajectory.TrajectoryWriter`
   and return a :class:`harness.engines.RunInfo`.

The harness makes ``summary.json`` from that file alone and compares it with the other engines.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from harness.engines import RunInfo
from harness.engines.reference import run_phase_steps
from harness.engines.registry import EngineAdapter, RunRequest
from harness.trajectory import PHASES, ContactFrame, TrajectoryWriter

NAME = "reference_fast"


def version(loaded) -> str:
    """What a run records; the harness reuses a cached run only when this is unchanged."""
    import reference_engine

    return f"{NAME} 1.0 (reference_engine {reference_engine.__version__}+{reference_engine._source_hash()[:12]}, fast)"


def _start(req: RunRequest, plan):
    """Your code: build the scene from the initial state and the plan (here: the reference
    engine's fast flavour)."""
    from reference_engine.simulate import EngineParams, Simulation
    from reference_engine.state import load_initial_state

    init = load_initial_state(req.initial_state)
    m = plan.material
    params = EngineParams(dt=plan.dt, young=m.young, poisson=m.poisson,
                          friction_angle=m.friction_angle, lz=plan.lz, skin=plan.skin,
                          variant="fast", threads=1)
    return init, Simulation(init, params, track_nonaffine=True)


def _advance_to(sim, plan, target: int) -> None:
    """Your code: advance to global step ``target`` (within one phase: the plan's phase of
    that step says compaction, shear or free motion, damping, servo pressure, shear rate)."""
    if target > sim.step:
        run_phase_steps(sim, plan.phase_at(target), target - sim.step)


def run(req: RunRequest) -> RunInfo:
    t0 = time.perf_counter()
    plan = dataclasses.replace(req.plan, variant="fast")
    req.run_dir.mkdir(parents=True, exist_ok=True)
    init, sim = _start(req, plan)
    path = req.run_dir / "trajectory.h5"
    writer = TrajectoryWriter(path, n_particles=init.n, radius=init.radius, mass=init.mass,
                              inertia=init.inertia, case_text=req.loaded.text,
                              case_hash=req.loaded.hash, engine=NAME,
                              engine_version=version(req.loaded), dt=plan.dt, lz=plan.lz,
                              extra={"variant": "fast"}, burst_lags=plan.burst_lags)
    origins = set(plan.fitting_bursts())
    loop = 0.0
    for step, frame_no, kind in plan.frame_steps():
        if frame_no - 1 in origins:
            # a burst: s(origin + lag) - s(origin) at each lag after this frame's predecessor
            origin, t_origin, s0 = sim.step, sim.time, sim.nonaffine.copy()
            inc = np.empty((len(plan.burst_lags), init.n, 2))
            for k, lag in enumerate(plan.burst_lags):
                t = time.perf_counter()
                _advance_to(sim, plan, origin + int(lag))
                loop += time.perf_counter() - t
                inc[k] = sim.nonaffine - s0
            writer.write_burst(origin_step=origin, origin_time=t_origin, increments=inc)
        t = time.perf_counter()
        _advance_to(sim, plan, step)
        loop += time.perf_counter() - t
        # Your code: the state at this step (positions, velocities, spins, the cell, stress...)
        contacts = None
        if frame_no % plan.contacts_every == 0:
            c = sim.contact_arrays()
            contacts = ContactFrame(c["pairs"], c["image"], c["normal_force"], c["shear_force"])
        writer.write_frame(step=sim.step, time=sim.time, strain=sim.strain, phase=PHASES[kind],
                           contacts=contacts, **sim.frame())
    writer.set_attr("loop_time_s", loop)
    writer.set_attr("wall_time_s", time.perf_counter() - t0)
    writer.close()
    return RunInfo(engine=NAME, engine_version=version(req.loaded), n_particles=init.n,
                   steps=sim.step, strain=sim.strain, wall_time_s=time.perf_counter() - t0,
                   loop_time_s=loop, trajectory=path, extra={"variant": "fast"})


ADAPTER = EngineAdapter(name=NAME, label="reference engine, fast flavour (example adapter)",
                        version=version, run=run,
                        description="examples/own_engine: the reference engine's fastmath "
                                    "flavour through the adapter interface")
