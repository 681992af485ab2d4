"""Adversarial runs, counted: mutated files through the readers and bad command lines.

Not a speed benchmark: it prints how many cases ended in each outcome, so a change that
lets a traceback, a MemoryError or a hang through shows as a count that is not zero.

* **Files**: ``--mutations N`` seeded mutations (bit flips, huge length fields, zero or
  0xFF fills, cuts, repeats, removals, junk text; ``tests/test_fuzz_readers.py``'s
  mutator) of the eight generated base files (six TDMS layouts, an LVM, a CSV), each
  read with :func:`vibelab.io.read_all` and :func:`vibelab.io.describe`, in a subprocess
  under a 4 GiB address-space limit with a 20 s alarm per call. Outcomes: ``ok`` (read,
  maybe with warnings), ``VibelabError`` (refused with a message), ``other`` (anything
  else: a defect).
* **Command lines**: ``--cli N`` seeded command lines built from every command, real and
  damaged paths (missing, a folder, a FIFO, ``/dev/zero``, a mutated file), out-of-range
  and malformed flag values, through :func:`vibelab.cli.main` in one process. Outcomes:
  the exit code, and whether stderr held at most one ``vibelab: error:`` line.

Run: ``python benchmarks/fuzz.py --mutations 5000 --cli 300`` (a few minutes).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import io as _io
import json
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
SEED = 20141008

FILE_FUZZ = textwrap.dedent("""
    import collections, json, resource, signal, sys, warnings
    from pathlib import Path
    import numpy as np
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
    import test_fuzz_readers as F
    from vibelab import io
    from vibelab.errors import VibelabError

    def alarm(signum, frame):
        raise TimeoutError("no answer within the alarm")

    signal.signal(signal.SIGALRM, alarm)
    folder, per_base, seed = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    rng = np.random.default_rng(seed)
    counts, examples = collections.Counter(), []
    for base in F._base_files(folder):
        data = base.read_bytes()
        for k in range(per_base):
            path = base.with_name(f"m{k}_{base.name}")
            path.write_bytes(F._mutate(data, rng))
            for call in (io.read_all, io.describe):
                signal.alarm(F.ALARM_S)
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        call(path)
                    counts["ok"] += 1
                except VibelabError:
                    counts["VibelabError"] += 1
                except BaseException as exc:
                    counts["other"] += 1
                    examples.append(f"{base.name} #{k} {call.__name__}: "
                                    f"{type(exc).__name__}: {exc}"[:200])
                finally:
                    signal.alarm(0)
            path.unlink()
    print(json.dumps({"counts": counts, "examples": examples[:10]}))
""")


def file_fuzz(mutations: int, seed: int) -> dict:
    """Counts per outcome of ``mutations`` mutated files (split over the 8 base files)."""
    per_base = max(1, round(mutations / 8))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), str(ROOT)])}
    with tempfile.TemporaryDirectory() as folder:
        proc = subprocess.run([sys.executable, "-c", FILE_FUZZ, folder, str(per_base),
                               str(seed)], capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        return {"counts": {"crashed": 1}, "examples": [proc.stderr[-2000:]]}
    doc = json.loads(proc.stdout.strip().splitlines()[-1])
    doc["files"] = per_base * 8
    return doc


def _cli_cases(folder: Path, n: int, rng: np.random.Generator) -> list[list[str]]:
    """``n`` command lines: a command, a path (good or damaged) and flags, some bad."""
    from vibelab import Recording
    from vibelab import io as vio

    t = np.arange(2000) / 1000.0
    good = folder / "run.tdms"
    vio.write(Recording(np.column_stack([np.sin(2 * np.pi * 50 * t), 3 * t]), 1000.0,
                        ["accel", "angle"], ["m/s^2", "rad"]), good)
    csv = folder / "run.csv"
    vio.write(Recording(np.column_stack([np.sin(2 * np.pi * 50 * t)]), 1000.0, ["accel"],
                        ["m/s^2"]), csv)
    broken = folder / "broken.tdms"
    broken.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 3])
    fifo = folder / "pipe"
    os.mkfifo(fifo)
    paths = [str(good), str(csv), str(broken), str(folder / "missing.tdms"), str(folder),
             str(fifo), "/dev/zero", str(ROOT / "data" / "rig.toml")]
    numbers = ["0", "-1", "1e400", "nan", "inf", "abc", "", "1.5", "1e-12", "99999999"]
    commands = {
        "info": ["--fs", "--json", "--rig", "--time-unit"],
        "velocity": ["--channel", "--cutoff", "--method", "--counts-per-rev", "--out", "--fs"],
        "spectrum": ["--channel", "--fmin", "--fmax", "--peaks", "--kind", "--scaling",
                     "--envelope", "--plot", "--unit"],
        "levels": ["--channel", "--band", "--unit", "--plot", "--json"],
        "modes": ["--channel", "--threshold-db", "--plot", "--group", "--json"],
        "critical-speed": ["--rig", "--modes", "--safety-factor", "--dn"],
        "identify-run": ["--experiment", "--system", "--param", "--channel", "--rig"],
        "simulate": ["--param", "--seed", "--system", "--out", "--max-samples"],
        "report": ["--html", "--pdf"],
        "identify": ["--out", "--jobs", "--scheduler", "--rig"],
    }
    values = {"--channel": ["accel", "angle", "nope", ""], "--method": ["central", "x"],
              "--kind": ["amplitude", "psd", "x"], "--scaling": ["peak", "rms", "x"],
              "--unit": ["g", "m/s^2", "furlong"], "--time-unit": ["ms", "x"],
              "--system": ["motor", "drive", "x"], "--experiment": ["max_velocity", "x"],
              "--group": ["Analog", "x"], "--envelope": ["100:400", "400:100", "x"],
              "--band": ["10:100", "100:10", "x:y"], "--cutoff": ["auto", "none", "-3"],
              "--param": ["duration_s=1e9", "x=1", "velocity_rad_s=nan", "=", "a"],
              "--scheduler": ["inproc://x", "tcp://127.0.0.1:1", "ucx://h:1"],
              "--rig": [str(ROOT / "data" / "rig.toml"), str(good), str(folder / "no.toml")],
              "--out": [str(folder / "o.tdms"), str(folder / "o.txt"), "/proc/vl/x",
                        str(good)],
              "--plot": [str(folder / "p.png"), str(folder / "p.xyz")],
              "--html": [str(folder / "r.html")], "--pdf": [str(folder / "r.pdf")]}
    flags_only = {"--json"}
    cases = []
    names = list(commands)
    for _ in range(n):
        cmd = names[int(rng.integers(len(names)))]
        argv = [cmd]
        if cmd == "simulate":
            argv.append(str(rng.choice(["daq_validation", "single_step", "x", "campaign"])))
        elif cmd != "critical-speed":
            argv.append(paths[int(rng.integers(len(paths)))])
        for flag in rng.choice(commands[cmd], size=min(len(commands[cmd]), int(rng.integers(0, 4))),
                               replace=False):
            argv.append(str(flag))
            if flag in flags_only:
                continue
            pool = values.get(str(flag), numbers)
            argv.append(str(pool[int(rng.integers(len(pool)))]))
        cases.append(argv)
    return cases


def cli_fuzz(n: int, seed: int) -> dict:
    """Exit codes and one-line-error counts of ``n`` command lines run in this process."""
    import warnings

    from vibelab.cli import main

    counts, examples = collections.Counter(), []
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for argv in _cli_cases(folder, n, rng):
            out, err = _io.StringIO(), _io.StringIO()
            try:
                with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                        warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    code = main(argv)
            except SystemExit as exc:  # argparse's --help or usage error
                code = exc.code if isinstance(exc.code, int) else 2
            except BaseException as exc:  # noqa: BLE001  (what the fuzz counts)
                code = f"raised {type(exc).__name__}"
                examples.append(f"{argv}: {type(exc).__name__}: {exc}"[:200])
            errors = [ln for ln in err.getvalue().splitlines()
                      if ln.startswith("vibelab: error:")]
            counts[f"exit {code}"] += 1
            if code == 2:
                counts["exit 2 with one error line" if len(errors) == 1
                       else "exit 2 without exactly one error line"] += 1
            if code == 1 or isinstance(code, str):
                examples.append(f"{argv}: {err.getvalue()[-300:]}")
    return {"counts": counts, "examples": examples[:10], "cases": n}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mutations", type=int, default=5000)
    parser.add_argument("--cli", type=int, default=300)
    parser.add_argument("--seed", type=int, default=SEED)
    args = parser.parse_args(argv)
    files = file_fuzz(args.mutations, args.seed)
    print(f"files: {files.get('files')} mutated files x 2 calls: "
          + ", ".join(f"{k} {v}" for k, v in sorted(files["counts"].items())))
    for ex in files["examples"]:
        print("   ", ex)
    cli = cli_fuzz(args.cli, args.seed)
    print(f"command lines: {cli['cases']}: "
          + ", ".join(f"{k} {v}" for k, v in sorted(cli["counts"].items())))
    for ex in cli["examples"]:
        print("   ", ex)
    bad = files["counts"].get("other", 0) + files["counts"].get("crashed", 0) + sum(
        v for k, v in cli["counts"].items() if k in ("exit 1",) or "raised" in k
        or "without" in k)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
