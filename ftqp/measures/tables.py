"""Named tables of buffers and parameters for the compiled kernels.

A kernel that reads many caller-owned buffers gets them through one **record**: a numpy
structured array of length 1 with one field per buffer (holding the buffer's address, viewed in
the kernel with :func:`ftqp.measures.kernels.view1` and friends) and one field per size,
parameter or scalar :class:`Output`. Numba reads the fields by name (``s = table[0]; s.H``), so a reader
follows each buffer from the line where the caller names it to the line where the kernel views
it: there is no hand-numbered slot in between. Passing the record costs about what passing two
int arrays did (numba fingerprints a structured array from its interned dtype, in C).

One :class:`TableSpec` per kernel lists its fields in one place; :meth:`TableSpec.build` checks
that every buffer is given, with the dtype the kernel views it as, C-contiguous and at least as
large as the kernel reads (from the spec's shape in terms of the table's sizes), and keeps the
buffers alive as long as the table.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Buffer:
    """A caller-owned array the kernel reads or writes by address.

    `shape` maps the table's values (sizes such as ``n``) to the shape the kernel views the
    buffer with; the buffer must hold at least that many elements."""

    name: str
    dtype: type
    shape: Callable[[Mapping[str, float]], tuple[int, ...]]
    doc: str = ""


@dataclass(frozen=True)
class Value:
    """A number held in the record itself: a size, a parameter, or an output the kernel writes."""

    name: str
    dtype: type
    doc: str = ""


@dataclass(frozen=True)
class Output(Value):
    """A number the kernel writes into the record (0 until the first call; not given to build)."""


class Table:
    """A built table: :attr:`array` (the record, length-1 structured array) goes to the kernel."""

    def __init__(self, spec: TableSpec, array: np.ndarray, keep: dict[str, np.ndarray]):
        self.spec = spec
        self.array = array
        self._keep = keep  # the kernel reads these addresses: the arrays live as long as the table

    def view(self, name: str) -> np.ndarray:
        """A length-1 array view of the value field `name` (read it as ``view[0]``; cheap per step)."""
        if name not in self.spec.values:
            raise KeyError(f"{name!r} is not a value field of {self.spec.name}")
        return self.array[name]

    def address(self, name: str) -> int:
        """The address held by buffer field `name`."""
        return int(self.array[0][name])

    def buffer(self, name: str) -> np.ndarray:
        """The array behind buffer field `name`."""
        return self._keep[name]

    def addresses(self) -> dict[str, int]:
        """Every buffer's address, by name."""
        return {name: self.address(name) for name in self.spec.buffers}


class TableSpec:
    """The fields of one kernel's record, in one place: :class:`Buffer` and :class:`Value` items."""

    def __init__(self, name: str, fields: tuple[Buffer | Value, ...]):
        names = [f.name for f in fields]
        if len(set(names)) != len(names):
            raise ValueError(f"{name}: duplicate field names")
        self.name = name
        self.fields = fields
        self.buffers = {f.name: f for f in fields if isinstance(f, Buffer)}
        self.values = {f.name: f for f in fields if isinstance(f, Value)}
        #: the record's dtype: buffer fields are int64 addresses, value fields their own dtype
        self.dtype = np.dtype([(f.name, np.int64 if isinstance(f, Buffer) else f.dtype) for f in fields])

    def build(self, buffers: Mapping[str, np.ndarray], **values) -> Table:
        """The record with every buffer's address and every value; raises RuntimeError (an
        internal error: callers are ftqp's own modules) if a field is missing or unknown, or a
        buffer has the wrong dtype, is not C-contiguous or is smaller than the kernel reads."""
        inputs = {name for name, f in self.values.items() if not isinstance(f, Output)}
        missing = (set(self.buffers) - set(buffers)) | (inputs - set(values))
        unknown = (set(buffers) - set(self.buffers)) | (set(values) - inputs)
        if missing or unknown:
            raise RuntimeError(f"internal: {self.name} table: missing {sorted(missing)}, unknown {sorted(unknown)}")
        table = np.zeros(1, dtype=self.dtype)
        for name, v in values.items():
            table[name] = v
        sizes = {name: table[0][name].item() for name in self.values}
        keep = {}
        for name, spec in self.buffers.items():
            arr = buffers[name]
            need = math.prod(spec.shape(sizes))
            if arr.dtype != spec.dtype or not arr.flags.c_contiguous or arr.size < need:
                raise RuntimeError(
                    f"internal: {self.name} buffer {name!r} must be C-contiguous {np.dtype(spec.dtype).name} "
                    f"with >= {need} entries; got {arr.dtype}, {arr.size} entries, "
                    f"contiguous={arr.flags.c_contiguous}"
                )
            if arr.size == 0:  # a view of nothing still needs a valid address
                arr = np.zeros(1, dtype=spec.dtype)
            table[name] = arr.ctypes.data
            keep[name] = arr
        return Table(self, table, keep)
