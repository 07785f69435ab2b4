"""Optional extras in tests: skipped when missing, except under FOSMC_REQUIRE_EXTRAS=1 (set by
``make test``, so CI fails instead of silently skipping the Pinocchio/MuJoCo cross-checks)."""

import importlib
import os
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def require(module: str):
    if os.environ.get("FOSMC_REQUIRE_EXTRAS") == "1":
        return importlib.import_module(module)
    return pytest.importorskip(module)


def states(n: int, count: int = 50, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random joint states (q in [-pi, pi], dq ~ N(0, 2^2)) for model cross-checks."""
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, n), rng.normal(scale=2.0, size=n)) for _ in range(count)]


def require_compiler() -> list[str]:
    """The system C compiler (fosmc.c_library.compiler); the C export's tests need one."""
    from fosmc.c_library import compiler
    from fosmc.errors import CompilerError

    try:
        return compiler()
    except CompilerError as e:
        if os.environ.get("FOSMC_REQUIRE_EXTRAS") == "1":
            pytest.fail(f"make test needs a C compiler for the C export's tests: {e}")
        pytest.skip(str(e))
