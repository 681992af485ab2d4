"""`vibelab identify` on a 200-run campaign: parallel speed-up, cached rerun, memory, Dask.

Run: ``.venv/bin/python benchmarks/bench_pipeline.py [--runs 200]``. Builds a campaign of
``--runs`` runs from symbolic links to the example campaign's files (cycling through them,
each link a run of its own in a generated runs.toml), then times, each in a fresh process:

1. ``--jobs 1`` (analysis in the command's process), cold cache;
2. ``--jobs 2`` (process pool), cold cache: the speed-up over 1 (target >= 1.7x);
3. the same command again: every run from the cache (target >= 20x faster than 2);
4. ``--scheduler local --jobs 2`` (Dask LocalCluster), cold cache, against 2;
5. a one-run campaign and one with each of the example's runs once: the peak resident
   memory of any one process of the 200-run commands must stay at that of the campaign
   with each run once (the largest run's working set plus the libraries): it does not
   grow with the number of runs, as runs are read one at a time per worker and only
   their small result dicts are kept.

The baseline of the speed-up is measured in the same run: two processes of pure Python
CPU work against one, before and after the two timed commands; no tool can gain more.
CPU seconds (the command and its children) are printed beside the wall time: on a
machine whose cores are busy with other work, ``CPU / wall`` shows how much of the two
cores the command actually got, which bounds the speed-up it can show.

Peak memory is ``ru_maxrss`` of the command's process and of its largest child
(``RUSAGE_CHILDREN``), measured by a wrapper process around each command.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CAMPAIGN = REPO / "data" / "example-campaign"

_WRAPPER = """
import json, resource, sys, time
from vibelab.cli import main
t = time.perf_counter()
code = main(sys.argv[1:])
wall = time.perf_counter() - t
ru = [resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
print(json.dumps({"code": code, "wall_s": wall,
    "cpu_s": sum(r.ru_utime + r.ru_stime for r in ru),
    "self_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    "child_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}))
"""


def _burn(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i
    return s


def machine_speedup(n: int = 10_000_000) -> float:
    """What two processes gain over one on pure CPU work here, now: the baseline.

    On an idle two-core machine this is ~2; on one whose cores are taken by other work
    (or a sandbox that grants one core's worth) it is ~1, and so is any parallel tool's.
    """
    from concurrent.futures import ProcessPoolExecutor

    t = time.perf_counter()
    _burn(n)
    _burn(n)
    serial = time.perf_counter() - t
    with ProcessPoolExecutor(2) as pool:
        pool.submit(_burn, 1).result()  # start the workers outside the timing
        t = time.perf_counter()
        list(pool.map(_burn, [n, n]))
        parallel = time.perf_counter() - t
    return serial / parallel


def _toml(v) -> str:
    return json.dumps(v) if not isinstance(v, bool) else ("true" if v else "false")


def build_campaign(folder: Path, n: int) -> Path:
    """``n`` runs: links to the example campaign's files, cycling, with a runs.toml."""
    sys.path.insert(0, str(REPO))
    import vibelab.io as vio

    source = list(vio.load_runs(CAMPAIGN))
    folder.mkdir(parents=True)
    os.symlink(CAMPAIGN / "rig.toml", folder / "rig.toml")
    lines = ['rig = "rig.toml"', ""]
    for i in range(n):
        spec = source[i % len(source)]
        name = f"run{i:03d}_{spec.file}"
        os.symlink(Path(spec.path).resolve(), folder / name)
        lines += ["[[runs]]", f"file = {_toml(name)}", f"experiment = {_toml(spec.experiment)}",
                  f"system = {_toml(spec.system)}", "[runs.params]"]
        lines += [f"{k} = {_toml(v)}" for k, v in spec.params.items()]
        lines.append("")
    (folder / "runs.toml").write_text("\n".join(lines), encoding="utf-8")
    return folder


def vio_runs():
    sys.path.insert(0, str(REPO))
    import vibelab.io as vio

    return vio.load_runs(CAMPAIGN)


def identify(camp: Path, out: Path, *opts: str) -> dict:
    """One `vibelab identify` in a fresh process; its wall time, exit code, peak memory."""
    # the campaign's runs are links to the example campaign's files: outside its folder
    cmd = [sys.executable, "-c", _WRAPPER, "identify", str(camp), "--out", str(out),
           "--allow-outside", *opts]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    lines = proc.stdout.strip().splitlines()
    if not lines or not lines[-1].startswith("{"):
        raise SystemExit(f"identify failed:\n{proc.stdout}\n{proc.stderr[-3000:]}")
    res = json.loads(lines[-1])
    res["summary"] = next((ln for ln in lines if ln.startswith("identify:")), "")
    return res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="runs in the campaign (200)")
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask LocalCluster")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        camp = build_campaign(tmp / "camp", args.runs)
        one = build_campaign(tmp / "one", 1)
        distinct = build_campaign(tmp / "distinct", len(list(vio_runs())))
        print(f"campaign: {args.runs} runs (links to data/example-campaign's "
              f"{len(list(CAMPAIGN.glob('*.tdms')))} files); {os.cpu_count()} cores; "
              f"load average {os.getloadavg()[0]:.1f}", flush=True)

        def step(name, *a):
            r = identify(*a)
            print(f"{name:>18}: {r['wall_s']:7.2f} s wall, {r['cpu_s']:7.2f} s CPU  exit "
                  f"{r['code']}  peak {max(r['self_mb'], r['child_mb']):5.0f} MB  | "
                  f"{r['summary']}", flush=True)
            return r

        r1 = step("one-run campaign", one, tmp / "out-one", "--jobs", "1")  # warms numba
        every = step("each run once", distinct, tmp / "out-e", "--jobs", "1")
        base_before = machine_speedup()
        serial = step("--jobs 1", camp, tmp / "out-1", "--jobs", "1")
        pool = step("--jobs 2", camp, tmp / "out-2", "--jobs", "2")
        base_after = machine_speedup()
        cached = step("cached rerun", camp, tmp / "out-2", "--jobs", "2")
        dask = None if args.no_dask else step("--scheduler local", camp, tmp / "out-d",
                                              "--jobs", "2", "--scheduler", "local")
    print(f"speed-up --jobs 2 over --jobs 1: {serial['wall_s'] / pool['wall_s']:.2f}x "
          "(target >= 1.7x); baseline: 2 processes of pure CPU work gain "
          f"{base_before:.2f}x before and {base_after:.2f}x after on this machine")
    print(f"cached rerun vs first --jobs 2 run: {pool['wall_s'] / cached['wall_s']:.1f}x "
          "faster (target >= 20x)")
    if dask is not None:
        print(f"Dask LocalCluster (2 workers) vs process pool (2): "
              f"{dask['wall_s'] / pool['wall_s']:.2f}x the time")
    print(f"CPU share: --jobs 1 had {serial['cpu_s'] / serial['wall_s']:.2f} cores, --jobs 2 "
          f"{pool['cpu_s'] / pool['wall_s']:.2f} (of 2 asked for; less means a busy machine)")
    base = max(r1["self_mb"], r1["child_mb"])
    each = max(every["self_mb"], every["child_mb"])
    for name, r in (("--jobs 1", serial), ("--jobs 2", pool)):
        peak = max(r["self_mb"], r["child_mb"])
        print(f"peak memory {name}, {args.runs} runs: {peak:.0f} MB per process = "
              f"{peak / each:.2f}x that of the campaign with each run once ({each:.0f} MB), "
              f"{peak / base:.2f}x that of a one-run campaign ({base:.0f} MB)")


if __name__ == "__main__":
    main()
