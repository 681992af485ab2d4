"""A Recording's samples are read-only everywhere outside the readers.

Every public way to get a Recording -- the readers (TDMS, LabVIEW text, CSV; whole,
``read_all``, in chunks; with and without a rig), :meth:`Rig.apply`, the Recording's
own methods, a simulated run's recording and :meth:`Recording.from_frame` when it
copies -- gives data that cannot be written, and whose read-only flag cannot be
switched back on: the arrays vibelab makes for a Recording are read-only themselves,
not only behind a read-only view. The readers convert their own freshly read buffer
(unit factors, then the rig's) before the Recording is made, so reading with a rig
adds no copy of the data; ``read_all`` and ``iter_chunks`` give exactly
what ``read`` gives.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from vibelab import io
from vibelab.io.manifests import parse_rig
from vibelab.recording import Recording

RIG = """
[rig]
name = "bench"

[channels.motor_angle]
source = "counts"
kind = "encoder"
counts_per_rev = 2400

[channels.accel_bearing_y]
source = "volts"
kind = "accelerometer"
sensitivity_v_per_g = 0.00977
"""

G0 = 9.80665


def _raw(n=64):
    k = np.arange(n, dtype=np.float64)
    return Recording(np.column_stack([600.0 + k, 0.00977 * np.sin(k)]), fs=1000.0,
                     channels=["counts", "volts"], units=["", "V"])


def _lvm(path, n=16):
    rows = "\n".join(f"{k * 0.001:.6f}\t{600 + k:.6f}\t{0.5:.6f}" for k in range(n))
    path.write_text(
        "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
        "Decimal_Separator\t.\nMulti_Headings\tNo\nX_Columns\tOne\n***End_of_Header***\t\n\n"
        f"Channels\t2\nSamples\t{n}\t{n}\nY_Unit_Label\t\tVolts\nX_Dimension\tTime\tTime\n"
        "X0\t0.0000000000000000E+0\t0.0000000000000000E+0\n"
        "Delta_X\t1.000000E-3\t1.000000E-3\n***End_of_Header***\t\n"
        f"X_Value\tcounts\tvolts\tComment\n{rows}\n")
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("readonly")
    rec = _raw()
    return {"tdms": io.write(rec, d / "run.tdms"), "csv": io.write(rec, d / "run.csv"),
            "lvm": _lvm(d / "run.lvm")}


def assert_frozen(rec: Recording, *, own: bool = True) -> None:
    """``rec.data`` is read-only and writing raises; with ``own`` (an array vibelab made)
    its flag cannot be switched on again either, because the array itself is read-only."""
    assert isinstance(rec, Recording)
    assert not rec.data.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        rec.data[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        rec[rec.channels[0]][:] = 0.0
    if own:
        with pytest.raises(ValueError, match="WRITEABLE"):
            rec.data.flags.writeable = True
        base = rec.data.base
        assert base is None or not base.flags.writeable


@pytest.mark.parametrize("kind", ["tdms", "csv", "lvm"])
@pytest.mark.parametrize("with_rig", [False, True])
def test_every_reader_gives_read_only_recordings(files, kind, with_rig):
    rig = parse_rig(RIG) if with_rig else None
    path = files[kind]
    whole = io.read(path, rig=rig)
    groups = list(io.read_all(path, rig=rig).values())
    chunks = list(io.iter_chunks(path, chunk_samples=5, rig=rig))
    for rec in [whole, *groups, *chunks]:
        assert_frozen(rec)
    # read_all and the chunks hold what read does, to the bit: the same conversion
    n = 16 if kind == "lvm" else 64
    assert len(groups) == 1 and len(chunks) == -(-n // 5) and whole.n_samples == n
    for rec in (groups[0], chunks[0]):
        assert (rec.channels, rec.units) == (whole.channels, whole.units)
    np.testing.assert_array_equal(groups[0].data, whole.data, strict=True)
    np.testing.assert_array_equal(np.concatenate([c.data for c in chunks]), whole.data,
                                  strict=True)
    if with_rig:  # and the rig's conversion was applied to the reader's buffer
        assert whole.channels == ("motor_angle", "accel_bearing_y")
        assert whole.units == ("rad", "m/s^2")
        # 601 counts of 2400 per rev, to float rounding (one product, one division)
        assert whole["motor_angle"][1] == pytest.approx(601 * 2 * np.pi / 2400, rel=1e-15)
        # a nonzero sample (sample 0 of the TDMS and CSV files is sin(0) = 0, which any
        # factor maps to 0): sample 1 is 0.00977 sin(1) V, i.e. sin(1) g; the LVM's 0.5 V.
        # 1e-15 (~4 ulp): the reader multiplies by G0 / 0.00977, the expectation divides
        # then multiplies, so the two differ by a few roundings (the CSV's decimal text
        # round-trips float64 exactly); a wrong factor (mV, g) is off by orders
        volts = 0.5 if kind == "lvm" else 0.00977 * np.sin(1.0)
        assert volts != 0.0
        assert whole["accel_bearing_y"][1] == pytest.approx(volts / 0.00977 * G0, rel=1e-15)
    else:
        assert whole.channels == ("counts", "volts")
        assert whole["counts"][1] == 601.0


def test_simulated_runs_and_frames_give_arrays_that_stay_read_only():
    import pandas as pd

    from vibelab.drive.experiments import SimOptions, single_step

    run = single_step(None, "motor", SimOptions(noise=False))
    assert_frozen(run.recording)  # every SimulatedRun.recording: vibelab's own array
    # a frame to_numpy has to copy (mixed dtypes): the copy is the Recording's, frozen
    mixed = pd.DataFrame({"a": np.arange(8), "b": np.ones(8)})
    assert_frozen(Recording.from_frame(mixed, units=["m", "m"], fs=10.0))
    # a float64 frame is wrapped (a view of the caller's memory): read-only through the
    # Recording, and the caller's frame stays writable
    frame = pd.DataFrame(np.zeros((8, 2)), columns=["a", "b"])
    rec = Recording.from_frame(frame, units=["m", "m"], fs=10.0)
    assert_frozen(rec, own=False)
    frame.iloc[0, 0] = 3.0
    assert frame.iloc[0, 0] == 3.0


def test_rig_apply_and_the_methods_give_read_only_recordings(files):
    rec = io.read(files["tdms"])
    rig = parse_rig(RIG)
    mapped = rig.apply(rec)
    assert_frozen(mapped)
    assert mapped["motor_angle"][1] == pytest.approx(601 * 2 * np.pi / 2400, rel=1e-15)
    for out in (mapped.select(["accel_bearing_y"]), mapped.slice_time(0.01, 0.03),
                mapped.replace("same"), mapped.filter(100.0),
                mapped.differentiate(["motor_angle"])):
        assert_frozen(out)
    # the input of each is untouched: its values are still the file's
    np.testing.assert_array_equal(rec["counts"][:3], [600.0, 601.0, 602.0])


def test_a_recording_of_the_callers_array_is_read_only_and_leaves_it_writable():
    raw = np.zeros((8, 1))
    rec = Recording(raw, fs=1.0, channels=["x"], units=["m"])
    assert_frozen(rec, own=False)
    raw[0, 0] = 2.0  # the caller's own array stays theirs (wrapped, not copied)
    assert rec.data[0, 0] == 2.0
    # a copy the constructor makes (another dtype, a list) is the Recording's alone
    assert_frozen(Recording(np.zeros((8, 1), dtype=np.float32), fs=1.0, channels=["x"],
                            units=["m"]))
    assert_frozen(Recording([[0.0], [1.0]], fs=1.0, channels=["x"], units=["m"]))


def _peak_of_read(path, rig):
    tracemalloc.start()
    try:
        out = io.read(path, rig=rig)
        return out, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_reading_with_a_rig_holds_one_copy_of_the_data(tmp_path):
    # 2^21 samples of one channel = 16 MiB, read straight into the Recording's array
    # (no staging buffer). The rig scales that buffer, so reading with it peaks where
    # reading without it does (numpy's allocations, traced by tracemalloc);
    # converting afterwards (a Rig.apply of the read Recording) holds a second data
    # array, +1.0x. 0.25x leaves room for metadata on either side.
    n = 1 << 21
    rec = Recording(np.full(n, 600.0), fs=1e4, channels=["counts"], units=[""])
    path = io.write(rec, tmp_path / "big.tdms")
    del rec
    rig = parse_rig(RIG)
    plain, peak_plain = _peak_of_read(path, None)
    nbytes = plain.data.nbytes
    del plain
    out, peak_rig = _peak_of_read(path, rig)
    assert out["motor_angle"][0] == pytest.approx(np.pi / 2, rel=1e-15)
    assert peak_rig < peak_plain + 0.25 * nbytes, (peak_plain / nbytes, peak_rig / nbytes)
    # the measurement can see a second copy: reading and then applying the rig holds two
    del out
    tracemalloc.start()
    try:
        rig.apply(io.read(path))
        peak_apply = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak_apply > peak_plain + 0.75 * nbytes, (peak_plain / nbytes, peak_apply / nbytes)


def test_a_channel_mapping_cannot_be_changed_and_its_users_get_plain_meta(files):
    rig = parse_rig(RIG)
    m = rig.mapping(["counts", "volts", "other"], ["", "V", "m"],
                    {"channel_sources": {"other": "g/other"}})
    assert m.channels == ("motor_angle", "accel_bearing_y", "other")
    assert m.factors[0] == 2 * np.pi / 2400 and m.factors[2] == 1.0
    with pytest.raises(TypeError):
        m.meta["rig"] = "x"
    with pytest.raises(TypeError):
        m.meta["channel_sources"]["motor_angle"] = "x"
    # lists given to the constructor are stored as tuples
    made = type(m)(channels=["a"], units=["m"], factors=[1], meta={"rig": "r"}, step="s")
    assert made.channels == ("a",) and made.factors == (1.0,)
    assert isinstance(made.units, tuple)
    # a plain copy for the Recording: what the readers and apply store is a dict
    assert m.meta_dict() == {"rig": "bench", "channel_sources": {
        "other": "g/other", "motor_angle": "counts", "accel_bearing_y": "volts"},
        "counts_per_rev": {"motor_angle": 2400.0}}
    assert type(m.meta_dict()["channel_sources"]) is dict
    for rec in (io.read(files["tdms"], rig=rig), rig.apply(io.read(files["tdms"]))):
        assert type(rec.meta["channel_sources"]) is dict
        assert rec.meta["channel_sources"]["motor_angle"].endswith("counts")
    # and the Recording still writes (the TDMS writer stores channel_sources)
    io.write(rig.apply(io.read(files["tdms"])), files["tdms"].parent / "mapped.tdms")


def test_apply_without_scaling_shares_a_callers_array():
    # what Rig.apply documents: nothing scaled, the data is shared, and a caller who
    # wrapped a writable array can still change it under both Recordings
    raw = np.zeros((4, 1))
    rec = Recording(raw, fs=1.0, channels=["other"], units=["m"])
    out = parse_rig(RIG).apply(rec)
    assert np.shares_memory(out.data, raw) and not out.data.flags.writeable
    raw[0, 0] = 5.0
    assert out.data[0, 0] == rec.data[0, 0] == 5.0


def test_reading_text_with_a_rig_adds_no_copy_either(tmp_path):
    # A text file's peak is its parsing (the lines as strings: many times the data,
    # what read's docstring states); the rig converts the parsed buffer in place, so
    # it adds nothing to that. 2^16 samples of two channels (1 MiB of float64) keep
    # the file small; 0.25x the data leaves room for metadata, as for TDMS. A warm-up
    # read first: the first read of a process allocates caches the others do not.
    n = 1 << 16
    rec = Recording(np.column_stack([np.full(n, 600.0), np.linspace(0.0, 1.0, n)]),
                    fs=1e4, channels=["counts", "volts"], units=["", "V"])
    path = io.write(rec, tmp_path / "big.csv")
    rig = parse_rig(RIG)
    io.read(path, rig=rig)
    plain, peak_plain = _peak_of_read(path, None)
    nbytes = plain.data.nbytes
    del plain
    out, peak_rig = _peak_of_read(path, rig)
    assert out["motor_angle"][0] == pytest.approx(np.pi / 2, rel=1e-15)
    assert peak_rig < peak_plain + 0.25 * nbytes, (peak_plain / nbytes, peak_rig / nbytes)
    # and the docstring's "many times the data": the parse dominates (measured ~17x)
    assert peak_plain > 4 * nbytes, peak_plain / nbytes
