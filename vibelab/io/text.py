"""LabVIEW measurement text files (LVM, "Write To Measurement File") and plain CSV.

**LabVIEW text** (NI, "Specification for the LabVIEW Measurement File (.lvm)")
is recognised by ``LabVIEW Measurement`` on its first line:
a file header (``Separator`` Tab/Comma, ``Decimal_Separator``, ``X_Columns``
No/One/Multi, ``Date``/``Time``...) ending in ``***End_of_Header***``, then one or more
segments, each with an optional header (``Channels``, ``Samples``, ``Y_Unit_Label``,
``X0``, ``Delta_X``, per channel and aligned with the data columns), a heading row
(``X_Value``, channel names, ``Comment``) and the data rows. Handled:

* tab or comma separator, decimal comma;
* ``X_Columns`` ``One`` (one time column), ``Multi`` (a time column before every
  channel) and ``No`` (an empty time column, so rows start with the separator);
* the ``Comment`` column (non-empty comments are kept in ``meta["comments"]``);
* channels that were never written (``Samples`` 0, or no values) are skipped with a
  note; channel names are trimmed of padding;
* channels whose ``Delta_X``/``Samples`` differ from the others are a separate clock;
* several segments with the same channels are joined (they must continue each other).

The time base comes from the X (time) column when there is one, checked by
:func:`vibelab.timing.check_timing` with the printed precision as extra tolerance:
the header's ``Delta_X``/``X0`` are used when they reproduce the X column within that
tolerance over the whole record (then the rate is exactly ``1 / Delta_X``), otherwise
**the data wins** and a :class:`TimingWarning` says so (``Delta_X`` is printed with 6
decimals, so 1/1024 s becomes 0.000977, which drifts 0.45 s over 1000 s). Without an
X column, ``Delta_X`` and ``X0`` give the clock; a ``Delta_X`` that is the printed
rounding of a whole rate's step (0.000977 for 1024 Hz) gives that whole rate, with a
:class:`TimingWarning`. LVM ``Date``/``Time`` are the PC's
local time without a zone, so ``meta["start_time"]`` stays None; they are kept in
``meta["file_properties"]``.

**Plain CSV** (comma, semicolon or tab, told by which one splits the first lines
evenly; decimal comma when a body cell has a comma and none a decimal point; a header
row of names; optional ``#`` comment lines before it; quoted cells; rows that end with
a separator; a row of units under the names): a time column (``time_s``, ``time``,
``t``, ``Time``, ``Time (s)``, ``X_Value``, or any ``time [s]``/``Time (ms)`` with a
time unit) uniform within ``rtol`` of a step plus the printed precision, or ``fs=``.
A name written ``"name [unit]"``, or ``"name (unit)"`` with a unit vibelab knows, gives
the unit. ``True``/``False`` columns read as 1/0; a column without any number is
skipped with a note in ``meta["skipped_channels"]``; a number column with a bad cell
is an error naming the cell.

**vibelab CSV** (what :func:`write_csv` writes, a plain CSV that :func:`read_text`
takes back exactly)::

    # vibelab CSV 1
    # fs_hz: 1000.0
    # t0_s: 0.0
    # start_time: 2024-05-01T12:00:00Z
    # meta: {"run": 3}
    # history: ["..."]
    time_s,motor_angle [rad],accel_bearing_y [m/s^2]
    0.0,0.0,0.125
    0.001,0.0026179938779914945,0.11

Values are written with Python's shortest round-trip ``repr``, so reading gives the
same float64 values bit for bit; ``fs_hz`` is used when it reproduces the time column.

References
----------
.. [1] National Instruments, "Specification for the LabVIEW Measurement File (.lvm)",
   https://www.ni.com/en/support/documentation/supplemental/06/specification-for-the-labview-measurement-file---lvm-.html
.. [2] Real LVM files in ladisk/lvm_read (``data/*.lvm``): header values are aligned
   with the data columns (the tag takes the first X column's place).
"""

from __future__ import annotations

import json
import math
import re
import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, TimebaseError
from ..recording import TIME_COLUMNS, Recording
from ..timing import check_timing
from ..units import normalize_unit
from ._clock import clock_meta, clock_rate, new_recording
from ._common import (
    READER_KEYS,
    ClockInfo,
    TimingWarning,
    atomic_output,
    check_target,
    iso_to_ns,
    ns_to_iso,
    to_json,
)

__all__ = ["TimingWarning", "read_text", "text_clocks", "text_recording", "write_csv",
           "is_labview_text"]

LVM_TAG = "LabVIEW Measurement"
_END = "***End_of_Header***"
_UNIT_RE = re.compile(r"^(.*?)\s*\[([^\[\]]*)\]\s*$")
_TIME_NAMES = {c.lower() for c in TIME_COLUMNS} | {"time [s]", "timestamp"}
# A time column whose name carries its unit: time_ms, t_us, timestamp_ns, Time-ms ...
_TIME_UNIT_NAME_RE = re.compile(r"^(time|t|timestamp)[ _\-]?(s|ms|us|µs|μs|ns)$", re.I)
# Allowed deviation of timestamps from a uniform clock, as a fraction of one step
# (on top of half the last printed digit).
_RTOL = 0.01


# ============================================================================ helpers
def _read_lines(path: Path) -> list[str]:
    raw = path.read_bytes()
    if b"\x00" in raw[:4096]:
        raise FileFormatError(
            "not a text file (it holds NUL bytes), nor a TDMS file", path=path,
            hint="vibelab reads TDMS, LabVIEW measurement (LVM) and CSV files",
        )
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("cp1252", errors="replace")  # LabVIEW on Windows
    return text.splitlines()


def is_labview_text(path) -> bool:
    """Whether a text file starts with ``LabVIEW Measurement`` (an LVM header).

    Parameters
    ----------
    path : str or os.PathLike
        The file; one that cannot be opened is not LabVIEW text.

    Returns
    -------
    bool
    """
    try:
        with open(path, "rb") as fh:
            head = fh.read(64)
    except OSError:
        return False
    return head.lstrip(b"\xef\xbb\xbf").startswith(LVM_TAG.encode())


#: The longest text a number cell may hold. [characters] The exact decimal expansion of
#: any float64 has at most 1074 digits after the point (2^-1074) and 309 before it
#: (1.8e308), never both, so 1100 characters hold any number a writer can print, sign
#: and exponent included; a longer cell is damage, and refusing it keeps a column's
#: parsing within a small multiple of its text.
MAX_NUMBER_CHARS = 1100


def _number_text(cell: str) -> str | None:
    """A cell as text Python's ``float`` may parse (padding trimmed), or None when it is
    not a number as a CSV writer prints one.

    ``float`` also reads ``1_000`` (digit grouping of Python source), full-width
    (``１２``) and Arabic-Indic (``١٢``) digits; no CSV or LabVIEW writer produces them,
    so a cell with an underscore or a non-ASCII character is not a number. What is left
    is ASCII ``[sign] digits [. digits] [e [sign] digits]``, ``inf``/``infinity`` and
    ``nan`` with a sign or not, as ``float`` defines them.
    """
    c = cell.strip()
    if len(c) > MAX_NUMBER_CHARS or not c.isascii() or "_" in c:
        return None
    return c


_NUMBER_CHARS = frozenset("0123456789.,eE+- \t")


def _refuse_long_number(data_lines: list[str], sep: str, names, path) -> None:
    """A cell of number characters longer than any number (:data:`MAX_NUMBER_CHARS`) is
    an error naming its row and column; only lines that long are split."""
    for i, ln in enumerate(data_lines):
        if len(ln) <= MAX_NUMBER_CHARS:
            continue
        for k, cell in enumerate(ln.split(sep)):
            if len(cell) > MAX_NUMBER_CHARS and _NUMBER_CHARS.issuperset(cell):
                name = names[k] if k < len(names) else f"column {k + 1}"
                raise _cell_error(path, f"column {name!r}", i + 1, cell.strip())


def _is_float_text(cell: str) -> bool:
    """Whether a cell (decimal point) is a number as a CSV writer prints one."""
    c = _number_text(cell)
    if not c:
        return False
    try:
        float(c)
    except ValueError:
        return False
    return True


def _cell_error(path, where: str, row: int, cell: str) -> FileFormatError:
    """The error for a cell that is not a number: names the column and the row."""
    if len(cell) > MAX_NUMBER_CHARS:
        return FileFormatError(
            f"{where}, row {row}: a cell of {len(cell)} characters, longer than any "
            f"number can be (at most {MAX_NUMBER_CHARS})", path=path,
            hint="the file is damaged there; fix or delete that cell",
        )
    shown = cell if len(cell) <= 40 else cell[:37] + "..."
    why = ("is not a number as a CSV writer prints one (digits 0-9, '.', an exponent; "
           "no '_' or other digits)" if not (cell.isascii() and "_" not in cell)
           else "is not a number")
    return FileFormatError(
        f"{where}, row {row}: {shown!r} {why}", path=path,
        hint="every cell of a channel column must be a number (or empty)",
    )


def _to_float(cells: list[str], decimal: str, path, where: str) -> np.ndarray:
    """Strings -> float64 (empty -> NaN), exact for repr-printed values (as ``float``).

    A cell must be a number as a CSV writer prints it (:func:`_number_text`); one that
    is not, or is longer than :data:`MAX_NUMBER_CHARS`, is a :class:`FileFormatError`
    naming the column (``where``) and the row. Memory: the values, plus (decimal comma)
    one converted copy of the cells' text, never a fixed-width array of every cell.
    """
    n = len(cells)
    if n and max(map(len, cells)) > MAX_NUMBER_CHARS:
        i = next(i for i, c in enumerate(cells) if len(c.strip()) > MAX_NUMBER_CHARS)
        raise _cell_error(path, where, i + 1, cells[i].strip())
    strings = cells if decimal != "," else [c.replace(",", ".") for c in cells]
    joined = "".join(strings)
    strict = joined.isascii() and "_" not in joined
    del joined
    if strict:
        try:  # the common case, no empty cell: Python's float, correctly rounded
            return np.fromiter(map(float, strings), dtype=np.float64, count=n)
        except ValueError:
            pass
    out = np.empty(n, dtype=np.float64)
    for i, raw in enumerate(strings):
        c = raw.strip()
        if not c:
            out[i] = math.nan
            continue
        text = _number_text(c)
        try:
            if text is None:
                raise ValueError
            out[i] = float(text)
        except ValueError:
            raise _cell_error(path, where, i + 1, cells[i].strip()) from None
    return out


def _empty(cells, values: np.ndarray | None = None) -> np.ndarray:
    """Which cells are empty (a missing sample, unlike a printed ``NaN``).

    With ``values`` (the cells as numbers, empty -> NaN) only the NaN cells are looked at.
    """
    if values is None:
        return np.fromiter((not c.strip() for c in cells), dtype=bool, count=len(cells))
    mask = np.zeros(len(cells), dtype=bool)
    for i in np.flatnonzero(np.isnan(values)):
        mask[i] = not cells[i].strip()
    return mask


def _resolution(cells, decimal: str) -> float:
    """Coarsest printed resolution (one unit of the last digit) among number strings. [s]"""
    worst = 0.0
    for c in cells[:2000]:
        c = c.strip().replace(decimal, ".") if decimal == "," else c.strip()
        if not c:
            continue
        mant, _, exp = c.lower().partition("e")
        digits = len(mant.split(".", 1)[1]) if "." in mant else 0
        try:
            e = int(exp) if exp else 0
        except ValueError:
            continue
        if e - digits > 300:  # 1e400: not a finite number; the time check refuses it
            continue
        worst = max(worst, 10.0 ** (e - digits))
    return worst


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        if n in seen:
            seen[n] += 1
            out.append(f"{n} #{seen[n]}")
        else:
            seen[n] = 1
            out.append(n)
    return out


def _rate_of_printed_step(dx: float, text: str | None, decimal: str, path) -> float:
    """``1 / Delta_X``, or the whole rate whose step ``Delta_X`` is the printed rounding of.

    LabVIEW prints ``Delta_X`` with 6 decimals, so 1/1024 s is written 0.000977 and
    ``1 / 0.000977 = 1023.54`` Hz, which drifts 0.45 s over 1000 s.
    When a whole rate ``r`` reproduces the printed text (``|1/r - Delta_X|`` at most half
    its last digit, and within 0.1 %), ``r`` is the rate that was set; a
    :class:`TimingWarning` says so unless the two differ by float rounding only.
    """
    fs = 1.0 / dx
    r = float(round(fs))
    if text is None or r <= 0 or r == fs:
        return fs
    gap = abs(1.0 / r - dx)
    if gap <= 4 * np.finfo(float).eps * dx:
        return r  # 1 / 2e-5 = 49999.99999999999: float rounding of 50000
    if gap <= 0.5 * _resolution([text], decimal) and gap <= 1e-3 * dx:
        warnings.warn(
            f"{path}: Delta_X {text.strip()} s is 1/{r:g} s rounded to its printed digits; "
            f"using {r:g} Hz (1/Delta_X would be {fs:.9g} Hz)",
            TimingWarning, stacklevel=5,
        )
        return r
    return fs


def _exact_span(first: str, last: str, decimal: str, factor: float):
    """The exact time from the first to the last printed time value [s] (decimal text is
    an exact rational number), or None when a cell is not a plain number."""
    try:
        a = Fraction(first.strip().replace(decimal, ".") if decimal == "," else first.strip())
        b = Fraction(last.strip().replace(decimal, ".") if decimal == "," else last.strip())
    except (ValueError, ZeroDivisionError):
        return None
    return (b - a) * Fraction(repr(float(factor)))


def _time_base(x: np.ndarray, resolution: float, header_dt, header_x0, where: str,
               path, header_text=None, decimal=".", span=None
               ) -> tuple[float | None, float, dict]:
    """Sample rate and t0 from an X/time column, preferring the header when it agrees.

    ``span`` (exact last - first time [s], from the printed text) makes the rate of a
    uniform column exact, as for integer clock ticks (:func:`vibelab.timing.check_timing`).
    """
    atol = 0.5 * resolution
    try:
        # printed decimals are exact: the ticks are the text itself, and how far each
        # value lies from the clock (its rounding to the printed digits) is the fit's
        # residual, which check_timing adds
        report = check_timing(x, rtol=_RTOL, atol=atol, span_s=span, tick_s=Fraction(0))
    except TimebaseError as exc:
        # a column that cannot be a clock (constant, damaged): no time base, and why;
        # reading it then needs fs= (see _clock.clock_rate), and t0 is 0 (its values are
        # not to be trusted, the first one included)
        return None, 0.0, {"source": where, "uniform": False, "error": exc.message}
    timing = {"source": where, **report.to_dict()}
    if not report.uniform:
        return None, float(x[0]), timing
    k = np.arange(x.size)
    if header_dt is not None and header_dt > 0:
        x0 = float(header_x0) if header_x0 is not None else float(x[0])
        dev = float(np.max(np.abs(x - (x0 + k * header_dt))))
        if dev <= report.tolerance_s:
            return _rate_of_printed_step(header_dt, header_text, decimal, path), x0, timing
        warnings.warn(
            f"{path}: the header says a step of {header_dt:.9g} s but the time column "
            f"gives {1.0 / report.fs_hz:.9g} s (they part by {dev:.3g} s over the "
            f"record); using the time column",
            TimingWarning,
            stacklevel=5,
        )
    return report.fs_hz, float(x[0]), timing


# ============================================================================ LVM
def _split(line: str, sep: str) -> list[str]:
    return line.split(sep)


def _parse_lvm(path: Path, lines: list[str]):
    sep = "\t"
    for ln in lines[:30]:
        if ln.startswith("Separator"):
            sep = "," if ln[len("Separator"):len("Separator") + 1] == "," else "\t"
            break
    # ---- file header
    file_props: dict[str, str] = {}
    i = 1
    while i < len(lines) and not lines[i].startswith(_END):
        cells = _split(lines[i], sep)
        if cells and cells[0].strip() == "Decimal_Separator":
            # the value may be the separator character itself (',' in a comma file)
            file_props["Decimal_Separator"] = lines[i][len("Decimal_Separator") + 1:].strip(
                " \t")[:1]
        elif cells and cells[0].strip():
            file_props[cells[0].strip()] = (cells[1].strip() if len(cells) > 1 else "")
        i += 1
    if i >= len(lines):
        raise FileFormatError(
            "LabVIEW file header has no ***End_of_Header***", path=path,
            hint="the file is cut or not a LabVIEW measurement file",
        )
    i += 1
    decimal = file_props.get("Decimal_Separator", ".") or "."
    if decimal not in (".", ","):
        decimal = "."
    if sep == "," and decimal == ",":
        raise FileFormatError(
            "comma separator with decimal comma cannot be told apart", path=path,
            hint="write the file with Separator Tab or Decimal_Separator '.'",
        )
    x_columns = file_props.get("X_Columns", "One").strip() or "One"
    segments = []
    n_lines = len(lines)
    while i < n_lines:
        # skip blank lines between blocks
        while i < n_lines and not lines[i].strip(sep + " \r\n"):
            i += 1
        if i >= n_lines:
            break
        header: dict[str, list[str]] = {}
        notes = []
        # a segment header: tag lines up to ***End_of_Header***
        if not lines[i].startswith("X_Value") and not _looks_numeric(lines[i], sep, decimal):
            while i < n_lines and not lines[i].startswith(_END):
                cells = _split(lines[i], sep)
                tag = cells[0].strip()
                if tag == "Notes":
                    notes.append(sep.join(cells[1:]).strip(sep))
                elif tag:
                    header[tag] = cells
                i += 1
            i += 1
        heading = None
        if i < n_lines and lines[i].startswith("X_Value"):
            heading = [c.strip() for c in _split(lines[i], sep)]
            i += 1
        rows = []
        while i < n_lines:
            ln = lines[i]
            if not ln.strip(sep + " \r\n"):
                # a blank line ends the segment if a header follows, else skip it
                j = i + 1
                while j < n_lines and not lines[j].strip(sep + " \r\n"):
                    j += 1
                if j >= n_lines or not _looks_numeric(lines[j], sep, decimal):
                    i = j
                    break
                i = j
                continue
            if not _looks_numeric(ln, sep, decimal):
                if _starts_segment(lines, i, sep):
                    break
                # a comment line among the data rows (typed while logging): keep it as a
                # comment of the next row and read on, instead of taking every row after
                # it for a segment header
                notes.append((len(rows), ln.strip(sep + " \r\n")))
                i += 1
                continue
            rows.append(_split(ln, sep))
            i += 1
        segments.append((header, heading, rows, notes))
    return file_props, sep, decimal, x_columns, segments


# Tags that begin a segment header or heading of a LabVIEW measurement file.
_SEGMENT_TAGS = {"Channels", "Samples", "Date", "Time", "Y_Unit_Label", "X_Dimension", "X0",
                 "Delta_X", "Notes", "Test_Name", "Test_Numbers", "Test_Series", "UUT_Name",
                 "UUT_Serial_Number", "Operator", "Project", "Description", _END, "X_Value",
                 "Y_Dimension"}


def _starts_segment(lines: list[str], i: int, sep: str) -> bool:
    """Whether a line that is not data begins a new segment (a header tag, a heading)."""
    first = lines[i].split(sep, 1)[0].strip()
    return first in _SEGMENT_TAGS or lines[i].startswith(_END)


def _is_number(cell: str, decimal: str) -> bool:
    """Whether a cell (padding trimmed) is a number, with ``decimal`` as decimal mark."""
    c = cell.strip()
    if decimal == ",":
        c = c.replace(",", ".")
    return _is_float_text(c)


def _looks_numeric(line: str, sep: str, decimal: str) -> bool:
    if line[:1].isdigit() or (line[:1] in "+-." and line[1:2].isdigit()):
        return True  # a number starts the line (the usual data row)
    for cell in _split(line, sep)[:3]:
        if cell.strip():
            return _is_number(cell, decimal)
    return bool(line.strip()) and line.startswith(sep)


def _lvm_layout(heading, n_cols: int, x_columns: str, header):
    """(channel columns, {channel column: X column or None}, comment column or None)."""
    if heading is None:
        n_chan = None
        if "Channels" in header and len(header["Channels"]) > 1:
            try:
                n_chan = int(header["Channels"][1])
            except ValueError:
                n_chan = None
        heading = []
        if x_columns == "Multi":
            for k in range(n_chan or n_cols // 2):
                heading += ["X_Value", f"Untitled {k}" if k else "Untitled"]
        else:
            heading = ["X_Value"] + [f"Untitled {k}" if k else "Untitled"
                                     for k in range(n_chan or max(n_cols - 1, 0))]
    comment = None
    chan_cols = []
    x_of = {}
    last_x = None
    for c, name in enumerate(heading):
        if name == "X_Value":
            last_x = c
            continue
        if name == "Comment" and c == len(heading) - 1:
            comment = c
            continue
        chan_cols.append(c)
        x_of[c] = last_x if x_columns in ("One", "Multi") else None
    return heading, chan_cols, x_of, comment


def _one_value(values: np.ndarray) -> bool:
    """Whether the values are all NaN or all the same (a fill, not a recording)."""
    finite = values[~np.isnan(values)]
    return finite.size == 0 or bool(np.all(finite == finite[0]))


def _tag_number(text, tag: str, channel: str, path) -> float | None:
    """A number of a segment header tag (``Delta_X``, ``X0``), or None when it is empty."""
    if not text:
        return None
    try:
        return float(text.replace(",", "."))
    except ValueError:
        raise FileFormatError(
            f"the segment header's {tag} for channel {channel!r} is {text!r}, not a number",
            path=path, hint="the header is damaged; fix or delete that value",
        ) from None


def _hval(header, tag, col):
    cells = header.get(tag)
    if cells is None or col >= len(cells):
        return None
    v = cells[col].strip()
    return v or None


def _lvm_clocks(path: Path, lines: list[str], time_unit: str | None = None):
    file_props, sep, decimal, x_columns, segments = _parse_lvm(path, lines)
    segments = [s for s in segments if s[2] or s[0]]
    if not segments or not any(s[2] for s in segments):
        raise FileFormatError("the LabVIEW file holds no data rows", path=path)
    base_header, base_heading = segments[0][0], segments[0][1]
    heading, chan_cols, x_of, comment_col = _lvm_layout(
        base_heading, max(len(r) for r in segments[0][2]) if segments[0][2] else 0,
        x_columns, base_header)
    names = _unique([heading[c].strip() or f"Untitled {k}" for k, c in enumerate(chan_cols)])
    # join the segments' rows (same channels required)
    all_rows = []
    seg_starts = []
    line_comments = []
    for _header, seg_heading, rows, seg_notes in segments:
        if seg_heading is not None and base_heading is not None and seg_heading != base_heading:
            raise FileFormatError(
                "segments of the file have different channels", path=path,
                hint="split the file into one file per channel set",
            )
        seg_starts.append(len(all_rows))
        line_comments += [(len(all_rows) + r, text) for r, text in
                          (n for n in seg_notes if isinstance(n, tuple))]
        all_rows.extend(rows)
    # the heading's Comment column is usually not in the rows: columns past the widest row
    # are empty (the checks below treat them so) rather than padded into every row
    width = max(len(r) for r in all_rows)
    table = [r if len(r) == width else r + [""] * (width - len(r)) for r in all_rows]
    columns = list(zip(*table, strict=True)) if table else []
    n_rows = len(table)
    comments = {}
    if comment_col is not None and comment_col < width:
        for r, txt in enumerate(columns[comment_col]):
            if txt.strip() and len(comments) < 1000:
                comments[r] = txt.strip()
    for r, text in line_comments[:1000]:
        comments[r] = f"{comments[r]}; {text}" if r in comments else text
    skipped = {}
    groups: dict[tuple, list] = {}
    for name, c in zip(names, chan_cols, strict=True):
        cells = columns[c] if c < width else ("",) * n_rows
        values = _to_float(list(cells), decimal, path, f"column {name!r}")
        # empty cells are samples the channel does not have; a printed NaN is a sample
        present = ~_empty(cells, values)
        n_present = int(present.sum())
        samples = _hval(base_header, "Samples", c)
        date = _hval(base_header, "Date", c)
        # LabVIEW marks a channel it never wrote with Samples 0 or the 1903/12/31 epoch
        # date; its cells are then empty or one fill value. A column whose values vary
        # holds data, whatever a (misaligned) header says.
        marked = samples == "0" or (date or "").startswith("1903/12/31")
        if n_present == 0 or (marked and _one_value(values[present])):
            skipped[name] = "empty channel (no samples)"
            continue
        unit = _hval(base_header, "Y_Unit_Label", c) or ""
        dx = _hval(base_header, "Delta_X", c)
        x0 = _hval(base_header, "X0", c)
        dxf = _tag_number(dx, "Delta_X", name, path)
        x0f = _tag_number(x0, "X0", name, path)
        full = n_present == n_rows
        if not full:
            values = values[present]
        xc = x_of.get(c) if full else None
        # channels whose X columns hold the same times share a clock (X_Columns Multi)
        xkey = hash(columns[xc]) if (xc is not None and xc < width) else None
        key = (full, xkey, dxf, x0f, values.size)
        groups.setdefault(key, []).append(  # dx: as printed
            (name, unit, values, dx, xc, _hval(base_header, "X_Dimension", c)))
    clocks = []
    arrays = {}
    several = len(groups) > 1
    stem = path.stem
    # LabVIEW writes X values, Delta_X and X0 in seconds; time_unit= says otherwise
    tfactor = normalize_unit(time_unit).factor if time_unit else 1.0
    for idx, ((_full, _xkey, dxf, x0f, n), members) in enumerate(groups.items()):
        xc = members[0][4]
        fs = None
        dx_text = members[0][3]
        if tfactor != 1.0:
            dxf = None if dxf is None else dxf * tfactor
            x0f = None if x0f is None else x0f * tfactor
            dx_text = None  # the printed-step rounding is judged in the file's unit only
        t0 = x0f or 0.0
        timing = None
        xcells = columns[xc] if (xc is not None and xc < width) else None
        if xcells is not None and any(s.strip() for s in xcells):
            x = _to_float(list(xcells), decimal, path, "X_Value column")
            if np.isnan(x).any():
                raise FileFormatError(
                    "the X_Value column has empty cells", path=path,
                    hint="every row needs its time, or no time column at all",
                )
            if x.size >= 2:
                fs, t0, timing = _time_base(x * tfactor,
                                            _resolution(list(xcells), decimal) * tfactor,
                                            dxf, x0f, "X_Value column", path,
                                            header_text=dx_text, decimal=decimal,
                                            span=_exact_span(xcells[0], xcells[-1],
                                                             decimal, tfactor))
        elif dxf is not None and dxf > 0:
            fs = _rate_of_printed_step(dxf, dx_text, decimal, path)
            if len(segments) > 1:
                _check_segments_continue(path, segments, seg_starts, dxf, x0f, decimal,
                                         members, heading, tfactor)
        label = f"{fs:g} Hz" if fs is not None else "no time base"
        key = f"{stem} ({label})" if several else stem
        if several and any(k == key for k in (c.key for c in clocks)):
            key = f"{stem} ({label}, clock {idx + 1})"
        clocks.append(ClockInfo(
            key=key, group=None, channels=tuple(m[0] for m in members),
            units=tuple(m[1] for m in members), fs=fs, t0=float(t0), n_samples=int(n),
            start_time=None, channel_properties={
                m[0]: {k: v for k, v in {
                    "Delta_X": m[3], "Y_Unit_Label": m[1] or None,
                    "X_Dimension": m[5],  # "Frequency": the file holds a spectrum (X in Hz)
                }.items() if v is not None} for m in members},
            group_properties={}, skipped=dict(skipped), timing=timing, kind="lvm",
        ))
        arrays[key] = np.column_stack([m[2] for m in members])
    if not clocks and skipped:  # only empty channels: describe still shows them
        clocks.append(ClockInfo(
            key=stem, group=None, channels=(), units=(), fs=None, t0=0.0, n_samples=0,
            start_time=None, channel_properties={}, group_properties={},
            skipped=dict(skipped), kind="lvm"))
        arrays[stem] = np.empty((0, 0))
    extra = {"comments": comments} if comments else {}
    return clocks, arrays, {"file_properties": file_props, "meta": extra, "history": ()}


def _check_segments_continue(path, segments, seg_starts, dxf, x0f, decimal, members,
                             heading, tfactor=1.0):
    """Without X columns, later segments' X0 must continue the first's clock."""
    name = members[0][0]
    c = heading.index(name) if name in heading else None
    for s, start in zip(segments[1:], seg_starts[1:], strict=True):
        x0 = _hval(s[0], "X0", c) if c is not None else None
        if x0 is None:
            continue
        expected = (x0f or 0.0) + start * dxf
        if abs(_tag_number(x0, "X0", name, path) * tfactor - expected) > 0.5 * dxf:
            raise TimebaseError(
                f"segment starting at row {start + 1} begins at X0 = {x0} s, "
                f"not {expected:.9g} s: the segments do not continue each other",
                path=path, hint="read the segments as separate files",
            )


# ============================================================================ plain CSV
_DECIMAL_POINT = re.compile(r"\d\.|\.\d")
_PAREN_UNIT_RE = re.compile(r"^(.*?)\s*\(([^()]*)\)\s*$")
_BOOLS = {"true": 1.0, "false": 0.0}


def _sniff_separator(sample: list[str]) -> str:
    """Tab, semicolon or comma: the one that splits the first lines into equal counts."""
    sample = [ln for ln in sample if ln.strip()]
    for sep in ("\t", ";", ","):
        counts = {ln.rstrip(sep).count(sep) for ln in sample}
        if len(counts) == 1 and counts.pop() > 0:
            return sep
    first = sample[0] if sample else ""
    return "\t" if "\t" in first else (";" if ";" in first else ",")


def _split_rows(lines: list[str], sep: str) -> list[list[str]]:
    """Lines -> cells; quoted cells (``"a, b"``) through :mod:`csv` when there are quotes."""
    if any('"' in ln for ln in lines):
        import csv as _csv

        return [list(r) for r in _csv.reader(lines, delimiter=sep)]
    return [ln.split(sep) for ln in lines]


def _trim_trailing(rows: list[list[str]]) -> list[list[str]]:
    """Drop empty cells after the last column (rows ended with a separator)."""
    head = rows[0]
    width = len(head)
    # trailing empty names whose column is empty in every row are not columns
    while width > 1 and not head[width - 1].strip() and not any(
            len(r) >= width and r[width - 1].strip() for r in rows[1:]):
        width -= 1
    out = [head[:width]]
    for r in rows[1:]:
        if len(r) > width and not any(c.strip() for c in r[width:]):
            r = r[:width]
        out.append(r)
    return out


# Cells read as NaN by the fast path, as ``float()`` reads them (empty: a missing sample).
_NAN_TEXT = ["", "nan", "NaN", "NAN", "-nan", "-NaN", "+nan", "+NaN"]


def _fast_numbers(data_lines: list[str], sep: str, decimal: str, width: int):
    """``[float64 column, ...]`` of a regular, all-number body, or None for the cell-by-cell
    reader (ragged rows, words, quotes: it gives the errors and notes).

    pandas' C parser reads the numbers as Python's ``float`` does (correctly rounded), in
    a fraction of the time and memory of splitting every cell into a Python string.
    """
    import csv as _csv
    import io as _io
    import itertools

    import pandas as pd

    if not data_lines:
        return None
    counts = np.fromiter(map(str.count, data_lines, itertools.repeat(sep)), dtype=np.int64,
                         count=len(data_lines))
    if int(counts.min()) < width - 1:
        return None
    if int(counts.max()) > width - 1:
        # rows that end with separators (one row with an extra comma, or all of them):
        # the cells after the last column must be empty, and are cut off
        fixed = list(data_lines)
        for i in np.flatnonzero(counts > width - 1):
            extra = int(counts[i]) - (width - 1)
            if not fixed[i].endswith(sep * extra):
                return None
            fixed[i] = fixed[i][:-extra]
        data_lines = fixed
    try:
        frame = pd.read_csv(
            _io.StringIO("\n".join(data_lines)), sep=sep, header=None, decimal=decimal,
            dtype=np.float64, keep_default_na=False, na_values=_NAN_TEXT,
            skip_blank_lines=False, quoting=_csv.QUOTE_NONE, engine="c",
            usecols=range(width))
    except (ValueError, pd.errors.ParserError):
        return None
    if frame.shape != (len(data_lines), width):
        return None
    for ln in data_lines:  # a cell longer than any number: the reader that names it
        if len(ln) > MAX_NUMBER_CHARS and any(
                len(c) > MAX_NUMBER_CHARS for c in ln.split(sep)):
            return None
    return [frame[k].to_numpy(dtype=np.float64, copy=True) for k in range(width)]


class _LazyColumns:
    """Cells of single columns of the data lines, split only when asked for."""

    def __init__(self, lines: list[str], sep: str):
        self._lines = lines
        self._sep = sep

    def __getitem__(self, k: int) -> list[str]:
        return [ln.split(self._sep)[k] for ln in self._lines]

    def head(self, k: int, n: int) -> list[str]:
        return [ln.split(self._sep)[k] for ln in self._lines[:n]]

    def last(self, k: int) -> str:
        return self._lines[-1].split(self._sep)[k]


def _header_number(header_meta: dict, key: str, path, *, positive: bool = False):
    """A number from a ``# key: value`` line, or None when there is no such line."""
    text = header_meta.get(key)
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise FileFormatError(
            f"the '# {key}:' line: {text!r} is not a number", path=path,
            hint=f"write it as a plain number, e.g. '# {key}: 1000'",
        ) from None
    if not math.isfinite(value) or (positive and value <= 0):
        raise FileFormatError(
            f"the '# {key}:' line gives {text!r}, not a finite"
            + (" positive" if positive else "") + " number", path=path,
        )
    return value


_UNNAMED_RE = re.compile(r"^Unnamed: ?\d+$")
_INDEX_NOTE = "index column (0, 1, ..., n-1 without a name): row numbers, not a channel"


def _is_row_number(values: np.ndarray) -> bool:
    """Whether a column counts 0, 1, ..., n-1 (or 1..n): a written DataFrame's index."""
    n = values.size
    if n == 0 or not np.isfinite(values).all():
        return False
    first = values[0]
    return first in (0.0, 1.0) and bool(np.array_equal(values, first + np.arange(n)))


def _words_to_float(cells, decimal: str):
    """A column that is not all numbers: True/False -> 1/0 (float64), a column without any
    number -> the reason to skip it (str), a numeric column with bad cells -> None."""
    words = [c.strip().lower() for c in cells]
    if all(w in _BOOLS or not w for w in words):
        return np.array([_BOOLS.get(w, math.nan) for w in words], dtype=np.float64)
    for w in words:  # a cell too long to be a number is not one (_number_text)
        if w and _is_float_text(w.replace(",", ".") if decimal == "," else w):
            return None
    return "text column (not numbers)"


def _plain_clocks(path: Path, lines: list[str], time_unit: str | None = None,
                  fs_given: bool = False):
    header_meta: dict[str, str] = {}
    i = 0
    while i < len(lines) and (lines[i].startswith("#") or not lines[i].strip()):
        body = lines[i].lstrip("#").strip()
        k, sep_, v = body.partition(":")
        if sep_:
            header_meta[k.strip().lower()] = v.strip()
        i += 1
    if i >= len(lines):
        raise FileFormatError("the CSV file holds no rows", path=path)
    vibelab_csv = lines[0].startswith("# vibelab CSV")
    sep = "," if vibelab_csv else _sniff_separator(lines[i:i + 6])
    body_lines = [ln for ln in lines[i:] if ln.strip()]
    quoted = any('"' in ln for ln in body_lines)
    # the first rows (names, units) are split here; the data rows by pandas when regular
    rows = _trim_trailing(_split_rows(body_lines if quoted else body_lines[:3], sep))
    head = [c.strip() for c in rows[0]]
    decimal = "."

    def numeric(cell):  # a number, or empty (with the decimal mark found below)
        return not cell.strip() or _is_number(cell, decimal)

    # decimal comma: some cell of the body has a comma and none a decimal point
    if sep != ",":
        rest = "\n".join(body_lines[1:])
        if "," in rest and not _DECIMAL_POINT.search(rest):
            decimal = ","
        del rest
    has_names = not all(numeric(c) for c in head)
    skip = 1 if has_names else 0
    raw_names = head if has_names else [f"column {k + 1}" for k in range(len(head))]
    unit_row = None
    # a row of units under the names: no cell of it is a number
    if len(rows) > skip and not any(numeric(c) and c.strip() for c in rows[skip]):
        unit_row = [c.strip() for c in rows[skip]]
        skip += 1
    width = len(raw_names)
    if not quoted:  # a damaged number cell is named before any cell is split
        _refuse_long_number(body_lines[skip:], sep, raw_names, path)
    numbers = None if quoted else _fast_numbers(body_lines[skip:], sep, decimal, width)
    if numbers is None:
        if not quoted:
            rows = _trim_trailing(_split_rows(body_lines, sep))
        data_rows = rows[skip:]
        n_rows = len(data_rows)
    else:
        data_rows = None
        n_rows = len(body_lines) - skip
    if not n_rows:
        raise FileFormatError("the CSV file has a header but no data rows", path=path)
    bad = None if numbers is not None else next(
        (r for r, row in enumerate(data_rows) if len(row) != width), None)
    if bad is not None:
        raise FileFormatError(
            f"row {bad + 1 + (2 if unit_row else 1)} has {len(data_rows[bad])} cells, "
            f"the header has {width}", path=path,
            hint="every row needs one cell per column",
        )
    names, units = [], []
    for k, raw in enumerate(raw_names):
        m = _UNIT_RE.match(raw)
        p = None if m else _PAREN_UNIT_RE.match(raw)
        if m:
            names.append(m.group(1).strip())
            units.append(m.group(2).strip())
        elif p and p.group(1).strip() and normalize_unit(p.group(2)).known:
            names.append(p.group(1).strip())
            units.append(p.group(2).strip())
        else:
            names.append(raw)
            units.append(unit_row[k] if unit_row and k < len(unit_row) else "")
    if numbers is None:
        columns = list(zip(*data_rows, strict=True))
    else:  # only the cells that are looked at as text: the first rows, an all-NaN column
        columns = _LazyColumns(body_lines[skip:], sep)
    tcol = None
    for k, (n, u) in enumerate(zip(names, units, strict=True)):
        named = _TIME_UNIT_NAME_RE.match(n.strip())
        if named and not u:
            units[k] = named.group(2)
            tcol = k
            break
        if n.lower() in _TIME_NAMES or (
                normalize_unit(u).unit == "s" and u and ("time" in n.lower() or n == "t")):
            tcol = k
            break
    # a column without a name (pandas' to_csv index, or "Unnamed: 0" when such a file
    # was read and written again) is a row number if it counts 0..n-1, else a channel
    # that needs a name
    # ("name [unit]" with an empty name, as vibelab writes one, keeps it)
    blank = {k for k, raw in enumerate(raw_names) if not raw.strip()}
    unnamed = blank | {k for k, n in enumerate(names) if _UNNAMED_RE.match(n)}
    names = [f"column {k + 1}" if k in blank else n for k, n in enumerate(names)]
    names = _unique(names)
    fs_key = "fs_hz" if header_meta.get("fs_hz") else "sample_rate_hz"
    fs_h = _header_number(header_meta, fs_key, path, positive=True)
    t0_h = _header_number(header_meta, "t0_s", path)
    start_time = header_meta.get("start_time") or None
    fs = fs_h
    t0 = t0_h if t0_h is not None else 0.0
    timing = None
    if tcol is not None:
        tunit = _time_unit(units[tcol], time_unit, names[tcol], path)
        span = None
        iso_times = False
        if numbers is not None:
            x = numbers[tcol] * tunit.factor
            resolution = _resolution(columns.head(tcol, 2000), decimal) * tunit.factor
            span = _exact_span(columns.head(tcol, 1)[0], columns.last(tcol), decimal,
                               tunit.factor)
        else:
            cells = list(columns[tcol])
            try:
                x = _to_float(cells, decimal, path, f"time column {names[tcol]!r}")
                x = x * tunit.factor
                resolution = _resolution(cells, decimal) * tunit.factor
                span = _exact_span(cells[0], cells[-1], decimal, tunit.factor)
            except FileFormatError:
                x, resolution, start_time, span = _datetimes(cells, path, names[tcol])
                iso_times = True
        if np.isnan(x).any():
            raise FileFormatError(f"the time column {names[tcol]!r} has empty cells",
                                  path=path)
        if x.size >= 2:
            fs, t0, timing = _time_base(
                x, resolution, None if fs_h is None else 1.0 / fs_h, t0_h,
                f"time column {names[tcol]!r}", path, span=span)
            if not units[tcol] and time_unit is None and not iso_times and not fs_given:
                _warn_unitless_time(x, fs, names[tcol], path)
            if fs is not None and fs_h is not None and math.isclose(
                    1.0 / fs, 1.0 / fs_h, rel_tol=1e-15, abs_tol=0.0):
                fs = fs_h
        else:
            t0 = float(x[0])
    chan_idx = [k for k in range(width) if k != tcol]
    skipped = {}
    values, kept = [], []
    for k in chan_idx:
        if numbers is not None:
            v = numbers[k]
            if np.isnan(v).all() and _empty(columns[k]).all():
                skipped[names[k]] = "empty channel (no samples)"
                continue
        else:
            if _empty(columns[k]).all():
                skipped[names[k]] = "empty channel (no samples)"
                continue
            try:
                v = _to_float(list(columns[k]), decimal, path, f"column {names[k]!r}")
            except FileFormatError:
                v = _words_to_float(columns[k], decimal)
                if v is None:
                    raise
                if isinstance(v, str):
                    skipped[names[k]] = v
                    continue
        if k in unnamed and _is_row_number(v):
            skipped[names[k]] = _INDEX_NOTE
            continue
        values.append(v)
        kept.append(k)
    meta_extra = {}
    if header_meta.get("meta"):
        try:
            meta_extra = json.loads(header_meta["meta"])
        except ValueError:
            raise FileFormatError("the '# meta:' line is not valid JSON", path=path) from None
    history = ()
    if header_meta.get("history"):
        try:
            history = tuple(json.loads(header_meta["history"]))
        except ValueError:
            history = ()
    file_props = {k: v for k, v in header_meta.items()
                  if k not in ("meta", "history", "fs_hz", "t0_s", "start_time")}
    if isinstance(meta_extra, dict) and isinstance(meta_extra.get("file_properties"), dict):
        file_props = meta_extra.pop("file_properties")
    if start_time is not None:
        start_time = ns_to_iso(iso_to_ns(start_time, path=path))
    clock = ClockInfo(
        key=path.stem, group=None, channels=tuple(names[k] for k in kept),
        units=tuple(units[k] for k in kept), fs=fs, t0=float(t0),
        n_samples=n_rows, start_time=start_time,
        channel_properties={names[k]: ({"unit": units[k]} if units[k] else {}) for k in kept},
        group_properties={}, skipped=skipped,
        time_channel=names[tcol] if tcol is not None else None, timing=timing, kind="csv",
    )
    data = np.column_stack(values) if values else np.empty((n_rows, 0))
    return [clock], {clock.key: data}, {"file_properties": file_props, "meta": meta_extra,
                                         "history": history}


def _time_unit(header_unit: str, time_unit: str | None, name: str, path):
    """How a time column's values become seconds: the unit the header gives, or
    ``time_unit`` (which wins, with a :class:`TimingWarning`, when the two differ)."""
    header = normalize_unit(header_unit) if header_unit else None
    if header is not None and (not header.known or header.unit != "s"):
        header = None  # "time [V]": not a time unit, read as seconds as before
    if time_unit is None:
        return header if header is not None else normalize_unit("s")
    given = normalize_unit(time_unit)
    if header is not None and header.factor != given.factor:
        warnings.warn(
            f"{path}: the time column {name!r} says {header_unit!r} but time_unit="
            f"{time_unit!r} was given; reading it in {time_unit}",
            TimingWarning, stacklevel=5,
        )
    return given


def _warn_unitless_time(x: np.ndarray, fs, name: str, path) -> None:
    """A time column without a unit whose values are whole numbers stepping by >= 1 (a
    microcontroller's ``millis()``): read as seconds it gives less than 1 Hz; say how to
    read it in ms. Nothing is changed: the file does not say which unit it is."""
    if fs is None or fs >= 1.0 or x.size < 2:
        return
    head = x[:2000]
    if not np.all(head == np.round(head)):
        return
    warnings.warn(
        f"{path}: the time column {name!r} has no unit; read as seconds it gives "
        f"{fs:.6g} Hz. If its values are milliseconds, pass time_unit='ms' (--time-unit "
        f"ms) for {fs * 1e3:.6g} Hz",
        TimingWarning, stacklevel=6,
    )


def _datetimes(cells, path, name):
    try:
        ns = np.array([iso_to_ns(c) for c in cells], dtype=np.int64)
    except Exception:
        raise FileFormatError(
            f"the time column {name!r} holds neither seconds nor ISO 8601 times",
            path=path,
        ) from None
    rel = (ns - ns[0]).astype(np.float64) * 1e-9
    # integer nanoseconds: the exact span gives an exact rate (check_timing)
    return rel, 1e-9, ns_to_iso(int(ns[0])), Fraction(int(ns[-1]) - int(ns[0]), 10**9)


# ============================================================================ public
def text_clocks(path, time_unit: str | None = None, *, fs_given: bool = False):
    """Parse a LabVIEW or plain CSV text file into its clocks and their values.

    Parameters
    ----------
    path : str or os.PathLike
        The text file (LabVIEW measurement when its first line says so, else CSV).
    time_unit : {"s", "ms", "us", "ns"}, optional
        Unit of the time column's values where the header does not say it (``time``,
        ``X_Value``); a header's unit (``time_ms``, ``t [ms]``, ``Time (us)``) is used
        otherwise. Default seconds.
    fs_given : bool
        The caller gives the sample rate, so a unit-less time column is not worth a
        warning about its unit.

    Returns
    -------
    clocks : list of ClockInfo
    arrays : dict
        ``{clock key: (n, channels) float64 in the file's units}``.
    file_info : dict
        ``file_properties``, ``meta`` (restored vibelab meta, comments), ``history``.

    Raises
    ------
    FileFormatError
        The file is missing, empty, not text, or not laid out as LVM or CSV.
    TimebaseError
        LabVIEW segments that do not continue each other.
    """
    path = Path(path)
    try:
        lines = _read_lines(path)
    except FileNotFoundError:
        raise FileFormatError("file not found", path=path) from None
    if not lines:
        raise FileFormatError("the file is empty", path=path)
    if lines[0].lstrip("\ufeff").startswith(LVM_TAG):
        return _lvm_clocks(path, lines, time_unit)
    return _plain_clocks(path, lines, time_unit, fs_given)


def text_recording(path, clock: ClockInfo, array: np.ndarray, names, rate: float,
                   file_info: dict, *, fs_given: bool = False, rig=None,
                   db_ref=None) -> Recording:
    """A read-only Recording of the named channels of one text clock, in SI.

    Parameters
    ----------
    path : str or os.PathLike
        The file the clock was parsed from (kept in ``meta["source"]``).
    clock : ClockInfo
        One clock of :func:`text_clocks`.
    array : numpy.ndarray
        Its values, ``arrays[clock.key]`` of :func:`text_clocks` (file units); not
        changed.
    names : sequence of str
        The channels of ``clock`` to keep, in this order.
    rate : float
        The sample rate to give the Recording. [Hz]
    file_info : dict
        The ``file_info`` of :func:`text_clocks`.
    fs_given : bool
        ``rate`` is the caller's ``fs=`` (noted in ``meta["fs_source"]``).
    rig : Rig, optional
        Rename and convert the channels (:meth:`vibelab.rig.Rig.apply`) in the new
        array, before the Recording is made.
    db_ref : tuple, optional
        The reference of a stored spectrum in dB, as parsed by
        :func:`vibelab.io._spectrum.parse_db_ref` (see :func:`vibelab.io.read`).

    Returns
    -------
    Recording
    """
    cols = [clock.channels.index(n) for n in names]
    meta, conv = clock_meta(path, clock, names, file_info, fs_given, db_ref)
    data = np.array(array[:, cols], dtype=np.float64, order="F")  # ours: converted in place
    return new_recording(data, names, conv, fs=rate, t0=clock.t0, meta=meta,
                         history=tuple(file_info.get("history", ()))
                         + (f"read({Path(path).name})",), rig=rig)


def read_text(path, fs=None) -> dict[str, Recording]:
    """Every clock of a text file as Recordings (see :func:`vibelab.io.read_all`).

    Parameters
    ----------
    path : str or os.PathLike
        A LabVIEW measurement or CSV file.
    fs : float, optional
        Sample rate [Hz] of every clock read; it overrides the file's time base
        (with a :class:`TimingWarning` when the two disagree).

    Returns
    -------
    dict of str to Recording
        ``{clock key: Recording}`` of the clocks that have channels.
    """
    clocks, arrays, info = text_clocks(path)
    return {c.key: text_recording(path, c, arrays[c.key], c.channels,
                                  clock_rate(c, fs, path), info)
            for c in clocks if c.channels}


def write_csv(rec: Recording, path) -> Path:
    """Write a Recording as a vibelab CSV (see the module docs), atomically.

    ``time_s`` is ``t0 + k / fs``; every value is written as its shortest round-trip
    ``repr``, so :func:`vibelab.io.read` gives back the same values, ``fs``, ``t0``,
    units, channel names and meta (JSON types; tuples come back as lists).

    Parameters
    ----------
    rec : Recording
        What to write (at least one sample).
    path : str or os.PathLike
        The ``.csv`` file to write; never the file ``rec`` was read from.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    FileFormatError
        A channel name or unit a CSV header cannot hold exactly.
    ParameterError
        ``path`` is the file ``rec`` was read from.
    """
    path = Path(path)
    check_target(rec, path)
    for name, unit in zip(rec.channels, rec.units, strict=True):
        # what the reader could not give back exactly: separators, quotes, brackets,
        # padding (trimmed on reading), a comment mark, the time column's own name
        if (any(ch in name for ch in ',"\n\r[]') or name.startswith("#")
                or name != name.strip() or name == "time_s"):
            raise FileFormatError(
                f"channel name {name!r} cannot be a CSV column name", path=path,
                hint="rename it (no commas, quotes, brackets, line breaks or padding, "
                     "not 'time_s') or write TDMS",
            )
        if any(ch in unit for ch in ',"\n\r[]') or unit != unit.strip():
            raise FileFormatError(
                f"unit {unit!r} of channel {name!r} cannot be written in a CSV header",
                path=path, hint="write TDMS, or a unit without commas, quotes or brackets",
            )
    meta = {k: v for k, v in rec.meta.items() if k not in READER_KEYS}
    if rec.meta.get("file_properties"):
        meta["file_properties"] = dict(rec.meta["file_properties"])
    lines = ["# vibelab CSV 1", f"# fs_hz: {rec.fs!r}", f"# t0_s: {rec.t0!r}"]
    if rec.meta.get("start_time"):
        lines.append(f"# start_time: {ns_to_iso(iso_to_ns(rec.meta['start_time'], path=path))}")
    if meta:
        lines.append(f"# meta: {to_json(meta)}")
    lines.append(f"# history: {to_json(list(rec.history))}")
    # always "name [unit]" (also "[]"), so a name like "Force (N)" is not read as a unit
    head = ["time_s"] + [f"{n} [{u}]" for n, u in zip(rec.channels, rec.units, strict=True)]
    lines.append(",".join(head))
    time = rec.time
    with atomic_output(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
        block = 1 << 16
        for a in range(0, rec.n_samples, block):
            rows = np.column_stack([time[a:a + block], rec.data[a:a + block]]).tolist()
            fh.write("".join(",".join(map(repr, r)) + "\n" for r in rows))
    return path
