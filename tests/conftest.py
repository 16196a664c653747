"""Shared test configuration: heavy tests run only when HERDKIT_SLOW=1; test helpers import by name."""

import os
import sys

import matplotlib
import pytest

matplotlib.use("Agg")

# the helper modules here (_faults) import by name under any --import-mode; spawned worker processes
# (the processes executor, Dask's LocalCluster) get this sys.path from their parent and import them too
_TESTS = os.path.dirname(os.path.abspath(__file__))
if _TESTS not in sys.path:
    sys.path.insert(0, _TESTS)


def pytest_collection_modifyitems(config, items):
    if os.environ.get("HERDKIT_SLOW") == "1" or "slow" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="heavy test: set HERDKIT_SLOW=1 (or -m slow) to run")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
