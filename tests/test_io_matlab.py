"""MATLAB MAT-files through scipy.io.loadmat, on generated files shaped like a bearing
data set (the Case Western Reserve University layout: X097_DE_time, X097_FE_time,
X097_BA_time as n x 1 doubles, X097RPM a 1 x 1 double; no sample rate stored)."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
import scipy.io as sio

from vibelab import io
from vibelab.cli import main
from vibelab.errors import FileFormatError, TimebaseError
from vibelab.io import TimingWarning

N = 24_000  # 2 s at CWRU's 12 kHz


def cwru_like(path, *, fmt="5", rpm=1796.0, seed=0):
    rng = np.random.default_rng(seed)
    values = {f"X097_{p}_time": rng.standard_normal((N, 1)) for p in ("DE", "FE", "BA")}
    sio.savemat(path, {**values, "X097RPM": np.array([[rpm]])}, format=fmt)
    return path, values


def test_a_bearing_data_file_needs_fs_and_then_reads_exactly(tmp_path):
    path, values = cwru_like(tmp_path / "97.mat")
    with pytest.raises(TimebaseError, match=r"MAT-file has no sample rate .*--fs HZ"):
        io.read(path)
    rec = io.read(path, fs=12_000.0)
    assert rec.channels == ("X097_DE_time", "X097_FE_time", "X097_BA_time")
    assert rec.fs == 12_000.0 and rec.n_samples == N and rec.meta["format"] == "mat"
    for name, v in values.items():
        np.testing.assert_array_equal(rec[name], v[:, 0])  # float64 stored: bit for bit
    # the RPM scalar is the shaft speed, 1796 rev/min = 1796 * 2 pi / 60 rad/s
    assert rec.meta["shaft_speed_rad_s"] == pytest.approx(1796 * 2 * math.pi / 60, rel=1e-15)
    assert rec.meta["file_properties"]["X097RPM"] == 1796.0


def test_a_level_4_file_reads_too(tmp_path):
    path, values = cwru_like(tmp_path / "v4.mat", fmt="4")
    rec = io.read(path, fs=48_000.0, channels=["X097_DE_time"])
    np.testing.assert_array_equal(rec["X097_DE_time"], values["X097_DE_time"][:, 0])


@pytest.mark.parametrize("name, value, fs", [("fs", 5000.0, 5000.0), ("Fs", 2048, 2048.0),
                                             ("sample_rate", 1e4, 1e4),
                                             ("dt", 1 / 1024, 1024.0)])
def test_a_scalar_named_like_a_rate_is_the_rate(tmp_path, name, value, fs):
    x = np.sin(np.arange(1000) * 0.1)
    path = tmp_path / "rate.mat"
    sio.savemat(path, {"accel": x, name: value})  # a 1-D array: saved as 1 x n
    rec = io.read(path)
    assert rec.fs == fs and rec.channels == ("accel",)
    np.testing.assert_array_equal(rec["accel"], x)


def test_a_time_vector_is_the_clock_and_is_checked(tmp_path):
    x = np.cos(np.arange(500) * 0.2)
    path = tmp_path / "t.mat"
    sio.savemat(path, {"accel": x, "t": 0.5 + np.arange(500) / 200.0})
    rec = io.read(path)
    assert rec.channels == ("accel",) and rec.fs == pytest.approx(200.0, rel=1e-12)
    assert rec.t0 == 0.5
    t = np.arange(500) / 200.0
    t[250:] += 0.1  # 20 samples missing
    sio.savemat(path, {"accel": x, "t": t})
    with pytest.raises(TimebaseError, match=r"the time is not uniform"):
        io.read(path)
    # a rate variable that the time vector contradicts: the data win, with a warning
    sio.savemat(path, {"accel": x, "t": np.arange(500) / 200.0, "fs": 100.0})
    with pytest.warns(TimingWarning, match=r"'fs' says 100 Hz but the time vector"):
        assert io.read(path).fs == pytest.approx(200.0, rel=1e-12)


def test_vectors_of_two_lengths_are_two_clocks(tmp_path):
    path = tmp_path / "two.mat"
    sio.savemat(path, {"accel": np.ones(400), "encoder": np.arange(100.0), "fs": 1000.0})
    recs = io.read_all(path)
    assert sorted(recs) == ["two (100 samples)", "two (400 samples)"]
    assert io.read(path, channels=["encoder"]).n_samples == 100
    with pytest.raises(TimebaseError, match=r"holds 2 clocks"):
        io.read(path)


def test_what_is_not_a_vector_is_skipped_with_the_reason(tmp_path):
    path = tmp_path / "mixed.mat"
    sio.savemat(path, {"accel": np.arange(10.0), "fs": 10.0, "M": np.ones((10, 3)),
                       "Z": np.ones(10) * (1 + 2j), "C": np.array([[1, 2]], dtype=object),
                       "note": "run 3, bearing B"})
    rec = io.read(path)
    assert rec.channels == ("accel",)
    skipped = rec.meta["skipped_channels"]
    assert "10x3 matrix" in skipped["M"] and "complex" in skipped["Z"]
    assert "C" in skipped
    assert rec.meta["file_properties"]["note"] == "run 3, bearing B"


def test_v73_and_damaged_files_are_refused_with_the_fix(tmp_path):
    path = tmp_path / "big.mat"
    head = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Mar 10 2014 HDF5 schema"
    path.write_bytes(head.ljust(512, b" ") + b"\x89HDF\r\n\x1a\n" + bytes(64))
    with pytest.raises(FileFormatError, match=r"v7\.3 MAT-file .*save\(FILE, '-v7'\)"):
        io.read(path)
    path, _ = cwru_like(tmp_path / "cut.mat")
    path.write_bytes(path.read_bytes()[:3000])
    with pytest.raises(FileFormatError, match=r"MAT-file is damaged: the element at byte"):
        io.read(path, fs=12_000.0)
    empty = tmp_path / "empty.mat"
    sio.savemat(empty, {"fs": 1000.0})
    with pytest.raises(FileFormatError, match=r"holds no numeric vector"):
        io.read(empty)


def test_info_and_levels_on_a_mat_file(tmp_path, capsys):
    path, values = cwru_like(tmp_path / "97.mat")
    assert main(["info", str(path), "--fs", "12000", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["format"] == "mat" and doc["recordings"][0]["fs_hz"] == 12_000.0
    assert [c["name"] for c in doc["recordings"][0]["channels"]] == list(values)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["levels", str(path), "--fs", "12000", "--channel", "X097_DE_time",
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    x = values["X097_DE_time"][:, 0]
    # RMS of the stored values (with or without the mean: N(0,1) samples have a mean
    # near 0.006, which moves the RMS by 2e-5 relative)
    assert out["channels"][0]["rms"] == pytest.approx(np.std(x), rel=1e-4)


def _element_offsets(raw: bytes):
    """Top-level element offsets of an uncompressed little-endian v5 MAT-file."""
    out, p = [], 128
    while p < len(raw):
        out.append(p)
        p += 8 + int.from_bytes(raw[p + 4:p + 8], "little")
    return out


def test_sizes_scipy_would_trust_are_checked_first(tmp_path):
    # scipy's C reader trusts an array's declared dims and complex flag: a 1x1 scalar
    # whose dims say 44033x1, or whose flags say complex without an imaginary part,
    # made it read past the data (a segmentation fault, found by mutating files)
    path = tmp_path / "s.mat"
    sio.savemat(path, {"accel": np.arange(10.0), "fs": 10.0}, do_compression=False)
    raw = bytearray(path.read_bytes())
    fs_at = _element_offsets(bytes(raw))[1]
    dims = bytearray(raw)
    dims[fs_at + 8 + 16 + 8:fs_at + 8 + 16 + 12] = (44033).to_bytes(4, "little")
    path.write_bytes(bytes(dims))
    with pytest.raises(FileFormatError, match=r"damaged: a 44033x1 array holds 1 values"):
        io.read(path)
    # array flags 0xAC06: a double flagged complex (and global) with no imaginary part,
    # and another variable after it: scipy 1.17 dies of SIGSEGV on this one byte
    sio.savemat(path, {"accel": np.arange(10.0), "fs": 10.0, "s": "txt"})
    cplx = bytearray(path.read_bytes())
    cplx[_element_offsets(bytes(cplx))[1] + 17] = 0xAC
    path.write_bytes(bytes(cplx))
    with pytest.raises(FileFormatError, match=r"MAT-file is damaged: an element header"):
        io.read(path)


def test_a_level_4_header_that_claims_more_than_the_file_is_refused(tmp_path):
    path = tmp_path / "v4.mat"
    sio.savemat(path, {"accel": np.arange(100.0)}, format="4")
    raw = bytearray(path.read_bytes())
    raw[8:12] = (10**8).to_bytes(4, "little")  # ncols
    path.write_bytes(bytes(raw))
    with pytest.raises(FileFormatError, match=r"Level 4\) is damaged: a 1x100000000 matrix"):
        io.read(path, fs=10.0)


def test_mutated_mat_files_give_vibelab_errors_only(tmp_path):
    # 4 layouts x 100 random byte mutations (and cuts): every outcome is a Recording or
    # a VibelabError; no other exception, no crash of the process, no MemoryError
    import scipy.sparse

    from vibelab.errors import VibelabError

    sources = []
    for k, (kw, values) in enumerate((
            ({}, {"a": np.arange(200.0), "b": np.ones((200, 1)), "fs": 100.0,
                  "X1RPM": 1700.0, "s": "txt"}),
            ({"do_compression": True}, {"a": np.arange(200.0), "fs": 100.0}),
            ({"format": "4"}, {"a": np.arange(200.0), "fs": 100.0}),
            ({}, {"a": np.arange(50.0), "c": np.array([[1, "x"]], dtype=object),
                  "st": {"f": 1.0, "g": np.ones(3)}, "sp": scipy.sparse.eye(3).tocsc(),
                  "z": np.ones(4) * 1j}))):
        src = tmp_path / f"src{k}.mat"
        sio.savemat(src, values, **kw)
        sources.append(src.read_bytes())
    rng = np.random.default_rng(20)
    target = tmp_path / "mutated.mat"
    outcomes = {"ok": 0, "error": 0}
    for raw in sources:
        for _ in range(100):
            b = bytearray(raw)
            for _ in range(int(rng.integers(1, 6))):
                b[int(rng.integers(0, len(b)))] = int(rng.integers(0, 256))
            if rng.random() < 0.2:
                b = b[:int(rng.integers(0, len(b)))]
            target.write_bytes(bytes(b))
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    io.read_all(target, fs=100.0)
                outcomes["ok"] += 1
            except VibelabError:
                outcomes["error"] += 1
    assert outcomes["ok"] > 0 and outcomes["error"] > 0
