"""Optional extras in tests: skipped when missing, except under FOSMC_REQUIRE_EXTRAS=1 (set by
``make test``, so CI fails instead of silently skipping the Pinocchio/MuJoCo cross-checks)."""

import importlib
import os
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def require(module: str):
    if os.environ.get("FOSMC_REQUIRE_EXTRAS") == "1":
        return importlib.import_module(module)
    return pytest.importorskip(module)
