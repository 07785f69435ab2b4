"""The flat ``[controller]`` table as a control law reads it.

A law's ``from_config(keys)`` (one named function per law) builds its parameter dataclasses
with [`ControllerKeys.build`][fosmc.controllers.keys.ControllerKeys.build]: each dataclass field is read from the
key of the same name (or an older spelling the law accepts), converted strictly by the field's annotation (a quoted
number is not a number), and range errors raised by the dataclass are reported under the key that set the value. The
reader remembers what it read, so the config layer can tell a key no law knows (an error) from a key this law does
not read (a warning when its value is not the default).
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from typing import Any, Mapping

from ..errors import ConfigError, GainError, OptionError


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def coerce(key: str, value: Any, hint: Any) -> Any:
    """``value`` as the annotated type ``hint``, or a ConfigError naming ``key``."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is float:
        if not _is_number(value):
            raise ConfigError(f"{key} = {value!r}: expected a number")
        return float(value)
    if hint is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise ConfigError(f"{key} = {value!r}: expected an integer")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} = {value!r}: expected true or false")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} = {value!r}: expected a string")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)) or not all(_is_number(v) for v in value):
            raise ConfigError(f"{key} = {value!r}: expected a list of numbers")
        fixed = [a for a in args if a is not Ellipsis]
        if Ellipsis not in args and len(value) != len(fixed):
            raise ConfigError(f"{key} = {value!r}: expected {len(fixed)} numbers")
        return tuple(float(v) for v in value)
    return value


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


@dataclasses.dataclass(frozen=True)
class KeyInfo:
    """One key a law reads: the field it fills and its default."""

    key: str
    default: Any
    alias_of: str | None = None  # the field this older spelling fills


class ControllerKeys:
    """Reads a flat ``[controller]`` table for one law (see the module docstring)."""

    def __init__(self, table: Mapping[str, Any], *, prefix: str = "controller"):
        self._table = dict(table)
        self._prefix = prefix
        self.read: dict[str, Any] = {}  # key -> value used (given or default), in reading order
        self.known: dict[str, KeyInfo] = {}

    def get(self, key: str, default: Any, hint: Any) -> Any:
        """The value of one key (converted by ``hint``), or ``default`` when it is not given."""
        self.known.setdefault(key, KeyInfo(key, default))
        value = coerce(f"{self._prefix}.{key}", self._table[key], hint) if key in self._table else default
        self.read[key] = value
        return value

    def make(self, cls: type, values: Mapping[str, Any], keys: Mapping[str, str]) -> Any:
        """``cls(**values)``, with a range error reported under ``keys[field]``."""
        try:
            return cls(**values)
        except (GainError, OptionError) as e:
            field = e.name.split("[")[0]
            key = keys.get(field, field) + e.name[len(field):]
            verb = "satisfy" if isinstance(e, GainError) else "be"
            raise ConfigError(f"{self._prefix}.{key} = {e.value!r} is out of range: must {verb} {e.allowed}") from None

    def build(self, cls: type, *, old_names: Mapping[str, str] | None = None, key_prefix: str = "") -> Any:
        """An instance of the dataclass ``cls`` from the table: each field from the key of the
        same name (after ``key_prefix``: field ``kp`` from key ``ctc_kp``); ``old_names`` maps a
        field to an older key read when the field's own key is not given."""
        old_names = dict(old_names or {})
        hints = _hints(cls)
        values: dict[str, Any] = {}
        source: dict[str, str] = {}
        for f in dataclasses.fields(cls):
            if not f.init:
                continue
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
            own = key_prefix + f.name
            old = old_names.get(f.name)
            if old is not None:
                self.known.setdefault(old, KeyInfo(old, default, alias_of=f.name))
            self.known.setdefault(own, KeyInfo(own, default))
            key = old if old is not None and own not in self._table and old in self._table else own
            if key in self._table:
                values[f.name] = coerce(f"{self._prefix}.{key}", self._table[key], hints[f.name])
                source[f.name] = key
            self.read[key] = values.get(f.name, default)
        return self.make(cls, values, source)
