"""Control laws by config name (``controller.kind``).

One line per built-in law (``"kind": "module:Class"``); the module is imported when the law is
first asked for, and law modules import no numba, so reading a config stays fast.
[`register`][fosmc.controllers.registry.register] adds a law of your own (a
[`Controller`][fosmc.controllers.law.Controller]
subclass); from then on ``controller.kind = "<its kind>"`` works in configs, studies, every
engine and [`RealTimeController`][fosmc.realtime.RealTimeController]. Registering is the one piece of
process-wide state in fosmc, like an import: do it once, before configs that name the law are
read.
"""

from __future__ import annotations

import functools
import importlib
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .keys import ControllerKeys, KeyInfo

BUILTIN = {
    "afoifxtsm": "fosmc.controllers.integral_surface:AFoIFxTSM",
    "foifxtsm": "fosmc.controllers.integral_surface:FoIFxTSM",
    "aftfosmc": "fosmc.controllers.aftfosmc:AFTFOSMC",
    "ablation": "fosmc.controllers.integral_surface:AblationController",
    "fxtsm": "fosmc.controllers.integral_surface:FxTSM",
    "ctc": "fosmc.controllers.ctc:ComputedTorque",
    "pismc": "fosmc.controllers.pismc:PISMC",
    "smc": "fosmc.controllers.smc:SlidingMode",
    "sta": "fosmc.controllers.sta:SuperTwisting",
    "ntsm": "fosmc.controllers.ntsm:TerminalSlidingMode",
    "asmc": "fosmc.controllers.asmc:AdaptiveSlidingMode",
    "asta": "fosmc.controllers.asta:AdaptiveSuperTwisting",
}
_REGISTERED: dict[str, type] = {}


def register(law: type) -> type:
    """Make ``law`` (a Controller subclass with a ``kind``) available to configs; returns it, so
    it can decorate the class. Registering another class under a taken kind is an error."""
    from .law import Controller

    if not (isinstance(law, type) and issubclass(law, Controller)) or not law.kind:
        raise TypeError(f"register() needs a Controller subclass with a kind, got {law!r}")
    taken = _REGISTERED.get(law.kind) or (law.kind in BUILTIN and get(law.kind))
    if taken and taken is not law:
        raise ConfigError(f"controller.kind = {law.kind!r} is already taken by {taken.__module__}.{taken.__name__}")
    _REGISTERED[law.kind] = law
    _keys.cache_clear()
    module_file = getattr(sys.modules.get(law.__module__), "__file__", None)
    if module_file:  # its cached kernel inlines fosmc's blocks: drop it when those changed
        from .._cache_guard import ensure_fresh_law_cache

        ensure_fresh_law_cache(Path(module_file))
    return law


def unregister(kind: str) -> None:
    """Forget a law added by [`register`][fosmc.controllers.registry.register] (built-in laws stay); for tests and
    notebooks."""
    if kind in BUILTIN:
        raise ConfigError(f"controller.kind = {kind!r} is built in and cannot be unregistered")
    _REGISTERED.pop(kind, None)
    _keys.cache_clear()


def registered() -> tuple[tuple[str, type], ...]:
    """The laws added by [`register`][fosmc.controllers.registry.register], as (kind, class) pairs in registration
    order: the state a cache of resolved ``[controller]`` tables depends on."""
    return tuple(_REGISTERED.items())


def kinds() -> list[str]:
    """The known kinds: the built-in laws, then the registered ones, in registration order."""
    return [*BUILTIN, *(k for k in _REGISTERED if k not in BUILTIN)]


def get(kind: str) -> type:
    """The law class of ``kind``, or a ConfigError listing the known kinds."""
    if kind in _REGISTERED:
        return _REGISTERED[kind]
    if kind not in BUILTIN:
        known = [repr(k) for k in kinds()]
        raise ConfigError(f"controller.kind = {kind!r}: Input should be {', '.join(known[:-1])} or {known[-1]} "
                          "(a registered control law)")
    module, _, name = BUILTIN[kind].partition(":")
    return getattr(importlib.import_module(module), name)


@dataclass(frozen=True)
class LawKeys:
    """The keys one law reads (its own, and the older spellings it accepts) with their defaults."""

    kind: str
    keys: dict[str, KeyInfo]



@functools.cache
def _keys() -> dict[str, LawKeys]:
    out = {}
    for kind in kinds():
        reader = ControllerKeys({})
        get(kind).from_config(reader)
        out[kind] = LawKeys(kind, dict(reader.known))
    return out


def law_keys(kind: str) -> LawKeys:
    return _keys()[kind] if kind in kinds() else LawKeys(kind, {})


def markdown_table() -> str:
    """Every known law as a Markdown table (kind, label, source, the gains ``fosmc tune`` tunes
    by default with their defaults), from the classes themselves: the docs' table of laws
    (docs/hooks.py)."""
    rows = ["| `controller.kind` | law | source | tuned by default (default value) |", "|---|---|---|---|"]
    for kind in kinds():
        law = get(kind)
        keys = law_keys(kind).keys
        tuned = ", ".join(f"`{k}` = {_shown(keys[k].default)}" if k in keys else f"`{k}`"
                          for k in law.tuned_by_default)
        rows.append(f"| `{kind}` | {law.label} | {law.source} | {tuned} |")
    return "\n".join(rows)


def _shown(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_shown(v) for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    return str(value).lower() if isinstance(value, bool) else str(value)


def all_keys() -> dict[str, Any]:
    """Every key some law reads, with its default (a law's own key wins over an older spelling
    that another law accepts in its place)."""
    own: dict[str, Any] = {}
    alias: dict[str, Any] = {}
    for lk in _keys().values():
        for key, info in lk.keys.items():
            (alias if info.alias_of else own).setdefault(key, info.default)
    return {**alias, **own}
