"""Reference engine: a numba 2D DEM of frictional discs in a sheared, stress-controlled bi-periodic cell
that repeats YADE 2023.02a's algorithm step for step (docs/yade_step.md).

Modules, one concern each (after jax-md's split): ``space`` (cell, images, flips), ``partition``
(neighbour lists), ``contact`` (the FrictPhys/CundallStrack law), ``integrate`` (leapfrog),
``control`` (stress and servo), ``kernels`` (the compiled step loop and its variants),
``simulate`` (the Python face: state, blow-up guard, checkpoints), ``prepare`` (packings),
``state`` (initial-state files). Imports nothing from ``harness``.
"""
import ast
import hashlib
import os
from pathlib import Path

__version__ = "0.1.0"

_DOC_OWNERS = (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)


def _canonical(node) -> str:
    """A fixed text form of an AST: node type and fields, no positions, None and empty lists
    left out (so that it does not follow ``ast.dump``'s changes between Python versions)."""
    if isinstance(node, ast.AST):
        parts = [type(node).__name__]
        for name in node._fields:
            value = getattr(node, name, None)
            if value is None or value == []:
                continue
            parts.append(f"{name}={_canonical(value)}")
        return "(" + " ".join(parts) + ")"
    if isinstance(node, list):
        return "[" + ",".join(_canonical(v) for v in node) + "]"
    return repr(node)


def code_text(source: bytes) -> str:
    """The code of a Python source: its AST without docstrings, in a fixed text form. Comments,
    docstrings, blank lines, indentation width and line wrapping do not change it; any change of
    a token that reaches the AST does. A source that does not parse is taken as its bytes."""
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError):
        return "unparsed:" + source.hex()
    for node in ast.walk(tree):
        if isinstance(node, _DOC_OWNERS) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                node.body = node.body[1:] or [ast.Pass()]
    return _canonical(tree)


def code_digest(paths) -> str:
    """sha256 (hex) of the names and the code (:func:`code_text`) of the files ``paths``, sorted
    by path: what an engine version hashes, so that an edit of comments or docstrings alone is
    the same engine (``harness.engines.yade.scripts_hash`` uses it for the YADE scripts)."""
    h = hashlib.sha256()
    for path in sorted(Path(p) for p in paths):
        h.update(path.name.encode() + b"\0")
        h.update(code_text(path.read_bytes()).encode() + b"\0")
    return h.hexdigest()


def _source_hash() -> str:
    """16 hex digits of :func:`code_digest` over this package's modules (the engine version
    shows 12; the numba cache folder is keyed by all 16)."""
    return code_digest(Path(__file__).parent.glob("*.py"))[:16]


def _configure_numba_cache() -> None:
    """Put compiled code in a folder keyed by the engine's code (:func:`_source_hash`): numba
    only checks the file of each function for staleness, so a change in a helper module would
    otherwise reuse stale machine code of the step loop that inlined the old helper
    (docs/performance.md §4.2). A comment-only edit keeps the folder: the code is the same, and
    numba's own check (the source file's time stamp) recompiles the edited file's functions."""
    from numba.core import config

    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.path.expanduser("~"), ".cache", "granulence-harness", "numba")
    config.CACHE_DIR = os.path.join(base, f"reference_engine-{__version__}-{_source_hash()}")


_configure_numba_cache()
