"""The shared base of the result-file models (:mod:`harness.models`, :mod:`harness.sweep_models`):
the one-line :class:`ResultFileError`, the strict and loose model bases, the versioned
:class:`ResultModel` and the small parts every file uses. Import them from :mod:`harness.models`.
"""
from __future__ import annotations

from typing import Any, ClassVar, Optional, Union

from pydantic import BaseModel, ConfigDict

#: a number of a result file: None where it could not be computed (NaN is written as null)
Num = Optional[float]
#: a case setting of a sweep axis (``protocol.shear.inertial_number: 0.01``, ``engine: yade``)
Scalar = Union[bool, int, float, str]


class ResultFileError(ValueError):
    """A result file that cannot be read as its model: unknown schema, bad JSON or a field that
    does not validate. ``str()`` is one line: file, schema, first failing field, fix."""

    def __init__(self, source: str, kind: str, schema: Any, field: str, problem: str, fix: str):
        self.source, self.kind, self.schema, self.field = str(source), kind, schema, field
        self.problem, self.fix = " ".join(str(problem).split()), fix
        super().__init__(f"{self.source}: {kind} file, schema {schema!r}: {field}: {self.problem}; "
                         f"fix: {fix}")


class _Strict(BaseModel):
    """A fixed structure: every key known, JSON types exact (an int is accepted for a float,
    nothing else is converted: ``"5"`` is not a number, ``1`` is not ``true``)."""

    model_config = ConfigDict(strict=True, extra="forbid", populate_by_name=True)


class _Loose(BaseModel):
    """An observable-specific structure: the keys named here are typed, any other is kept."""

    model_config = ConfigDict(strict=True, extra="allow", populate_by_name=True)


class ResultModel(_Strict):
    """Base of the file models: the schema string, older ones read, and their migration."""

    KIND: ClassVar[str] = ""
    SCHEMA: ClassVar[str] = ""
    #: older schema strings this model reads (each migrated by :meth:`migrate`); ``None`` stands
    #: for a file without a schema string
    OLDER: ClassVar[tuple] = ()
    #: how to make the file again, with ``{case}``, ``{engine}``, ``{name}``, ``{path}`` filled in
    FIX: ClassVar[str] = ""

    @classmethod
    def migrate(cls, data: Any) -> dict:
        """The data of an older schema (one in ``OLDER``) as data of the current ``SCHEMA``, in
        memory. The base has no older schema: nothing to migrate."""
        return data

    @classmethod
    def fix(cls, data: Any, source: str) -> str:
        d = data if isinstance(data, dict) else {}
        return cls.FIX.format(case=d.get("case") or "CASE", engine=d.get("engine") or "ENGINE",
                              name=d.get("name") or "NAME", path=source)


# ------------------------------------------------------------------------------- shared parts
class ValueStderr(_Strict):
    """One estimate reduced to its value and standard error (same unit as the observable)."""

    value: Num
    stderr: Num
