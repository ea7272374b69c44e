"""Reference engine: a numba 2D DEM of frictional discs in a sheared, stress-controlled bi-periodic
cell that repeats YADE 2023.02a's algorithm step for step (``../shared/yade_notes.md``).

Modules, one concern each (after jax-md's split): ``space`` (cell, images, flips), ``partition``
(neighbour lists), ``contact`` (the FrictPhys/CundallStrack law), ``integrate`` (leapfrog),
``control`` (servo), ``simulate`` (the compiled step loop and its variants), ``prepare`` (packings),
``state`` (state containers and checkpoints). Imports nothing from ``harness``.
"""

__version__ = "0.1.0"
