"""``sweep.json`` (``harness.sweep/2``): the models of a sweep's result file (:mod:`harness.sweep`,
:mod:`harness.sweep_analysis`), loaded and written through :mod:`harness.models`.

Version 2 adds what a sweep over an ensemble of packings says: each run's ``seed`` and ``point``
(its setting), the sweep's ``ensemble`` and total ``compute``, and in ``analysis`` the
``groups`` (one per setting: cost, and per observable the mean and the difference from the
reference with its error and ``status``), the physics labels, the error bounds of the fronts and
recommendations and the large-N fits (``finite_size``). Every added field is optional, so a
version-1 file is a version-2 file once its schema string is changed (:meth:`Sweep.migrate`);
its settings simply have no groups. Units: costs in particle-steps, ns per particle-step or
seconds of stepping on one core; errors in the observable's unit.
"""
from __future__ import annotations

from typing import Any, ClassVar, Literal, Optional

from pydantic import Field, model_validator

from harness.models_base import Num, ResultModel, Scalar, ValueStderr, _Strict

SWEEP_SCHEMA = "harness.sweep/2"
#: what a difference from the reference is (harness.sweep_analysis)
Status = Literal["reference", "resolved", "not resolved", "no error", "not computed"]
FitStatus = Literal["too few sizes", "poor fit", "no trend", "extrapolated"]


class SweepPoint(_Strict):
    """One run of a sweep (``harness.sweep.run_point``): a failed run has ``error`` and no
    results."""

    case: str
    engine: str
    settings: dict[str, Scalar] = Field(description="axis -> value of this point")
    wall_time_s: Num = Field(description="whole run [s]")
    error: Optional[str] = None
    cached: Optional[bool] = None
    engine_version: Optional[str] = None
    n_particles: Optional[int] = None
    steps: Optional[int] = None
    particle_steps: Optional[int] = Field(None, description="steps x N: the cost")
    ns_per_particle_step: Num = None
    observables: Optional[dict[str, ValueStderr]] = None
    errors: Optional[dict[str, Num]] = Field(None, description="observable -> |value - reference value| (version 1)")
    seed: Optional[int] = Field(None, description="packing seed of this run (sweeps with an ensemble)")
    point: Optional[str] = Field(None, description="the setting this run belongs to (case name without -s<seed>)")

    @model_validator(mode="after")
    def _ran_or_failed(self):
        if self.error is None:
            missing = [k for k in ("cached", "observables", "particle_steps") if getattr(self, k) is None]
            if missing:
                raise ValueError(f"a point without 'error' needs {', '.join(missing)}")
        return self


class PointRef(_Strict):
    case: str
    engine: str
    settings: dict[str, Scalar]


class FrontRow(PointRef):
    particle_steps: int
    wall_time_s: Num
    error: float = Field(description="|value - reference value|, in the observable's unit")
    pareto: bool
    cost_s: Num = Field(None, description="particle-steps x ns per particle-step [s]")
    ns_per_particle_step: Num = None
    error_bound: Num = Field(None, description="|difference| + t x its standard error")
    stderr: Num = Field(None, description="standard error of the difference")
    status: Optional[Status] = None
    physics_changed: Optional[bool] = None
    eligible: Optional[bool] = Field(None, description="may be on the front: same physics, or "
                                                       "physics changed but within errors")


class Cheapest(PointRef):
    error: float
    particle_steps: int
    wall_time_s: Num
    cost_relative_to_reference: float
    cost_s: Num = None
    error_bound: Num = None
    status: Optional[Status] = None
    physics_changed: Optional[bool] = None
    differs_on: Optional[list[str]] = Field(None, description="observables whose difference is resolved")


class Recommendation(_Strict):
    observable: str
    tolerance: float
    converged_value: float
    cheapest: Optional[Cheapest] = Field(description="null: no point within the tolerance")
    note: Optional[str] = None


class Difference(_Strict):
    """One observable of one setting, against the reference setting."""

    n: int = Field(description="runs with a value")
    mean: Num
    sd_across_seeds: Num
    stderr: Num = Field(description="between-seed sd/sqrt(n), or the single run's claimed error")
    difference: Num
    stderr_difference: Num
    dof: Num
    t_crit: Num
    method: Optional[str]
    status: Status
    error: Num = Field(description="|difference|")
    error_bound: Num = Field(description="|difference| + t_crit x stderr_difference")


class Setting(PointRef):
    """One setting of the grid on one engine: its runs over the ensemble, reduced."""

    seeds: list[int]
    n_runs: int
    n_failed: int
    particle_steps: int = Field(description="per packing")
    ns_per_particle_step: Num = Field(description="median of the setting's runs")
    cost_s: Num
    wall_time_s: Num = Field(description="mean per run [s]")
    physics_changed: bool
    changed_physics: list[str] = Field(description="physics axes whose value differs from the reference")
    differs_on: list[str]
    observables: dict[str, Difference]


class SmallestSize(_Strict):
    tolerance: float
    n_particles: Num = Field(description="smallest N from which on every size is within; null: none")


class FiniteSizeFit(_Strict):
    """The large-N fit of one observable (:func:`harness.finite_size.fit`)."""

    observable: str
    engine: str
    settings: dict[str, Scalar] = Field(description="the other axes' values")
    status: FitStatus
    reason: Optional[str] = None
    form: str
    exponent: float
    level: float
    n_sizes: int
    limit: Num
    limit_stderr: Num
    a: Num = None
    stderr_a: Num = None
    b: Num = None
    stderr_b: Num = None
    chi2: Num = None
    dof: Optional[int] = None
    p_value: Num = None
    z: Num = None
    weighted_mean: Num = None
    weighted_mean_stderr: Num = None
    sizes: list[float]
    values: list[Num]
    stderrs: list[Num]
    cost_s: list[Num]
    smallest_size: list[SmallestSize]


class SweepAnalysis(_Strict):
    reference_point: Optional[PointRef] = Field(description="the most accurate point; null when none ran")
    fronts: dict[str, list[FrontRow]]
    recommendations: list[Recommendation]
    level: Num = Field(None, description="two-sided level of 'resolved' and of the error bounds")
    cost: Optional[str] = None
    cost_measure: Optional[Literal["cost_s", "particle_steps"]] = None
    physics_axes: Optional[list[str]] = None
    groups: Optional[list[Setting]] = None
    finite_size: Optional[list[FiniteSizeFit]] = None


class Compute(_Strict):
    """What the sweep's results cost (``harness.sweep.compute_record``)."""

    runs: int
    failed: int
    reused: int
    particle_steps: int
    stepping_s: float = Field(description="sum of particle-steps x ns per particle-step [s]")
    run_wall_time_s: float = Field(description="sum of the runs' own wall times [s]")
    core_hours: float
    this_call_wall_s: float = Field(description="wall time of the harness sweep call that wrote the file [s]")
    note: str


class SweepEnsemble(_Strict):
    seeds: Optional[list[int]] = None
    n_seeds: Optional[int] = None
    first_seed: Optional[int] = None
    level: float


class SweepContext(_Strict):
    """The setting a sweep's axes depart from (``harness.sweep.sweep_context``)."""

    case_hash: str = Field(description="hash of the base case with the sweep's one-valued axes "
                                       "applied, as validated, without name, engines, checks, "
                                       "ensemble, packing seed, threads and checkpoint interval")
    settings: dict[str, Scalar] = Field(description="varying axis -> its value in that case")


class Sweep(ResultModel):
    """``sweep.json``: cost against accuracy over a grid of settings (``harness/sweep.py``)."""

    KIND: ClassVar[str] = "sweep"
    SCHEMA: ClassVar[str] = SWEEP_SCHEMA
    OLDER: ClassVar[tuple] = ("harness.sweep/1",)
    FIX: ClassVar[str] = "rerun `harness sweep` on the sweep file of sweep {name}"

    schema_: Literal["harness.sweep/2"] = Field(alias="schema")
    name: str
    description: str
    base: str = Field(description="base case file, relative to the sweep file")
    axes: dict[str, list[Scalar]]
    observables: list[str]
    ensemble: Optional[SweepEnsemble] = None
    points: list[SweepPoint]
    wall_time_s: float = Field(description="the whole sweep [s]")
    scheduler: str
    compute: Optional[Compute] = None
    context: Optional[SweepContext] = Field(
        None, description="the setting the axes depart from; sweeps of one context_hash are "
                          "combined by harness.knobs_front")
    analysis: SweepAnalysis

    @classmethod
    def migrate(cls, data: Any) -> dict:
        """Version 1 is version 2 without the optional fields: only the schema string changes."""
        return dict(data, schema=SWEEP_SCHEMA)
