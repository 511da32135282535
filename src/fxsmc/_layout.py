"""Declared layouts of the packed arrays that the compiled core reads.

A compiled kernel takes plain float arrays, so every parameter set is packed. Each packed array
has ONE declaration, and both the packing (Python side) and the indices (kernel side) come from
it, so they cannot drift apart:

>>> FCFSMC_PARAMETERS = Layout("p", "q", "delta")
>>> I = FCFSMC_PARAMETERS.index          # a NamedTuple of ints: I.p == 0, I.q == 1, ...
>>> FCFSMC_PARAMETERS.pack(p=0.5, q=1.5, delta=0.01)
array([0.5 , 1.5 , 0.01])

Kernels read ``par[I.p]``: Numba freezes a global NamedTuple of ints into constants, so this costs
what a literal index costs. :class:`Rows` declares the rows of a 2-D array (one row per
per-joint quantity, n columns) the same way, and :class:`Blocks` a record of named runs of
several values each (a robot's per-joint record: axis 3, rotation 9, ...), with their offsets.
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


class LayoutError(ValueError):
    """A packed array does not match its declaration (a programming error, not a user error)."""


class Layout:
    """Named scalar slots of a 1-D float vector, in declaration order."""

    def __init__(self, *names: str):
        if len(set(names)) != len(names):
            raise LayoutError(f"duplicate names in layout {names}")
        self.names = tuple(names)
        self.index = namedtuple("Index", names)(*range(len(names)))

    @property
    def size(self) -> int:
        return len(self.names)

    def pack(self, values: Mapping[str, float] | None = None, **kw: float) -> np.ndarray:
        """The vector with every declared name set, and no other name given."""
        values = {**(values or {}), **kw}
        missing = [n for n in self.names if n not in values]
        extra = [n for n in values if n not in self.names]
        if missing or extra:
            raise LayoutError(f"layout {self.names}: missing {missing}, unknown {extra}")
        return np.array([float(values[n]) for n in self.names], dtype=float)

    def unpack(self, vector: np.ndarray) -> dict[str, float]:
        vector = np.asarray(vector)
        if vector.shape != (self.size,):
            raise LayoutError(f"layout {self.names} has {self.size} slots, got shape {vector.shape}")
        return {n: float(vector[i]) for i, n in enumerate(self.names)}

    def __repr__(self) -> str:
        return f"Layout{self.names}"


class Rows(Layout):
    """Named rows of a 2-D float array with one column per joint."""

    def pack(self, values: Mapping[str, np.ndarray] | None = None, *, n: int, **kw) -> np.ndarray:  # type: ignore[override]
        values = {**(values or {}), **kw}
        missing = [r for r in self.names if r not in values]
        extra = [r for r in values if r not in self.names]
        if missing or extra:
            raise LayoutError(f"rows {self.names}: missing {missing}, unknown {extra}")
        out = np.zeros((self.size, n))
        for i, r in enumerate(self.names):
            row = np.asarray(values[r], dtype=float)
            if row.shape != (n,):
                raise LayoutError(f"row {r!r} must have {n} entries, got shape {row.shape}")
            out[i] = row
        return out

    def unpack(self, array: np.ndarray) -> dict[str, np.ndarray]:  # type: ignore[override]
        array = np.asarray(array)
        if array.ndim != 2 or array.shape[0] != self.size:
            raise LayoutError(f"rows {self.names}: expected {self.size} rows, got shape {array.shape}")
        return {r: array[i].copy() for i, r in enumerate(self.names)}

    def __repr__(self) -> str:
        return f"Rows{self.names}"


@dataclass(frozen=True)
class Block:
    """A named run of ``size`` float64 values, with what it holds."""

    name: str
    size: int
    doc: str = ""


class Blocks:
    """A record of named blocks, in declaration order: ``offsets[name]`` and ``size`` come from the
    declaration, and ``index`` holds the offsets as a NamedTuple (constants for the kernels)."""

    def __init__(self, *blocks: Block):
        names = [b.name for b in blocks]
        if len(set(names)) != len(names):
            raise LayoutError(f"duplicate names in blocks {names}")
        self.blocks = tuple(blocks)
        self.offsets, at = {}, 0
        for b in blocks:
            self.offsets[b.name] = at
            at += b.size
        self.size = at
        self.index = namedtuple("Offsets", names)(*self.offsets.values())

    def __iter__(self):
        return iter(self.blocks)

    def __add__(self, other) -> tuple[Block, ...]:
        return self.blocks + tuple(other)

    def view(self, array: np.ndarray, name: str, base: int = 0) -> np.ndarray:
        """The values of block ``name`` in the record that starts at ``array[base]``."""
        o = base + self.offsets[name]
        return array[o : o + next(b.size for b in self.blocks if b.name == name)]

    def __repr__(self) -> str:
        return f"Blocks{tuple(b.name for b in self.blocks)}"
