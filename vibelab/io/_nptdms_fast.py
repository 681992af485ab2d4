"""The fast TDMS read path: plain numeric channels read straight from the file into
their columns, from nptdms's parsed segment index (not public API).

This is the only module of vibelab that reads nptdms's private attributes. It was
written against nptdms 1.x (``pyproject.toml`` pins ``nptdms>=1.7,<2``) and reads
exactly what :data:`INTERNALS` lists: the reader's list of parsed segments
(``TdmsFile._reader._segments``; each segment's ``toc_mask``, ``position``,
``data_position``, ``next_segment_pos``, ``num_chunks``, ``ordered_objects``,
``final_chunk_lengths_override`` and ``_get_chunk_size()``; each segment object's
``path``, ``has_data``, ``data_size``, ``data_type`` and ``number_values``) and the
properties a channel inherits (``TdmsChannel._group_properties``,
``_file_properties``), to find where each channel's values lie in the file.

Anything missing there (an ``AttributeError``) makes :func:`group_plans` return
:data:`FALLBACK` for every channel, and :mod:`vibelab.io.tdms` then reads them through
nptdms's public API (``TdmsFile.data_chunks``, ``TdmsChannel.read_data``): the same
values, several times slower. :func:`internals_problem` says whether the installed
nptdms still has them (a test calls it, so a new nptdms that moves them fails the
test suite with that message instead of silently reading slower).

A plan (:func:`group_plans`, :func:`plan_of`) lists a channel's extents; the readers
(:func:`read_extents`, :func:`read_blocks`, :func:`read_rows`) fill float64 columns
from them with a few long reads.

References
----------
.. [1] National Instruments, "TDMS File Format Internal Structure" (the ToC bits, the
   lead-in, raw data chunks and interleaved rows),
   https://www.ni.com/en/support/documentation/supplemental/07/tdms-file-format-internal-structure.html
.. [2] A. Reeve et al., npTDMS 1.x, ``nptdms/reader.py`` and ``nptdms/tdms_segment.py``
   (repository adamreeve/npTDMS): ``TdmsReader``, ``TdmsSegment``, ``TdmsSegmentObject``.
"""

from __future__ import annotations

import sys

import numpy as np

from ..errors import FileFormatError

__all__ = [
    "BLOCK", "CHUNK_READ", "FALLBACK", "INTERNALS", "NATIVE_F8", "TOC_BIG_ENDIAN",
    "TOC_INTERLEAVED", "TOC_META", "TOC_RAW_DATA", "group_plans", "internals_problem",
    "oversized_segment", "plan_of", "read_blocks", "read_extents", "read_rows",
    "read_values", "readinto_exact",
]

# Bits of a segment's ToC mask (NI, "TDMS File Format Internal Structure").
TOC_META = 1 << 1
TOC_RAW_DATA = 1 << 3
TOC_INTERLEAVED = 1 << 5
TOC_BIG_ENDIAN = 1 << 6
# Samples per block when a channel is converted (dtype cast, scaling) on its way in.
BLOCK = 1 << 20
#: What the fast path reads of nptdms's private API, ``(class, attribute)`` (the class
#: names as in nptdms 1.x); :func:`internals_problem` checks each on a real file.
INTERNALS = (
    ("TdmsFile", "_reader"),
    ("TdmsChannel", "_reader"),
    ("TdmsChannel", "_group_properties"),
    ("TdmsChannel", "_file_properties"),
    ("TdmsReader", "_segments"),
    ("TdmsSegment", "toc_mask"),
    ("TdmsSegment", "position"),
    ("TdmsSegment", "data_position"),
    ("TdmsSegment", "next_segment_pos"),
    ("TdmsSegment", "num_chunks"),
    ("TdmsSegment", "ordered_objects"),
    ("TdmsSegment", "final_chunk_lengths_override"),
    ("TdmsSegment", "_get_chunk_size"),
    ("TdmsSegmentObject", "path"),
    ("TdmsSegmentObject", "has_data"),
    ("TdmsSegmentObject", "data_size"),
    ("TdmsSegmentObject", "data_type"),
    ("TdmsSegmentObject", "number_values"),
)


def oversized_segment(tdms):
    """``(index, byte, why)`` of the first segment whose objects declare more data per
    chunk than the segment holds (a damaged value count: nptdms would allocate that many
    values, GiBs, before reading), or None."""
    try:
        segments = tdms._reader._segments or []
        for i, seg in enumerate(segments):
            if not (seg.toc_mask & TOC_RAW_DATA):
                continue
            held = seg.next_segment_pos - seg.data_position
            chunk = seg._get_chunk_size()
            if chunk > held:
                return i, int(seg.position), (f"declares {chunk} bytes of data per chunk but "
                                              f"holds {held}")
    except AttributeError:  # nptdms internals changed: no check
        return None
    return None



def group_plans(group_obj, names) -> dict:
    """``{name: [(positions, count, dtype)] or FALLBACK}`` for channels of one group, from
    ONE walk over the file's segments (a wide group of ``m`` channels in ``s`` segments
    costs ``s * m`` steps, not ``s * m^2`` as looking each channel up in turn would).

    A channel's extents list where its values lie in the file: plain numeric data in
    contiguous (non-interleaved, non-DAQmx) segments without scaling. Any other channel
    is ``FALLBACK``: nptdms reads it (interleaved segments, DAQmx raw data, scaling).
    """
    from nptdms import scaling

    plans: dict = {}
    try:
        channels = {n: group_obj[n] for n in names}
        by_path = {}

        def has_scale_keys(props):
            return any(str(k).startswith("NI_Scal") or k == "NI_Number_Of_Scales"
                       for k in props)

        first = next(iter(channels.values()), None)
        shared = first is not None and (has_scale_keys(first._group_properties)
                                        or has_scale_keys(first._file_properties))
        for n, ch in channels.items():
            if not shared and not has_scale_keys(ch.properties):
                plans[n] = []  # no scaling property anywhere: plain values
                by_path[ch.path] = n
                continue
            try:
                scaled = scaling.get_scaling(ch.properties, ch._group_properties,
                                             ch._file_properties) is not None
            except AttributeError:
                raise
            except Exception:  # damaged scaling: nptdms's reader says what is wrong
                scaled = True
            if scaled:
                plans[n] = FALLBACK
            else:
                plans[n] = []
                by_path[ch.path] = n
        if not by_path:
            return plans
        segments = next(iter(channels.values()))._reader._segments
        dtypes: dict = {}  # (nptdms type, byte order) -> numpy dtype, made once
        for seg in segments:
            toc = seg.toc_mask
            if not (toc & TOC_RAW_DATA) or not seg.num_chunks:
                continue
            interleaved = bool(toc & TOC_INTERLEAVED)
            offset = 0  # byte of each channel's block in a chunk
            in_row = 0  # byte of each channel's value in an interleaved row
            hits = []
            data_objs = []
            for o in seg.ordered_objects:
                if not o.has_data:
                    continue
                data_objs.append(o)
                n = by_path.get(o.path)
                if n is not None:
                    hits.append((n, o, offset, in_row))
                offset += o.data_size
                if interleaved:
                    in_row += getattr(o.data_type, "size", None) or 0
            if not hits:
                continue
            chunk = offset
            endian = ">" if toc & TOC_BIG_ENDIAN else "<"
            row_ok = False
            if interleaved:
                plain_objs = all(type(o).__name__ == "TdmsSegmentObject"
                                 and o.data_type.nptype is not None for o in data_objs)
                # interleaved rows: every channel has the same number of values per
                # chunk, so the chunks are one run of rows of ``chunk / values`` bytes
                per_chunk = {int(o.number_values) for o in data_objs}
                row_ok = (plain_objs and len(per_chunk) == 1
                          and chunk == in_row * next(iter(per_chunk)))
            override = seg.final_chunk_lengths_override is not None
            for n, o, off, off_row in hits:
                plan = plans[n]
                if plan is FALLBACK:
                    continue
                dt = o.data_type
                if (override or type(o).__name__ != "TdmsSegmentObject"
                        or dt.nptype is None or (interleaved and not row_ok)):
                    plans[n] = FALLBACK
                    continue
                dtype = dtypes.get((dt, endian))
                if dtype is None:
                    dtype = dtypes[(dt, endian)] = np.dtype(dt.nptype).newbyteorder(endian)
                if interleaved:  # one run of rows, see plan_of
                    values = int(o.number_values)
                    plan.append((int(seg.data_position), 0, 1, values * int(seg.num_chunks),
                                 dtype, chunk // values, off_row))
                    continue
                plan.append((int(seg.data_position), chunk, int(seg.num_chunks),
                             int(o.number_values), dtype, 0, off))
    except AttributeError:  # nptdms internals changed: use the public reader
        return {n: FALLBACK for n in names}
    return plans


def readinto_exact(fh, view: memoryview, path) -> None:
    got = 0
    total = len(view)
    while got < total:
        n = fh.readinto(view[got:])
        if not n:
            raise FileFormatError(
                f"the data ends {total - got} bytes early", path=path,
                hint="the file is damaged",
            )
        got += n


NATIVE_F8 = np.dtype("<f8") if sys.byteorder == "little" else np.dtype(">f8")


def read_values(fh, dtype: np.dtype, dest: np.ndarray, path) -> None:
    """Read ``len(dest)`` values of ``dtype`` at the file position into float64 ``dest``."""
    if dtype == NATIVE_F8:
        readinto_exact(fh, memoryview(dest).cast("B"), path)
        return
    if dtype.kind == "f" and dtype.itemsize == 8:  # float64 of the other byte order
        readinto_exact(fh, memoryview(dest).cast("B"), path)
        dest.byteswap(inplace=True)
        return
    n = len(dest)
    buf = np.empty(min(n, BLOCK), dtype=dtype)
    for i in range(0, n, BLOCK):
        m = min(BLOCK, n - i)
        part = buf[:m]
        readinto_exact(fh, memoryview(part.view(np.uint8)), path)
        dest[i:i + m] = part


FALLBACK = object()


def plan_of(extents):
    """Extents and the channel index at which each one starts.

    An extent is ``(first byte, stride, chunks, values per chunk, dtype, row bytes,
    offset)``: contiguous blocks at ``first + offset + k * stride`` for ``k < chunks``
    (``row == 0``; ``first`` is the segment's data, ``stride`` its chunk), or one run of
    interleaved rows of ``row`` bytes from ``first``, this channel ``offset`` bytes into
    each row.
    """
    sizes = [count * chunks for _f, _s, chunks, count, _d, _r, _i in extents]
    starts = [0]
    for size in sizes:
        starts.append(starts[-1] + size)
    return extents, starts


def read_extents(plan, fh, dest: np.ndarray, start: int, path, rows=None,
                  blocks=None) -> None:
    """Samples ``start .. start + len(dest)`` of a channel whose extents are known.

    Values in interleaved rows are not read here but listed in ``rows``
    (``{(first byte, row bytes, first row, rows): [(byte in row, dtype, dest)]}``), so
    that :func:`read_rows` reads each run of rows once for all its channels. With
    ``blocks`` (a dict), whole contiguous extents of chunks up to ``CHUNK_READ`` bytes
    are listed there the same way (``{(first, stride, chunks): [(offset, values, dtype,
    dest)]}``) for :func:`read_blocks`.
    """
    import bisect

    stop = start + len(dest)
    extents, starts = plan
    first_extent = max(0, bisect.bisect_right(starts, start) - 1)
    for e in range(first_extent, len(extents)):
        first, stride, chunks, count, dtype, row, in_row = extents[e]
        idx = starts[e]
        if idx >= stop:
            break
        if not count:
            continue
        if row:
            a, b = max(start, idx), min(stop, idx + count * chunks)
            if b > a:
                rows.setdefault((first, row, a - idx, b - a), []).append(
                    (in_row, dtype, dest[a - start:b - start]))
            continue
        if (blocks is not None and stride <= CHUNK_READ and idx >= start
                and idx + count * chunks <= stop):
            blocks.setdefault((first, stride, chunks), []).append(
                (in_row, count, dtype, dest[idx - start:idx - start + count * chunks]))
            continue
        first += in_row
        itemsize = dtype.itemsize
        native = dtype == NATIVE_F8
        for k in range(max(0, (start - idx) // count), chunks):
            c0 = idx + k * count
            if c0 >= stop:
                break
            a = start if start > c0 else c0
            b = min(stop, c0 + count)
            if b <= a:
                continue
            fh.seek(first + k * stride + (a - c0) * itemsize)
            part = dest[a - start:b - start]
            if native:  # the common case, straight into the column
                view = memoryview(part).cast("B")
                got = fh.readinto(view)
                if got != len(view):
                    readinto_exact(fh, view[got:], path)  # short read: finish, or say so
                continue
            read_values(fh, dtype, part, path)


# Largest chunk read whole to copy several channels out of it [byte]; bigger chunks are
# read channel by channel, straight into the columns (few, long reads either way).
CHUNK_READ = 16 << 20


def read_blocks(blocks: dict, fh, path) -> None:
    """Read each listed chunk once (one read instead of one per channel, which is what
    costs for a wide group in many segments) and copy every channel's block out of it."""
    for (first, stride, chunks), members in blocks.items():
        if len(members) == 1:  # one channel: straight into its column
            off, count, dtype, dest = members[0]
            for k in range(chunks):
                fh.seek(first + k * stride + off)
                read_values(fh, dtype, dest[k * count:(k + 1) * count], path)
            continue
        lo = min(off for off, _c, _d, _x in members)
        hi = max(off + count * dtype.itemsize for off, count, dtype, _x in members)
        buf = np.empty(hi - lo, dtype=np.uint8)
        for k in range(chunks):
            fh.seek(first + k * stride + lo)
            readinto_exact(fh, memoryview(buf), path)
            for off, count, dtype, dest in members:
                dest[k * count:(k + 1) * count] = np.frombuffer(buf, dtype, count, off - lo)


def read_rows(rows: dict, fh, path) -> None:
    """Read runs of interleaved rows once each, in blocks of about ``8 * BLOCK`` bytes,
    and copy every listed channel's column out of them (see :func:`read_extents`)."""
    for (base, row, first, count), members in rows.items():
        per_block = max(1, (8 * BLOCK) // row)
        buf = np.empty(min(count, per_block) * row, dtype=np.uint8)
        for r in range(0, count, per_block):
            m = min(per_block, count - r)
            part = buf[:m * row]
            fh.seek(base + (first + r) * row)
            readinto_exact(fh, memoryview(part), path)
            for inrow, dtype, dest in members:
                column = np.ndarray((m,), dtype=dtype, buffer=part, offset=inrow,
                                    strides=(row,))
                dest[r:r + m] = column



def internals_problem() -> str | None:
    """What the fast path needs of nptdms's private API and the installed nptdms lacks.

    Writes a small TDMS file in memory (a float64 channel in two segments), checks
    every attribute of :data:`INTERNALS` on its parsed objects, then plans and reads
    its channel by the fast path and compares the values with nptdms's public reader.

    Returns
    -------
    str or None
        None when the fast path works; else one line naming the nptdms version, what
        is missing or wrong, and that reading falls back to nptdms's public API.
    """
    import io

    import nptdms
    from nptdms import ChannelObject, TdmsFile, TdmsWriter

    values = np.arange(12, dtype=np.float64) * 0.25
    buf = io.BytesIO()
    with TdmsWriter(buf) as writer:
        writer.write_segment([ChannelObject("g", "c", values[:8],
                                            {"wf_increment": 0.5})])
        writer.write_segment([ChannelObject("g", "c", values[8:])])
    buf.seek(0)
    version = getattr(nptdms, "__version__", "?")
    problems = []
    tdms = TdmsFile.open(buf)
    try:
        channel = tdms["g"]["c"]
        reader = getattr(tdms, "_reader", None)
        segments = getattr(reader, "_segments", None) or []
        objects = {"TdmsFile": tdms, "TdmsChannel": channel, "TdmsReader": reader,
                   "TdmsSegment": segments[0] if segments else None}
        first = objects["TdmsSegment"]
        ordered = getattr(first, "ordered_objects", None) or []
        objects["TdmsSegmentObject"] = ordered[0] if ordered else None
        for cls, attr in INTERNALS:
            obj = objects[cls]
            if obj is None or not hasattr(obj, attr):
                problems.append(f"{cls}.{attr}")
        if objects["TdmsSegmentObject"] is not None and (
                type(objects["TdmsSegmentObject"]).__name__ != "TdmsSegmentObject"):
            problems.append("a plain segment object is no longer a TdmsSegmentObject")
        if not problems:
            plan = group_plans(tdms["g"], ["c"])["c"]
            if plan is FALLBACK:
                problems.append("a plain float64 channel is not planned for the fast path")
            else:
                got = np.empty(len(values))
                read_extents(plan_of(plan), buf, got, 0, "<probe>")
                if not np.array_equal(got, channel[:]):
                    problems.append("the fast path reads other values than nptdms")
    finally:
        tdms.close()
    if not problems:
        return None
    return (f"nptdms {version} moved what vibelab's fast TDMS path reads "
            f"({'; '.join(problems)}): files are read through nptdms's public API "
            "(same values, slower); update vibelab/io/_nptdms_fast.py for this nptdms")
