"""Typed models (pydantic v2) of the result files after ``trajectory.h5``; one loader for them all.

* ``summary.json``    (``harness.summary/1``):    :class:`Summary`, kind ``"summary"``;
* ``comparison.json`` (``harness.comparison/2``): :class:`Comparison`, each check a :class:`Check`
  with its :class:`CheckStatus`, kind ``"comparison"``;
* ``sweep.json``      (``harness.sweep/2``):      :class:`Sweep`, kind ``"sweep"``
  (:mod:`harness.sweep_models`; version 1 files migrate in memory);
* ``bench.json``      (``harness.bench/1``):      :class:`Bench`, kind ``"bench"``.

The stable top level of each file is modelled strictly (required keys, JSON types, no unknown
keys); the large observable-specific parts (a summary's ``observables``, ``curves`` and
``analysis``) are typed loosely (known keys typed where they appear, anything else allowed), so
every file the harness writes validates. Numbers may be ``null``: the writers turn NaN and
infinities into null (``harness.summary._clean``).

Versioning: each model has its current schema string (``SCHEMA``) and the older ones it still
reads (``OLDER``); a file of an older schema is turned into the current one in memory by the
model's :meth:`ResultModel.migrate` (the file on disk is not rewritten). A version changes when
the format does: summary and bench are at version 1; sweep is at version 2 since its settings
run over an ensemble of packings with paired differences, statuses and the compute (version 1
files migrate by their schema string alone: every field added is optional); comparison is at version 2 since
engine checks pair any registered engines (``against`` is any engine name, one check per pair
of the first engine with each other one; version 1 had only reference against yade, a special
case of it, so a version-1 file migrates by its schema string alone); :class:`Bench` also reads
the hand-written table shapes the report has always accepted. A new version bumps ``SCHEMA``,
moves the old string to ``OLDER`` and teaches ``migrate`` the step.

Readers go through :func:`load_result`; writers pass their dict through :func:`checked` before
writing it (the dict is written as it is: validation never changes a written byte). A file with
an unknown schema string, or one that does not validate, raises :class:`ResultFileError`, whose
message is one line naming the file, the schema, the first failing field and the fix.
``harness schema summary|comparison|sweep|bench`` prints each model's JSON Schema.
"""
from __future__ import annotations

import json
from enum import Enum
from pathlib import Path
from typing import Any, ClassVar, Literal, Optional, Union

from pydantic import Field, ValidationError, ValidationInfo, field_validator

from harness.models_base import (Num, ResultFileError, ResultModel, Scalar,  # noqa: F401
                                 ValueStderr, _Loose, _Strict)
# the sweep file's models (harness.sweep/2) have a module of their own
from harness.sweep_models import (SWEEP_SCHEMA, Cheapest, FrontRow, PointRef,  # noqa: F401
                                  Recommendation, Sweep, SweepAnalysis, SweepPoint)

SUMMARY_SCHEMA = "harness.summary/1"
COMPARISON_SCHEMA = "harness.comparison/2"
BENCH_SCHEMA = "harness.bench/1"


# ------------------------------------------------------------------------------- shared parts
class Machine(_Strict):
    """Where a run or a bench was made (``harness.bench.machine``)."""

    platform: str
    python: str
    cpus: Optional[int] = Field(description="os.cpu_count(); null when unknown")
    processor: str


# ------------------------------------------------------------------------------------ summary
class Observable(_Loose):
    """One entry of ``observables``: a scalar ``{value, stderr, ...}`` (``value`` null with a
    ``reason`` when it cannot be computed) or a curve (``flatness``: ``tau``, ``x``, ``y``, ...).
    Units: lengths in mean diameters D, times in shear strain, velocities in gdot D."""

    value: Num = None
    stderr: Num = None
    reason: Optional[str] = None


class AnalysisRecord(_Loose):
    """``analysis``: how the observables were made (harness.summary.analyse_trajectory)."""

    version: Optional[int] = Field(None, description="analysis version; absent before version 2 "
                                                     "(a cached summary of another version is re-analysed)")
    units: dict[str, str]
    mean_diameter: Num = Field(description="mean disc diameter D [length unit of the engine]")
    steady_state: dict[str, Any] = Field(description="method, start_strain [-], n_frames, ...")
    errors: dict[str, Any] = Field(description="error method, n_blocks, interval, ...")
    nonaffine_source: Optional[str]
    spectrum_source: Optional[str]
    settings: dict[str, Any] = Field(description="the case's analysis block")
    nonaffine_reconstruction: Optional[dict[str, Any]] = None


class Summary(ResultModel):
    """``summary.json``: one engine run reduced to observables (``harness/summary.py``)."""

    KIND: ClassVar[str] = "summary"
    SCHEMA: ClassVar[str] = SUMMARY_SCHEMA
    FIX: ClassVar[str] = "rerun `harness compare {case} --rerun` (or `harness run {case} --engine {engine}`)"

    schema_: Literal["harness.summary/1"] = Field(alias="schema")
    case: str
    case_hash: Optional[str] = Field(None, description="sha256 of the case; written by every engine run")
    engine: str
    engine_version: str
    n_particles: int
    steps: int = Field(description="time steps of the whole run")
    strain: Num = Field(description="accumulated shear strain [-]")
    wall_time_s: Num = Field(description="whole run, start-up included [s]")
    ns_per_particle_step: Num = Field(description="time in the step loop / (N x steps) [ns]")
    trajectory: Optional[str] = Field(None, description="path of the trajectory.h5 it was made from")
    machine: Optional[Machine] = None
    run_extra: Optional[dict[str, Any]] = Field(None, description="engine-specific run facts")
    analysis: AnalysisRecord
    observables: dict[str, Observable]
    curves: dict[str, Any] = Field(description="what the report's figures need")
    notes: list[str]


# --------------------------------------------------------------------------------- comparison
class CheckStatus(str, Enum):
    """Verdict of one check; ``not computed`` (no value) counts as not passed."""

    PASS = "pass"
    FAIL = "fail"
    NOT_COMPUTED = "not computed"


class Spread(_Strict):
    """Per-seed values of one engine and observable over an ensemble (harness.ensemble)."""

    n: int
    mean: Num
    sd_across_seeds: Num
    stderr_of_mean: Num = Field(description="sd_across_seeds / sqrt(n)")
    rms_claimed_stderr: Num = Field(description="rms of the single runs' standard errors")
    n_claimed_stderr: int
    sd_over_rms_stderr: Num


class Check(_Strict):
    """One check (``harness.compare._check``): ``value`` of ``engine`` against ``expected`` (the
    other engine, the paper or a closed form), in the observable's unit."""

    observable: str
    engine: str
    against: str = Field(description="the other engine, 'paper' or 'analytic'")
    value: Num
    expected: Num
    tolerance: str = Field(description="the rule, in words")
    passed: bool
    status: CheckStatus = Field(strict=False)
    reason: Optional[str] = Field(None, description="why not computed (or a note)")
    stderr: Num = None
    expected_stderr: Num = None
    tolerance_value: Num = Field(None, description="the tolerance, in the observable's unit")
    difference: Num = Field(None, description="value - expected")
    relative_error: Num = Field(None, description="|value - expected| / |expected| (analytic)")
    method: Optional[str] = None
    source: Optional[str] = Field(None, description="the paper's sentence, or the closed form's source")
    # ensemble checks (Welch t-test on per-seed values; harness.ensemble.welch)
    level: Num = None
    stderr_difference: Num = None
    dof: Num = Field(None, description="Welch-Satterthwaite degrees of freedom")
    t_crit: Num = None
    t: Num = None
    p_value: Num = None
    per_seed: Optional[dict[str, dict[str, float]]] = Field(None, description="engine -> seed -> value")
    spread: Optional[Union[Spread, dict[str, Spread]]] = Field(None, description="one Spread, or engine -> Spread")

    @field_validator("status")
    @classmethod
    def _status_matches_passed(cls, status: CheckStatus, info: ValidationInfo) -> CheckStatus:
        # the writer derives both from one verdict: a disagreement is a corrupted file
        passed = info.data.get("passed")
        if passed is not None and passed != (status is CheckStatus.PASS):
            raise ValueError(f"status {status.value!r} disagrees with passed = {passed}")
        return status


class LeftOut(_Strict):
    """Checks a restricted run left out (``harness compare --engines reference``)."""

    engine_checks: list[str]
    reason: str


class SteadyWindow(_Strict):
    """The common steady window of both engines (``harness.compare.window_record``)."""

    start_strain: float = Field(description="the later of the steady-state starts [-]")
    starts: dict[str, float]
    reanalysed: list[str]
    rule: str
    values: dict[str, dict[str, ValueStderr]] = Field(description="engine -> observable -> re-analysed value")


class EnsembleRun(_Strict):
    seed: int
    case: str
    dir: str
    cached: bool


class SeedRow(_Strict):
    seed: int
    case: str
    observables: dict[str, dict[str, ValueStderr]] = Field(description="engine -> observable -> estimate")
    steady_window: Optional[SteadyWindow] = None


class Ensemble(_Strict):
    """The packings of an ensemble comparison (``harness.ensemble.compare_ensemble``)."""

    seeds: list[int]
    level: float = Field(description="two-sided level of the Welch test")
    runs: dict[str, list[EnsembleRun]]
    runs_dir: str
    per_seed: list[SeedRow]
    pooled_errors: Optional[list[dict]] = Field(
        None, description="per steady-state mean and engine: errors with the correlation time "
                          "pooled over the seeds (harness.ensemble_errors.pooled_rows)")
    pooled_errors_reason: Optional[str] = Field(None, description="why pooled_errors is missing")


class Comparison(ResultModel):
    """``comparison.json``: the verdict of one case (``harness/compare.py``, ``harness/ensemble.py``)."""

    KIND: ClassVar[str] = "comparison"
    SCHEMA: ClassVar[str] = COMPARISON_SCHEMA
    FIX: ClassVar[str] = "rerun `harness compare {case}`"

    OLDER: ClassVar[tuple] = ("harness.comparison/1",)

    schema_: Literal["harness.comparison/2"] = Field(alias="schema")
    case: str
    case_hash: str
    tier: str
    engines: list[str]
    reused: dict[str, bool] = Field(description="engine -> whether its runs were reused")
    left_out: Optional[LeftOut] = None
    checks: list[Check]
    passed: bool = Field(description="at least one check, and every check passed")
    n_checks: int
    n_failed: int
    n_not_computed: int
    steady_window: Optional[SteadyWindow] = None
    ensemble: Optional[Ensemble] = None

    @classmethod
    def migrate(cls, data: Any) -> dict:
        """Version 1 (reference against yade only, ``against`` one of yade, paper, analytic) is
        version 2 with two engines: only the schema string changes."""
        return dict(data, schema=COMPARISON_SCHEMA)

    @field_validator("passed", "n_checks", "n_failed", "n_not_computed")
    @classmethod
    def _counts_match_checks(cls, v, info: ValidationInfo):
        # the verdict and the counts are derived from the checks: they must agree with them
        checks = info.data.get("checks")
        if checks is None:
            return v
        want = {"passed": bool(checks) and all(c.passed for c in checks), "n_checks": len(checks),
                "n_failed": sum(c.status is CheckStatus.FAIL for c in checks),
                "n_not_computed": sum(c.status is CheckStatus.NOT_COMPUTED for c in checks)}[info.field_name]
        if v != want:
            raise ValueError(f"is {v} but the checks give {want}")
        return v


# -------------------------------------------------------------------------------------- bench
class BenchRow(_Loose):
    """One timing (``harness.bench.time_reference`` / ``time_yade``); a hand-written table may
    have any columns, so only the keys named here are typed."""

    engine: Optional[str] = None
    n: Optional[int] = Field(None, description="particles")
    variant: Optional[str] = None
    threads: Optional[int] = None
    thread_policy: Optional[str] = Field(None, description="threads > 1: 'adaptive' or 'fixed'")
    threaded_fraction: Num = Field(None, description="share of the timed steps run threaded")
    steps: Optional[int] = None
    ns_per_particle_step: Num = Field(None, description="median over the timed chunks [ns]")
    ratio_to_reference: Num = None
    runs: Optional[int] = Field(None, description="YADE row and the reference timed beside it: "
                                "paired runs; ns_per_particle_step is their median")
    ratio_min: Num = Field(None, description="YADE row: the smallest of the pairs' ratios "
                           "(ratio_to_reference is their median)")
    ratio_max: Num = Field(None, description="YADE row: the largest of the pairs' ratios")
    relative_to_full: Num = None
    label: Optional[str] = None


class Bench(ResultModel):
    """``bench.json``: ``harness bench --json`` (``harness/bench.py``), or a hand-written table in
    one of the shapes :meth:`migrate` reads."""

    KIND: ClassVar[str] = "bench"
    SCHEMA: ClassVar[str] = BENCH_SCHEMA
    OLDER: ClassVar[tuple] = (None,)
    FIX: ClassVar[str] = "rerun `harness bench --json {path}` (or write one of the table shapes of harness.models.Bench.migrate)"

    schema_: Literal["harness.bench/1"] = Field(alias="schema")
    rows: list[BenchRow]
    columns: Optional[list[str]] = Field(None, description="column order of a hand-written table")
    note: Optional[str] = None
    machine: Optional[Machine] = None
    startup: Optional[dict[str, Num]] = Field(None, description="cold_compile_s, cached_start_s [s]")
    yade: Optional[BenchRow] = None
    reference_same_run: Optional[BenchRow] = Field(None, description="the reference timed beside YADE")
    variants: Optional[list[BenchRow]] = None
    roofline: Optional[dict] = Field(None, description="harness bench --roofline: counts per "
                                     "particle-step, measured machine bounds, each flavour "
                                     "against them (harness/roofline.py)")

    @classmethod
    def migrate(cls, data: Any) -> Any:
        """A table without a schema string, in any shape the report has always shown, as a
        ``harness.bench/1`` object:

        * a list of row objects, ``[{"engine": "reference", "n_particles": 1000, ...}, ...]``;
        * an object with such a list under ``"rows"`` (and optionally ``"note"``, ``"columns"``);
        * an object ``{"columns": [..], "rows": [[..], ..]}`` (rows as lists): each row becomes
          an object keyed by the columns (``column i`` past the named ones; short rows padded
          with null).

        Anything else is returned as it is, for validation to reject."""
        if isinstance(data, list):
            data = {"rows": data}
        if not isinstance(data, dict):
            return data
        data = dict(data, schema=BENCH_SCHEMA)
        if data.get("note") is not None and not isinstance(data["note"], str):
            data["note"] = str(data["note"])
        rows = data.get("rows")
        if isinstance(rows, list) and rows and all(isinstance(r, (list, tuple)) for r in rows):
            width = max(len(r) for r in rows)
            named = [str(c) for c in (data.get("columns") or [])][:width]
            cols = named + [f"column {i + 1}" for i in range(len(named), width)]
            data["columns"] = cols
            data["rows"] = [dict(zip(cols, list(r) + [None] * (width - len(r)))) for r in rows]
        return data


# ------------------------------------------------------------------------------ load and write
MODELS: dict[str, type[ResultModel]] = {m.KIND: m for m in (Summary, Comparison, Sweep, Bench)}


def model_for(kind: str) -> type[ResultModel]:
    """The model of ``kind`` (summary, comparison, sweep, bench)."""
    try:
        return MODELS[kind]
    except KeyError:
        raise ValueError(f"unknown result kind {kind!r} (known: {', '.join(MODELS)})") from None


def _where(loc: tuple) -> str:
    """A pydantic error location as a field path: ``checks[0].status``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _current(data: Any, kind: str, source: str) -> Any:
    """``data`` as data of the current schema: as it is when it has it, else migrated from an
    older schema the model reads; raises :class:`ResultFileError` for any other schema."""
    cls = model_for(kind)
    schema = data.get("schema") if isinstance(data, dict) else None
    if schema == cls.SCHEMA:
        return data
    if schema not in cls.OLDER:
        readable = ", ".join(s for s in (cls.SCHEMA, *cls.OLDER) if s)
        what = "no schema string" if schema is None else f"unknown schema (this harness reads {readable})"
        raise ResultFileError(source, kind, schema, "schema", what, cls.fix(data, source))
    return cls.migrate(data)


def _first_error(exc: ValidationError) -> tuple[str, str]:
    """(field path, message) of the first validation error; the message says how many more."""
    errs = exc.errors(include_url=False)
    more = f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""
    return _where(errs[0]["loc"]), str(errs[0]["msg"]).removeprefix("Value error, ") + more


def validate_result(data: Any, kind: str, source: str = "<data>") -> ResultModel:
    """``data`` (a parsed file) as the current model of ``kind``, migrated from an older schema
    if need be; raises :class:`ResultFileError`."""
    return _validated(data, _current(data, kind, source), kind, source)


def _validated(data: Any, current: Any, kind: str, source: str) -> ResultModel:
    """The model of ``current`` (``data`` migrated); errors name ``data``'s own schema."""
    cls = model_for(kind)
    try:
        return cls.model_validate(current)
    except ValidationError as exc:
        field, problem = _first_error(exc)
        schema = data.get("schema") if isinstance(data, dict) else None
        raise ResultFileError(source, kind, schema, field, problem, cls.fix(data, source)) from None


def _read(path: Path, kind: str) -> Any:
    text = path.read_text(encoding="utf-8")
    try:
        return json.loads(text)
    except ValueError as exc:
        raise ResultFileError(path, kind, None, "(file)", f"not JSON: {exc}",
                              model_for(kind).fix({}, str(path))) from None


def load_result(path: Union[str, Path], kind: str, *, model: bool = False) -> Any:
    """Read the ``kind`` file at ``path`` (summary, comparison, sweep, bench), migrate it to the
    current schema and validate it. Returns the migrated dict (what the readers index by key;
    for a file of the current schema exactly what ``json.load`` gives) or, with ``model=True``,
    the model.

    Raises :class:`ResultFileError` (a ValueError: one line naming the file, the schema, the
    first failing field and the fix), and OSError when the file cannot be read."""
    path = Path(path)
    data = _read(path, kind)
    current = _current(data, kind, str(path))
    validated = _validated(data, current, kind, str(path))
    return validated if model else current


def checked(data: dict, kind: str, path: Union[str, Path]) -> dict:
    """``data`` unchanged, once it validates as the current ``kind`` model: a writer calls this
    just before writing ``path``, so no file the harness writes breaks its contract. A failure
    is a bug of the harness (the writer and this module disagree)."""
    cls = model_for(kind)
    if not isinstance(data, dict) or data.get("schema") != cls.SCHEMA:
        raise ResultFileError(path, kind, data.get("schema") if isinstance(data, dict) else None,
                              "schema", f"a writer must write {cls.SCHEMA}",
                              "a bug of the harness: report it")
    try:
        cls.model_validate(data)
    except ValidationError as exc:
        field, problem = _first_error(exc)
        raise ResultFileError(path, kind, cls.SCHEMA, field, problem,
                              "a bug of the harness (the writer and harness/models.py disagree): "
                              "report it") from None
    return data


def json_schema(kind: str) -> dict:
    """The JSON Schema of the ``kind`` file (``harness schema KIND``)."""
    return model_for(kind).model_json_schema(by_alias=True)
