"""Exception tree of fosmc: every error the library raises on purpose derives from FosmcError."""

from __future__ import annotations

from typing import Any


class FosmcError(Exception):
    """Root of all fosmc errors."""


class ConfigError(FosmcError, ValueError):
    """A configuration key is unknown, missing or out of its allowed range.

    The message always starts with the dotted key, e.g. ``controller.beta``.
    """


class GainError(FosmcError, ValueError):
    """A controller gain is outside the range its law's stability proof needs.

    ``name`` is the gain's field name in its gains dataclass (``"beta"``, ``"xi0[1]"``); the
    config boundary reports it under the config key that set it (``controller.beta``).
    """

    def __init__(self, name: str, value: float, allowed: str):
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"gain {name} = {value!r} is out of range: must satisfy {allowed}")


class OptionError(FosmcError, ValueError):
    """A setting that is not a gain (switching function, operator method, step, tolerance) has
    a value outside its allowed set or range. ``name`` is the setting, ``allowed`` the rule."""

    def __init__(self, name: str, value: Any, allowed: str, *, reason: str | None = None):
        self.name = name
        self.value = value
        self.allowed = allowed
        rule = reason or (f"is not {allowed}" if allowed.startswith("one of") else f"is out of range: must be {allowed}")
        super().__init__(f"{name} = {value!r} {rule}")


class ShapeError(FosmcError, ValueError):
    """An array has the wrong shape for the number of joints or samples."""


class OutputError(FosmcError, ValueError):
    """An output directory cannot be used: empty, an existing file, not writable, holding a
    different run or study, or locked by another process. The message names the option."""


class CompilerError(FosmcError, RuntimeError):
    """The system C compiler is missing or refused an exported controller (the message has its
    command line and output)."""


class DivergenceError(FosmcError, RuntimeError):
    """A simulation left the finite or user-bounded region.

    Attributes
    ----------
    time : float
        Simulation time of the first offending sample.
    signal : str
        Name of the offending signal, e.g. ``"q[1]"`` or ``"tau[0]"``.
    result : fosmc.result.Result
        Everything computed up to (and including) the offending step.
    """

    def __init__(self, message: str, *, time: float, signal: str, result: Any):
        self.time = time
        self.signal = signal
        self.result = result
        super().__init__(message)


class ConfigWarning(UserWarning):
    """A config key was given a value that the chosen control law does not read."""


class StepSizeWarning(UserWarning):
    """The configured control step is in the region where the sampled loop rings or diverges."""
