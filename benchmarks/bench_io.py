"""Benchmark: reading big TDMS files with vibelab against nptdms's defaults.

Writes a four-channel float64 TDMS file of ``--size-gb`` GB (one segment) and the same
data in ``--segments`` segments under ``--dir`` (default /tmp), then times, each in a
fresh subprocess on a warm page cache, with the peak resident memory above the
process's baseline (``VmHWM`` minus the RSS after imports, both from /proc/self/status):

* ``nptdms read``      -- ``TdmsFile.read(path)`` then ``channel[:]`` for each channel
                          (the baseline);
* ``nptdms chunks``    -- ``TdmsFile.open`` + ``data_chunks()`` into a preallocated array;
* ``raw bytes``        -- the whole file read with ``readinto`` into a page-aligned
                          numpy buffer (the upper bound). Not ``np.fromfile``: its
                          destination starts 16 bytes past a page boundary, and the
                          kernel's copy into it runs about 3x slower (4K aliasing
                          between source and destination), which made the "upper
                          bound" slower than vibelab's read. Not an anonymous ``mmap``
                          either: page-aligned, but faulted in 4 KB pages, where
                          numpy's large arrays get transparent huge pages;
* ``vibelab read``     -- ``vibelab.io.read(path)``;
* ``vibelab rig``      -- ``vibelab.io.read(path, rig=...)`` with a rig converting two of
                          the channels (an accelerometer in V, an encoder): the reader
                          converts its own buffer, so the peak stays that of a read;
* ``vibelab subset``   -- ``vibelab.io.read(path, channels=["c1"])``;
* ``vibelab chunks``   -- ``vibelab.io.iter_chunks(path, ["c1"], 2**20)`` (sum of values);
* ``vibelab describe`` -- ``vibelab.io.describe(path)`` (what ``vibelab info`` does:
                          metadata only).

It prints the times, the speed-up of each against the baseline, and peak memory as a
multiple of the data returned; then ``vibelab read`` and ``raw bytes`` again, run
alternately ``--repeat`` times as whole processes (interpreter start and imports
included, the same for both), with the minimum wall time of each: paired runs on a
shared machine see the same load. The files are deleted at the end.

Usage::

    .venv/bin/python benchmarks/bench_io.py --size-gb 1.0 --segments 100
    .venv/bin/python benchmarks/bench_io.py --size-gb 0.05   # quick look
    .venv/bin/python benchmarks/bench_io.py --size-gb 0.2 --modes vibelab_read,vibelab_rig
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

N_CHANNELS = 4

# A rig for the ``vibelab_rig`` mode: two of the four channels converted to SI.
BENCH_RIG = """
[rig]
name = "bench"

[channels.accel_bearing_y]
source = "c0"
kind = "accelerometer"
sensitivity_v_per_g = 0.00977

[channels.motor_angle]
source = "c1"
kind = "encoder"
counts_per_rev = 2400
"""


def _status_bytes(key: str) -> int:
    """A memory figure of this process from /proc/self/status (VmRSS, VmHWM) [byte].

    VmHWM (the peak RSS of this process image) is used rather than ``ru_maxrss``,
    which Linux carries over from the parent across fork + exec.
    """
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    return 0


def child(mode: str, path: str) -> None:
    import numpy as np
    from nptdms import TdmsFile

    import vibelab.io as vio

    base = _status_bytes("VmRSS")
    t = time.perf_counter()
    returned = 0
    if mode == "nptdms_read":
        f = TdmsFile.read(path)
        arrays = [ch[:] for ch in f["G"].channels()]
        returned = sum(a.nbytes for a in arrays)
    elif mode == "nptdms_chunks":
        with TdmsFile.open(path) as f:
            chans = f["G"].channels()
            out = np.empty((len(chans[0]), len(chans)))
            for j, ch in enumerate(chans):
                for chunk in ch.data_chunks():
                    out[chunk.offset:chunk.offset + len(chunk), j] = chunk[:]
        returned = out.nbytes
    elif mode == "raw":
        size = os.path.getsize(path)
        # a numpy buffer (numpy asks for transparent huge pages on large allocations, as
        # vibelab's own arrays get) from its first page boundary on
        whole = np.empty(size + 4096, dtype=np.uint8)
        start = -whole.ctypes.data % 4096
        raw = whole[start : start + size]
        view = memoryview(raw)
        with open(path, "rb", buffering=0) as fh:
            got = 0
            while got < size:
                k = fh.readinto(view[got:])
                if not k:
                    break
                got += k
        returned = raw.nbytes
    elif mode == "vibelab_read":
        rec = vio.read(path)
        returned = rec.data.nbytes
    elif mode == "vibelab_rig":
        from vibelab.io.manifests import parse_rig

        rig = parse_rig(BENCH_RIG)
        t = time.perf_counter()  # the rig's parse is not the read
        rec = vio.read(path, rig=rig)
        assert rec.channels[:2] == ("accel_bearing_y", "motor_angle")
        returned = rec.data.nbytes
    elif mode == "vibelab_subset":
        rec = vio.read(path, channels=["c1"])
        returned = rec.data.nbytes
    elif mode == "vibelab_describe":
        summary = vio.describe(path)
        returned = 0
        assert summary.recordings[0].samples > 0
    elif mode == "vibelab_chunks":
        total = 0.0
        for piece in vio.iter_chunks(path, ["c1"], 1 << 20):
            total += float(piece.data.sum())
            returned = max(returned, piece.data.nbytes)
    else:
        raise SystemExit(f"unknown mode {mode}")
    elapsed = time.perf_counter() - t
    peak = _status_bytes("VmHWM") - base
    print(json.dumps({"mode": mode, "seconds": elapsed, "peak_bytes": peak,
                      "returned_bytes": returned}))


def _run(mode: str, path: Path, repeat: int) -> dict:
    best = None
    for _ in range(repeat):
        out = subprocess.run([sys.executable, __file__, "--child", mode, str(path)],
                             check=True, capture_output=True, text=True)
        res = json.loads(out.stdout.strip().splitlines()[-1])
        if best is None or res["seconds"] < best["seconds"]:
            best = res
    return best


def _paired(path: Path, repeat: int) -> dict:
    """Minimum whole-process wall time [s] of vibelab read and the raw read, run alternately."""
    walls = {"vibelab_read": [], "raw": []}
    for _ in range(repeat):
        for mode in walls:
            t = time.perf_counter()
            subprocess.run([sys.executable, __file__, "--child", mode, str(path)], check=True,
                           capture_output=True, text=True)
            walls[mode].append(time.perf_counter() - t)
    return {m: min(w) for m, w in walls.items()}


def _write(path: Path, n: int, segments: int) -> None:
    import numpy as np
    from nptdms import ChannelObject, TdmsWriter

    per = -(-n // segments)
    rng = np.random.default_rng(0)
    with TdmsWriter(path) as w:
        for s in range(segments):
            a, b = s * per, min(n, (s + 1) * per)
            if a >= b:
                break
            objs = []
            for c in range(N_CHANNELS):
                props = {"wf_increment": 1e-5, "unit_string": "V"} if s == 0 else None
                objs.append(ChannelObject("G", f"c{c}", rng.standard_normal(b - a), props))
            w.write_segment(objs)


def _warm(path: Path) -> None:
    with open(path, "rb") as fh:
        while fh.read(1 << 24):
            pass


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--size-gb", type=float, default=1.0)
    p.add_argument("--segments", type=int, default=100)
    p.add_argument("--dir", default="/tmp")
    p.add_argument("--repeat", type=int, default=2, help="runs per measurement (best kept)")
    p.add_argument("--modes", default=None,
                   help="comma-separated modes to run (default all; the paired whole-process "
                        "runs need vibelab_read and raw)")
    p.add_argument("--child", nargs=2, metavar=("MODE", "PATH"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        child(*args.child)
        return 0
    n = int(args.size_gb * 1e9 / (8 * N_CHANNELS))
    files = {
        "1 segment": Path(args.dir) / "vibelab_bench_contiguous.tdms",
        f"{args.segments} segments": Path(args.dir) / "vibelab_bench_fragmented.tdms",
    }
    try:
        _write(files["1 segment"], n, 1)
        _write(files[f"{args.segments} segments"], n, args.segments)
        modes = ["nptdms_read", "nptdms_chunks", "raw", "vibelab_read", "vibelab_rig",
                 "vibelab_subset", "vibelab_chunks", "vibelab_describe"]
        if args.modes:
            modes = [m for m in modes if m in args.modes.split(",")]
        for label, path in files.items():
            _warm(path)
            size = os.path.getsize(path)
            print(f"\n{label}: {path} ({size / 1e9:.3f} GB, {N_CHANNELS} x {n} float64)")
            results = {m: _run(m, path, args.repeat) for m in modes}
            base = results["nptdms_read"]["seconds"] if "nptdms_read" in results else None
            print(f"  {'mode':<16}{'time [s]':>10}{'speed-up':>10}{'peak [MB]':>11}"
                  f"{'returned [MB]':>15}{'peak/returned':>15}")
            for m, r in results.items():
                ratio = r["peak_bytes"] / r["returned_bytes"] if r["returned_bytes"] else 0
                speed = f"{base / r['seconds']:>10.2f}" if base else f"{'-':>10}"
                print(f"  {m:<16}{r['seconds']:>10.3f}{speed}"
                      f"{r['peak_bytes'] / 1e6:>11.1f}{r['returned_bytes'] / 1e6:>15.1f}"
                      f"{ratio:>15.3f}")
            if not {"nptdms_read", "vibelab_read", "raw"} <= set(results):
                continue
            v = results["vibelab_read"]["seconds"]
            raw = results["raw"]["seconds"]
            print(f"  vibelab read: {base / v:.2f}x the nptdms default, "
                  f"{raw / v:.2f} of the raw-read speed (in-process times)")
            pair = _paired(path, max(args.repeat, 3))
            print(f"  paired whole processes, minimum of {max(args.repeat, 3)}: vibelab read "
                  f"{pair['vibelab_read']:.3f} s, raw read {pair['raw']:.3f} s, ratio "
                  f"{pair['vibelab_read'] / pair['raw']:.2f}")
    finally:
        for path in files.values():
            path.unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
