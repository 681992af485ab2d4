"""`vibelab identify` against an adversarial user: edited caches, killed jobs, FIFOs,
stale outputs, bad output folders and schedulers, run paths that leave the campaign.

The analyser, summariser and PPF writer are the stand-ins of test_pipeline.py (they read
the runs, so results come from the data), except that the summariser here puts the
largest ``ramp_rate_rad_s2`` of the max_velocity runs into the PPF configuration: the path
a value of a cache entry takes into the firmware header, which is what an edited entry
must not reach. Everything that could hang runs under a time bound.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from test_pipeline import _cli_doubles, _subset, fake_analyse, fake_write_ppf

import vibelab.io as vio
from vibelab import pipeline
from vibelab.cli import main
from vibelab.errors import ConfigError, ParameterError, VibelabError
from vibelab.io.safe_read import NotRegularFile, read_regular

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


class PpfSummary:
    """A summary whose PPF limit is the largest ramp rate of the system's max_velocity runs."""

    def __init__(self, system, dicts, with_ppf=True, figures=("runs",)):
        self.system, self.dicts, self.names = system, dicts, figures
        rates = [d["result"]["param"] for d in dicts if d["experiment"] == "max_velocity"]
        self.ppf = ({"system": system, "omega_max_rad_s": max(rates)}
                    if rates and with_ppf else None)

    def to_dict(self):
        return {"stall_velocity_rad_s": float(len(self.dicts)),
                "practical_max_velocity_rad_s": None, "max_jump_curve": [],
                "acceleration_rad_s2": None, "dead_zone": None, "avoid_bands_rad_s": [],
                "best_controller": None}

    def figures(self):
        from matplotlib.figure import Figure

        out = {}
        for name in self.names:
            fig = Figure(figsize=(3, 2))
            fig.add_subplot().bar([0], [len(self.dicts)])
            out[name] = fig
        return out


def ppf_summarise(system, run_dicts, *, rig=None):
    return PpfSummary(system, run_dicts)


def no_ppf_summarise(system, run_dicts, *, rig=None):
    return PpfSummary(system, run_dicts, with_ppf=False, figures=())


DOUBLES = {"analyse": fake_analyse, "summarise": ppf_summarise, "write_ppf": fake_write_ppf}


def _mv_campaign(dst: Path) -> Path:
    """Two max_velocity runs and one single_step run of the motor."""
    return _subset(dst, {"max_velocity": 2, "single_step": 1})


def _identify(camp, out, **kw):
    """identify_campaign with the stand-ins, returning (result, CacheWarnings)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = pipeline.identify_campaign(camp, out, jobs=1, **{**DOUBLES, **kw})
    return res, [w for w in caught if issubclass(w.category, pipeline.CacheWarning)]


def _bounded(fn, timeout_s=60.0):
    """Run ``fn`` in a thread; fail (instead of hanging the suite) if it takes longer."""
    box = {}

    def target():
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 - re-raised below
            box["error"] = exc

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(timeout_s)
    assert not t.is_alive(), f"did not finish within {timeout_s} s (it hangs)"
    if "error" in box:
        raise box["error"]
    return box["value"]


def _run_entries(out: Path) -> list[Path]:
    return sorted(p for p in (out / ".cache").glob("*.json")
                  if not p.name.startswith("summary-"))


def _entry_of(out: Path, camp: Path, spec) -> Path:
    """The cache entry of one run (its key computed as the pipeline does)."""
    rig = vio.load_rig(camp / "rig.toml")
    key = pipeline.cache_key(pipeline._sha256_file(Path(spec.path))[0], spec.experiment,
                             spec.system, spec.params, pipeline._rig_fingerprint(rig),
                             pipeline._callable_name(fake_analyse), file_name=spec.file)
    path = out / ".cache" / f"{key}.json"
    assert path.is_file()
    return path


def _resign(out: Path, path: Path, doc: dict) -> None:
    """Sign ``doc`` with this installation's key, as vibelab would (for structure tests)."""
    cache = pipeline._Cache(out)
    cache.write(path.name, doc)


# --------------------------------------------------------------------------- item 2: HMAC
@pytest.fixture(scope="module")
def camp(tmp_path_factory):
    return _mv_campaign(tmp_path_factory.mktemp("adv") / "camp")


def test_edited_cache_entries_do_not_reach_the_ppf_header(camp, tmp_path):
    """The issue's attack: a result edited in the max_velocity entries of OUT/.cache."""
    out = tmp_path / "out"
    first, caught = _identify(camp, out)
    assert not caught
    header = (out / "ppf_motor.h").read_text()
    truth = max(r["result"]["param"] for r in first.results["runs"]
                if r["experiment"] == "max_velocity")
    assert f"PPF_OMEGA_MAX_RAD_S {truth}" in header
    edited = 0
    for spec in vio.load_runs(camp):
        if spec.experiment != "max_velocity":
            continue
        p = _entry_of(out, camp, spec)
        doc = json.loads(p.read_text())
        doc["run"]["result"]["param"] = 99.0
        p.write_text(json.dumps(doc, indent=2))
        edited += 1
    assert edited == 2
    res, caught = _identify(camp, out)
    assert res.analysed == edited and res.cache_hits == len(res.runs) - edited
    assert len(caught) == 1  # one warning for the whole run, with the count
    assert f"{edited} cache entries refused" in str(caught[0].message)
    assert "hmac_sha256 does not match" in str(caught[0].message)
    assert (out / "ppf_motor.h").read_text() == header  # 99 never reaches the firmware
    assert "99" not in (out / "ppf_motor.toml").read_text()
    assert res.details["cache"]["refused"] == edited
    # the refused entries were written again, signed: the next run is all hits, silent
    res, caught = _identify(camp, out)
    assert res.cache_hits == len(res.runs) and not caught


def test_an_entry_renamed_onto_another_key_or_unsigned_is_refused(camp, tmp_path):
    out = tmp_path / "out"
    _identify(camp, out)
    a, b = _run_entries(out)[:2]
    ta, tb = a.read_text(), b.read_text()
    a.write_text(tb)  # swapped: each is a valid entry, signed, under the other's name
    b.write_text(ta)
    c = _run_entries(out)[2]
    doc = json.loads(c.read_text())
    doc.pop("hmac_sha256")
    c.write_text(json.dumps(doc))
    res, caught = _identify(camp, out)
    assert res.analysed == 3 and len(caught) == 1
    assert "3 cache entries refused" in str(caught[0].message)


def test_entries_of_another_installation_are_refused(camp, tmp_path, monkeypatch):
    out = tmp_path / "out"
    _identify(camp, out)
    monkeypatch.setenv(pipeline.CACHE_KEY_ENV, str(tmp_path / "other" / "key"))
    res, caught = _identify(camp, out)
    assert res.cache_hits == 0 and len(caught) == 1


def test_the_key_is_made_once_0600_outside_out_and_reused(camp, tmp_path, monkeypatch):
    key = tmp_path / "home-cache" / "vibelab" / "cache-key"
    monkeypatch.delenv(pipeline.CACHE_KEY_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "home-cache"))
    assert pipeline.cache_key_file() == key
    out = tmp_path / "out"
    _identify(camp, out)
    assert stat.S_IMODE(key.stat().st_mode) == 0o600
    text = key.read_text()
    assert len(bytes.fromhex(text.strip())) == 32
    res, caught = _identify(camp, out)
    assert res.cache_hits == len(res.runs) and not caught and key.read_text() == text
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/dir")  # not absolute: ignored (XDG spec)
    assert pipeline.cache_key_file() == Path.home() / ".cache" / "vibelab" / "cache-key"


def test_without_a_usable_key_the_cache_is_not_used(camp, tmp_path, monkeypatch):
    (tmp_path / "afile").write_text("x")
    monkeypatch.setenv(pipeline.CACHE_KEY_ENV, str(tmp_path / "afile" / "key"))
    res, caught = _identify(camp, tmp_path / "out")
    assert res.exit_code == 0 and len(caught) == 1
    assert "the cache is not used" in str(caught[0].message)
    assert not list((tmp_path / "out" / ".cache").iterdir())
    bad = tmp_path / "badkey"
    bad.write_text("not a key\n")
    monkeypatch.setenv(pipeline.CACHE_KEY_ENV, str(bad))
    res, caught = _identify(camp, tmp_path / "out2")
    assert "is not a vibelab cache key" in str(caught[0].message)


def test_a_replaced_or_linked_cached_figure_is_refused(camp, tmp_path):
    out = tmp_path / "out"
    first, _ = _identify(camp, out)
    figures = {r.file: (out / r.figure).read_bytes() for r in first.runs}
    pngs = sorted((out / ".cache").glob("*.png"))
    assert len(pngs) == len(first.runs)
    other = pngs[1].read_bytes()
    pngs[0].write_bytes(other)  # a valid PNG, not this run's
    pngs[1].unlink()
    secret = tmp_path / "secret.png"
    secret.write_bytes(b"\x89PNG\r\n\x1a\nSECRET")
    pngs[1].symlink_to(secret)  # a link to a file outside OUT
    res, caught = _identify(camp, out)
    assert res.analysed == 2 and len(caught) == 1
    for r in res.runs:  # every figure in OUT is the run's own, none is the secret
        assert (out / r.figure).read_bytes() == figures[r.file]
    assert not any(b"SECRET" in p.read_bytes() for p in (out / "fig").iterdir())


def test_edited_cached_summary_files_are_refused(camp, tmp_path):
    out = tmp_path / "out"
    _identify(camp, out)
    header = (out / "ppf_motor.h").read_text()
    cached = [p for p in (out / ".cache").glob("summary-*") if p.suffix != ".json"]
    assert cached
    for p in cached:
        if b"PPF_OMEGA_MAX_RAD_S" in p.read_bytes():
            p.write_text("#define PPF_OMEGA_MAX_RAD_S 94.05f\n")
    (out / "ppf_motor.h").unlink()
    res, caught = _identify(camp, out)
    assert (out / "ppf_motor.h").read_text() == header
    assert len(caught) == 1 and "SHA-256 is not the one its entry records" in str(
        caught[0].message)


def test_a_signed_entry_of_the_wrong_structure_is_refused_naming_the_key(camp, tmp_path):
    out = tmp_path / "out"
    _identify(camp, out)
    path = _run_entries(out)[0]
    doc = json.loads(path.read_text())
    doc.pop("hmac_sha256")
    doc["run"]["status"] = 7
    _resign(out, path, doc)
    res, caught = _identify(camp, out)
    assert res.analysed == 1
    assert "`run.status` is int, expected str" in str(caught[0].message)
    summary = next((out / ".cache").glob("summary-*.json"))
    doc = json.loads(summary.read_text())
    doc.pop("hmac_sha256")
    doc["files"] = {"../../escape.txt": next(iter(doc["files"].values()))}
    _resign(out, summary, doc)
    res, caught = _identify(camp, out)
    assert "`files` names '../../escape.txt'" in str(caught[0].message)
    assert not (tmp_path / "escape.txt").exists()


#: The cache entries' layout version the loader expects.
FMT = pipeline._CACHE_FORMAT


@pytest.mark.parametrize("doc, match", [
    ({}, "`format` is missing"),
    ({"format": True}, "`format` is bool, expected int"),
    ({"format": 1}, f"`format` is 1, expected {FMT}"),
    ({"format": FMT, "analysed_at": "t", "analyser": "a", "vibelab_version": "v",
      "figure": True, "figure_sha256": None}, "`figure_sha256` is not the SHA-256"),
    ({"format": FMT, "analysed_at": "t", "analyser": "a", "vibelab_version": "v",
      "figure": False, "figure_sha256": None, "run": {"status": "ok", "error": None,
      "bug": False, "result": {}, "evidence": {}, "warnings": [3], "elapsed_s": 0}},
     r"`run.warnings\[0\]` is int"),
    ({"format": FMT, "analysed_at": "t", "analyser": "a", "vibelab_version": "v",
      "figure": False, "figure_sha256": None, "run": {"status": "ok", "error": None,
      "bug": False, "result": {}, "evidence": {}, "warnings": [], "elapsed_s": -1}},
     "`run.elapsed_s` is -1, expected a duration"),
])
def test_the_run_entry_loader_names_the_wrong_key(doc, match):
    with pytest.raises(pipeline._BadEntry, match=match):
        pipeline._validate_run_entry(doc)


# --------------------------------------------------------------------------- item 4: workers
_KILL_SCRIPT = textwrap.dedent("""
    import os, sys, time
    sys.path.insert(0, {tests!r})
    from pathlib import Path
    from vibelab import pipeline
    import test_pipeline as T

    PIDS = Path({pids!r})

    def slow_analyse(path, **kw):
        (PIDS / str(os.getpid())).write_text("x")
        time.sleep(120)  # far longer than the test waits
        return T.fake_analyse(path, **kw)

    pipeline.identify_campaign({camp!r}, {out!r}, jobs=2, analyse=slow_analyse,
                               summarise=T.fake_summarise, write_ppf=T.fake_write_ppf)
""")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead (its parent, this test's child, is gone; init reaps it)
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork + /proc: Linux")
def test_killed_identify_leaves_no_worker_and_no_lock(camp, tmp_path):
    """`identify --jobs 2`, SIGKILLed while both workers analyse: within 10 s both workers
    are gone and OUT/.lock can be taken (the old workers lived on, holding it)."""
    pids, out = tmp_path / "pids", tmp_path / "out"
    pids.mkdir()
    script = _KILL_SCRIPT.format(tests=str(HERE), pids=str(pids), camp=str(camp),
                                 out=str(out))
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while len(workers) < 2 and time.monotonic() < deadline:
            workers = [int(p.name) for p in pids.iterdir()]
            time.sleep(0.1)
        assert len(workers) == 2, "the workers did not start"
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        deadline = time.monotonic() + 10  # the watcher polls every 0.5 s; prctl is at once
        while any(_alive(p) for p in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(p) for p in workers), "pool workers outlived their parent"
        fd = os.open(out / ".lock", os.O_RDWR)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # free: no worker holds it
        finally:
            os.close(fd)
    finally:
        for p in workers:
            try:
                os.kill(p, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if proc.poll() is None:
            proc.kill()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork: POSIX")
def test_the_parent_watcher_alone_ends_an_orphaned_worker(tmp_path):
    """The portable fallback without prctl: a child that only watches its parent's pid
    exits within a few polls of the parent's death."""
    pidfile = tmp_path / "child"
    script = textwrap.dedent(f"""
        import os, time
        from vibelab import pipeline
        parent = os.getpid()
        if os.fork() == 0:
            pipeline._watch_parent(parent)
            open({str(pidfile)!r}, "w").write(str(os.getpid()))
            time.sleep(120)
            os._exit(0)
        time.sleep(120)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 30
        while not pidfile.exists() or not pidfile.read_text():
            assert time.monotonic() < deadline
            time.sleep(0.05)
        child = int(pidfile.read_text())
        proc.kill()
        proc.wait(10)
        deadline = time.monotonic() + 5  # 10 polls of PARENT_POLL_S
        while _alive(child) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(child)
    finally:
        if proc.poll() is None:
            proc.kill()


# --------------------------------------------------------------------------- item 6: FIFOs
def _with_entry(camp: Path, dst: Path, name: str) -> Path:
    """A copy of ``camp`` whose first run's file is replaced by the manifest entry ``name``."""
    shutil.copytree(camp, dst)
    first = vio.load_runs(dst).runs[0].file
    text = (dst / "runs.toml").read_text().replace(f'"{first}"', json.dumps(name), 1)
    (dst / "runs.toml").write_text(text)
    return dst


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="FIFOs: POSIX")
def test_a_fifo_run_entry_is_a_failed_run_not_a_hang(camp, tmp_path):
    c = _with_entry(camp, tmp_path / "c", "pipe.tdms")
    os.mkfifo(c / "pipe.tdms")
    res = _bounded(lambda: _identify(c, tmp_path / "out")[0], 30)
    bad = [r for r in res.runs if r.file == "pipe.tdms"]
    assert bad[0].status == "failed" and "is a FIFO (named pipe)" in bad[0].error
    assert res.exit_code == 3 and len(res.failed) == 1


def test_a_device_run_entry_is_a_failed_run_not_a_hang(camp, tmp_path):
    c = _with_entry(camp, tmp_path / "c", "/dev/zero")
    with pytest.raises(ConfigError, match="leads outside the campaign folder"):
        _bounded(lambda: _identify(c, tmp_path / "out"), 30)
    res = _bounded(lambda: _identify(c, tmp_path / "out", allow_outside=True)[0], 30)
    assert "is a device, not a regular file" in res.runs[0].error


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="FIFOs: POSIX")
def test_fifos_planted_in_the_cache_and_the_outputs_do_not_block(camp, tmp_path):
    out = tmp_path / "out"
    first, _ = _identify(camp, out)
    entry = _run_entries(out)[0]
    entry.unlink()
    os.mkfifo(entry)
    png = sorted((out / ".cache").glob("*.png"))[1]
    png.unlink()
    os.mkfifo(png)
    figure = out / first.runs[2].figure
    figure.unlink()
    os.mkfifo(figure)
    (out / ".outputs.json").unlink()
    os.mkfifo(out / ".outputs.json")
    res, caught = _bounded(lambda: _identify(camp, out), 30)
    assert res.exit_code == 0 and res.analysed == 2
    assert "is a FIFO (named pipe), not a regular file" in str(caught[0].message)
    assert stat.S_ISREG((out / first.runs[2].figure).lstat().st_mode)  # replaced


def test_sha256_reads_only_regular_files_and_no_more_than_their_size(tmp_path):
    f = tmp_path / "f"
    f.write_bytes(b"abc" * 1000)
    assert pipeline._sha256_file(f) == (hashlib.sha256(b"abc" * 1000).hexdigest(), 3000)
    with pytest.raises(NotRegularFile, match="is a folder"):
        pipeline._sha256_file(tmp_path)
    with pytest.raises(NotRegularFile, match="is a device"):
        pipeline._sha256_file(Path("/dev/zero"))
    (tmp_path / "link").symlink_to(f)
    with pytest.raises(NotRegularFile, match="is a symbolic link"):
        pipeline._sha256_file(tmp_path / "link", follow=False)
    with pytest.raises(NotRegularFile, match="is larger than 10 bytes"):
        read_regular(f, 10)


def test_manifest_and_rig_reads_are_bounded(tmp_path, monkeypatch):
    from vibelab.io import manifests

    monkeypatch.setattr(manifests, "TOML_MAX_BYTES", 100)
    (tmp_path / "runs.toml").write_text("#" * 200 + "\n")
    with pytest.raises(ConfigError, match="is larger than 100 bytes"):
        vio.load_runs(tmp_path)


# --------------------------------------------------------------------------- item 7: stale
def test_a_rerun_without_ppf_removes_the_previous_ppf_files(camp, tmp_path):
    """The issue's case: the rerun has ppf_file null; the old header must not stay."""
    out = tmp_path / "out"
    _identify(camp, out)
    assert (out / "ppf_motor.h").is_file() and (out / "fig" / "motor_runs.png").is_file()
    (out / "notes.txt").write_text("mine")  # a user's file in OUT
    res, _ = _identify(camp, out, summarise=no_ppf_summarise)
    assert res.results["systems"]["motor"]["ppf_file"] is None
    assert not (out / "ppf_motor.h").exists() and not (out / "ppf_motor.toml").exists()
    assert not (out / "fig" / "motor_runs.png").exists()  # a figure: no special case
    assert (out / "notes.txt").read_text() == "mine"
    record = json.loads((out / ".outputs.json").read_text())
    assert set(record["files"]) == {p.relative_to(out).as_posix() for p in res.written}
    assert "results.json" in record["files"] and "ppf_motor.h" not in record["files"]
    # every file left in OUT is one of this run's, the user's, or vibelab's bookkeeping
    left = {p.relative_to(out).as_posix() for p in out.rglob("*")
            if p.is_file() and ".cache" not in p.parts}
    assert left == set(record["files"]) | {"notes.txt", ".lock", ".outputs.json"}


def test_figures_of_runs_no_longer_in_the_manifest_are_removed(camp, tmp_path):
    c = tmp_path / "c"
    shutil.copytree(camp, c)
    out = tmp_path / "out"
    first, _ = _identify(c, out)
    gone = first.runs[-1]
    text = (c / "runs.toml").read_text()
    (c / "runs.toml").write_text(text[:text.rindex("[[runs]]")])
    res, _ = _identify(c, out)
    assert len(res.runs) == len(first.runs) - 1
    assert not (out / gone.figure).exists()
    assert all((out / r.figure).is_file() for r in res.runs)


def test_a_file_changed_or_replaced_since_vibelab_wrote_it_is_never_removed(camp, tmp_path):
    out = tmp_path / "out"
    _identify(camp, out)
    (out / "ppf_motor.h").write_text("// my own edits\n")
    (out / "ppf_motor.toml").unlink()
    (out / "ppf_motor.toml").symlink_to(tmp_path / "elsewhere.toml")
    (tmp_path / "elsewhere.toml").write_text("x")
    _identify(camp, out, summarise=no_ppf_summarise)
    assert (out / "ppf_motor.h").read_text() == "// my own edits\n"
    assert (out / "ppf_motor.toml").is_symlink()


def test_a_forged_outputs_record_removes_nothing(camp, tmp_path):
    out = tmp_path / "out"
    _identify(camp, out)
    user = out / "mine.txt"
    user.write_text("a user's file")
    record = json.loads((out / ".outputs.json").read_text())
    record["files"]["mine.txt"] = hashlib.sha256(b"a user's file").hexdigest()
    (out / ".outputs.json").write_text(json.dumps(record))  # the digest no longer matches
    _, caught = _identify(camp, out)
    assert user.read_text() == "a user's file"
    assert ".outputs.json: hmac_sha256 does not match" in str(caught[0].message)
    # and a signed record naming a path outside OUT is refused by the loader
    with pytest.raises(pipeline._BadEntry, match="not a path inside the output folder"):
        pipeline._validate_outputs({"format": 1, "files": {"../x": "0" * 64}})


# --------------------------------------------------------------------------- item 8: tracebacks
@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="root writes into read-only folders")
def test_read_only_out_is_one_line(camp, tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        for out in (ro, ro / "sub"):
            assert main(["identify", str(camp), "--out", str(out), "--jobs", "1"]) == 2
            err = capsys.readouterr().err
            assert err.startswith("vibelab: error: ") and err.count("\n") == 1
            assert "permission denied" in err
    finally:
        ro.chmod(0o755)


@pytest.mark.parametrize("where", ["out", "sub", "lock", "cache"])
def test_an_out_that_cannot_be_written_is_one_error(camp, tmp_path, monkeypatch, where):
    """What a read-only OUT does (as root, simulated: the OS refuses each creation)."""
    out = tmp_path / "ro"
    if where != "sub":
        out.mkdir()
    target = {"out": out, "sub": out, "lock": out / ".lock", "cache": out / ".cache"}[where]
    real_open, real_mkdir = os.open, os.mkdir

    def deny(path, *a, **k):
        if Path(path) == target:
            raise PermissionError(13, "Permission denied", str(path))
        return (real_open if deny.kind == "open" else real_mkdir)(path, *a, **k)

    if where == "lock":
        deny.kind = "open"
        monkeypatch.setattr(os, "open", deny)
    else:
        deny.kind = "mkdir"
        monkeypatch.setattr(os, "mkdir", deny)
        if where == "out":
            monkeypatch.setattr(os, "access", lambda p, m: Path(p) != out)
    with pytest.raises(ParameterError, match="(permission denied|Permission denied)"):
        _identify(camp, out)
    assert not (out / ".cache").exists()  # refused before anything was made or analysed


@pytest.mark.parametrize("out", ["/proc/vl", "/proc/vl/sub", "/dev/null/x"])
def test_an_out_in_a_place_no_folder_can_be_made_is_one_line(camp, out, capsys):
    assert main(["identify", str(camp), "--out", out, "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vibelab: error: ") and err.count("\n") == 1
    assert not os.path.exists(out)


@pytest.mark.parametrize("address, match", [
    ("tls://h:1", "tls:// needs this client's certificates"),
    ("inproc://x", "exists only inside the Python process"),
    ("ucx://h:1", "needs the UCX transport"),
    ("tcp://h", "is not a Dask scheduler address"),
    ("tcp://h:99999", "is not a Dask scheduler address"),
    ("tcp://[::1:8786", "is not a Dask scheduler address"),
])
def test_bad_scheduler_addresses_are_one_line(camp, tmp_path, capsys, address, match):
    pytest.importorskip("distributed")
    out = tmp_path / "o"
    assert main(["identify", str(camp), "--out", str(out), "--scheduler", address]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("vibelab: error: ") and match in err[-1]
    assert not out.exists()


def test_an_entry_200000_brackets_deep_is_a_miss(camp, tmp_path):
    out = tmp_path / "out"
    _identify(camp, out)
    entry = _run_entries(out)[0]
    entry.write_text("[" * 200_000 + "]" * 200_000)
    res, caught = _identify(camp, out)
    assert res.analysed == 1 and len(caught) == 1
    assert "nested too deep" in str(caught[0].message)


# --------------------------------------------------------------------------- item 10: scheduler
def test_an_unreachable_scheduler_creates_nothing_and_warns_once(camp, tmp_path,
                                                                   monkeypatch, capsys):
    pytest.importorskip("distributed")
    monkeypatch.setattr(pipeline, "SCHEDULER_TIMEOUT_S", 1.0)  # nothing listens on port 9
    out = tmp_path / "o"
    assert main(["identify", str(camp), "--out", str(out),
                 "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.splitlines()
    warns = [line for line in err if line.startswith("vibelab: warning: ")]
    assert len(warns) == 1 and "trusted with the run files and with code" in warns[0]
    assert err[-1].startswith("vibelab: error: ") and "cannot reach" in err[-1]
    assert not out.exists()  # no fig/, .cache/ or .lock before the scheduler answered


def test_readme_documents_tls_and_the_trust():
    readme = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")  # the command reference
    assert "tls://" in readme and "distributed.Security" in readme
    assert "unpickles" in readme and "--allow-outside" in readme


# --------------------------------------------------------------------------- item 11: paths
@pytest.mark.parametrize("spelling", ["./{f}", "{abs}/{f}", "sub/../{f}"])
def test_one_file_spelt_twice_is_a_duplicate(camp, tmp_path, spelling):
    c = tmp_path / "c"
    shutil.copytree(camp, c)
    (c / "sub").mkdir()
    first = vio.load_runs(c).runs[0]
    entry = spelling.format(f=first.file, abs=c.resolve())
    text = (c / "runs.toml").read_text()
    (c / "runs.toml").write_text(text + f'\n[[runs]]\nfile = {json.dumps(entry)}\n'
                                 'experiment = "max_velocity"\nsystem = "motor"\n')
    with pytest.raises(ConfigError, match=r"is listed already as run #1 \(as "):
        _identify(c, tmp_path / "out")


def test_a_link_to_a_listed_file_is_a_duplicate_and_a_link_inside_is_fine(camp, tmp_path):
    c = tmp_path / "c"
    shutil.copytree(camp, c)
    first = vio.load_runs(c).runs[0]
    (c / "alias.tdms").symlink_to(first.file)
    text = (c / "runs.toml").read_text()
    (c / "runs.toml").write_text(text.replace(f'"{first.file}"', '"alias.tdms"', 1))
    assert vio.load_runs(c).runs[0].file == "alias.tdms"  # a link inside the folder: read
    (c / "runs.toml").write_text(text + '\n[[runs]]\nfile = "alias.tdms"\n'
                                 'experiment = "max_velocity"\nsystem = "motor"\n')
    with pytest.raises(ConfigError, match="is listed already as run #1"):
        vio.load_runs(c)


@pytest.mark.parametrize("entry", ["../../etc/passwd", "/etc/passwd", "link", "../x.tdms"])
def test_a_run_leaving_the_campaign_folder_is_refused_naming_it(camp, tmp_path, entry,
                                                                capsys, monkeypatch):
    _cli_doubles(monkeypatch)
    c = _with_entry(camp, tmp_path / "c", entry)
    (c / "link").symlink_to("/etc/passwd")
    (tmp_path / "x.tdms").write_bytes((c / vio.load_runs(camp).runs[1].file).read_bytes())
    with pytest.raises(ConfigError, match=rf"#1 file '{entry}' leads outside the campaign"):
        _identify(c, tmp_path / "out")
    assert main(["identify", str(c), "--out", str(tmp_path / "o"), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert "--allow-outside" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
    # with --allow-outside the entry is read where it is (and /etc/passwd is no run file)
    code = main(["identify", str(c), "--out", str(tmp_path / "o"), "--jobs", "1",
                 "--allow-outside"])
    assert code == (0 if entry == "../x.tdms" else 3)


# --------------------------------------------------------------------------- fuzz
FUZZ_SEED = 20141008
FUZZ_CASES = 300  # per reader; the whole test takes a few seconds


def _mutate_json(doc, rng):
    """One random change to a JSON document: a value replaced by another type, a key
    removed or added, a list emptied, nesting deepened."""
    doc = json.loads(json.dumps(doc))
    paths = []

    def walk(node, path):
        paths.append(path)
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, path + [k])
        elif isinstance(node, list):
            for i, v in enumerate(node[:4]):
                walk(v, path + [i])

    walk(doc, [])
    path = paths[int(rng.integers(len(paths)))]
    parent, last = None, None
    node = doc
    for p in path:
        parent, last, node = node, p, node[p]
    choices = [None, True, 0, -1, 1e308, "x", "../../etc/passwd", [], {}, [[[[1]]]],
               {"a": None}, "0" * 64, 2]
    new = choices[int(rng.integers(len(choices)))]
    action = int(rng.integers(3))
    if parent is None:
        return new if action == 0 else doc
    if action == 0:
        parent[last] = new
    elif action == 1 and isinstance(parent, dict):
        del parent[last]
    elif isinstance(parent, dict):
        parent[f"extra{int(rng.integers(9))}"] = new
    else:
        parent[last] = [node]
    return doc


def test_fuzz_the_cache_entry_reader(camp, tmp_path):
    """Mutated entries, re-signed (so the structure check is what is exercised) or not
    (byte damage): the outcome is a verified entry or a miss, never an exception, and an
    entry that passes can be turned into an outcome and a summary."""
    out = tmp_path / "out"
    _identify(camp, out)
    rng = np.random.default_rng(FUZZ_SEED)
    run_entry = _run_entries(out)[0]
    summary = next((out / ".cache").glob("summary-*.json"))
    bases = [(run_entry, pipeline._validate_run_entry),
             (summary, pipeline._summary_validator("motor")),
             (out / ".outputs.json", pipeline._validate_outputs)]
    cache = pipeline._Cache(out)
    originals = {p: p.read_bytes() for p, _ in bases}
    outcomes = {"taken": 0, "miss": 0}
    spec = vio.load_runs(camp).runs[0]
    t0 = time.monotonic()
    for case in range(FUZZ_CASES):
        path, validate = bases[case % len(bases)]
        name = "/.outputs.json" if path.name == ".outputs.json" else path.name
        doc = json.loads(originals[path])
        doc.pop("hmac_sha256")
        if rng.random() < 0.7:
            mutated = _mutate_json(doc, rng)
            try:
                cache.write(name, mutated, path=path) if isinstance(mutated, dict) else \
                    path.write_text(json.dumps(mutated))
            except (ValueError, TypeError):
                continue
        else:
            raw = bytearray(originals[path])
            for _ in range(int(rng.integers(1, 4))):
                raw[int(rng.integers(len(raw)))] = int(rng.integers(256))
            path.write_bytes(bytes(raw))
        got = cache.read(name, validate, path=path)
        if got is None:
            outcomes["miss"] += 1
            continue
        outcomes["taken"] += 1
        if validate is pipeline._validate_run_entry:  # what the pipeline does with it
            got["figure"] = False
            pipeline._outcome(spec, ("cache", got, "k"), ("0" * 64, 1), cache,
                              out / "fig", out, "a", [])
    for p, data in originals.items():
        p.write_bytes(data)
    assert outcomes["miss"] > FUZZ_CASES // 2 and outcomes["taken"] > 0
    assert time.monotonic() - t0 < 30


def test_fuzz_the_manifest_reader(camp, tmp_path):
    """Mutated runs.toml texts: a Campaign or a ConfigError, never another exception."""
    base = (camp / "runs.toml").read_text()
    rng = np.random.default_rng(FUZZ_SEED)
    pieces = ['"', "'", "[", "]]", "=", "\n", "\x00", "../", "/etc/passwd", "file = 3",
              "[[runs]]", "{", "1e999", "\\u0000", "é", "params = 1", '"./', "\ud800"]
    outcomes = {"ok": 0, "error": 0}
    t0 = time.monotonic()
    for _ in range(FUZZ_CASES):
        text = base
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(len(text) + 1))
            if rng.random() < 0.5:
                text = text[:i] + pieces[int(rng.integers(len(pieces)))] + text[i:]
            else:
                text = text[:i] + text[i + int(rng.integers(1, 40)):]
        try:
            (tmp_path / "runs.toml").write_text(text, encoding="utf-8",
                                                errors="surrogatepass")
            shutil.copy(camp / "rig.toml", tmp_path / "rig.toml")
            vio.load_runs(tmp_path)
            outcomes["ok"] += 1
        except VibelabError:
            outcomes["error"] += 1
    assert outcomes["error"] > 0 and outcomes["ok"] > 0
    assert time.monotonic() - t0 < 30


def test_a_tls_scheduler_with_certificates_from_the_dask_configuration(camp, tmp_path):
    """The README's recipe: a tls:// scheduler, the client's certificates given through the
    Dask configuration keys, results equal to the process pool's."""
    distributed = pytest.importorskip("distributed")
    import dask

    if shutil.which("openssl") is None:
        pytest.skip("openssl makes the test certificate")
    key, cert = tmp_path / "key.pem", tmp_path / "cert.pem"
    made = subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes",
                           "-keyout", str(key), "-out", str(cert), "-days", "1",
                           "-subj", "/CN=localhost"], capture_output=True, timeout=60)
    if made.returncode != 0:
        pytest.skip("openssl could not make a certificate")
    sec = distributed.Security(tls_ca_file=str(cert), tls_scheduler_cert=str(cert),
                               tls_scheduler_key=str(key), tls_worker_cert=str(cert),
                               tls_worker_key=str(key), tls_client_cert=str(cert),
                               tls_client_key=str(key), require_encryption=True)
    serial, _ = _identify(camp, tmp_path / "serial")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  protocol="tls://", security=sec,
                                  dashboard_address=None) as cluster, \
            dask.config.set({"distributed.comm.tls.ca-file": str(cert),
                             "distributed.comm.tls.client.cert": str(cert),
                             "distributed.comm.tls.client.key": str(key)}):
        assert cluster.scheduler_address.startswith("tls://")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = pipeline.identify_campaign(camp, tmp_path / "tls",
                                             scheduler=cluster.scheduler_address, **DOUBLES)
    assert res.analysed == len(res.runs) and res.exit_code == 0
    assert [r["result"] for r in res.results["runs"]] == \
        [r["result"] for r in serial.results["runs"]]
    assert sum(issubclass(w.category, pipeline.SchedulerWarning) for w in caught) == 1


def test_the_summary_entry_loader_names_the_wrong_key():
    validate = pipeline._summary_validator("motor")
    results = dict.fromkeys(pipeline.SYSTEM_KEYS)
    good = {"format": FMT, "summary": {}, "results": results,
            "ppf": {"toml": "ppf_motor.toml", "header": "ppf_motor.h"},
            "figures": {"runs": "fig/motor_runs.png"},
            "files": {"ppf_motor.toml": "summary-" + "a" * 12 + "-" + "b" * 64,
                      "ppf_motor.h": "summary-" + "c" * 12 + "-" + "d" * 64,
                      "fig/motor_runs.png": "summary-" + "e" * 12 + "-" + "f" * 64}}
    validate(good)  # what vibelab writes passes
    # ... also with the twin check of the PPF, which every summary with a rig has: a
    # validator that refused it analysed every summary again on every rerun
    validate({**good, "results": {**results, "ppf_check": {"verified": True}}})
    for change, match in [
        ({"ppf": {"toml": "../x.toml", "header": "ppf_motor.h"}}, "`ppf.toml` is '../x.toml'"),
        ({"figures": {"runs": "/etc/passwd"}}, "`figures.runs` is '/etc/passwd'"),
        ({"results": {}}, "`results` has the keys"),
        ({"results": {**results, "ppf_check": []}}, "`results.ppf_check` is list"),
        ({"files": {}}, "`files` lacks"),
        ({"summary": []}, "`summary` is list, expected dict"),
    ]:
        with pytest.raises(pipeline._BadEntry, match=re.escape(match)):
            validate({**good, **change})


def test_the_key_is_made_without_hard_links_and_never_replaced(tmp_path, monkeypatch):
    key = tmp_path / "k" / "cache-key"

    def no_links(src, dst):
        raise OSError(1, "Operation not permitted")

    monkeypatch.setattr(os, "link", no_links)
    first = pipeline._load_or_make_key(key)
    assert len(first) == 32 and stat.S_IMODE(key.stat().st_mode) == 0o600
    assert pipeline._load_or_make_key(key) == first  # read back, not made again
    assert [p.name for p in key.parent.iterdir()] == ["cache-key"]  # no temporary left


def test_the_issue_attack_with_the_real_identification(tmp_path):
    """`result.stall_velocity_rad_s = 99` in the max_velocity entries, rerun: the old code
    took them ("hits") and wrote PPF_OMEGA_MAX_RAD_S 94.05f (0.95 x 99) into the header."""
    camp = _subset(tmp_path / "c", {"max_velocity": 2})
    out = tmp_path / "out"
    first = pipeline.identify_campaign(camp, out, jobs=1)
    assert first.exit_code == 0
    header = (out / "ppf_motor.h").read_text()
    for p in _run_entries(out):
        doc = json.loads(p.read_text())
        assert "stall_velocity_rad_s" in doc["run"]["result"]
        doc["run"]["result"]["stall_velocity_rad_s"] = 99
        p.write_text(json.dumps(doc, indent=2))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = pipeline.identify_campaign(camp, out, jobs=1)
    assert res.cache_hits == 0 and res.analysed == 2
    assert (out / "ppf_motor.h").read_text() == header and "94.05" not in header
    assert [str(w.message) for w in caught if w.category is pipeline.CacheWarning][0] \
        .startswith("2 cache entries refused")
