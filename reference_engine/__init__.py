"""Reference engine: a numba 2D DEM of frictional discs in a sheared, stress-controlled bi-periodic cell
that repeats YADE 2023.02a's algorithm step for step (``../shared/yade_notes.md``).

Modules, one concern each (after jax-md's split): ``space`` (cell, images, flips), ``partition``
(neighbour lists), ``contact`` (the FrictPhys/CundallStrack law), ``integrate`` (leapfrog),
``control`` (stress and servo), ``kernels`` (the compiled step loop and its variants),
``simulate`` (the Python face: state, blow-up guard, checkpoints), ``prepare`` (packings),
``state`` (initial-state files). Imports nothing from ``harness``.
"""
import hashlib
import os
from pathlib import Path

__version__ = "0.1.0"


def _source_hash() -> str:
    h = hashlib.sha256()
    for path in sorted(Path(__file__).parent.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _configure_numba_cache() -> None:
    """Put compiled code in a folder keyed by the engine's source: numba only checks the file of
    each function for staleness, so a change in a helper module would otherwise reuse stale
    machine code of the step loop that inlined the old helper."""
    from numba.core import config

    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.path.expanduser("~"), ".cache", "granulence-harness", "numba")
    config.CACHE_DIR = os.path.join(base, f"reference_engine-{__version__}-{_source_hash()}")


_configure_numba_cache()
