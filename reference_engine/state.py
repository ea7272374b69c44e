"""Initial-state files: the one packing both engines start from.

An initial state is an ``.npz`` with, for N discs:

=================  ========  ==================================================================
key                shape     meaning
=================  ========  ==================================================================
radius             [N]       disc radius [length]
mass               [N]       rho*pi*r^2*t [mass] (YADE gets exactly these bits)
inertia            [N]       m r^2 / 2 [mass*length^2]
position           [N,2]     unwrapped centres [length]
velocity           [N,2]     velocities, fluctuations only (no affine field) [length/time]
angular_velocity   [N]       spins [rad/time]
cell               [2,2]     cell matrix H, columns are the cell vectors [length]
meta               0-d str   JSON: how the state was made (seed, pressure, steps, ...)
=================  ========  ==================================================================

Contact history is never stored: both engines start from contact-free history (every contact is
created at step 0 with zero shear force), as YADE always does.
"""
from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

import numpy as np


@dataclass
class InitialState:
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    cell: np.ndarray
    meta: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.radius.shape[0])

    def validate(self) -> None:
        """Shapes, dtypes and finiteness; raises ValueError naming the array."""
        n = self.n
        want = {"radius": (n,), "mass": (n,), "inertia": (n,), "position": (n, 2),
                "velocity": (n, 2), "angular_velocity": (n,), "cell": (2, 2)}
        for key, shape in want.items():
            arr = getattr(self, key)
            if arr.shape != shape or arr.dtype != np.float64:
                raise ValueError(f"initial state: {key} must be float64 {shape}, got {arr.dtype} {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"initial state: {key} has non-finite values")
        if np.any(self.radius <= 0) or np.any(self.mass <= 0) or np.any(self.inertia <= 0):
            raise ValueError("initial state: radius, mass and inertia must be > 0")
        if self.cell[1, 0] != 0.0 or self.cell[0, 0] <= 0 or self.cell[1, 1] <= 0:
            raise ValueError("initial state: cell must be upper triangular with positive diagonal")


def save_initial_state(path: Union[str, Path], state: InitialState) -> None:
    """Write atomically (temporary name, then rename)."""
    state.validate()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    np.savez(buf, radius=state.radius, mass=state.mass, inertia=state.inertia,
             position=state.position, velocity=state.velocity,
             angular_velocity=state.angular_velocity, cell=state.cell,
             meta=np.array(json.dumps(state.meta, sort_keys=True)))
    tmp = path.with_name(f"{path.name}.{os.getpid()}.partial")  # unique: parallel writers
    tmp.write_bytes(buf.getvalue())
    os.replace(tmp, path)


def load_initial_state(path: Union[str, Path]) -> InitialState:
    with np.load(path, allow_pickle=False) as z:
        state = InitialState(
            radius=z["radius"].astype(np.float64), mass=z["mass"].astype(np.float64),
            inertia=z["inertia"].astype(np.float64), position=z["position"].astype(np.float64),
            velocity=z["velocity"].astype(np.float64),
            angular_velocity=z["angular_velocity"].astype(np.float64),
            cell=z["cell"].astype(np.float64), meta=json.loads(str(z["meta"])))
    state.validate()
    return state


def disc_mass(radius: np.ndarray, density: float, thickness: float) -> np.ndarray:
    """rho*pi*r^2*t [mass]."""
    return density * np.pi * radius * radius * thickness


def disc_inertia(mass: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """m r^2/2 [mass*length^2]."""
    return 0.5 * mass * radius * radius
