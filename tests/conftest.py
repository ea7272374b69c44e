"""Shared pytest options, markers and fixtures.

``@pytest.mark.yade`` tests need the real YADE: skipped with the reason locally when it is
missing, but failed under CI (``CI`` set), where `make test` must have installed it.
``@pytest.mark.validate`` tests only run with ``--validate``.
"""
from __future__ import annotations

import os

import pytest


def pytest_addoption(parser):
    parser.addoption("--validate", action="store_true", default=False,
                     help="also run the long validation and paper-scale runs")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--validate"):
        return
    skip = pytest.mark.skip(reason="long validation run: use --validate")
    for item in items:
        if "validate" in item.keywords:
            item.add_marker(skip)


def _yade_missing_reason():
    from harness.engines.yade_locate import YadeNotFound, find_yade

    try:
        find_yade()
    except YadeNotFound as exc:
        return str(exc)
    return None


@pytest.fixture(autouse=True)
def _require_yade(request):
    if request.node.get_closest_marker("yade") is None:
        return
    reason = _yade_missing_reason()
    if reason is None:
        return
    if os.environ.get("CI"):
        pytest.fail("CI must run the real YADE: " + reason)
    pytest.skip(reason)


@pytest.fixture
def hash_by_hand():
    """The case hash rebuilt independently of ``caseio.canonical_case``: the model's JSON dump
    without the hash-neutral and validation-only fields (each must be there: a path that is
    missing raises), sorted and compact, sha256. One copy for every test that pins a hash."""
    import hashlib
    import json

    from harness.caseio import HASH_NEUTRAL_DEFAULTS, VALIDATION_ONLY

    def rebuild(case) -> str:
        d = case.model_dump(mode="json")
        for path in (*HASH_NEUTRAL_DEFAULTS, *VALIDATION_ONLY):
            parent = d
            for key in path[:-1]:
                parent = parent[key]
            del parent[path[-1]]
        canon = json.dumps(d, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canon.encode()).hexdigest()

    return rebuild
