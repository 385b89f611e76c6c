"""Declared layouts of the float rows the compiled kernels read and write: a row's fields named once.

A row is declared by a NamedTuple or a dataclass, a line a field; layout() makes of it the row's indices, a
NamedTuple of ints with a field for each field of the row (SPAN.time_s is where time_s is in a SPAN row). numba
compiles a global tuple's items as constants, so inside a kernel state[SPAN.time_s] costs what state[0] does.
A number field (float, int, bool, float | None) is one float of the row; a field whose type is a declaration
already laid out is a sub-row, that layout's size long, its index where it starts
(row[SPAN.estimate + FILTER.depth_m]); a field of any other type (an array its owner appends after the row) is not
in the row. The layout also gives the row's size and field names, and packs and unpacks it.
"""

from __future__ import annotations

import collections
import dataclasses
import sys
import types
import typing
from collections.abc import Sequence
from typing import Any, ClassVar, NamedTuple

import numpy as np

_NUMBERS = (float, int, bool)
_LAYOUTS: dict[type, Layout] = {}  # declaration -> its layout, for the sub-rows of later declarations


class _Field(NamedTuple):
    """A field of a declaration in its row: its index (a sub-row's start) and sub-layout, or (sub None) the kind
    of number unpack makes of its float."""

    name: str
    index: int
    sub: Layout | None
    kind: type


class Layout:
    """The indices of a row, a NamedTuple of ints made by layout(): where each field of the declaration is in
    the row (a sub-row's: where it starts)."""

    __slots__ = ()
    size: ClassVar[int]                 # floats in the row
    names: ClassVar[tuple[str, ...]]    # the floats' fields in row order, a sub-row's as "field.sub_field"
    declaration: ClassVar[type]         # the NamedTuple or dataclass that declares the row
    parts: ClassVar[tuple[_Field, ...]]
    _whole: ClassVar[bool]                           # a NamedTuple all of whose fields are in the row
    _special: ClassVar[tuple[tuple[int, _Field], ...]]  # (position in parts, field): sub-rows, ints, bools; last first

    def pack(self, values: Any, **overrides: Any) -> np.ndarray:
        """The row of values (the declaration's instance or any object with its fields as attributes), overrides
        replacing fields by name (a sub-row's value packed by its layout, or its row already: an array)."""
        return np.array(self._numbers(values, overrides), dtype=float)

    def unpack(self, row: np.ndarray | Sequence[float], **extra: Any) -> Any:
        """The declaration's instance holding row's values (an int or bool field as one, a sub-row as its
        declaration's instance), with extra (the fields not in the row) by name."""
        numbers = row.tolist() if isinstance(row, np.ndarray) else list(row)
        if len(numbers) != self.size:
            raise ValueError(f"a row of {len(numbers)} numbers, not {self.declaration.__name__}'s {self.size}")
        return self._made(numbers, 0, extra)

    def source_files(self) -> set[str]:
        """The files declaring this row and its sub-rows, and this one: a kernel compiled with its indices depends
        on them."""
        files = {__file__, sys.modules[self.declaration.__module__].__file__}
        for f in self.parts:
            if f.sub is not None:
                files |= f.sub.source_files()
        return files

    # pack and unpack run tens of times a simulated second in the SITL: a whole NamedTuple goes by position, and
    # only the fields that are not plain floats (_special) are visited one by one
    def _numbers(self, values: Any, overrides: dict[str, Any]) -> list[float]:
        if self._whole and not overrides and type(values) is self.declaration:
            items = list(values)
        else:
            items = [overrides[f.name] if f.name in overrides else getattr(values, f.name) for f in self.parts]
        for position, f in self._special:
            if f.sub is not None:
                items[position:position + 1] = f.sub._sub_numbers(items[position])
        return items

    def _sub_numbers(self, value: Any) -> list[float]:
        """A sub-row's numbers: value packed, or value's own if it is the row already (an array of this size)."""
        if not isinstance(value, np.ndarray):
            return self._numbers(value, {})
        if value.shape != (self.size,):
            raise ValueError(f"a row of shape {value.shape}, not {self.declaration.__name__}'s ({self.size},)")
        return value.tolist()

    def _made(self, numbers: list[float], start: int, extra: dict[str, Any]) -> Any:
        items = numbers[start:start + self.size]
        for _, f in self._special:
            if f.sub is None:
                items[f.index] = f.kind(items[f.index])
            else:
                items[f.index:f.index + f.sub.size] = [f.sub._made(items, f.index, {})]
        if self._whole and not extra:
            return self.declaration._make(items)
        return self.declaration(**dict(zip(self._fields, items, strict=True)), **extra)


def _number_kind(hint: Any) -> type | None:
    """float, int or bool for a number's type hint (float | None is a float), else None."""
    if hint in _NUMBERS:
        return hint
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        kinds = [a for a in typing.get_args(hint) if a is not type(None)]
        return kinds[0] if len(kinds) == 1 and kinds[0] in _NUMBERS else None
    return None


def layout(declaration: type) -> Layout:
    """The layout of the row that declaration (a NamedTuple or dataclass) declares."""
    hints = typing.get_type_hints(declaration)
    if dataclasses.is_dataclass(declaration):
        declared = [f.name for f in dataclasses.fields(declaration) if f.init]
    else:
        declared = list(declaration._fields)
    parts, index = [], 0
    for name in declared:
        sub, kind = _LAYOUTS.get(hints[name]), _number_kind(hints[name])
        if sub is None and kind is None:
            continue
        if name in Layout.__annotations__ or hasattr(Layout, name) or hasattr(tuple, name):
            raise ValueError(f"{declaration.__name__}.{name}: a row's field may not be named as a Layout attribute")
        parts.append(_Field(name, index, sub, kind or float))
        index += 1 if sub is None else sub.size
    names = tuple(n for f in parts for n in ((f.name,) if f.sub is None else (f"{f.name}.{s}" for s in f.sub.names)))
    indices = collections.namedtuple(f"{declaration.__name__}Indices", [f.name for f in parts],
                                     module=declaration.__module__)
    cls = type(f"{declaration.__name__}Layout", (indices, Layout),
               {"__slots__": (), "__module__": declaration.__module__, "size": index, "names": names,
                "declaration": declaration, "parts": tuple(parts),
                "_whole": not dataclasses.is_dataclass(declaration) and len(parts) == len(declared),
                "_special": tuple((i, f) for i, f in reversed(list(enumerate(parts)))
                                  if f.sub is not None or f.kind is not float)})
    out = cls(*(f.index for f in parts))
    _LAYOUTS[declaration] = out
    return out
