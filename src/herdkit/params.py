"""The paper's parameters and every path's defaults; they live in :mod:`herdkit.model` (re-exported here)."""

from .model._params import *  # noqa: F401,F403
from .model._params import __all__  # noqa: F401
