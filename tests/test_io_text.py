"""LabVIEW measurement text (LVM / "Write To Measurement File") and plain CSV.

The LabVIEW files are written here from the format description (NI, "Specification for
the LabVIEW Measurement File (.lvm)"; the layout of the real
files in ladisk/lvm_read's data folder): file header, segment header with per-column
values aligned with the data columns, heading row, data rows, ``Comment`` last.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from vibelab import io
from vibelab.errors import FileFormatError, TimebaseError

G0 = 9.80665


def lvm(path, columns, *, sep="\t", decimal=".", x_columns="One", dt=0.001, x0=0.0,
        units=None, names=None, n=None, delta_x_text=None, comments=None, samples=None,
        x_decimals=6, extra_header="", write_heading=True):
    """Write a LabVIEW measurement file with the given channel columns (lists of floats)."""
    names = names or [f"ch{i}" for i in range(len(columns))]
    units = units or ["Volts"] * len(columns)
    n = n if n is not None else max(len(c) for c in columns)

    def num(v, fmt="{:.6f}"):
        if v is None:
            return ""
        if v != v:
            return "NaN"  # LabVIEW's spelling of a NaN sample
        s = fmt.format(v)
        return s.replace(".", ",") if decimal == "," else s

    dxt = delta_x_text if delta_x_text is not None else num(dt, "{:.6E}")
    file_header = [
        "LabVIEW Measurement", "Writer_Version" + sep + "2", "Reader_Version" + sep + "2",
        "Separator" + sep + ("Tab" if sep == "\t" else "Comma"),
        "Decimal_Separator" + sep + decimal, "Multi_Headings" + sep + "No",
        "X_Columns" + sep + x_columns, "Time_Pref" + sep + "Relative",
        "Operator" + sep + "vibelab", "Date" + sep + "2013/02/19",
        "Time" + sep + "09:51:39" + ("," if decimal == "," else ".") + "1970510124996275989",
        "***End_of_Header***" + sep, "",
    ]
    # column layout
    layout = []  # (kind, index)
    if x_columns == "Multi":
        for k in range(len(columns)):
            layout += [("x", k), ("c", k)]
    else:
        layout = [("x", None)] + [("c", k) for k in range(len(columns))]
    samples = samples or [len(c) for c in columns]

    def hdr(tag, per_channel):
        # the tag takes the place of the first (X) column: values align with data columns
        cells = [tag] + [per_channel(k) if kind == "c" else "" for kind, k in layout[1:]]
        return sep.join(cells)

    seg_header = [
        "Channels" + sep + str(len(columns)),
        hdr("Samples", lambda k: str(samples[k])),
        hdr("Date", lambda k: "2013/02/19"),
        hdr("Y_Unit_Label", lambda k: units[k]),
        hdr("X_Dimension", lambda k: "Time"),
        hdr("X0", lambda k: num(x0, "{:.16E}")),
        hdr("Delta_X", lambda k: dxt),
    ]
    if extra_header:
        seg_header.append(extra_header)
    seg_header.append("***End_of_Header***" + sep)
    heading = sep.join(["X_Value" if kind == "x" else f"  {names[k]}  " for kind, k in layout]
                       + ["Comment"])
    rows = []
    for r in range(n):
        cells = []
        for kind, k in layout:
            if kind == "x":
                cells.append("" if x_columns == "No" else num(x0 + r * dt,
                                                             f"{{:.{x_decimals}f}}"))
            else:
                col = columns[k]
                cells.append(num(col[r]) if r < len(col) and col[r] is not None else "")
        if comments and r in comments:
            cells.append(comments[r])
        rows.append(sep.join(cells))
    lines = file_header + seg_header + ([heading] if write_heading else []) + rows
    path.write_text("\r\n".join(lines) + "\r\n", encoding="utf-8")
    return path


def _values(n=50, seed=0):
    rng = np.random.default_rng(seed)
    # round to the 6 decimals LabVIEW prints, so the expected values are exact
    return np.round(rng.uniform(-5, 5, n), 6)


# comma separator with decimal comma cannot be parsed (see test_lvm_errors)
@pytest.mark.parametrize("sep, decimal", [("\t", "."), ("\t", ","), (",", ".")])
@pytest.mark.parametrize("x_columns", ["No", "One", "Multi"])
def test_lvm_layouts(tmp_path, sep, decimal, x_columns):
    a, b = _values(seed=1), _values(seed=2)
    path = lvm(tmp_path / "m.lvm", [list(a), list(b)], sep=sep, decimal=decimal,
               x_columns=x_columns, units=["Volts", "g"], names=["Force", "Accel"])
    rec = io.read(path)
    assert rec.channels == ("Force", "Accel")  # padding trimmed
    assert rec.units == ("V", "m/s^2")
    # values printed with 6 decimals are parsed to the nearest float64: exact
    np.testing.assert_array_equal(rec["Force"], a)
    np.testing.assert_array_equal(rec["Accel"], b * G0)
    assert rec.fs == 1000.0 and rec.t0 == 0.0
    assert rec.meta["format"] == "lvm"
    assert rec.meta["file_properties"]["Operator"] == "vibelab"
    assert rec.meta["start_time"] is None  # LabVIEW's Date/Time is local time
    if x_columns == "No":
        assert "timing" not in rec.meta
    else:
        assert rec.meta["timing"]["uniform"] is True


def test_lvm_comment_column_and_empty_channel(tmp_path):
    a = _values(seed=3)
    path = lvm(tmp_path / "c.lvm", [list(a), [None] * 50], names=["Dev1/ai0", "Untitled"],
               samples=[50, 0], comments={0: "OK", 7: "LOST COMMUNICATION"})
    rec = io.read(path)
    assert rec.channels == ("Dev1/ai0",)
    assert rec.meta["skipped_channels"] == {"Untitled": "empty channel (no samples)"}
    assert rec.meta["comments"] == {0: "OK", 7: "LOST COMMUNICATION"}
    np.testing.assert_array_equal(rec["Dev1/ai0"], a)


def test_lvm_channel_on_its_own_clock(tmp_path):
    """A channel with fewer samples and its own Delta_X (sparse rows) is a second clock."""
    a = _values(40, seed=4)
    slow = [float(k) if r % 4 == 0 else None for k, r in enumerate(range(40))]
    path = lvm(tmp_path / "s.lvm", [list(a), slow], samples=[40, 10])
    recs = io.read_all(path)
    assert len(recs) == 2
    fast, sparse = (recs[k] for k in sorted(recs, key=lambda k: -recs[k].n_samples))
    np.testing.assert_array_equal(fast["ch0"], a)
    assert sparse.channels == ("ch1",) and sparse.n_samples == 10
    np.testing.assert_array_equal(sparse["ch1"], np.arange(0.0, 40.0, 4.0))
    with pytest.raises(TimebaseError, match="2 clocks"):
        io.read(path)


def test_lvm_delta_x_disagreeing_with_x_column_warns_and_data_wins(tmp_path):
    a = _values(seed=5)
    path = lvm(tmp_path / "d.lvm", [list(a)], dt=0.001, delta_x_text="2.000000E-3")
    with pytest.warns(io.TimingWarning, match="header says a step of 0.002 s.*time column"):
        rec = io.read(path)
    # fit to times printed with 6 decimals (error <= 5e-7 s over 49 ms)
    assert rec.fs == pytest.approx(1000.0, rel=1e-5)


def test_lvm_rounded_delta_x_of_1024_hz(tmp_path):
    """Delta_X = 0.000977 (1/1024 s rounded to 6 decimals) drifts; the X column wins."""
    n = 4000
    a = [0.0] * n
    path = lvm(tmp_path / "r.lvm", [a], dt=1 / 1024, delta_x_text="0.000977", x_decimals=9)
    with pytest.warns(io.TimingWarning):
        rec = io.read(path)
    # least-squares fit to times printed with 9 decimals: error ~1e-9 s / 3.9 s
    assert rec.fs == pytest.approx(1024.0, rel=1e-8)


def test_lvm_x_column_agreeing_with_delta_x_gives_exact_rate(tmp_path):
    path = lvm(tmp_path / "e.lvm", [list(_values(seed=6))], dt=0.0002, x0=0.5)
    rec = io.read(path)
    assert rec.fs == 5000.0 and rec.t0 == 0.5


def test_lvm_non_uniform_x_column(tmp_path):
    path = lvm(tmp_path / "j.lvm", [list(_values(seed=7))])
    lines = path.read_bytes().decode().split("\r\n")
    k = next(i for i, ln in enumerate(lines) if ln.startswith("0.010000"))
    lines[k] = lines[k].replace("0.010000", "0.010400", 1)
    path.write_text("\r\n".join(lines))
    with pytest.raises(TimebaseError, match=r"not uniform.*vibelab\.signal\.resample"):
        io.read(path)
    assert io.describe(path).recordings[0].fs_hz is None


def test_lvm_two_segments_are_joined(tmp_path):
    a = _values(20, seed=8)
    one = lvm(tmp_path / "one.lvm", [list(a[:10])], x_columns="No").read_bytes().decode()
    header, _, body = one.partition("***End_of_Header***\t\r\n\r\n")
    seg2 = lvm(tmp_path / "two.lvm", [list(a[10:])], x_columns="No",
               x0=0.01).read_bytes().decode()
    seg2 = seg2.partition("***End_of_Header***\t\r\n\r\n")[2]
    path = tmp_path / "joined.lvm"
    path.write_bytes((one + "\r\n" + seg2).encode())
    rec = io.read(path)
    np.testing.assert_array_equal(rec["ch0"], a)
    bad = tmp_path / "gap.lvm"
    seg3 = lvm(tmp_path / "three.lvm", [list(a[10:])], x_columns="No",
               x0=5.0).read_bytes().decode()
    bad.write_bytes((one + "\r\n" + seg3.partition("***End_of_Header***\t\r\n\r\n")[2]).encode())
    with pytest.raises(TimebaseError, match="do not continue each other"):
        io.read(bad)


def test_lvm_errors(tmp_path):
    p = tmp_path / "h.lvm"
    p.write_text("LabVIEW Measurement\t\nWriter_Version\t2\n")
    with pytest.raises(FileFormatError, match="no \\*\\*\\*End_of_Header"):
        io.read(p)
    p.write_text("LabVIEW Measurement\t\nSeparator,Comma\nDecimal_Separator,,\n"
                 "***End_of_Header***,\n")
    with pytest.raises(FileFormatError, match="cannot be told apart"):
        io.read(p)
    p.write_text("LabVIEW Measurement\t\nSeparator\tTab\n***End_of_Header***\t\n\n")
    with pytest.raises(FileFormatError, match="no data rows"):
        io.read(p)
    path = lvm(tmp_path / "x.lvm", [[1.0, 2.0, 3.0]])
    path.write_text(path.read_text().replace("2.000000", "2.0q"))
    with pytest.raises(FileFormatError, match=r"'2.0q' is not a number"):
        io.read(path)


# ----------------------------------------------------------------------------- plain CSV
def test_plain_csv_time_column(tmp_path):
    t = np.arange(100) / 200.0
    v = np.sin(t)
    path = tmp_path / "p.csv"
    lines = ["Time (s),disp [mm],v"] + [f"{ti:.6f},{float(vi)!r},{float(vi)!r}"
                                       for ti, vi in zip(t, v, strict=True)]
    path.write_text("\n".join(lines))
    rec = io.read(path)
    # uniform within 1 % of a step plus half the printed digit; fit of 6-decimal times
    assert rec.fs == pytest.approx(200.0, rel=1e-6)
    assert rec.units == ("m", "1") and rec.channels == ("disp", "v")
    np.testing.assert_array_equal(rec["v"], v)
    np.testing.assert_array_equal(rec["disp"], v * 1e-3)


def test_plain_csv_semicolon_decimal_comma_and_unit_row(tmp_path):
    path = tmp_path / "eu.csv"
    path.write_text("time;Kraft\ns;Newtons\n0,000;1,5\n0,010;2,5\n0,020;3,5\n")
    rec = io.read(path)
    np.testing.assert_array_equal(rec["Kraft"], [1.5, 2.5, 3.5])
    # 3 times printed exactly to 3 decimals: the least-squares rate is off by rounding only
    assert rec.unit("Kraft") == "N" and rec.fs == pytest.approx(100.0, rel=1e-12)


def test_plain_csv_without_time_needs_fs(tmp_path):
    path = tmp_path / "n.csv"
    path.write_text("a,b\n1,2\n3,4\n5,6\n")
    with pytest.raises(TimebaseError, match="no time base.*fs="):
        io.read(path)
    rec = io.read(path, fs=10.0)
    np.testing.assert_array_equal(rec.data, [[1, 2], [3, 4], [5, 6]])
    headerless = tmp_path / "h.csv"
    headerless.write_text("1,2\n3,4\n")
    assert io.read(headerless, fs=1.0).channels == ("column 1", "column 2")


def test_plain_csv_non_uniform_time(tmp_path):
    path = tmp_path / "nu.csv"
    t = np.arange(50) / 1000.0
    t[20:] += 0.003  # three dropped samples
    path.write_text("time_s,v\n" + "\n".join(f"{float(x)!r},1.0" for x in t))
    with pytest.raises(TimebaseError, match=r"1 gap\(s\).*vibelab\.signal\.resample"):
        io.read(path)


def test_plain_csv_iso_time_column(tmp_path):
    path = tmp_path / "iso.csv"
    path.write_text("timestamp,v\n2024-01-01T00:00:00Z,1\n2024-01-01T00:00:00.5Z,2\n"
                    "2024-01-01T00:00:01Z,3\n")
    rec = io.read(path)
    # exact: ISO times are integer ns, the rate comes from their exact span
    assert rec.fs == 2.0 and rec.meta["start_time"] == "2024-01-01T00:00:00Z"


def test_plain_csv_errors(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("time_s,a\n0,1\n0.1\n")
    with pytest.raises(FileFormatError, match="row 3 has 1 cells, the header has 2"):
        io.read(p)
    p.write_text("# only a comment\n")
    with pytest.raises(FileFormatError, match="holds no rows"):
        io.read(p)
    p.write_text("")
    with pytest.raises(FileFormatError, match="the file is empty"):
        io.read(p)
    p.write_text("a,b\n")
    with pytest.raises(FileFormatError, match="header but no data rows"):
        io.read(p)
    p.write_text("time_s,a\n0,1\n,2\n")
    with pytest.raises(FileFormatError, match="time column 'time_s' has empty cells"):
        io.read(p)
    p.write_text("# meta: {nope\ntime_s,a\n0,1\n1,2\n")
    with pytest.raises(FileFormatError, match="not valid JSON"):
        io.read(p)
    p.write_text("timestamp,a\nnoon,1\nlater,2\n")
    with pytest.raises(FileFormatError, match="neither seconds nor ISO 8601"):
        io.read(p)


def test_lvm_empty_time_column_uses_delta_x(tmp_path):
    """'Empty time column': X_Columns One but no times in it; Delta_X and X0 give the clock."""
    p = tmp_path / "e.lvm"
    p.write_text("LabVIEW Measurement\t\nWriter_Version\t2\nSeparator\tTab\n"
                 "Decimal_Separator\t.\nX_Columns\tOne\n***End_of_Header***\t\n\n"
                 "Channels\t1\t\nSamples\t3\t\nY_Unit_Label\tmm\t\nX0\t0.5\t\n"
                 "Delta_X\t0.25\t\n***End_of_Header***\t\nX_Value\tDisp\tComment\n"
                 "\t1.0\n\t2.0\n\t3.0\n")
    rec = io.read(p)
    assert rec.fs == 4.0 and rec.t0 == 0.5 and rec.units == ("m",)
    np.testing.assert_array_equal(rec["Disp"], np.array([1.0, 2.0, 3.0]) * 1e-3)


def test_lvm_without_segment_header(tmp_path):
    """'No headers': the heading row follows the file header; the X column gives the clock."""
    p = tmp_path / "n.lvm"
    p.write_text("LabVIEW Measurement\t\nSeparator\tTab\nDecimal_Separator\t.\n"
                 "X_Columns\tOne\n***End_of_Header***\t\n\nX_Value\tA\tComment\n"
                 "0.0\t1.0\n0.1\t2.0\n0.2\t3.0\n")
    rec = io.read(p)
    # 3 times printed with 1 decimal: fit exact to rounding
    assert rec.fs == pytest.approx(10.0, rel=1e-12) and rec.channels == ("A",)


def test_lvm_nan_samples_stay_in_place(tmp_path):
    """LabVIEW prints a NaN sample as 'NaN': it is a sample, not a missing cell, so the
    channel keeps its clock and every other sample its time."""
    a = [1.0, 2.0, float("nan"), 4.0, 5.0]
    b = [1.0, 2.0, 3.0, 4.0, 5.0]
    path = lvm(tmp_path / "nan.lvm", [a, b], dt=0.1)
    assert "NaN" in path.read_text()  # the generator prints nan as LabVIEW does
    rec = io.read(path)
    assert rec.channels == ("ch0", "ch1") and rec.fs == 10.0  # exact: rational span
    np.testing.assert_array_equal(rec["ch0"], a)  # assert_array_equal: NaN == NaN
    np.testing.assert_array_equal(rec["ch1"], b)


def test_plain_csv_header_numbers_that_are_not_numbers(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("# fs_hz: 1 kHz\na\n1\n2\n")
    with pytest.raises(FileFormatError, match=r"'# fs_hz:' line.*'1 kHz' is not a number"):
        io.read(p)
    p.write_text("# fs_hz: -5\na\n1\n2\n")
    with pytest.raises(FileFormatError, match=r"'# fs_hz:' line.*positive"):
        io.read(p)
    p.write_text("# fs_hz: 10\n# t0_s: soon\na\n1\n2\n")
    with pytest.raises(FileFormatError, match=r"'# t0_s:' line.*'soon' is not a number"):
        io.read(p)


def test_plain_csv_trailing_separators(tmp_path):
    """Spreadsheet exports often end every row (or only the data rows) with the separator."""
    expected = [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]
    for text in ("time_s,a,b,\n0,1,2,\n0.5,3,4,\n1,5,6,\n",
                 "time_s,a,b\n0,1,2,\n0.5,3,4,\n1,5,6,\n",
                 "time_s\ta\tb\t\r\n0\t1\t2\t\r\n0.5\t3\t4\t\r\n1\t5\t6\t\r\n"):
        p = tmp_path / "t.csv"
        p.write_text(text)
        rec = io.read(p)
        # exact: the rate of printed decimals comes from their exact (rational) span
        assert rec.channels == ("a", "b") and rec.fs == 2.0
        assert rec.meta["skipped_channels"] == {}
        np.testing.assert_array_equal(rec.data, expected)


def test_plain_csv_decimal_comma_seen_in_any_row(tmp_path):
    """The decimal comma is told from every data cell, not the last row only."""
    p = tmp_path / "eu.csv"
    p.write_text("time;a\n0;1,5\n1;2,5\n2;3\n")
    rec = io.read(p)
    np.testing.assert_array_equal(rec["a"], [1.5, 2.5, 3.0])
    assert rec.fs == 1.0  # exact: rational span of the printed times


def test_plain_csv_quoted_cells(tmp_path):
    """Quoted header and data cells (R, Excel), with the separator inside quotes."""
    p = tmp_path / "q.csv"
    p.write_text('"time","v [mm]","note, text"\n0,"1.5",\n0.25,2.5,\n0.5,3.5,\n')
    rec = io.read(p)
    # exact: rational span of the printed times
    assert rec.channels == ("v",) and rec.units == ("m",) and rec.fs == 4.0
    assert rec.meta["skipped_channels"] == {"note, text": "empty channel (no samples)"}
    # one multiplication by 1e-3 on each side: exact
    np.testing.assert_array_equal(rec["v"], np.array([1.5, 2.5, 3.5]) * 1e-3)


def test_plain_csv_units_in_parentheses(tmp_path):
    """'Force (N)' and 'Time (ms)' give units when vibelab knows the unit."""
    p = tmp_path / "u.csv"
    p.write_text("Time (ms),Force (N),Accel (bearing)\n0,1,7\n1,2,8\n2,3,9\n")
    rec = io.read(p)
    assert rec.fs == 1000.0  # time in ms: 1 ms steps; exact from the rational span
    assert rec.channels == ("Force", "Accel (bearing)")
    assert rec.units == ("N", "1")


def test_plain_csv_text_and_bool_columns(tmp_path):
    """A column of words is skipped with a note (like TDMS string channels); True/False is 1/0;
    a numeric column with one bad cell is still an error."""
    p = tmp_path / "t.csv"
    p.write_text("time_s,v,status,flag\n0,1,ok,True\n0.5,2,ok,False\n1,3,lost,true\n")
    rec = io.read(p)
    assert rec.channels == ("v", "flag")
    assert rec.meta["skipped_channels"] == {"status": "text column (not numbers)"}
    np.testing.assert_array_equal(rec["flag"], [1.0, 0.0, 1.0])
    p.write_text("time_s,v\n0,1\n0.5,x2\n1,3\n")
    with pytest.raises(FileFormatError, match=r"column 'v', row 2: 'x2' is not a number"):
        io.read(p)


# ----------------------------------------------------------------------------- hand-made LVMs
# Literal files in the layouts of real LabVIEW output (NI LVM spec; the files in
# ladisk/lvm_read's data folder), with numbers of our own, each read by vibelab and by the
# small independent parse below.
_LVM_MULTI_E = (
    "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
    "Decimal_Separator\t.\nMulti_Headings\tYes\nX_Columns\tMulti\nTime_Pref\tAbsolute\n"
    "Operator\tbench\nDate\t2014/03/12\nTime\t14:05:00.25\n***End_of_Header***\t\n\t\n"
    "Channels\t2\t\t\t\nSamples\t4\t\t4\t\nDate\t2014/03/12\t\t2014/03/12\t\n"
    "Y_Unit_Label\tVolts\t\tg\t\nX_Dimension\tTime\t\tTime\t\n"
    "X0\t0.0000000000000000E+0\t\t0.0000000000000000E+0\t\n"
    "Delta_X\t1.953125E-5\t\t1.953125E-5\t\n***End_of_Header***\t\t\t\t\n"
    "X_Value\tVoltage\tX_Value\tAcceleration\tComment\n"
    "0.000000\t-0.035229\t0.000000\t0.532608\n1.953125E-5\t-0.034882\t1.953125E-5\t0.502991\n"
    "3.906250E-5\t-0.034191\t3.906250E-5\t0.467541\n5.859375E-5\t-0.033000\t5.859375E-5\t0.4\n"
)
_LVM_V1_NO_DECIMAL = (  # LVM 1.0: no Decimal_Separator, ',' in the header time only
    "LabVIEW Measurement\t\nWriter_Version\t0.92\nReader_Version\t1\nSeparator\tTab\n"
    "Multi_Headings\tYes\nX_Columns\tMulti\nTime_Pref\tAbsolute\nDate\t2016/12/12\n"
    "Time\t09:54:07,284627\n***End_of_Header***\t\n\t\nChannels\t2\t\t\t\n"
    "Samples\t3\t\t3\t\nY_Unit_Label\tg\t\tmm\t\nX0\t0.0000000000000000E+0\t\t"
    "0.0000000000000000E+0\t\nDelta_X\t0.000250\t\t0.000250\t\n***End_of_Header***\t\t\t\t\n"
    "X_Value\tax\tX_Value\tdisp\tComment\n0.000000\t-0.008807\t0.000000\t1.5\n"
    "0.000250\t-0.025979\t0.000250\t1.25\n0.000500\t-0.011987\t0.000500\t1.125\n"
)
_LVM_NO_X_DECIMAL_COMMA = (
    "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
    "Decimal_Separator\t,\nMulti_Headings\tNo\nX_Columns\tNo\nTime_Pref\tRelative\n"
    "Date\t2013/02/19\nTime\t09:51:39,1970510124996275989\n***End_of_Header***\t\n\t\n"
    "Channels\t2\t\t\nSamples\t3\t3\t\nY_Unit_Label\tNewtons\tm/s^2\t\n"
    "X0\t5,0000000000000000E-1\t5,0000000000000000E-1\t\nDelta_X\t3,906250E-5\t3,906250E-5\t\n"
    "***End_of_Header***\t\t\t\nX_Value\tExcitation (Trigger)\tResponse (Trigger)\tComment\n"
    "\t0,914018\t1,204792\n\t-0,5\t2,25\n\t0,125\t-3\n"
)
_LVM_COMMA_EMPTY_CHANNEL = (
    "LabVIEW Measurement,\nWriter_Version,2\nReader_Version,2\nSeparator,Comma\n"
    "Decimal_Separator,.\nMulti_Headings,No\nX_Columns,One\nTime_Pref,Relative\n"
    "***End_of_Header***,\n,\nNotes,X values guaranteed valid only for Dev0/Ai0\n"
    "Channels,3\nSamples,3,0,3\nDate,2016/08/11,1903/12/31,2016/08/11\n"
    "Y_Unit_Label,Volts,Volts,mV\nX0,0.0000000000000000E+0,0.0000000000000000E+0,"
    "0.0000000000000000E+0\nDelta_X,0.001000,1.000000,0.001000\n***End_of_Header***,,,,\n"
    "X_Value,Dev0/Ai0,Untitled,Dev0/Ai1,Comment\n0.000000,-0.011923,,7.254639,OK\n"
    "0.001000,-0.009206,,7.25,\n0.002000,-0.014640,,7.250977,LOST COMMUNICATION\n"
)


def _hand_parse(text: str):
    """Independent minimal LVM parse: {channel: (values in file units, unit, Delta_X, X0)}."""
    lines = text.splitlines()
    sep = "," if "Separator,Comma" in lines[:6] else "\t"
    dec = "," if f"Decimal_Separator{sep}," in lines else "."

    def num(cell):
        return float(cell.replace(",", ".")) if dec == "," else float(cell)

    last_end = max(i for i, ln in enumerate(lines) if ln.startswith("***End_of_Header***"))
    header = {ln.split(sep)[0]: ln.split(sep) for ln in lines[:last_end]}
    heading = lines[last_end + 1].split(sep)
    rows = [ln.split(sep) for ln in lines[last_end + 2:] if ln.strip()]
    out = {}
    for c, name in enumerate(heading):
        if name in ("X_Value", "Comment"):
            continue
        cells = [r[c] if c < len(r) else "" for r in rows]
        if not any(cells):
            continue
        out[name.strip()] = (np.array([num(x) for x in cells]), header["Y_Unit_Label"][c],
                             num(header["Delta_X"][c]), num(header["X0"][c]))
    return out


@pytest.mark.parametrize("text", [_LVM_MULTI_E, _LVM_V1_NO_DECIMAL, _LVM_NO_X_DECIMAL_COMMA,
                                  _LVM_COMMA_EMPTY_CHANNEL],
                         ids=["multi-x-e-notation", "lvm1-no-decimal", "no-x-decimal-comma",
                              "comma-empty-channel"])
def test_lvm_variants_against_a_hand_parse(tmp_path, text):
    path = tmp_path / "v.lvm"
    path.write_bytes(text.replace("\n", "\r\n").encode())  # LabVIEW writes CR-LF
    ref = _hand_parse(text)
    rec = io.read(path)
    assert rec.channels == tuple(ref)
    for name, (values, unit, dx, x0) in ref.items():
        conv = io.core.normalize_unit(unit)
        # one multiplication by the unit factor on each side: exact
        np.testing.assert_array_equal(rec[name], values * conv.factor)
        assert rec.unit(name) == conv.unit
        # the X column (where there is one) agrees with Delta_X, so the rate is 1 / Delta_X
        assert rec.fs == 1.0 / dx and rec.t0 == x0
    if text is _LVM_COMMA_EMPTY_CHANNEL:
        assert rec.meta["skipped_channels"] == {"Untitled": "empty channel (no samples)"}
        assert rec.meta["comments"] == {0: "OK", 2: "LOST COMMUNICATION"}


def test_lvm_more_error_paths(tmp_path):
    path = lvm(tmp_path / "x.lvm", [[1.0, 2.0, 3.0]])
    text = path.read_text()
    # a time cell missing from the X column
    path.write_text(text.replace("\n0.001000\t", "\n\t", 1))
    with pytest.raises(FileFormatError, match="X_Value column has empty cells"):
        io.read(path)
    # a second segment with other channels
    one = lvm(tmp_path / "a.lvm", [[1.0, 2.0]], names=["A"]).read_text()
    two = lvm(tmp_path / "b.lvm", [[1.0, 2.0]], names=["B"]).read_text()
    path.write_text(one + two.partition("***End_of_Header***\t\n\n")[2])
    with pytest.raises(FileFormatError, match="segments of the file have different channels"):
        io.read(path)


_CSV_VARIANTS = {
    "plain": "time_s,a [mm],b\n0,1.5,-2\n0.5,2.5,3e-3\n1.0,nan,inf\n1.5,,4\n",
    "semicolon-comma": "Time (s);Kraft (N)\n0,0;1,5\n0,1;NaN\n0,2;3\n",
    "tab-trailing": "time\ta\tb\t\n0\t1\t\t\n1\t2\t\t\n2\t3\t\t\n",
    "units-row": "time;Kraft\ns;Newtons\n0,000;1,5\n0,010;2,5\n0,020;3,5\n",
    "headerless": "# fs_hz: 10\n1,2\n3,4\n5,6\n",
    "vibelab": "# vibelab CSV 1\n# fs_hz: 3.0\n# t0_s: -1.0\ntime_s,x [V],y []\n"
               "-1.0,5e-324,-0.0\n-0.6666666666666667,1.7976931348623157e+308,0.1\n",
}


@pytest.mark.parametrize("name", sorted(_CSV_VARIANTS))
def test_csv_fast_reader_matches_the_cell_by_cell_reader(tmp_path, name, monkeypatch):
    """pandas' C parser (regular all-number files) against the cell-by-cell reader (the
    second implementation, also the one used for ragged or worded files): same bits."""
    from vibelab.io import text as vtext

    path = tmp_path / f"{name}.csv"
    path.write_text(_CSV_VARIANTS[name])
    used = []
    real = vtext._fast_numbers
    monkeypatch.setattr(vtext, "_fast_numbers",
                        lambda *a: used.append(real(*a) is not None) or real(*a))
    fast = io.read(path)
    assert used == [True]  # every variant here is regular: the fast path read it
    monkeypatch.setattr(vtext, "_fast_numbers", lambda *a: None)
    slow = io.read(path)
    assert fast.data.tobytes() == slow.data.tobytes()  # same bits, NaN and -0.0 included
    assert (fast.fs, fast.t0, fast.channels, fast.units) == (
        slow.fs, slow.t0, slow.channels, slow.units)
    assert dict(fast.meta) == dict(slow.meta)


def test_lvm_delta_x_printed_from_a_whole_rate_gives_that_rate(tmp_path):
    """Delta_X 0.000977 is 1/1024 s printed with 6 decimals (LabVIEW): without an X
    column, 1/0.000977 = 1023.54 Hz would drift 0.45 s over 1000 s; 1024 Hz is what was set."""
    p = lvm(tmp_path / "r.lvm", [[0.0] * 8], x_columns="No", delta_x_text="0.000977")
    with pytest.warns(io.TimingWarning, match=r"0.000977 s is 1/1024 s rounded.*1024 Hz"):
        rec = io.read(p)
    assert rec.fs == 1024.0
    # a short X column that agrees with the rounded Delta_X: the same whole rate
    p = lvm(tmp_path / "x.lvm", [[0.0] * 8], dt=1 / 1024, delta_x_text="0.000977")
    with pytest.warns(io.TimingWarning, match="1/1024 s rounded"):
        assert io.read(p).fs == 1024.0
    # a step written by hand that no whole rate prints as: 1 / Delta_X as it is
    p = lvm(tmp_path / "h.lvm", [[0.0] * 8], x_columns="No", delta_x_text="0.3")
    assert io.read(p).fs == 1 / 0.3  # the same single IEEE division on both sides
    # an exact step needs no warning (1 / 2e-5 is 49999.99999999999 in float64)
    p = lvm(tmp_path / "e.lvm", [[0.0] * 8], x_columns="No", delta_x_text="2.000000E-5")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert io.read(p).fs == 50000.0


def test_binary_file_with_a_text_suffix(tmp_path):
    p = tmp_path / "book.csv"
    p.write_bytes(b"PK\x03\x04" + bytes(range(256)) * 4)  # e.g. an .xlsx renamed .csv
    with pytest.raises(FileFormatError, match="not a text file .*NUL bytes.*nor a TDMS"):
        io.read(p)


def test_lvm_header_numbers_that_are_not_numbers(tmp_path):
    path = lvm(tmp_path / "x.lvm", [[1.0, 2.0, 3.0]], x_columns="No")
    text = path.read_text()
    path.write_text(text.replace("1.000000E-03", "1.0000O0E-03"))
    with pytest.raises(FileFormatError, match=r"Delta_X for channel 'ch0' is '1.0000O0E-03'"):
        io.read(path)
    path.write_text(text.replace("0.0000000000000000E+00", "0.0O0E+0"))
    with pytest.raises(FileFormatError, match=r"X0 for channel 'ch0' is '0.0O0E\+0', not a"):
        io.describe(path)


def test_time_column_errors_name_the_file_and_column(tmp_path):
    p = tmp_path / "flat.csv"
    p.write_text("time_s,v\n0,1\n0,2\n0,3\n")
    with pytest.raises(TimebaseError, match=r"flat\.csv: 'flat': time column 'time_s' cannot "
                                            r"be a clock: .*never increases"):
        io.read(p)
    assert io.read(p, fs=2.0).fs == 2.0  # a column that cannot be a clock: fs= gives it


def test_the_former_module_name_binds_the_text_readers_and_warns():
    import importlib
    import sys

    import vibelab.io.text as text

    sys.modules.pop("vibelab.io.csv", None)
    with pytest.warns(DeprecationWarning, match=r"vibelab\.io\.csv is deprecated and is "
                                                r"removed in vibelab 0\.2; import vibelab\.io\.text"):
        former = importlib.import_module("vibelab.io.csv")

    assert former.read_text is text.read_text and former.write_csv is text.write_csv
    assert former.__all__ == text.__all__
    assert all(getattr(former, n) is getattr(text, n) for n in text.__all__)
