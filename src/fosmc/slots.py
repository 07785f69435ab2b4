"""Named slots of fosmc's packed vectors: each layout is described once, here or beside its owner.

A compiled kernel reads a flat float vector (the law's input/output vector X, the loop's sensor
settings, a gain vector, ...). Spelling an offset by hand (``5 * n + n * n``) in every reader
makes reordering a slot a silent change of the numbers, so each such vector has one
[`VectorLayout`][fosmc.slots.VectorLayout]: an ordered list of named [`Slot`][fosmc.slots.Slot] s whose sizes are
polynomials in the joint count n. From it come

* ``layout.at``: a named tuple of offset coefficients ``(a, b, c)`` (offset = a n + b n^2 + c),
  which kernels read as ``view1(X, at(IO_AT.tau, n), n)``: a global tuple is a compile-time
  constant for numba, so a named offset costs what the hand-written one did;
* [`VectorLayout.offset`][fosmc.slots.VectorLayout.offset], [`size`][fosmc.slots.VectorLayout.size],
[`view`][fosmc.slots.VectorLayout.view],
  [`pack`][fosmc.slots.VectorLayout.pack] for Python code;
* [`VectorLayout.markdown`][fosmc.slots.VectorLayout.markdown]: the table the docs print (and, later, a C struct).

A fixed-size vector of scalars (a dataclass's fields in order, the loop's settings) is an
[`enum.IntEnum`][fosmc.slots.enum.IntEnum] made by [`field_slots`][fosmc.slots.field_slots]; kernels index it by member
(``g[SurfaceSlot.SIGMA1]``), which numba also folds to a constant.

This module imports nothing heavy: configs and docs read layouts without numba.
"""

from __future__ import annotations

import dataclasses
import enum
from collections import namedtuple
from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np


@dataclass(frozen=True)
class Size:
    """a n + b n^2 + c elements, for an n-joint system (``rest``: whatever follows the last
    fixed slot, e.g. a delay line whose length is a run setting)."""

    per_joint: int = 0
    per_joint_squared: int = 0
    fixed: int = 0
    rest: bool = False

    def __call__(self, n: int) -> int:
        if self.rest:
            raise ValueError("a 'rest' slot has no size of its own: it is what follows the fixed slots")
        return self.per_joint * n + self.per_joint_squared * n * n + self.fixed

    def __add__(self, other: "Size") -> "Size":
        return Size(self.per_joint + other.per_joint, self.per_joint_squared + other.per_joint_squared,
                    self.fixed + other.fixed)

    def __str__(self) -> str:
        if self.rest:
            return "the rest"
        terms = [t for t in (_term(self.per_joint, "n"), _term(self.per_joint_squared, "n²"),
                             str(self.fixed) if self.fixed else "") if t]
        return " + ".join(terms) or "0"


def _term(k: int, what: str) -> str:
    return "" if k == 0 else (what if k == 1 else f"{k} {what}")


N = Size(per_joint=1)
N2 = Size(per_joint_squared=1)
REST = Size(rest=True)


def fixed(k: int) -> Size:
    return Size(fixed=k)


@dataclass(frozen=True)
class Slot:
    """One named part of a vector: ``size`` elements, read as a matrix of ``cols`` columns
    when ``cols`` is given ("n": n columns)."""

    name: str
    size: Size
    meaning: str = ""
    cols: str | int | None = None


class VectorLayout:
    """An ordered list of slots (see the module docstring)."""

    def __init__(self, name: str, slots: Iterable[Slot]):
        self.name = name
        self.slots = tuple(slots)
        names = [s.name for s in self.slots]
        if len(set(names)) != len(names):
            raise ValueError(f"layout {name}: slot names repeat: {names}")
        if any(s.size.rest for s in self.slots[:-1]):
            raise ValueError(f"layout {name}: only the last slot may be 'the rest'")
        offsets, total = [], Size()
        for s in self.slots:
            offsets.append(total)
            if not s.size.rest:
                total = total + s.size
        self._offsets = dict(zip(names, offsets))
        self._fixed_size = total
        typename = "".join(w.capitalize() for w in name.replace("-", " ").split()) + "Offsets"
        self.at = namedtuple(typename, names)(
            *((o.per_joint, o.per_joint_squared, o.fixed) for o in offsets))

    def __repr__(self) -> str:
        return f"VectorLayout({self.name!r}, {[s.name for s in self.slots]})"

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.slots)

    def slot(self, name: str) -> Slot:
        for s in self.slots:
            if s.name == name:
                return s
        raise KeyError(f"layout {self.name} has no slot {name!r}; slots: {', '.join(self.names)}")

    def offset(self, name: str, n: int) -> int:
        self.slot(name)
        return self._offsets[name](n)

    def size(self, n: int, rest: int = 0) -> int:
        """Elements of the whole vector (``rest``: the length of a final 'rest' slot)."""
        return self._fixed_size(n) + rest

    def _length(self, s: Slot, n: int, total: int) -> int:
        return total - self.offset(s.name, n) if s.size.rest else s.size(n)

    def view(self, vec: np.ndarray, name: str, n: int) -> np.ndarray:
        """The slot ``name`` of ``vec`` (a view; a matrix when the slot has columns)."""
        s = self.slot(name)
        o = self.offset(name, n)
        part = vec[o : o + self._length(s, n, vec.shape[0])]
        if s.cols is None:
            return part
        cols = n if s.cols == "n" else int(s.cols)
        return part.reshape(-1, cols)

    def views(self, vec: np.ndarray, n: int) -> dict[str, np.ndarray]:
        return {name: self.view(vec, name, n) for name in self.names}

    def pack(self, n: int, values: Mapping[str, object], *, rest: int = 0) -> np.ndarray:
        """A vector with every slot named in ``values`` filled (the others zero); each value is
        checked against its slot's size."""
        unknown = set(values) - set(self.names)
        if unknown:
            raise KeyError(f"layout {self.name} has no slot(s) {sorted(unknown)}; slots: {', '.join(self.names)}")
        out = np.zeros(self.size(n, rest))
        for name, value in values.items():
            target = self.view(out, name, n)
            a = np.asarray(value, dtype=float)
            if a.size != target.size:
                raise ValueError(f"layout {self.name}: slot {name!r} holds {target.size} values, got {a.size}")
            target[...] = a.reshape(target.shape)
        return out

    def markdown(self) -> str:
        """The layout as a Markdown table (slot, offset, size, meaning)."""
        rows = ["| slot | offset | size | meaning |", "|---|---|---|---|"]
        for s in self.slots:
            o = self._offsets[s.name]
            rows.append(f"| `{s.name}` | {o} | {s.size} | {s.meaning} |")
        return "\n".join(rows)


def field_slots(cls, name: str | None = None) -> type[enum.IntEnum]:
    """An IntEnum with one member per field of the dataclass ``cls``, in field order, named in
    upper case (``sigma1`` -> ``SIGMA1``): the layout of ``pack_fields(instance)``."""
    names = [f.name.upper() for f in dataclasses.fields(cls)]
    return enum.IntEnum(name or f"{cls.__name__}Slot", names, start=0)


def pack_fields(obj) -> np.ndarray:
    """The fields of a dataclass instance as a float vector, in field order (field_slots)."""
    return np.array([float(getattr(obj, f.name)) for f in dataclasses.fields(obj)])


def pack_as(cls, **values: float) -> np.ndarray:
    """A vector in the field layout of ``cls`` from a value for every one of its fields, named
    (a law that reuses another's kernel fills that kernel's layout, without its range checks)."""
    names = [f.name for f in dataclasses.fields(cls)]
    if set(values) != set(names):
        raise KeyError(f"{cls.__name__} layout: missing {sorted(set(names) - set(values))}, "
                       f"unknown {sorted(set(values) - set(names))}")
    return np.array([float(values[k]) for k in names])
