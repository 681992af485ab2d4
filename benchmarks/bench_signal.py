"""Benchmark: filter + differentiate + Welch PSD of one long channel, vibelab vs bare scipy/numpy.

The baseline is the bare calls, ``scipy.signal.sosfiltfilt`` -> ``numpy.gradient`` ->
``scipy.signal.welch``. vibelab runs ``butter_filter`` -> ``differentiate(overwrite_x=True)``
-> ``welch_psd`` on the same data in the same run. Each pipeline runs in its own fresh
process, so its peak memory (``VmHWM`` from ``/proc/self/status``, minus the resident size
before the input is made) can be read cleanly; the input counts as 1x.

Usage::

    .venv/bin/python benchmarks/bench_signal.py            # 1e8 samples (~800 MB per copy)
    .venv/bin/python benchmarks/bench_signal.py --n 1e7    # smaller

It prints one line per pipeline and the ratios vibelab / baseline (time, peak memory),
and checks both give the same PSD. Targets: time <= 1.2x, memory <= 3x input.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time


def _status(key: str) -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    raise RuntimeError(f"{key} not in /proc/self/status")


def child(which: str, n: int, fs: float, cutoff: float, nperseg: int, seed: int) -> dict:
    import numpy as np
    from scipy import signal as ss

    from vibelab import signal as vs
    from vibelab import spectral as sp

    sos = vs.butter_sos(fs, cutoff, order=4)
    # warm up (numba loads its cached kernels, scipy its modules) outside the timing
    small = np.random.default_rng(0).standard_normal(10_000)
    if which == "vibelab":
        vs.differentiate(vs.butter_filter(small, fs, cutoff), fs, overwrite_x=True)
        sp.welch_psd(small, fs, nperseg=1024)
    else:
        ss.welch(np.gradient(ss.sosfiltfilt(sos, small), 1 / fs), fs, nperseg=1024)
    base = _status("VmRSS")
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=np.float64)
    t *= 2 * np.pi * 37.0 / fs
    x = np.sin(t)
    del t
    x += rng.standard_normal(n)  # a tone in noise, float64, n samples
    times = {}
    t0 = time.perf_counter()
    if which == "vibelab":
        y = vs.butter_filter(x, fs, cutoff)
        t1 = time.perf_counter()
        vs.differentiate(y, fs, overwrite_x=True)
        t2 = time.perf_counter()
        psd = sp.welch_psd(y, fs, nperseg=nperseg).values
    else:
        y = ss.sosfiltfilt(sos, x)
        t1 = time.perf_counter()
        v = np.gradient(y, 1.0 / fs)
        del y
        t2 = time.perf_counter()
        psd = ss.welch(v, fs, nperseg=nperseg)[1]
    t3 = time.perf_counter()
    times = {"filter_s": t1 - t0, "differentiate_s": t2 - t1, "psd_s": t3 - t2,
             "total_s": t3 - t0}
    peak = _status("VmHWM") - base
    return {"which": which, **times, "peak_bytes": peak, "input_bytes": x.nbytes,
            "psd": psd.tolist()}


def run(which, args) -> dict:
    cmd = [sys.executable, __file__, "--child", which, "--n", str(args.n), "--fs", str(args.fs),
           "--cutoff", str(args.cutoff), "--nperseg", str(args.nperseg)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=float, default=1e8, help="samples (default 1e8)")
    p.add_argument("--fs", type=float, default=10_000.0, help="sample rate [Hz]")
    p.add_argument("--cutoff", type=float, default=100.0, help="low-pass cutoff [Hz]")
    p.add_argument("--nperseg", type=int, default=4096, help="Welch segment")
    p.add_argument("--child", choices=("vibelab", "baseline"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    args.n = int(args.n)
    if args.child:
        print(json.dumps(child(args.child, args.n, args.fs, args.cutoff, args.nperseg, 1)))
        return 0
    import numpy as np

    res = {w: run(w, args) for w in ("baseline", "vibelab")}
    gb = 1024**3
    print(f"n = {args.n:.3g} samples ({res['baseline']['input_bytes'] / gb:.2f} GiB input), "
          f"fs = {args.fs:g} Hz, cutoff {args.cutoff:g} Hz, nperseg {args.nperseg}")
    for w, r in res.items():
        print(f"{w:9s} filter {r['filter_s']:7.2f} s  differentiate {r['differentiate_s']:6.2f} s"
              f"  psd {r['psd_s']:6.2f} s  total {r['total_s']:7.2f} s  peak memory "
              f"{r['peak_bytes'] / gb:6.2f} GiB = {r['peak_bytes'] / r['input_bytes']:.2f} x input")
    b, v = res["baseline"], res["vibelab"]
    diff = np.max(np.abs(np.array(v["psd"]) - np.array(b["psd"])) / np.max(b["psd"]))
    print(f"ratio vibelab/baseline: time {v['total_s'] / b['total_s']:.2f} (target <= 1.2), "
          f"filter {v['filter_s'] / b['filter_s']:.2f}, differentiate "
          f"{v['differentiate_s'] / b['differentiate_s']:.2f}, psd {v['psd_s'] / b['psd_s']:.2f}; "
          f"peak memory {v['peak_bytes'] / b['peak_bytes']:.2f} of baseline, "
          f"{v['peak_bytes'] / v['input_bytes']:.2f} x input (target <= 3)")
    print(f"PSD agreement: max |difference| / max = {diff:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
