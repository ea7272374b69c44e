"""Shared pytest options and markers.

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
