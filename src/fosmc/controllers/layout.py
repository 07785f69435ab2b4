"""How a control law's data is packed for its compiled kernel: three flat vectors.

* ``P`` (float): the parameters, fixed for a run (gains, rates, operator design, ...);
* ``S`` (float): the working state, created per run and advanced by every step;
* ``L`` (int): the layout of both and the law's integer options.

A law names its blocks with two `enum.IntEnum` classes, one for ``P`` and one for
``S``, and its integer options with a third; [`Layout`][fosmc.controllers.layout.Layout] packs a value for every member,
in member order, and writes the table the kernel reads::

    L = [n, n_codes, n_params, n_state, codes..., (offset, rows, cols) per P block, ... per S block]

The kernel gets block views by member (``K.param(P, L, Params.GAINS)``,
``K.state2(S, L, State.WORK)``, see [`fosmc.controllers.blocks`][fosmc.controllers.blocks]), so adding a block is one
enum member, its value in the law's ``parameters()`` or ``initial_state()``, and its use in the
kernel.
"""

from __future__ import annotations

import enum
from collections import namedtuple
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..slots import N, N2, Slot, VectorLayout, fixed

HEADER = 4  # n, n_codes, n_params, n_state


def _members(values: Mapping, what: str) -> list:
    keys = list(values)
    if not keys:
        return keys
    enum_type = type(keys[0])
    expected = list(enum_type) if isinstance(keys[0], enum.IntEnum) else None
    if expected is None or keys != expected or [int(k) for k in keys] != list(range(len(keys))):
        raise ValueError(f"{what} must give one value per member of one IntEnum numbered 0, 1, ..., in order; "
                         f"got keys {keys}")
    return keys


def _pack(values: Mapping, what: str) -> tuple[np.ndarray, list[tuple[int, int, int]], list[tuple[int, ...]]]:
    _members(values, what)
    table, shapes, parts, offset = [], [], [], 0
    for key, value in values.items():
        a = np.asarray(value, dtype=float)
        if a.ndim > 2:
            raise ValueError(f"{what} block {key!r} must be at most 2-D, got shape {a.shape}")
        rows, cols = (1, a.size) if a.ndim < 2 else a.shape
        table.append((offset, rows, cols))
        shapes.append(a.shape)
        parts.append(a.ravel())
        offset += a.size
    vec = np.concatenate(parts) if parts else np.zeros(0)
    return np.ascontiguousarray(vec, dtype=float), table, shapes


@dataclass(frozen=True, eq=False)
class Layout:
    """The packed P, the table L and the initial S of one law instance (see the module docstring)."""

    n: int
    P: np.ndarray
    L: np.ndarray
    S0: np.ndarray
    state_names: tuple[str, ...]
    _state_table: tuple[tuple[int, int, int], ...] = field(repr=False)
    _state_shapes: tuple[tuple[int, ...], ...] = field(repr=False)

    @classmethod
    def build(cls, n: int, codes: Mapping, params: Mapping, state: Mapping) -> "Layout":
        _members(codes, "codes")
        P, p_table, _ = _pack(params, "parameters")
        S0, s_table, s_shapes = _pack(state, "state")
        header = [int(n), len(codes), len(p_table), len(s_table)]
        L = np.array(header + [int(v) for v in codes.values()] + [x for row in p_table + s_table for x in row],
                     dtype=np.int64)
        for a in (P, L, S0):
            a.setflags(write=False)
        names = tuple(getattr(k, "name", str(k)).lower() for k in state)
        return cls(int(n), P, L, S0, names, tuple(s_table), tuple(s_shapes))

    def state_view(self, S: np.ndarray, name: str) -> np.ndarray:
        """The block ``name`` (lower-case member name) of a state vector, in its own shape."""
        try:
            i = self.state_names.index(name)
        except ValueError:
            raise KeyError(f"no state block {name!r}; blocks: {', '.join(self.state_names)}") from None
        offset, rows, cols = self._state_table[i]
        return S[offset : offset + rows * cols].reshape(self._state_shapes[i])


IO = VectorLayout("X", (
    Slot("q", N, "measured joint positions (rad or m)"),
    Slot("dq", N, "measured joint velocities"),
    Slot("qd", N, "reference q_d at this sample"),
    Slot("dqd", N, "reference q_d'"),
    Slot("ddqd", N, "reference q_d''"),
    Slot("M0", N2, "nominal mass matrix at the measured state (row-major)", cols="n"),
    Slot("b0", N, "nominal bias C0 dq + G0 at the measured state"),
    Slot("tau", N, "written by the law: its torque command (N m)"),
    Slot("s", N, "written by the law: the sliding variable"),
    Slot("e2", N, "written by the law: e2 (NaN for laws without it)"),
    Slot("xi", fixed(3), "written by the law: the three robust-gain estimates used (zeros for laws without them)"),
    Slot("C0", N2, "nominal Coriolis matrix C0(q, dq) at the measured state (row-major), filled for laws with "
                   "uses_coriolis (passivity-based laws: C0 dq_r)", cols="n"),
))  # the input/output vector of one law step: what the loop writes, then what the law writes
IO_AT = IO.at  # offsets for the kernels: at(IO_AT.tau, n)
# what blocks.io returns: one view per slot but C0 (blocks.coriolis_matrix), as registered laws unpack it
IOViews = namedtuple("IOViews", [name for name in IO.names if name != "C0"])


def io_size(n: int) -> int:
    """Length of the input/output vector X of an n-joint law (the layout ``IO``)."""
    return IO.size(n)
