"""Every numba kernel compiles once per machine, not once per process.

Three fresh interpreters share one empty numba cache folder (``NUMBA_CACHE_DIR``). The
first compiles and writes the kernels; the second and third must load every kernel
from the cache (numba's ``dispatcher.stats``: a cache hit and no miss) and leave the
folder as it was (same files, same sizes). A kernel keyed on something that changes
between processes -- a closure, whose pickled form carries a per-process id -- fails
both: it misses in every process and adds a cache file each time.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Run each kernel once (the filter kernels on a short signal, the drive integrator on
# a 10 ms ramp) and print {kernel name: [cache hits, cache misses]}.
SCRIPT = r"""
import json
import numpy as np
from vibelab import _kernels, signal
from vibelab.drive import DriveParams, StepSchedule, simulate
from vibelab.drive import _kernel as K
from vibelab.io.manifests import thesis_rig

x = np.random.default_rng(0).standard_normal(1000)
signal.butter_filter(x, 1000.0, 50.0)
signal.differentiate(x.copy(), 1000.0, overwrite_x=True)
p = DriveParams.from_rig(thesis_rig(), system="motor")
sched = StepSchedule.linear_ramp(10.0, 20.0, 0.01, p.microstep_angle_rad)
simulate(p, sched, sched.times[-1])
kernels = {k.py_func.__name__: k for k in _kernels.KERNELS}
kernels["drive.run"] = K.run
print(json.dumps({name: [sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values())]
                  for name, k in kernels.items()}))
"""


def _run(cache_dir: Path) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir),
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _listing(cache_dir: Path) -> dict:
    return {str(p.relative_to(cache_dir)): p.stat().st_size
            for p in cache_dir.rglob("*") if p.is_file()}


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="numba JIT disabled")
def test_second_process_loads_every_kernel_from_the_cache(tmp_path):
    first = _run(tmp_path)
    assert set(first) == {"filtfilt_cols", "central_cols", "drive.run"}
    files = _listing(tmp_path)
    assert files, "the first process wrote no cache files"
    for _ in range(2):
        stats = _run(tmp_path)
        for name, (hits, misses) in stats.items():
            assert (hits, misses) == (1, 0), f"{name}: {hits} cache hits, {misses} misses"
        assert _listing(tmp_path) == files  # no new index or object file, none rewritten
