"""Modules imported on first attribute access.

A control law's module must not import numba (``fosmc.config`` reads every law's keys, and
``fosmc config show`` should not pay for a compiler it does not use), yet its kernel calls
compiled building blocks. The kernel reaches them as attributes of a lazily imported module
(``K.robust_gain(...)``): numba resolves and inlines module attributes when it compiles the
kernel, and that first attribute access is what imports the building blocks (and numba).
"""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType


def lazy_module(name: str) -> ModuleType:
    """``import name``, deferred until an attribute of the returned module is first used."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        raise ImportError(f"no module named {name!r}")
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module
