"""The format registry (``vibelab/io/formats.py``) and its worked example, NumPy ``.npz``.

Checked against independent answers: the same synthetic recording written in every
writable format reads back to the same bits; a file is recognised by its content under a
wrong suffix; the ``.npz`` reader agrees with ``numpy.load`` on files numpy writes;
``io/core.py`` names no format (adding ``.npz`` touched none of its code); and the
worked example in ``docs/architecture.md`` is the registration and runs.
"""

from __future__ import annotations

import ast
import io as pyio
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.io as sio
from test_io_text import lvm

from vibelab import io
from vibelab.errors import FileFormatError, ParameterError, TimebaseError
from vibelab.io import TimingWarning, formats
from vibelab.recording import Recording

ROOT = Path(__file__).resolve().parents[1]
ARCH = ROOT / "docs" / "architecture.md"


def _rec(n=300, fs=2000.0, t0=0.25):
    t = t0 + np.arange(n) / fs
    data = np.column_stack([np.sin(2 * np.pi * 50 * t), 1e-3 * np.cos(2 * np.pi * 7 * t)])
    return Recording(data, fs=fs, channels=["accel_bearing_y", "motor_angle"],
                     units=["m/s^2", "rad"], t0=t0, meta={"run_id": "r1", "gain": 0.5},
                     history=("made(test)",))


# ============================================================================ registry
def test_every_format_io_reads_is_registered_once():
    assert list(formats.REGISTRY) == ["tdms", "lvm", "mat", "csv", "npz"]
    assert formats.FALLBACK == "csv"
    writable = {n for n, f in formats.REGISTRY.items() if f.write is not None}
    assert writable == {"tdms", "csv", "npz"}
    for f in formats.REGISTRY.values():
        assert all(s.startswith(".") and s == s.lower() for s in f.suffixes), f.name


@pytest.mark.parametrize("fmt,wrong", [("tdms", "x.csv"), ("csv", "x.npz"),
                                        ("npz", "x.dat"), ("npz", "x.txt")])
def test_content_decides_over_the_suffix(tmp_path, fmt, wrong):
    rec = _rec()
    written = io.write(rec, tmp_path / f"a.{fmt}")
    renamed = tmp_path / wrong
    shutil.copy(written, renamed)
    # a CSV is text: only its suffix would say otherwise, and .npz says npz
    expect = "npz" if (fmt == "csv" and wrong.endswith(".npz")) else fmt
    assert io.core.file_format(renamed) == expect
    if expect == fmt:
        np.testing.assert_array_equal(io.read(renamed).data, rec.data)


def test_lvm_and_mat_by_content_and_suffix(tmp_path):
    lv = lvm(tmp_path / "a.txt", [[1.0, 2.0, 3.0]])
    assert io.core.file_format(lv) == "lvm"
    mat = tmp_path / "m.bin"
    sio.savemat(mat, {"accel": np.arange(5.0), "fs": 100.0})
    assert io.core.file_format(mat) == "mat"
    empty = tmp_path / "e.npz"
    empty.write_bytes(b"")
    assert io.core.file_format(empty) == "npz"  # by its suffix: the reader says what is wrong
    with pytest.raises(FileFormatError, match="not a .npz archive"):
        io.read(empty)
    other = tmp_path / "notes.log"
    other.write_text("t,x\n0,1\n0.5,2\n")
    assert io.core.file_format(other) == "csv"


def test_register_refuses_a_second_format_of_a_name_and_a_non_format():
    with pytest.raises(ParameterError, match="'npz' is registered already"):
        formats.register(formats.REGISTRY["npz"])
    with pytest.raises(ParameterError, match="register needs a Format"):
        formats.register("npz")


def test_writer_for_by_name_and_suffix(tmp_path):
    assert formats.writer_for(tmp_path / "a.TXT").name == "csv"
    assert formats.writer_for(tmp_path / "a.bin", "NPZ").name == "npz"
    with pytest.raises(ParameterError, match="format='lvm' is not a format vibelab writes"):
        formats.writer_for(tmp_path / "a.lvm", "lvm")
    with pytest.raises(ParameterError, match=r"cannot tell the format .*\.npz"):
        io.write(_rec(), tmp_path / "x.lvm")


def test_a_new_format_is_one_registration(tmp_path, monkeypatch):
    # a toy format registered at run time is read, chunked, described and written by
    # vibelab.io's entry points with no other change
    monkeypatch.setattr(formats, "REGISTRY", dict(formats.REGISTRY))

    def parse(path, time_unit, *, fs_given=False):
        values = np.loadtxt(path, skiprows=1, ndmin=2)
        clock = io._common.ClockInfo(
            key="toy", group=None, channels=("a",), units=("V",), fs=10.0, t0=0.0,
            n_samples=len(values), start_time=None, kind="toy")
        return [clock], {"toy": values}, {"file_properties": {}, "meta": {}, "history": ()}

    formats.register(formats.parsed_format(
        "toy", (".toy",), sniff=lambda p, head: head.startswith(b"TOY\n"), parse=parse))
    path = tmp_path / "r.anything"
    path.write_text("TOY\n1\n2\n3\n4\n5\n")
    assert io.core.file_format(path) == "toy"
    rec = io.read(path)
    np.testing.assert_array_equal(rec["a"], [1, 2, 3, 4, 5])
    assert rec.fs == 10.0 and rec.meta["format"] == "toy"
    chunks = list(io.iter_chunks(path, chunk_samples=2))
    assert [c.n_samples for c in chunks] == [2, 2, 1] and chunks[2].t0 == pytest.approx(0.4)
    assert io.describe(path).format == "toy"
    assert list(io.read_all(path)) == ["toy"]


# ============================================================================ same shape
def _files(tmp_path) -> dict:
    """The same two channels at 2 kHz in every format vibelab reads [file units SI]."""
    rec = _rec()
    out = {f: io.write(rec, tmp_path / f"r.{f}") for f in ("tdms", "csv", "npz")}
    mat = tmp_path / "r.mat"
    sio.savemat(mat, {"accel_bearing_y": rec.data[:, 0], "motor_angle": rec.data[:, 1],
                      "fs": rec.fs})
    out["mat"] = mat
    out["lvm"] = lvm(tmp_path / "r.lvm", [list(rec.data[:, 0])], dt=1 / rec.fs,
                     names=["accel_bearing_y"], units=["m/s^2"])
    return out


def test_every_format_gives_the_same_shapes(tmp_path):
    rec = _rec()
    for name, path in _files(tmp_path).items():
        fmt = formats.detect(path)
        assert fmt.name == name
        found = fmt.clocks(path, time_unit=None, fs_given=False, with_timing=True)
        assert isinstance(found, formats.FileClocks)
        assert all(isinstance(c, io._common.ClockInfo) for c in found.clocks)
        assert {"file_properties", "meta"} <= set(found.info)
        assert (found.values is None) == (name == "tdms")
        one = io.read(path)
        every = io.read_all(path)
        assert isinstance(one, Recording) and list(every.values())[0].channels == one.channels
        chunks = list(io.iter_chunks(path, chunk_samples=128))
        np.testing.assert_array_equal(np.vstack([c.data for c in chunks]), one.data)
        assert one.fs == rec.fs, name
        # LVM prints 6 decimals (1e-6 of a unit of amplitude 1); the others are exact
        tol = 1e-6 if name == "lvm" else 0.0
        np.testing.assert_allclose(one["accel_bearing_y"], rec["accel_bearing_y"],
                                   rtol=0, atol=tol)


def test_core_names_no_format_in_its_code():
    # dispatch goes through the registry: no string constant of a format name in
    # io/core.py outside docstrings (adding .npz touched none of its code)
    tree = ast.parse((ROOT / "vibelab" / "io" / "core.py").read_text())
    docstrings = {id(n.body[0].value) for n in ast.walk(tree)
                  if isinstance(n, ast.Module | ast.FunctionDef | ast.ClassDef)
                  and n.body and isinstance(n.body[0], ast.Expr)
                  and isinstance(n.body[0].value, ast.Constant)}
    names = set(formats.REGISTRY)
    found = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
             and isinstance(n.value, str) and id(n) not in docstrings
             and n.value in names]
    assert found == [], found
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
                for a in n.names}
    assert not imported & {"tdms", "text", "matlab", "npz"}


# ============================================================================ .npz
def test_npz_written_by_numpy_by_hand_reads_as_numpy_loads_it(tmp_path):
    path = tmp_path / "hand.npz"
    x = np.random.default_rng(1).standard_normal((64, 2)).astype(np.float32)
    np.savez(path, data=x, channels=np.array(["a", "b"]), fs_hz=np.float64(512.0))
    rec = io.read(path)
    with np.load(path) as z:
        np.testing.assert_array_equal(rec.data, z["data"].astype(np.float64))
    assert rec.fs == 512.0 and rec.t0 == 0.0 and rec.units == ("1", "1")
    assert rec.channels == ("a", "b") and rec.meta["format"] == "npz"
    one = tmp_path / "one.npz"
    np.savez_compressed(one, data=np.arange(10.0), channels=["v"], fs_hz=5.0,
                        units=["mV"], t0_s=-1.0)
    rec1 = io.read(one)
    np.testing.assert_allclose(rec1["v"], np.arange(10.0) * 1e-3, rtol=1e-15)
    assert rec1.units == ("V",) and rec1.t0 == -1.0


def test_npz_start_time_and_rig_and_channel_choice(tmp_path):
    rec = _rec().replace("start", meta={**_rec().meta,
                                        "start_time": "2024-05-01T12:00:00.5Z"})
    path = io.write(rec, tmp_path / "s.npz")
    back = io.read(path, channels=["motor_angle"])
    assert back.channels == ("motor_angle",) and back.meta["start_time"] == rec.meta[
        "start_time"]
    np.testing.assert_array_equal(back["motor_angle"], rec["motor_angle"])


def _member(z: zipfile.ZipFile, name: str, arr: np.ndarray) -> None:
    buf = pyio.BytesIO()
    np.lib.format.write_array(buf, np.asarray(arr))
    z.writestr(name, buf.getvalue())


@pytest.mark.parametrize("arrays,match", [
    ({"data": np.zeros((4, 2))}, r"needs the arrays .*no \['channels', 'fs_hz'\]"),
    ({"data": np.zeros((4, 2)), "channels": np.array(["a"]), "fs_hz": np.float64(1)},
     "'channels' must be 2 names"),
    ({"data": np.zeros((4, 2)), "channels": np.array(["a", "a"]), "fs_hz": np.float64(1)},
     "must be distinct"),
    ({"data": np.zeros((2, 2, 2)), "channels": np.array(["a", "b"]),
      "fs_hz": np.float64(1)}, "'data' must be a 2-D array"),
    ({"data": np.zeros(4, complex), "channels": np.array(["a"]), "fs_hz": np.float64(1)},
     "'data' must be a 2-D array of real numbers"),
    ({"data": np.zeros(4), "channels": np.array(["a"]), "fs_hz": np.array([1.0, 2.0])},
     "'fs_hz' must be one real number"),
    ({"data": np.zeros(4), "channels": np.array(["a"]), "fs_hz": np.float64(1),
      "units": np.array(["V", "V"])}, "'units' must be 1 strings"),
    ({"data": np.zeros(4), "channels": np.array(["a"]), "fs_hz": np.float64(1),
      "meta_json": np.array("{not json")}, "'meta_json' is not JSON"),
    ({"data": np.zeros(4), "channels": np.array(["a"]), "fs_hz": np.float64(1),
      "history_json": np.array('{"a": 1}')}, "'history_json' must be a JSON list"),
    ({"data": np.zeros(4), "channels": np.array(["a"]), "fs_hz": np.float64(1),
      "start_time": np.float64(3)}, "'start_time' must be one string"),
])
def test_npz_layout_errors_name_the_array(tmp_path, arrays, match):
    path = tmp_path / "bad.npz"
    with zipfile.ZipFile(path, "w") as z:
        for k, v in arrays.items():
            _member(z, f"{k}.npy", v)
    with pytest.raises(FileFormatError, match=match):
        io.read(path)


def test_npz_objects_are_not_unpickled_and_sizes_are_checked(tmp_path):
    path = tmp_path / "obj.npz"
    np.savez(path, data=np.zeros(3), channels=np.array(["a"], dtype=object), fs_hz=1.0)
    with pytest.raises(FileFormatError, match="holds Python objects"):
        io.read(path)
    # a header declaring 8 GB over 32 bytes of data is refused before anything allocates
    big = tmp_path / "big.npz"
    with zipfile.ZipFile(big, "w") as z:
        head = pyio.BytesIO()
        np.lib.format.write_array_header_1_0(
            head, {"shape": (10**9,), "fortran_order": False, "descr": "<f8"})
        z.writestr("data.npy", head.getvalue() + bytes(32))
        _member(z, "channels.npy", np.array(["a"]))
        _member(z, "fs_hz.npy", np.float64(1.0))
    with pytest.raises(FileFormatError, match="declares 8000000000 bytes of data but the "
                                              "file holds"):
        io.read(big)


def test_npz_rate_and_time_unit_follow_the_common_rules(tmp_path):
    path = tmp_path / "r.npz"
    np.savez(path, data=np.zeros(4), channels=["a"], fs_hz=np.float64(-5.0))
    with pytest.raises(TimebaseError, match="not a physical sample rate"):
        io.read(path)
    with pytest.warns(TimingWarning, match="the file's time base .fs_hz array. says -5 Hz"):
        assert io.read(path, fs=100.0).fs == 100.0
    with pytest.raises(ParameterError, match="a NPZ file gives its times in seconds"):
        io.read(path, fs=100.0, time_unit="ms")


def test_npz_is_never_written_over_its_source(tmp_path):
    path = io.write(_rec(), tmp_path / "a.npz")
    before = path.read_bytes()
    with pytest.raises(ParameterError, match="refusing to overwrite the file"):
        io.write(io.read(path), path)
    assert path.read_bytes() == before


# ============================================================================ the docs
def _blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, re.S)


def test_the_worked_example_in_architecture_md_is_the_registration_and_runs(tmp_path,
                                                                            monkeypatch):
    text = ARCH.read_text()
    section = text[text.index("### Worked example: a reader for NumPy `.npz`"):]
    section = section[:section.index("\n## ", 1)] if "\n## " in section[1:] else section
    register, usage = _blocks(section)[:2]
    source = (ROOT / "vibelab" / "io" / "formats.py").read_text()
    assert register.strip() in source  # the doc shows the one registration there is
    monkeypatch.chdir(tmp_path)
    exec(compile(usage, str(ARCH), "exec"), {})  # its asserts are the example's checks
