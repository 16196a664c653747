"""Which compiled kernels run a model: the built-in instance, or one compiled for a user's law.

The built-in laws share one instance of :mod:`herdkit.engine._kernels`, cached on disk
by Numba. A :class:`~herdkit.model.CustomLaw` cannot be passed to those kernels as an
argument (Numba does not cache functions that take a dispatcher), so for each custom
law the kernels' source is executed a second time into a fresh module object, with the
law's compiled function and parameters injected as the globals ``_CUSTOM_SPEED`` and
``_CUSTOM_PARAMS`` before the source runs. In that instance ``speed_factor`` calls the
law, nothing is cached on disk, and every kernel compiles on its first use in the
process: measured on 2 cores, about 15 s for the label kernels (the farthest, circle and
follower maps and the certificates), 1 s for the leader table and 7 s for the flock
kernels, so about 24 s for a law used everywhere, against about 1 s to load the
built-in instance from the cache. Instances are kept per law (equal laws share one)
for the life of the process.
"""

from __future__ import annotations

import importlib.util
import itertools
import math
import threading
from types import ModuleType

import numpy as np

from ..model import _formulas as F
from . import _kernels as _builtin

__all__ = ["kernels_for", "coupled_for", "bound_to_law", "custom_instances"]

_INSTANCES: dict = {}
_BOUND: dict = {}
_LOCK = threading.Lock()
_COUNTER = itertools.count(1)


def kernels_for(model) -> ModuleType:
    """The kernels module for ``model`` (a :class:`~herdkit.model.Model`): built-in or the law's own."""
    law = model.evader
    if law.code != F.LAW_CUSTOM:
        return _builtin
    with _LOCK:
        mod = _INSTANCES.get(law)
        if mod is None:
            mod = _load(law)
            _INSTANCES[law] = mod
    return mod


def bound_to_law(module: ModuleType, model) -> ModuleType:
    """``module`` (a kernels source that reads the single-evader kernels from its global ``_KERNELS``) bound to
    ``model``'s law: ``module`` itself for a built-in law; for a custom law, a second execution of its source
    with that law's :func:`kernels_for` instance injected as ``_KERNELS`` (uncached, compiled on first use),
    one per (module, law) for the life of the process."""
    law = model.evader
    if law.code != F.LAW_CUSTOM:
        return module
    kernels = kernels_for(model)
    with _LOCK:
        mod = _BOUND.get((module.__name__, law))
        if mod is None:
            name = f"{module.__name__}_custom{next(_COUNTER)}"
            spec = importlib.util.spec_from_file_location(name, module.__file__)
            if spec is None or spec.loader is None:  # pragma: no cover - the source ships with the package
                raise RuntimeError(f"the kernels source {module.__name__} cannot be found for a custom law.")
            mod = importlib.util.module_from_spec(spec)
            mod._KERNELS = kernels
            spec.loader.exec_module(mod)
            _BOUND[module.__name__, law] = mod
    return mod


def coupled_for(model) -> ModuleType:
    """The coupled-flock kernels (:mod:`herdkit.engine._coupled`) bound to ``model``'s law (:func:`bound_to_law`;
    a custom law's compile on first use, about 10 s)."""
    from . import _coupled

    return bound_to_law(_coupled, model)


def custom_instances() -> int:
    """How many custom-law instances this process has compiled."""
    return len(_INSTANCES)


def _load(law) -> ModuleType:
    """Execute the kernels' source into a new module with the law injected; refuse a law that does not compile there."""
    name = f"{_builtin.__name__}_custom{next(_COUNTER)}"
    spec = importlib.util.spec_from_file_location(name, _builtin.__file__)
    if spec is None or spec.loader is None:  # pragma: no cover - the source ships with the package
        raise RuntimeError("the engine's kernels source cannot be found for a custom law.")
    mod = importlib.util.module_from_spec(spec)
    mod._CUSTOM_SPEED = law.jitted
    mod._CUSTOM_PARAMS = tuple(float(p) for p in law.params)
    spec.loader.exec_module(mod)
    # Compile the right-hand side once now: a law that does not compile inside the kernels is refused
    # here, in one sentence, instead of from deep inside the first parallel run.
    rec = np.zeros(1, dtype=mod.MODEL_DTYPE)
    rec["mode"] = mod.MODE_FIXED
    rec["law"] = F.LAW_CUSTOM
    rec["R"] = rec["omega"] = rec["rp_fixed"] = rec["dt"] = rec["inv_dt"] = 1.0
    rec["limit"] = math.inf
    try:
        mod.field_at(0.0, 0.5, 0.0, 1.0, rec[0], np.zeros((1, 4)))
    except Exception as exc:  # Numba's typing and lowering errors
        text = str(exc).strip()
        first = text.splitlines()[0][:160] if text else type(exc).__name__
        raise ValueError(
            f"the custom law {law.label!r} cannot be compiled into the engine ({first}); write it with plain "
            f"arithmetic and math/numpy functions of floats, f(d, *params) -> float."
        ) from None
    return mod
