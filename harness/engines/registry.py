"""The engine registry: one :class:`EngineAdapter` per engine, found by name.

The built-in engines are ``reference`` (the numba engine in this repository) and ``yade``
(YADE 2023.02a through ``yade_scripts/``). Any other DEM code joins through a Python entry point
in the group ``granulence_harness.engines`` (docs/own_engine.md): the entry point's name is the
engine's name in case files and on the command line, its object an :class:`EngineAdapter` (or a
function of no arguments returning one). An adapter gets a :class:`RunRequest` (the case, its
run plan, the initial-state file every engine starts from, the run directory) and writes
``run_dir/trajectory.h5`` (:class:`harness.trajectory.TrajectoryWriter`); the harness then makes
``summary.json`` from that file alone, as for the built-in engines.

The first engine of a comparison (``reference`` when it runs) is the one every other engine is
checked against (:func:`engine_pairs`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Optional

from harness.case import ENGINE_NAME_PATTERN

if TYPE_CHECKING:  # pragma: no cover
    from harness.caseio import LoadedCase
    from harness.engines import RunInfo
    from harness.run_plan import RunPlan

ENTRY_POINT_GROUP = "granulence_harness.engines"
#: an engine name (the case files' pattern: harness.case.ENGINE_NAME_PATTERN)
NAME_PATTERN = re.compile(ENGINE_NAME_PATTERN)
#: line styles and colours given to engines that name none (after the built-ins' two)
_EXTRA_STYLES = (
    {"ls": "-.", "marker": "^", "c": ("#2e7d32", "#81c784"), "colour": "green"},
    {"ls": ":", "marker": "D", "c": ("#6a1b9a", "#ba68c8"), "colour": "purple"},
    {"ls": (0, (5, 1, 1, 1)), "marker": "v", "c": ("#00838f", "#4dd0e1"), "colour": "teal"},
)


class EngineRegistryError(ValueError):
    """An engine name that is not registered, or an entry point that does not give an adapter;
    the message is one line for the user."""


@dataclass(frozen=True)
class RunRequest:
    """What an adapter gets: everything a run needs, all of it engine-neutral.

    ``plan`` is the run plan (time step, phases with their steps, frame steps
    ``plan.frame_steps()``, burst lags, checkpoint interval), ``initial_state`` the ``.npz`` of
    the prepared packing (:func:`reference_engine.state.load_initial_state` reads it), and
    ``run_dir`` the directory to write ``trajectory.h5`` and ``run.log`` into."""

    loaded: "LoadedCase"
    plan: "RunPlan"
    initial_state: Path
    run_dir: Path
    resume: bool = False
    timeout_s: Optional[float] = None


@dataclass(frozen=True)
class EngineAdapter:
    """One engine as the harness sees it.

    ``version(loaded)`` is the version string a fresh run of the case would record (a cached run
    is reused only when it matches); ``run(request)`` runs the case and returns a
    :class:`harness.engines.RunInfo`; ``style`` is the report's line style, marker and the two
    colours (x and y series) of the engine's curves (matplotlib values: ``{"ls", "marker", "c":
    (x colour, y colour), "colour": its name in the report's legend}``)."""

    name: str
    label: str
    version: Callable[["LoadedCase"], str]
    run: Callable[[RunRequest], "RunInfo"]
    style: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""
    source: str = "built-in"


def _reference_version(loaded: "LoadedCase") -> str:
    from harness.engines.reference import engine_version
    from harness.run_plan import make_plan

    return engine_version(make_plan(loaded.case, loaded.hash))


def _reference_run(req: RunRequest) -> "RunInfo":
    from harness.engines.reference import run_reference

    return run_reference(req.loaded, req.plan, req.initial_state, req.run_dir, resume=req.resume)


def _yade_version(loaded: "LoadedCase") -> str:
    from harness.engines.yade import engine_version

    return engine_version()


def _yade_run(req: RunRequest) -> "RunInfo":
    from harness.engines.yade import run_yade

    return run_yade(req.loaded, req.plan, req.initial_state, req.run_dir, timeout_s=req.timeout_s,
                    resume=req.resume)


BUILTIN = (
    EngineAdapter(name="reference", label="reference engine", version=_reference_version,
                  run=_reference_run, style={"ls": "-", "marker": "o", "c": ("#1f4e9c", "#5fa2e8"),
                         "colour": "blue"},
                  description="the numba engine of this repository (reference_engine/)"),
    EngineAdapter(name="yade", label="YADE", version=_yade_version, run=_yade_run,
                  style={"ls": "--", "marker": "s", "c": ("#b8321f", "#f0934f"), "colour": "red/orange"},
                  description="YADE 2023.02a through yade_scripts/ (Debian package yade)"),
)

_cache: Optional[dict] = None
_broken: dict = {}


def _entry_points() -> list:
    from importlib.metadata import entry_points

    return list(entry_points(group=ENTRY_POINT_GROUP))


def _from_entry_point(ep) -> EngineAdapter:
    where = f"entry point '{ep.name} = {ep.value}' (group {ENTRY_POINT_GROUP})"
    if not NAME_PATTERN.match(ep.name):
        raise EngineRegistryError(f"{where}: the name must match {NAME_PATTERN.pattern} "
                                  "(lower case, digits, '_'); rename the entry point")
    try:
        obj = ep.load()
    except Exception as exc:  # any import-time failure of a third-party module
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise EngineRegistryError(f"{where} failed to load ({type(exc).__name__}: {first}); "
                                  "fix or uninstall that package") from None
    if not isinstance(obj, EngineAdapter) and callable(obj):
        obj = obj()
    if not isinstance(obj, EngineAdapter):
        raise EngineRegistryError(f"{where} gives a {type(obj).__name__}, not a "
                                  "harness.engines.registry.EngineAdapter; return one")
    if obj.name != ep.name:
        raise EngineRegistryError(f"{where} gives the adapter of engine '{obj.name}'; the entry "
                                  "point's name and the adapter's name must be the same")
    return replace(obj, source=f"entry point {ep.value}")


def _load() -> dict:
    global _cache
    if _cache is not None:
        return _cache
    engines = {a.name: a for a in BUILTIN}
    _broken.clear()
    extra = 0
    for ep in sorted(_entry_points(), key=lambda e: e.name):
        if ep.name in engines:
            _broken[ep.name] = (f"entry point '{ep.name} = {ep.value}' (group {ENTRY_POINT_GROUP}) "
                                f"would replace the {engines[ep.name].source} engine "
                                f"'{ep.name}'; give it another name")
            continue
        try:
            adapter = _from_entry_point(ep)
        except EngineRegistryError as exc:
            _broken[ep.name] = str(exc)
            continue
        if not adapter.style:
            adapter = replace(adapter, style=_EXTRA_STYLES[extra % len(_EXTRA_STYLES)])
        extra += 1
        engines[adapter.name] = adapter
    _cache = engines
    return engines


def reload() -> None:
    """Forget the discovered engines (tests that install an entry point call this)."""
    global _cache
    _cache = None


def names() -> list[str]:
    """The registered engines: the built-ins first, then the others by name."""
    return list(_load())


def broken() -> dict:
    """Entry points that failed to give an adapter: name -> one-line reason."""
    _load()
    return dict(_broken)


def get(name: str) -> EngineAdapter:
    """The adapter of engine ``name``; :class:`EngineRegistryError` (one line) when there is none."""
    engines = _load()
    if name in engines:
        return engines[name]
    if name in _broken:
        raise EngineRegistryError(f"engine '{name}': {_broken[name]}")
    raise EngineRegistryError(f"unknown engine '{name}' (registered: {', '.join(engines)}; others "
                              f"register through the entry point group {ENTRY_POINT_GROUP})")


def label(name: str) -> str:
    """The engine's name for people (reports); an unknown name is shown as it is."""
    engines = _load()
    return engines[name].label if name in engines else name


def style(name: str) -> Mapping[str, Any]:
    """The engine's line style, marker and colours; an unknown name gets the reference's."""
    engines = _load()
    return (engines.get(name) or engines["reference"]).style


_LINE_NAMES = {"-": "solid", "--": "dashed", "-.": "dash-dot", ":": "dotted"}


def legend_text(name: str) -> str:
    """'reference engine solid (blue)': how the report's text names an engine's curves."""
    st = style(name)
    line = _LINE_NAMES.get(st.get("ls"), "patterned") if isinstance(st.get("ls"), str) else "patterned"
    colour = st.get("colour")
    return f"{label(name)} {line}" + (f" ({colour})" if colour else "")


def order_key(name: str) -> tuple:
    """Sort key that lists engines in registry order (reference, yade, then the others)."""
    known = names()
    return (known.index(name) if name in known else len(known), name)


def engine_pairs(engines: list[str]) -> list[tuple[str, str]]:
    """The engine-against-engine pairs of a comparison: the first engine (``reference`` when it
    is among them) against each of the others, in the order given."""
    if len(engines) < 2:
        return []
    base = "reference" if "reference" in engines else engines[0]
    return [(base, e) for e in engines if e != base]
