"""Fuzz the readers: seeded mutations of generated TDMS, LVM, CSV and .npz files.

Each mutated file goes through :func:`vibelab.io.read_all` and :func:`vibelab.io.describe`;
the only outcomes allowed are success (with or without warnings) and a
:class:`~vibelab.errors.VibelabError`. Anything else (a traceback, ``MemoryError``, a hang)
is a defect. The run is bounded: a fixed number of mutations from a fixed seed, in a
subprocess under an address-space limit (so a damaged length field that makes something
allocate GiBs fails here instead of swapping the machine) and a per-file alarm.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
# Mutations per base file (x 10 base files, each read with read_all and describe).
MUTATIONS = 60
SEED = 20141008
ADDRESS_SPACE = 4 << 30  # [byte] far above what a few-kB file needs; far below a GiB bug
ALARM_S = 20  # [s] per file; a reader that blocks or loops runs into it


def _base_files(folder: Path) -> list[Path]:
    import tdms_scenarios as S

    files = []
    for make in (S.fragmented, S.interleaved, S.daqmx_raw, S.timestamp_clock,
                 S.incremental_metadata, S.big_endian):
        sub = folder / make.__name__
        sub.mkdir()
        path = make(sub, 3)[0] if make is S.fragmented else make(sub)[0]
        files.append(path)
    lvm = folder / "base.lvm"
    lvm.write_text(
        "LabVIEW Measurement\t\nSeparator\tTab\nDecimal_Separator\t.\nX_Columns\tOne\n"
        "***End_of_Header***\t\n\nChannels\t2\nSamples\t8\t8\nY_Unit_Label\tV\tmm\n"
        "X0\t0\t0\nDelta_X\t0.001\t0.001\n***End_of_Header***\nX_Value\tA\tB\tComment\n"
        + "".join(f"{k / 1000!r}\t{k * 0.5!r}\t{-k}\t{'c' if k == 3 else ''}\n"
                  for k in range(8)))
    files.append(lvm)
    csv = folder / "base.csv"
    csv.write_text("# fs_hz: 100\ntime_s,motor [rad],accel [g]\n"
                   + "".join(f"{k / 100!r},{k * 0.1!r},{(-1) ** k * 0.5!r}\n" for k in range(12)))
    files.append(csv)
    # after the others, so their mutations (one seeded stream) stay what they were
    from vibelab import io
    from vibelab.recording import Recording

    rec = Recording(np.arange(24.0).reshape(12, 2), fs=100.0, channels=["a", "b"],
                    units=["V", "mm"], meta={"run_id": "fuzz"})
    files.append(io.write(rec, folder / "base.npz"))
    packed = folder / "packed.npz"
    np.savez_compressed(packed, data=rec.data, channels=["a", "b"], fs_hz=100.0)
    files.append(packed)
    return files


def _mutate(data: bytes, rng: np.random.Generator) -> bytes:
    """One random damage: flipped bits, overwritten bytes (0x00, 0xFF, huge integers,
    text), a cut, an inserted or repeated run, or a removed run."""
    b = bytearray(data)
    n = len(b)
    kind = int(rng.integers(8))
    at = int(rng.integers(max(1, n)))
    if kind == 0:  # bit flips
        for _ in range(int(rng.integers(1, 6))):
            i = int(rng.integers(n))
            b[i] ^= 1 << int(rng.integers(8))
    elif kind == 1:  # a length field gone huge (little- or big-endian)
        value = int(rng.choice([2**31 - 1, 2**32 - 1, 2**40, 2**63 - 1, 2**64 - 1]))
        width = int(rng.choice([4, 8]))
        order = "little" if rng.random() < 0.8 else "big"
        b[at:at + width] = (value % (1 << (8 * width))).to_bytes(width, order)
    elif kind == 2:  # zero-fill a region
        length = int(rng.integers(1, 64))
        b[at:at + length] = bytes(min(length, n - at))
    elif kind == 3:  # 0xFF-fill a region
        length = int(rng.integers(1, 32))
        b[at:at + length] = b"\xff" * min(length, n - at)
    elif kind == 4:  # cut
        b = b[:at]
    elif kind == 5:  # repeat a run
        length = int(rng.integers(1, 80))
        b[at:at] = b[at:at + length]
    elif kind == 6:  # remove a run
        del b[at:at + int(rng.integers(1, 40))]
    else:  # text that is not a number, a huge exponent, a NUL
        junk = rng.choice([b"1e400", b"nan", b"-inf", b"\x00", b"abc", b"\t\t", b"\xe9",
                           b"1e308", b",,,", b"\n\n"])
        b[at:at] = bytes(junk)
    return bytes(b)


def run_fuzz(folder: str, mutations: int, seed: int) -> list[dict]:
    """Mutate, read, and return the failures (not VibelabError, not success)."""
    import signal
    import traceback
    import warnings

    from vibelab import io
    from vibelab.errors import VibelabError

    def alarm(signum, frame):
        raise TimeoutError("the reader did not return within the alarm")

    signal.signal(signal.SIGALRM, alarm)
    out = Path(folder)
    rng = np.random.default_rng(seed)
    failures = []
    for base in _base_files(out):
        data = base.read_bytes()
        for k in range(mutations):
            path = base.with_name(f"m{k}_{base.name}")
            path.write_bytes(_mutate(data, rng))
            for call in (io.read_all, io.describe):
                signal.alarm(ALARM_S)
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        call(path)
                except VibelabError:
                    pass
                except BaseException as exc:  # noqa: BLE001  (what the test is about)
                    keep = out / f"fail_{len(failures)}_{base.name}"
                    keep.write_bytes(path.read_bytes())
                    failures.append({"base": base.name, "mutation": k, "call": call.__name__,
                                     "error": f"{type(exc).__name__}: {exc}"[:300],
                                     "file": str(keep),
                                     "trace": traceback.format_exc()[-1500:]})
                finally:
                    signal.alarm(0)
            path.unlink()
    return failures


def test_mutated_files_give_a_vibelab_error_or_a_result(tmp_path):
    """Under a 4 GiB address-space limit: a damaged length field that allocates GiBs
    shows as a MemoryError failure here rather than as a swapping machine."""
    code = textwrap.dedent(f"""
        import json, resource, sys
        resource.setrlimit(resource.RLIMIT_AS, ({ADDRESS_SPACE}, {ADDRESS_SPACE}))
        import test_fuzz_readers as F
        print(json.dumps(F.run_fuzz({str(tmp_path)!r}, {MUTATIONS}, {SEED})))
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), str(ROOT)])}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    failures = json.loads(proc.stdout.strip().splitlines()[-1])
    assert not failures, "\n\n".join(
        f"{f['base']} mutation {f['mutation']} ({f['call']}): {f['error']}\n{f['trace']}"
        for f in failures[:5])
