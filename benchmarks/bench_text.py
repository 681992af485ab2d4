"""Benchmark: reading CSV and LabVIEW LVM text with vibelab against pandas.read_csv.

Writes a four-channel vibelab CSV (``vibelab.io.write``, shortest round-trip values) and a
LabVIEW LVM (tab separated, 6 decimals, one X column) of ``--rows`` rows under ``--dir``,
then times, each in a fresh subprocess, with the peak resident memory above the
process's baseline after imports (``VmHWM`` minus ``VmRSS`` from /proc/self/status):

* ``pandas csv``   -- ``pandas.read_csv(path, comment="#")`` (the baseline: it does not
                      check the clock, units or anything else);
* ``vibelab csv``  -- ``vibelab.io.read(path)`` of the same CSV;
* ``pandas lvm``   -- ``pandas.read_csv(path, sep="\\t", skiprows=<header lines>)``;
* ``vibelab lvm``  -- ``vibelab.io.read(path)`` of the LVM.

It prints each time, its ratio to the pandas time for the same file, and the peak
memory as a multiple of the float64 data returned. The files are deleted at the end.

Usage::

    .venv/bin/python benchmarks/bench_text.py --rows 500000
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

N_CHANNELS = 4

_CHILD = r"""
import json, sys, time
import numpy as np, pandas as pd
from vibelab import io
def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024
    return 0
case, path, skip = sys.argv[1], sys.argv[2], int(sys.argv[3])
base = status("VmRSS")
t = time.perf_counter()
if case == "pandas csv":
    n = pd.read_csv(path, comment="#").to_numpy().nbytes
elif case == "pandas lvm":
    n = pd.read_csv(path, sep="\t", skiprows=skip).to_numpy().nbytes
else:
    n = io.read(path).data.nbytes
dt = time.perf_counter() - t
print(json.dumps({"s": dt, "peak": status("VmHWM") - base, "bytes": n}))
"""


def _write_files(folder: Path, rows: int) -> tuple[Path, Path, int]:
    import numpy as np

    from vibelab import io
    from vibelab.recording import Recording

    rng = np.random.default_rng(0)
    data = rng.standard_normal((rows, N_CHANNELS))
    rec = Recording(data, fs=1000.0, channels=[f"c{i}" for i in range(N_CHANNELS)],
                    units=["V"] * N_CHANNELS)
    csv = io.write(rec, folder / "bench.csv")
    lvm = folder / "bench.lvm"
    head = ["LabVIEW Measurement\t", "Writer_Version\t2", "Separator\tTab",
            "Decimal_Separator\t.", "X_Columns\tOne", "***End_of_Header***\t", "",
            "Channels\t4\t\t\t\t", "Samples" + f"\t{rows}" * N_CHANNELS,
            "Y_Unit_Label" + "\tVolts" * N_CHANNELS, "X0" + "\t0.0000000000000000E+0" * 4,
            "Delta_X" + "\t1.000000E-3" * N_CHANNELS, "***End_of_Header***\t\t\t\t\t"]
    heading = "X_Value\t" + "\t".join(rec.channels) + "\tComment"
    with open(lvm, "w", newline="") as fh:
        fh.write("\r\n".join(head + [heading]) + "\r\n")
        for a in range(0, rows, 1 << 16):
            block = np.column_stack([np.arange(a, min(rows, a + (1 << 16))) * 1e-3,
                                     data[a:a + (1 << 16)]])
            fh.write("".join("\t".join(f"{v:.6f}" for v in r) + "\r\n" for r in block))
    return csv, lvm, len(head)


def _run(case: str, path: Path, skip: int) -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD, case, str(path), str(skip)],
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=500_000)
    ap.add_argument("--dir", default="/tmp")
    args = ap.parse_args()
    folder = Path(args.dir)
    t = time.perf_counter()
    csv, lvm, skip = _write_files(folder, args.rows)
    print(f"wrote {csv.stat().st_size / 1e6:.0f} MB CSV and {lvm.stat().st_size / 1e6:.0f} MB "
          f"LVM ({args.rows} rows x {N_CHANNELS} channels) in {time.perf_counter() - t:.1f} s")
    try:
        for fmt, path in (("csv", csv), ("lvm", lvm)):
            base = _run(f"pandas {fmt}", path, skip)
            mine = _run(f"vibelab {fmt}", path, skip)
            data = args.rows * N_CHANNELS * 8
            for name, r in ((f"pandas {fmt}", base), (f"vibelab {fmt}", mine)):
                print(f"{name:13s} {r['s']:7.2f} s  {r['s'] / base['s']:5.2f}x pandas  "
                      f"peak {r['peak'] / data:5.1f}x the data")
    finally:
        csv.unlink(missing_ok=True)
        lvm.unlink(missing_ok=True)


if __name__ == "__main__":
    main()
