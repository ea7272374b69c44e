"""Common machinery of the analyses (freud style).

An analysis is configured at construction, ``compute(traj)`` fills it and returns ``self``, and
its results are read-only properties that raise :class:`NotComputedError` before ``compute``.
``plot(ax=None)`` draws the result on a matplotlib axes (a new Agg figure when none is given;
the pyplot backend is never touched) and returns the axes.
"""
from __future__ import annotations

import functools
from typing import Any, Callable


class NotComputedError(RuntimeError):
    """A result was read before ``compute()``."""


def result(fn: Callable) -> property:
    """A result property: raises :class:`NotComputedError` until ``compute`` has run."""

    @functools.wraps(fn)
    def getter(self):
        if not getattr(self, "_computed", False):
            raise NotComputedError(
                f"{type(self).__name__}.{fn.__name__} is not available: call "
                f"{type(self).__name__}(...).compute(traj) first")
        return fn(self)

    return property(getter)


class Analysis:
    """Base class: ``_computed`` flips to True at the end of ``compute``."""

    _computed = False

    @property
    def computed(self) -> bool:
        return self._computed

    def _done(self) -> "Analysis":
        self._computed = True
        return self

    def _axes(self, ax: Any = None) -> Any:
        if ax is not None:
            return ax
        from matplotlib.figure import Figure

        return Figure(figsize=(5, 4)).add_subplot()

    def __repr__(self) -> str:
        state = "computed" if self._computed else "not computed"
        return f"<{type(self).__name__} ({state})>"
