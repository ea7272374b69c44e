"""Loading case files: strict YAML with line numbers, then the pydantic schema.

Every problem becomes one line ``FILE:LINE: field.path: message``. The YAML is parsed with PyYAML's
safe loader only, after three checks that plain ``yaml.safe_load`` does not make: a duplicated key
is an error (safe_load keeps the last one silently), any explicit tag is an error (no
``!!python/object``), and aliases are refused outright (so an alias bomb cannot expand).
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union, get_args, get_origin

import yaml
from pydantic import BaseModel, ValidationError

from harness.case import Case
from harness.case_rules import cross_field_problems
from harness.case_bounds import derived_problems
from harness.run_plan import analysis_window_problems

MAX_CASE_BYTES = 1_000_000
MAX_DEPTH = 20

_STANDARD_TAGS = {
    "tag:yaml.org,2002:map", "tag:yaml.org,2002:seq", "tag:yaml.org,2002:str",
    "tag:yaml.org,2002:int", "tag:yaml.org,2002:float", "tag:yaml.org,2002:bool",
    "tag:yaml.org,2002:null",
}


class _CaseLoader(yaml.SafeLoader):
    """Safe loader with YAML 1.2 floats and no timestamps (dates stay strings)."""


_CaseLoader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:timestamp"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
# YAML 1.2 floats such as 1e4 (PyYAML's YAML 1.1 resolver reads them as strings).
_CaseLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a case file."""

    file: str
    line: int
    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.path}: {self.message}"


class CaseError(Exception):
    """A case file is invalid; ``problems`` holds every problem found, in file order."""

    def __init__(self, problems: list[Problem]):
        self.problems = sorted(problems, key=lambda p: (p.file, p.line, p.path))
        super().__init__("\n".join(str(p) for p in self.problems))


@dataclass(frozen=True)
class LoadedCase:
    """A validated case with the text it came from."""

    case: Case
    text: str
    path: str
    hash: str


# Fields added to the schema after results were committed, with their defaults. At its default
# such a field is left out of the canonical form, so growing the schema does not change the
# identity of every existing case file (committed results name the hash of their case); written
# with another value it counts like every other field. What a newer harness does differently by
# default (bursts of the tracer windows, the pdf windows) is what the engine and analysis
# versions record, not the case.
HASH_NEUTRAL_DEFAULTS: dict[tuple[str, ...], object] = {
    ("ensemble",): None,
    ("numerics", "strain_per_step"): None,
    ("numerics", "output", "bursts_every"): 10,
    ("analysis", "pdf_taus"): [1e-3, 1e-1],
    ("material", "rotation"): True,
}


#: Fields only validation reads (a permission, not a setting): never part of a case's identity,
#: so a sweep may grant one to every point without renaming its finished runs.
VALIDATION_ONLY: tuple[tuple[str, ...], ...] = (("numerics", "beyond_linear_bound"),)


def _parent(d: dict, path: tuple[str, ...]) -> Optional[dict]:
    """The dict that holds the last key of ``path`` in ``d``, or None where the path breaks."""
    for key in path[:-1]:
        d = d.get(key) if isinstance(d, dict) else None
    return d if isinstance(d, dict) else None


def drop_paths(d: dict, paths) -> dict:
    """``d`` without the nested keys ``paths`` (tuples of keys; absent ones are ignored), in place."""
    for path in paths:
        parent = _parent(d, path)
        if parent is not None:
            parent.pop(path[-1], None)
    return d


def canonical_case(case: Case) -> dict:
    """The validated case as the JSON dict its hash is taken of (:func:`case_hash`)."""
    d = drop_paths(case.model_dump(mode="json"), VALIDATION_ONLY)
    for path, default in HASH_NEUTRAL_DEFAULTS.items():
        parent = _parent(d, path)
        if parent is not None and path[-1] in parent and parent[path[-1]] == default:
            del parent[path[-1]]
    return d


def case_hash(case: Case) -> str:
    """sha256 of the canonical JSON of the validated case: formatting and comments do not count,
    nor do later-added fields left at their neutral default (:data:`HASH_NEUTRAL_DEFAULTS`)."""
    canon = json.dumps(canonical_case(case), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()


# ------------------------------------------------------------------------------------ YAML layer
class _Lines:
    """Maps a field path (tuple of keys and indices) to the YAML line of that key."""

    def __init__(self) -> None:
        self.key_line: dict[tuple, int] = {}

    def line_of(self, path: tuple) -> int:
        while path:
            if path in self.key_line:
                return self.key_line[path]
            path = path[:-1]
        return self.key_line.get((), 1)


def _walk(node: yaml.Node, path: tuple, lines: _Lines, problems: list[tuple[int, tuple, str]],
          depth: int) -> None:
    if depth > MAX_DEPTH:
        problems.append((node.start_mark.line + 1, path, f"nested deeper than {MAX_DEPTH} levels"))
        return
    if node.tag not in _STANDARD_TAGS:
        problems.append((node.start_mark.line + 1, path,
                         f"YAML tag {node.tag.replace('tag:yaml.org,2002:', '!!')} is not allowed "
                         "in a case file (data only); remove the tag"))
        return
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, int] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag not in _STANDARD_TAGS:
                problems.append((key_node.start_mark.line + 1, path, "keys must be plain names"))
                continue
            key = key_node.value
            line = key_node.start_mark.line + 1
            sub = path + (key,)
            if key in seen:
                problems.append((line, sub, f"duplicated key '{key}' (first at line {seen[key]}); "
                                            "keep one"))
                continue
            seen[key] = line
            lines.key_line[sub] = line
            _walk(value_node, sub, lines, problems, depth + 1)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            sub = path + (i,)
            lines.key_line[sub] = item.start_mark.line + 1
            _walk(item, sub, lines, problems, depth + 1)


def _parse_yaml(text: str, fname: str) -> tuple[Any, _Lines]:
    """Strict YAML parse; raises CaseError with line numbers."""
    try:
        # The event stream is parsed without recursion; the composer below recurses once per
        # level, so the depth is checked here first (600 levels would end in a RecursionError).
        depth = 0
        for event in yaml.parse(text, Loader=_CaseLoader):
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
                raise CaseError([Problem(fname, event.start_mark.line + 1, "(file)",
                                         "YAML anchors and aliases (&name, *name) are not allowed "
                                         "in case files; write the values out")])
            if isinstance(event, yaml.CollectionStartEvent):
                depth += 1
                if depth > MAX_DEPTH + 1:
                    raise CaseError([Problem(fname, event.start_mark.line + 1, "(file)",
                                             f"nested deeper than {MAX_DEPTH} levels; a case file "
                                             "is a few levels of mappings and lists")])
            elif isinstance(event, yaml.CollectionEndEvent):
                depth -= 1
        loader = _CaseLoader(text)
        try:
            node = loader.get_single_node()
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        line = mark.line + 1 if mark is not None else 1
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise CaseError([Problem(fname, line, "(file)", f"not valid YAML: {what}")]) from None
    if node is None:
        raise CaseError([Problem(fname, 1, "(file)", "the file is empty; a case is a mapping "
                                                     "of name, tier, packing, ...")])
    if not isinstance(node, yaml.MappingNode):
        raise CaseError([Problem(fname, node.start_mark.line + 1, "(file)",
                                 f"a case file must be a mapping of keys, found a "
                                 f"{'list' if isinstance(node, yaml.SequenceNode) else 'single value'}")])
    lines = _Lines()
    lines.key_line[()] = node.start_mark.line + 1
    found: list[tuple[int, tuple, str]] = []
    _walk(node, (), lines, found, 0)
    if found:
        raise CaseError([Problem(fname, ln, _dotted(p), msg) for ln, p, msg in found])
    loader = _CaseLoader(text)
    try:
        data = loader.get_single_data()
    except yaml.YAMLError as exc:  # pragma: no cover - composing succeeded above
        raise CaseError([Problem(fname, 1, "(file)", f"not valid YAML: {exc}")]) from None
    finally:
        loader.dispose()
    return data, lines


# ------------------------------------------------------------------------------ pydantic layer
def _dotted(path: tuple) -> str:
    if not path:
        return "(root)"
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _data_path(loc: tuple, data: Any) -> tuple:
    """Pydantic's error location without the union tags it inserts (e.g. 'generated')."""
    out: list = []
    cur = data
    for part in loc:
        if isinstance(cur, dict) and part in cur:
            out.append(part)
            cur = cur[part]
        elif isinstance(cur, list) and isinstance(part, int) and 0 <= part < len(cur):
            out.append(part)
            cur = cur[part]
        elif isinstance(cur, dict) and cur.get("kind") == part:
            continue
        else:
            out.append(part)
            cur = None
    return tuple(out)


def _model_at(path: tuple, data: Any, root: type[BaseModel] = Case) -> type[BaseModel] | None:
    """The pydantic model class that validates the mapping at ``path`` (for allowed keys)."""
    from harness import case as case_mod

    model: Any = root
    cur = data
    for part in path:
        if model is None:
            return None
        ann = model.model_fields[part].annotation if part in getattr(model, "model_fields", {}) else None
        cur = cur.get(part) if isinstance(cur, dict) else None
        model = _unwrap(ann, cur, case_mod)
    return model


def _unwrap(ann: Any, value: Any, case_mod: Any) -> Any:
    if ann is None:
        return None
    origin = get_origin(ann)
    if origin is list:
        return None
    args = [a for a in get_args(ann) if a is not type(None)]
    if origin is Union or (origin is not None and str(origin).endswith("Annotated")):
        if args and str(origin).endswith("Annotated"):
            return _unwrap(args[0], value, case_mod)
        models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
        if len(models) == 1:
            return models[0]
        if isinstance(value, dict):
            for mdl in models:
                kind = mdl.model_fields.get("kind")
                if kind is not None and value.get("kind") in get_args(kind.annotation):
                    return mdl
        return None
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    return None


def _fmt(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _message(err: dict, path: tuple, data: Any, root: type[BaseModel] = Case) -> str:
    kind = err["type"]
    ctx = err.get("ctx", {}) or {}
    value = err.get("input")
    if kind == "extra_forbidden":
        model = _model_at(path[:-1], data, root)
        allowed = ", ".join(model.model_fields) if model is not None else "see `harness schema`"
        return f"unknown key '{path[-1]}'; allowed here: {allowed}"
    if kind == "missing":
        return "required field is missing"
    bounds = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}
    if kind in bounds:
        limit = next(iter(ctx.values()))
        return f"must be {bounds[kind]} {limit} (found {_fmt(value)})"
    if kind == "finite_number":
        return f"must be a finite number (found {_fmt(value)})"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected')} (found {_fmt(value)})"
    if kind == "union_tag_invalid":
        return f"'kind' must be one of {ctx.get('expected_tags')} (found {_fmt(ctx.get('tag'))})"
    if kind == "union_tag_not_found":
        return "missing 'kind' (one of 'generated', 'explicit')"
    if kind in ("too_short", "too_long"):
        return f"{err['msg'].lower()} (found {_fmt(value) if not isinstance(value, (list, str)) else len(value)})"
    if kind == "string_pattern_mismatch":
        return f"must match {ctx.get('pattern')} (found {_fmt(value)})"
    return f"{err['msg']} (found {_fmt(value)})"


def _ensure_finite(data: Any, path: tuple, lines: _Lines, fname: str, out: list[Problem]) -> None:
    """Pydantic's strict floats accept nan/inf written as .nan/.inf; report them with the line."""
    if isinstance(data, dict):
        for k, v in data.items():
            _ensure_finite(v, path + (k,), lines, fname, out)
    elif isinstance(data, list):
        for i, v in enumerate(data):
            _ensure_finite(v, path + (i,), lines, fname, out)
    elif isinstance(data, float) and not math.isfinite(data):
        out.append(Problem(fname, lines.line_of(path), _dotted(path),
                           f"must be a finite number (found {data!r})"))


def parse_yaml(text: str, fname: str) -> tuple[Any, "_Lines"]:
    """Strict YAML (no duplicate keys, tags or aliases) and the line of every key; raises CaseError."""
    return _parse_yaml(text, fname)


def validate_model(root: type[BaseModel], data: Any, lines: "_Lines", fname: str):
    """``root.model_validate(data)`` with every error as a FILE:LINE: path: message Problem."""
    problems: list[Problem] = []
    if not isinstance(data, dict):
        raise CaseError([Problem(fname, 1, "(file)", "must be a mapping")])
    _ensure_finite(data, (), lines, fname, problems)
    if problems:
        raise CaseError(problems)
    try:
        return root.model_validate(data)
    except ValidationError as exc:
        for err in exc.errors():
            path = _data_path(tuple(err["loc"]), data)
            problems.append(Problem(fname, lines.line_of(path), _dotted(path), _message(err, path, data, root)))
        raise CaseError(problems) from None


def parse_case(text: str, fname: str = "<case>") -> LoadedCase:
    """Validate case text; raises :class:`CaseError` listing every problem."""
    data, lines = _parse_yaml(text, fname)
    if not isinstance(data, dict):  # pragma: no cover - checked on the node
        raise CaseError([Problem(fname, 1, "(file)", "a case file must be a mapping")])
    problems: list[Problem] = []
    _ensure_finite(data, (), lines, fname, problems)
    if problems:
        raise CaseError(problems)
    try:
        case = Case.model_validate(data)
    except ValidationError as exc:
        for err in exc.errors():
            path = _data_path(tuple(err["loc"]), data)
            problems.append(Problem(fname, lines.line_of(path), _dotted(path), _message(err, path, data)))
        raise CaseError(problems) from None
    try:
        cross = cross_field_problems(case)
        # derived quantities (dt, steps, frames, memory) only mean something for a coherent case
        cross = cross or derived_problems(case)
        # windows the run's data cannot support: needs a coherent protocol with sane sizes
        cross = cross or analysis_window_problems(case)
    except ArithmeticError as exc:  # a value so extreme that the checks' own arithmetic fails
        cross = [((), f"values too extreme to check ({type(exc).__name__}: {exc}); keep every "
                      "number within a few decades of the shipped cases")]
    for path, msg in cross:
        problems.append(Problem(fname, lines.line_of(path), _dotted(path), msg))
    from harness.paper import paper_value_problems

    for path, msg in paper_value_problems(case):
        problems.append(Problem(fname, lines.line_of(path), _dotted(path), msg))
    if problems:
        raise CaseError(problems)
    return LoadedCase(case=case, text=text, path=fname, hash=case_hash(case))


def load_case(path: Union[str, Path]) -> LoadedCase:
    """Read and validate one case file; raises :class:`CaseError`."""
    fname = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise CaseError([Problem(fname, 1, "(file)", f"cannot read: {exc.strerror}")]) from None
    if len(raw) > MAX_CASE_BYTES:
        raise CaseError([Problem(fname, 1, "(file)", f"larger than {MAX_CASE_BYTES} bytes; "
                                                     "a case file is a few hundred lines at most")])
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise CaseError([Problem(fname, line, "(file)", "not UTF-8 text (is this a YAML file?)")]) from None
    if "\x00" in text:
        raise CaseError([Problem(fname, text[: text.index("\x00")].count("\n") + 1, "(file)",
                                 "contains NUL bytes; not a YAML text file")])
    return parse_case(text, fname)
