"""Declared row layouts: the indices follow the declaration (a sub-row's from where it starts), pack and unpack
are each other's inverse with the declared kinds, and a compiled kernel reads a row through them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pytest

import firmware_sim.layout
from firmware_sim.jit import kernel
from firmware_sim.layout import layout


class Point(NamedTuple):
    x_m: float
    n: int
    on: bool


class Track(NamedTuple):
    time_s: float
    start: Point
    end: Point
    speed_mps: float | None


@dataclass(frozen=True)
class Craft:
    mass_kg: float = 2.0
    track: Track = Track(0.0, Point(1.0, 2, True), Point(3.0, 4, False), 5.0)
    name: str = "craft"                                   # not a number: not in the row
    samples: np.ndarray = field(default_factory=lambda: np.zeros(3), compare=False)


POINT, TRACK, CRAFT = layout(Point), layout(Track), layout(Craft)


def test_a_flat_row_is_its_declaration_in_order():
    assert tuple(POINT) == (0, 1, 2) and POINT.size == 3
    assert POINT.names == Point._fields
    assert (POINT.x_m, POINT.n, POINT.on) == (0, 1, 2)


def test_a_sub_row_starts_where_its_field_is_and_takes_its_layouts_size():
    assert (TRACK.time_s, TRACK.start, TRACK.end, TRACK.speed_mps) == (0, 1, 4, 7)
    assert TRACK.size == 8
    assert TRACK.names == ("time_s", "start.x_m", "start.n", "start.on", "end.x_m", "end.n", "end.on",
                           "speed_mps")
    row = np.arange(TRACK.size, dtype=float)
    assert row[TRACK.end + POINT.n] == 5.0


def test_pack_and_unpack_are_inverse_with_the_declared_kinds():
    track = Track(0.5, Point(1.5, 7, True), Point(-2.0, 0, False), 3.25)
    row = TRACK.pack(track)
    assert row.dtype == np.float64 and row.tolist() == [0.5, 1.5, 7.0, 1.0, -2.0, 0.0, 0.0, 3.25]
    back = TRACK.unpack(row)
    assert back == track
    assert type(back.start.n) is int and type(back.start.on) is bool and type(back.end) is Point
    assert TRACK.unpack(row.tolist()) == track  # a sequence as well as an array


def test_a_missing_optional_number_packs_as_nan():
    assert np.isnan(TRACK.pack(Track(0.0, Point(0.0, 0, False), Point(0.0, 0, False), None))[TRACK.speed_mps])


def test_a_dataclass_row_leaves_out_the_fields_that_are_not_numbers_and_takes_them_back_by_name():
    craft = Craft(mass_kg=4.0)
    assert CRAFT.size == 1 + TRACK.size and CRAFT.track == 1
    row = CRAFT.pack(craft)
    assert row[CRAFT.mass_kg] == 4.0 and row[CRAFT.track + TRACK.end + POINT.x_m] == 3.0
    back = CRAFT.unpack(row, name="again", samples=craft.samples)
    assert back == Craft(mass_kg=4.0, name="again")


def test_pack_takes_any_object_with_the_fields_and_overrides_by_name():
    @dataclass
    class Looser:
        x_m: str
        n: int
        on: bool

    assert POINT.pack(Looser("not a number", 3, False), x_m=9.0).tolist() == [9.0, 3.0, 0.0]
    assert TRACK.pack(TRACK.unpack(np.zeros(TRACK.size)), end=Point(1.0, 1, True))[TRACK.end:TRACK.end + 3].tolist() \
        == [1.0, 1.0, 1.0]


def test_a_sub_row_packs_from_its_row_as_well_as_from_its_declaration():
    start = np.array([1.5, 7.0, 1.0])
    assert TRACK.pack(Track(0.5, start, Point(-2.0, 0, False), 3.25)).tolist() == \
        TRACK.pack(Track(0.5, Point(1.5, 7, True), Point(-2.0, 0, False), 3.25)).tolist()
    assert TRACK.pack(TRACK.unpack(np.zeros(TRACK.size)), end=start)[TRACK.end:TRACK.end + 3].tolist() == start.tolist()


def test_a_row_of_the_wrong_size_is_refused():
    with pytest.raises(ValueError, match="not Track's 8"):
        TRACK.unpack(np.zeros(TRACK.size - 1))
    with pytest.raises(ValueError, match=r"not Point's \(3,\)"):
        TRACK.pack(Track(0.5, np.zeros(2), Point(-2.0, 0, False), 3.25))


def test_a_field_named_as_a_layout_attribute_is_refused():
    class Clash(NamedTuple):
        size: float

    with pytest.raises(ValueError, match="Clash.size"):
        layout(Clash)


@kernel
def _end_n(row: np.ndarray) -> float:
    return row[TRACK.end + POINT.n]


def test_a_kernel_reads_a_row_through_its_layout():
    assert _end_n(np.arange(TRACK.size, dtype=float)) == 5.0


def test_a_kernel_depends_on_the_files_declaring_the_rows_it_reads():
    """numba's cache sees a kernel's own file only: a changed declaration elsewhere must change the kernel's."""
    assert TRACK.source_files() == {firmware_sim.layout.__file__, __file__}
    assert TRACK.source_files() <= _end_n.source_files()
