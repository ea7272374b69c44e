"""The one pattern every observable follows (freud style).

* Configured at construction; ``Cls.from_settings(settings, **inputs)`` configures it from the
  case's analysis settings (:class:`harness.case.Analysis`, the one schema of those settings;
  None: its defaults) and the analyses it reuses (``steady``, ``nonaffine``, ...).
* ``compute(traj)`` fills it and returns ``self``; its results are read-only properties that
  raise :class:`NotComputedError` before ``compute``. After ``compute`` nothing raises for a run
  too short to analyse: a value that cannot be computed is a
  :class:`harness.stats.Estimate` with ``value=None`` and a ``reason``, and ``reason`` (None,
  or why there was nothing to analyse) is a result of every observable.
* ``to_dict()``: the JSON of its results, exactly as ``summary.json`` holds them (for an
  observable with one headline its entry; :class:`PackingStructure` and
  :class:`TracerVelocities`, which hold several, return them by their summary names).
  ``summary_part()``: everything it contributes to ``summary.json`` (:class:`SummaryPart`);
  :func:`harness.summary.analyse_trajectory` merges the parts.
* ``plot(ax=None)`` draws the result on a matplotlib axes (a new Agg figure when none is given;
  the pyplot backend is never touched) and returns the axes; an observable that is not
  computed, or that has nothing to draw, gets a note on the axes saying why instead.
"""
from __future__ import annotations

import functools
import textwrap
from dataclasses import dataclass, field
from typing import Any, Callable, Optional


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


def settings_or_default(settings: Any = None) -> Any:
    """``settings`` (a :class:`harness.case.Analysis`), or the schema's defaults for None."""
    if settings is None:
        from harness.case import Analysis

        return Analysis()
    return settings


@dataclass
class SummaryPart:
    """What one observable contributes to ``summary.json``: entries of its ``observables``,
    ``curves`` and ``analysis`` sections, and notes (docs/architecture.md §4.4)."""

    observables: dict = field(default_factory=dict)
    curves: dict = field(default_factory=dict)
    analysis: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"analysis": dict(self.analysis), "observables": dict(self.observables),
                "curves": dict(self.curves), "notes": list(self.notes)}

    @staticmethod
    def merge(parts: "list[SummaryPart]") -> "SummaryPart":
        """One part from several, in order (a later entry of the same name replaces one)."""
        out = SummaryPart()
        for p in parts:
            out.observables.update(p.observables)
            out.curves.update(p.curves)
            out.analysis.update(p.analysis)
            out.notes.extend(p.notes)
        return out


def draw_note(ax: Any, text: str) -> Any:
    """``text`` in the middle of ``ax`` (a plot with nothing to draw says why)."""
    ax.text(0.5, 0.5, textwrap.fill(text, 60), transform=ax.transAxes, ha="center",
            va="center", fontsize="small", color="0.35")
    ax.set_xticks([])
    ax.set_yticks([])
    return ax


def _after_compute(fn: Callable) -> Callable:
    """``fn`` raising :class:`NotComputedError` until ``compute`` has run (as the results do)."""

    @functools.wraps(fn)
    def wrapper(self, *args, **kw):
        if not self._computed:
            raise NotComputedError(
                f"{type(self).__name__}.{fn.__name__}() is not available: call "
                f"{type(self).__name__}(...).compute(traj) first")
        return fn(self, *args, **kw)

    wrapper._after_compute = True
    return wrapper


class Observable:
    """Base class: ``_computed`` flips to True at the end of ``compute``. Subclasses define
    ``compute``, ``to_dict``, ``summary_part``, ``_plot(ax, **kw)`` and ``_nothing_to_plot()``
    (``to_dict`` and ``summary_part`` raise :class:`NotComputedError` before ``compute``)."""

    _computed = False

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        for name in ("to_dict", "summary_part"):
            fn = cls.__dict__.get(name)
            if fn is not None and not getattr(fn, "_after_compute", False):
                setattr(cls, name, _after_compute(fn))

    @property
    def computed(self) -> bool:
        return self._computed

    def _done(self) -> "Observable":
        self._computed = True
        return self

    @_after_compute
    def to_dict(self) -> dict:
        """The JSON of the results, as ``summary.json`` holds them (see the module docstring)."""
        raise NotImplementedError

    @_after_compute
    def summary_part(self) -> SummaryPart:
        """What this observable puts in ``summary.json`` (nothing, for one that only feeds others)."""
        return SummaryPart()

    def missing_reason(self) -> Optional[str]:
        """Why the result cannot be drawn (not computed, or nothing computed); None: it can."""
        if not self._computed:
            return (f"{type(self).__name__}: not computed (call "
                    f"{type(self).__name__}(...).compute(traj) first)")
        return self._nothing_to_plot()

    def _nothing_to_plot(self) -> Optional[str]:
        return getattr(self, "_reason", None)

    def plot(self, ax: Any = None, **kw) -> Any:
        """Draw the result on ``ax`` (a new Agg figure when None) and return the axes; a note
        saying why when there is nothing to draw."""
        ax = self._axes(ax)
        why = self.missing_reason()
        if why is not None:
            return draw_note(ax, f"{type(self).__name__}: {why}" if self._computed else why)
        return self._plot(ax, **kw)

    def _plot(self, ax: Any, **kw) -> Any:
        return draw_note(ax, f"{type(self).__name__}: no plot")

    def _axes(self, ax: Any = None) -> Any:
        if ax is not None:
            return ax
        from matplotlib.figure import Figure

        return Figure(figsize=(5, 4)).add_subplot()

    def __repr__(self) -> str:
        state = "computed" if self._computed else "not computed"
        return f"<{type(self).__name__} ({state})>"
