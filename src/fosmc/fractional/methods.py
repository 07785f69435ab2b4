"""Names and codes of the fractional-operator methods, and the check of gl-window's window
(nothing heavy imported: read by configs and kernels)."""

from __future__ import annotations

import math

from ..errors import OptionError

METHODS: dict[str, int] = {"soe": 0, "gl": 1, "gl-direct": 2, "pi-direct": 3, "oustaloup": 4, "gl-window": 5}
SOE, GL, GL_DIRECT, PI_DIRECT, OUSTALOUP, GL_WINDOW = (METHODS[m] for m in ("soe", "gl", "gl-direct", "pi-direct",
                                                                    "oustaloup", "gl-window"))


def check_window(method: str, memory, name: str = "fractional_memory") -> float | None:
    """The window of a gl-window operator (s, > 0), required for it and refused for the others."""
    if method != "gl-window":
        if memory is not None:
            raise OptionError(name, memory, "absent unless fractional_method = 'gl-window'",
                              reason=f"applies to fractional_method = 'gl-window' only (the method is {method!r})")
        return None
    if memory is None:
        raise OptionError(name, None, "a window > 0 (s), which fractional_method = 'gl-window' requires",
                          reason="is required by fractional_method = 'gl-window' (its window, s)")
    if isinstance(memory, bool) or not (isinstance(memory, (int, float)) and memory > 0 and math.isfinite(memory)):
        raise OptionError(name, memory, "a finite window > 0 (s)")
    return float(memory)
