"""Tests of dcgait._io (atomic writes) and dcgait._checks."""

from __future__ import annotations

import pytest

from dcgait._checks import is_int
from dcgait._io import atomic_write, atomic_write_csv, atomic_write_text


def test_an_atomic_write_replaces_the_whole_file_and_leaves_no_temporary(tmp_path):
    path = atomic_write_text(tmp_path / "deep" / "report.md", "first\n")
    assert path.read_text() == "first\n" and oct(path.stat().st_mode & 0o777) == "0o644"
    atomic_write_text(path, "second\n")
    assert path.read_text() == "second\n"
    assert [p.name for p in path.parent.iterdir()] == ["report.md"]


def test_a_failed_write_keeps_the_previous_file(tmp_path):
    path = atomic_write_text(tmp_path / "model.pt", "good")

    def half_then_fail(f):
        f.write(b"half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_write(path, half_then_fail)
    assert path.read_text() == "good" and [p.name for p in tmp_path.iterdir()] == ["model.pt"]



def test_a_csv_has_a_column_for_every_key_of_any_row_in_order_of_appearance(tmp_path):
    path = atomic_write_csv(tmp_path / "rows.csv", [{"a": 1, "b": 2.5}, {"a": 3, "c": "x"}])
    assert path.read_bytes() == b"a,b,c\r\n1,2.5,\r\n3,,x\r\n"
    assert [p.name for p in tmp_path.iterdir()] == ["rows.csv"]

@pytest.mark.parametrize(("value", "expected"), [
    (3, True), (0, True), (-2, True), (True, False), (False, False), (3.0, False), ("3", False),
    (None, False)])
def test_is_int_refuses_bools_floats_and_strings(value, expected):
    assert is_int(value) is expected
