"""Preparation: a seeded loose packing, compacted isotropically to P0, saved at rest.

The loose packing is random sequential addition (largest discs first) in a rectangular cell at
the requested solid fraction; its discs are then renumbered in spatial order (rows of a few
diameters), which keeps neighbours close in memory for the whole run (simple shear preserves
rows). The compaction is the engine's own isotropic servo with Cundall damping; it stops when
the pressure is within tolerance and the unbalanced force is small. The result has zero
velocities and no contact history: the initial state both engines start from.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from numba import njit

from reference_engine.simulate import MODE_ISO, EngineParams, Simulation
from reference_engine.state import InitialState, disc_inertia, disc_mass


class PreparationError(Exception):
    """The packing could not be generated or compacted as asked."""


@njit(cache=True)
def _rsa(radius, width, height, seed, max_tries):
    """Random sequential addition in a periodic rectangle; returns positions and how many were placed."""
    np.random.seed(seed)
    n = radius.shape[0]
    r_max = radius.max()
    gx = max(1, int(width // (2.0 * r_max)))
    gy = max(1, int(height // (2.0 * r_max)))
    cap = 64
    grid = np.full((gx, gy, cap), -1, dtype=np.int64)
    fill = np.zeros((gx, gy), dtype=np.int64)
    pos = np.zeros((n, 2))
    for k in range(n):
        placed = False
        for _ in range(max_tries):
            x = np.random.random() * width
            y = np.random.random() * height
            cx = min(gx - 1, int(x / width * gx))
            cy = min(gy - 1, int(y / height * gy))
            ok = True
            for ddx in range(-1, 2):
                if not ok:
                    break
                for ddy in range(-1, 2):
                    if not ok:
                        break
                    ix = (cx + ddx) % gx
                    iy = (cy + ddy) % gy
                    for q in range(fill[ix, iy]):
                        j = grid[ix, iy, q]
                        dx = pos[j, 0] - x
                        dy = pos[j, 1] - y
                        dx -= width * math.floor(dx / width + 0.5)
                        dy -= height * math.floor(dy / height + 0.5)
                        rr = radius[j] + radius[k]
                        if dx * dx + dy * dy < rr * rr:
                            ok = False
                            break
            if ok and fill[cx, cy] < cap:
                pos[k, 0] = x
                pos[k, 1] = y
                grid[cx, cy, fill[cx, cy]] = k
                fill[cx, cy] += 1
                placed = True
                break
        if not placed:
            return pos, k
    return pos, n


@dataclass(frozen=True)
class PackingSpec:
    n: int
    d_min: float
    d_max: float
    seed: int
    loose_solid_fraction: float = 0.5
    aspect_ratio: float = 1.0
    density: float = 1.0
    thickness: float = 1.0


def loose_packing(spec: PackingSpec) -> InitialState:
    """Non-overlapping random discs (diameters uniform in [d_min, d_max]) in a rectangular cell."""
    rng = np.random.default_rng(spec.seed)
    diam = rng.uniform(spec.d_min, spec.d_max, spec.n) if spec.d_max > spec.d_min else np.full(spec.n, spec.d_min)
    radius = 0.5 * diam
    area = float(np.sum(np.pi * radius * radius)) / spec.loose_solid_fraction
    width = math.sqrt(area / spec.aspect_ratio)
    height = width * spec.aspect_ratio
    order = np.argsort(-radius, kind="stable")
    placed_r = radius[order]
    pos, placed = _rsa(placed_r, width, height, int(rng.integers(0, 2**31 - 1)), 200_000)
    if placed < spec.n:
        raise PreparationError(
            f"random placement stopped after {placed} of {spec.n} discs at solid fraction "
            f"{spec.loose_solid_fraction}: lower packing.loose_solid_fraction")
    # Spatial order: rows of ~4 mean diameters, x within a row.
    row = np.floor(pos[:, 1] / (2.0 * (spec.d_min + spec.d_max))).astype(np.int64)
    spatial = np.lexsort((pos[:, 0], row))
    r = placed_r[spatial].copy()
    p = pos[spatial].copy()
    m = disc_mass(r, spec.density, spec.thickness)
    return InitialState(radius=r, mass=m, inertia=disc_inertia(m, r), position=p,
                        velocity=np.zeros((spec.n, 2)), angular_velocity=np.zeros(spec.n),
                        cell=np.array([[width, 0.0], [0.0, height]]),
                        meta={"seed": spec.seed, "loose_solid_fraction": spec.loose_solid_fraction})


@dataclass(frozen=True)
class CompactionSpec:
    pressure: float
    strain_rate_max: float
    gain: float = 1.0
    damping: float = 0.2
    pressure_tolerance: float = 0.01
    unbalanced_force: float = 0.01
    max_steps: int = 2_000_000
    chunk: int = 500


def compact(state: InitialState, params: EngineParams, spec: CompactionSpec,
            progress: Optional[Callable[[int, float, float], None]] = None) -> InitialState:
    """Isotropic servo compaction to P0; returns the packing at rest (no history, zero velocity)."""
    t0 = time.perf_counter()
    sim = Simulation(state, params, track_nonaffine=False)
    p = ub = float("nan")
    while sim.step < spec.max_steps:
        sim.run(min(spec.chunk, spec.max_steps - sim.step), mode=MODE_ISO, damping=spec.damping,
                p0=spec.pressure, gain=spec.gain, rate_max=spec.strain_rate_max)
        p = sim.pressure()
        ub = sim.unbalanced_force()
        if progress is not None:
            progress(sim.step, p, ub)
        if abs(p - spec.pressure) / spec.pressure < spec.pressure_tolerance and ub < spec.unbalanced_force:
            break
    else:
        raise PreparationError(
            f"compaction did not converge in {spec.max_steps} steps: P = {p:.4g} (target "
            f"{spec.pressure:g}), unbalanced force {ub:.3g} (target {spec.unbalanced_force:g}); "
            f"raise protocol.preparation.max_steps or damping")
    H = sim.synced_cell()
    phi = float(np.sum(np.pi * sim.radius ** 2) / (H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]))
    meta = dict(state.meta)
    meta.update({"compaction_steps": sim.step, "pressure": p, "unbalanced_force": ub,
                 "solid_fraction": phi, "coordination": 2.0 * sim.n_contacts / sim.n,
                 "wall_time_s": time.perf_counter() - t0})
    return sim.to_initial_state(meta)
