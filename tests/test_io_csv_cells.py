"""CSV cells: what a CSV writer prints is a number, the rest is refused naming the cell;
a damaged cell never makes parsing allocate more than a small multiple of the file."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from vibelab import io
from vibelab.errors import FileFormatError
from vibelab.io.text import MAX_NUMBER_CHARS


def damaged_csv(path, n_rows, long_cell, *, empty=True, extra_comma=True):
    """The shape of the file that exhausted memory: ``n_rows`` rows, one empty cell, one
    long cell (row 50 of column ``a``) and a row with an extra comma."""
    rows = ["time_s,a,b"]
    rows += [f"{k * 0.001!r},{math.sin(k):.6f},{k % 7}" for k in range(n_rows)]
    if empty:
        rows[10] = f"{9 * 0.001!r},,3"
    rows[50] = f"{49 * 0.001!r},{long_cell},1"
    if extra_comma:
        rows[70] = rows[70] + ","
    path.write_text("\n".join(rows) + "\n")
    return path


def peak_of(fn, tmp_path):
    warm = tmp_path / "warm.csv"  # imports (pandas ...) are not the parser's memory
    warm.write_text("time_s,a\n0.0,1\n0.001,\n0.002,3,\n")
    io.read(warm)
    tracemalloc.start()
    try:
        try:
            out = fn()
        except FileFormatError as exc:
            out = exc
        return out, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


# A bound on the parser's peak, as a multiple of the file size. Measured: a damaged
# cell is refused at 6x (the lines as strings, nothing split), a ragged file with an
# empty cell and an extra comma reads at 11x (pandas' parser, the lines, the columns).
# The old fixed-width array of every cell took rows x longest cell x 4 bytes: 400x for
# a 2,000-digit cell in 20,000 rows, 1600x at 8,000 digits (5.96 GiB for the reported
# 1.9 MB file). 20x leaves room for allocator and version changes.
PEAK_LIMIT = 20


def test_a_cell_longer_than_any_number_is_an_error_naming_row_and_column(tmp_path):
    path = damaged_csv(tmp_path / "damaged.csv", 20_000, "1" * 2000)
    size = path.stat().st_size
    err, peak = peak_of(lambda: io.read(path), tmp_path)
    assert isinstance(err, FileFormatError)
    assert "column 'a', row 50" in str(err) and "2000 characters" in str(err)
    assert peak < PEAK_LIMIT * size, f"peak {peak / size:.0f}x the file"
    with pytest.raises(FileFormatError, match=r"column 'a', row 50: a cell of 2000 "
                                             r"characters, longer than any number"):
        io.read(path)


def test_a_long_but_valid_cell_is_read_within_the_memory_bound(tmp_path):
    # 1.000...0 (1,000 zeros) is a number a fixed-point writer can print: read exactly
    long = "1." + "0" * (MAX_NUMBER_CHARS - 100)
    path = damaged_csv(tmp_path / "long.csv", 20_000, long)
    size = path.stat().st_size
    rec, peak = peak_of(lambda: io.read(path, fs=1000.0), tmp_path)
    assert not isinstance(rec, Exception), rec
    assert rec["a"][49] == 1.0 and math.isnan(rec["a"][9])
    assert rec["a"][100] == pytest.approx(math.sin(100), abs=5e-7)  # 6 printed decimals
    assert peak < PEAK_LIMIT * size, f"peak {peak / size:.0f}x the file"


def test_a_long_cell_in_a_regular_file_is_refused_too(tmp_path):
    # no empty cell, no extra comma: the fast (pandas) parser reads it, the check holds
    path = damaged_csv(tmp_path / "regular.csv", 200, "2" * 1500, empty=False,
                       extra_comma=False)
    with pytest.raises(FileFormatError, match=r"column 'a', row 50: a cell of 1500"):
        io.read(path)


@pytest.mark.parametrize("cell", ["1_000", "\uff11\uff12", "\u0661\u0662", "1 000"])
def test_cells_python_float_reads_but_no_writer_prints_are_refused(tmp_path, cell):
    # float() reads 1_000 as 1000 and full-width / Arabic-Indic digits as 12
    path = tmp_path / "odd.csv"
    path.write_text(f"time_s,a\n0.0,1.5\n0.001,{cell}\n0.002,2.5\n", encoding="utf-8")
    with pytest.raises(FileFormatError, match=r"column 'a', row 2: .* is not a number"):
        io.read(path)


def test_cells_a_csv_writer_prints_are_numbers(tmp_path):
    cells = ["1.5", "-2", "+.5", "5.", "1e-3", "-1.25E+02", " 7.0 ", "inf", "-inf", "nan",
             "NaN", "Infinity", ""]
    path = tmp_path / "ok.csv"
    path.write_text("time_s,a\n" + "".join(f"{k * 0.001!r},{c}\n" for k, c in enumerate(cells)))
    got = io.read(path)["a"]
    want = [1.5, -2.0, 0.5, 5.0, 1e-3, -125.0, 7.0, math.inf, -math.inf, math.nan,
            math.nan, math.inf, math.nan]
    np.testing.assert_array_equal(got, want)


def test_decimal_comma_cells_still_read_and_grouping_refused(tmp_path):
    path = tmp_path / "comma.csv"
    path.write_text("time_s;a\n0,000;1,5\n0,001;-2,25\n0,002;\n0,003;3\n")
    np.testing.assert_array_equal(io.read(path)["a"], [1.5, -2.25, math.nan, 3.0])
    path.write_text("time_s;a\n0,000;1,5\n0,001;1_0,5\n0,002;3\n")
    with pytest.raises(FileFormatError, match=r"row 2: '1_0,5'"):
        io.read(path)


def test_a_text_column_is_still_skipped_and_bools_still_read(tmp_path):
    path = tmp_path / "words.csv"
    path.write_text("time_s,label,flag,a\n0.0,run,True,1\n0.001,stop,False,2\n"
                    "0.002,\u0661,True,3\n")
    rec = io.read(path)
    assert rec.channels == ("flag", "a")
    np.testing.assert_array_equal(rec["flag"], [1.0, 0.0, 1.0])
    assert "label" in rec.meta["skipped_channels"]


def test_an_index_column_is_not_a_channel(tmp_path):
    import pandas as pd

    frame = pd.DataFrame({"time_s": np.arange(6) / 10, "a": [1.0, 2, 3, 4, 5, 6]})
    path = tmp_path / "frame.csv"
    frame.to_csv(path)  # the index first, under an empty name
    rec = io.read(path)
    assert rec.channels == ("a",) and rec.fs == pytest.approx(10.0)
    assert "index column" in rec.meta["skipped_channels"]["column 1"]
    # read by pandas and written again: the index becomes "Unnamed: 0"
    again = tmp_path / "again.csv"
    pd.read_csv(path).to_csv(again)
    rec = io.read(again)
    assert rec.channels == ("a",) and "Unnamed: 0" in rec.meta["skipped_channels"]


def test_an_unnamed_column_that_is_not_an_index_gets_a_name(tmp_path):
    path = tmp_path / "unnamed.csv"
    path.write_text("time_s,,b\n0.0,5.5,1\n0.1,6.5,2\n0.2,7.5,3\n")
    rec = io.read(path)
    assert rec.channels == ("column 2", "b")
    np.testing.assert_array_equal(rec["column 2"], [5.5, 6.5, 7.5])
