"""``simulate campaign --out DIR`` from several processes, and a campaign killed half-way.

Before the fix two writers of one folder mixed runs of different seeds under one README,
and a killed campaign left run files without a ``runs.toml`` plus hidden temporary files
that later runs did not clean. Now (``vibelab.io.output.staged_folder``) a campaign is
built in a hidden staging folder next to ``DIR`` and swapped into place when complete,
under an exclusive ``flock`` of ``.DIR.lock``: readers see the old campaign or the whole
new one; a second writer is refused in one line; the next writer removes what a killed
one left.
"""

from __future__ import annotations

import hashlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import vibelab.io as vio
from vibelab.cli import main
from vibelab.drive import experiments, programme
from vibelab.errors import ConfigError, ParameterError
from vibelab.io.output import WRITTEN_LIST

REPO = Path(__file__).resolve().parents[1]

# A campaign writer that stops after its first run: it writes FLAG, then waits for GO
# (or to be killed). The reduced motor-only programme keeps it to a few seconds.
WRITER = """
import sys, time
from pathlib import Path
from vibelab.drive import programme
out, flag, go, seed = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3]), int(sys.argv[4])
def progress(fraction, what):
    if not flag.exists():
        flag.write_text(str(fraction))
        while not go.exists():
            time.sleep(0.02)
programme.campaign(None, out, reduced=True, systems=("motor",), seed=seed,
                     progress=progress)
"""


def start_writer(tmp_path, out, seed):
    flag, go = tmp_path / f"flag{seed}", tmp_path / f"go{seed}"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(out), str(flag), str(go),
                             str(seed)], env={**os.environ, "PYTHONPATH": str(REPO)},
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120  # import + numba compile + one run, on a busy machine
    while not flag.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"writer did not start: {proc.communicate()[1]}")
        time.sleep(0.05)
    return proc, go


def digest(folder: Path) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir()) if p.is_file()}


def staging_left(out: Path) -> list:
    return sorted(p.name for p in out.parent.glob(f".{out.name}.staging-*"))


def reduced(monkeypatch):
    real = programme.campaign
    monkeypatch.setattr(programme, "campaign",
                        lambda *a, **k: real(*a, **{**k, "reduced": True,
                                                    "systems": ("motor",)}))


def test_a_second_writer_is_refused_and_readers_never_see_a_partial_campaign(
        tmp_path, monkeypatch, capsys):
    out = tmp_path / "camp"
    writer, go = start_writer(tmp_path, out, seed=1)
    try:
        # while the first writer runs, DIR does not exist yet: no reader sees its runs
        # without their manifest (before the fix: run files and no runs.toml)
        with pytest.raises(ConfigError, match="runs manifest not found"):
            vio.load_runs(out)
        assert not out.exists() and len(staging_left(out)) == 1
        reduced(monkeypatch)
        assert main(["simulate", "campaign", "--seed", "2", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1
        assert f"camp: another process (pid {writer.pid}) is writing this folder" in err
        # the library refuses the same way (a script, a notebook)
        with pytest.raises(ParameterError, match="another process .* is writing"):
            programme.campaign(None, out, reduced=True, systems=("motor",), seed=3)
    finally:
        go.write_text("go")
        assert writer.wait(timeout=120) == 0, writer.stderr.read()
    camp = vio.load_runs(out)
    assert all((out / r.file).is_file() for r in camp)
    readme = (out / "README.md").read_text()
    assert "base seed 1" in readme  # one writer's campaign, whole
    assert staging_left(out) == []
    names = {p.name for p in out.iterdir()}
    assert names == {r.file for r in camp} | {"runs.toml", "rig.toml", "README.md",
                                              WRITTEN_LIST}


def test_a_killed_campaign_leaves_the_old_one_and_the_next_run_cleans_up(tmp_path,
                                                                        monkeypatch):
    out = tmp_path / "camp"
    programme.campaign(None, out, reduced=True, systems=("motor",), seed=0)
    # a temporary file the writers before the fix left behind (fixed name, never cleaned)
    (out / "runs.toml.tmp").write_text("torn")
    before = digest(out)
    writer, _ = start_writer(tmp_path, out, seed=5)
    writer.send_signal(signal.SIGKILL)  # mid-campaign: after its first run was written
    writer.wait(timeout=30)
    # a reader sees the old campaign, complete and unchanged
    assert digest(out) == before
    camp = vio.load_runs(out)
    assert all((out / r.file).is_file() for r in camp)
    left = staging_left(out)
    assert len(left) == 1 and any((out.parent / left[0]).iterdir())  # the killed run's files
    # the next writer takes the lock the kernel released, removes the leftovers and
    # writes its campaign; the old temporary file goes with the old campaign
    reduced(monkeypatch)
    assert main(["simulate", "campaign", "--seed", "5", "--out", str(out)]) == 0
    assert staging_left(out) == []
    assert not (out / "runs.toml.tmp").exists()
    assert "base seed 5" in (out / "README.md").read_text()
    assert all((out / r.file).is_file() for r in vio.load_runs(out))


def test_a_failing_campaign_removes_its_staging_folder(tmp_path, monkeypatch):
    def boom(*a, **k):
        raise ParameterError("simulated failure")

    monkeypatch.setattr(experiments, "run_experiment", boom)
    out = tmp_path / "camp"
    with pytest.raises(ParameterError, match="simulated failure"):
        programme.campaign(None, out, reduced=True, systems=("motor",))
    assert not out.exists() and staging_left(out) == []


# ------------------------------------------ a user's files are never moved or deleted
def test_a_folder_with_a_users_files_is_refused_and_left_intact(tmp_path, monkeypatch,
                                                                capsys):
    # before the fix: exit 0, and both files replaced by the campaign's own (a run of the
    # same name, the campaign's README)
    out = tmp_path / "bench"
    out.mkdir()
    (out / "README.md").write_text("my notes\n")
    (out / "daq_validation_motor_01.tdms").write_bytes(b"my recording")
    before = digest(out)
    reduced(monkeypatch)
    assert main(["simulate", "campaign", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert (f"{out}: holds 2 file(s) that are not part of a simulated campaign "
            "(README.md, daq_validation_motor_01.tdms)") in err
    assert "move those files out" in err
    assert digest(out) == before and staging_left(out) == []
    # the library refuses the same way, before any simulation
    monkeypatch.setattr(experiments, "run_experiment",
                        lambda *a, **k: pytest.fail("simulated before refusing"))
    with pytest.raises(ParameterError, match=r"holds 2 file\(s\) .*README\.md"):
        programme.campaign(None, out, reduced=True, systems=("motor",))
    assert digest(out) == before and staging_left(out) == []


def test_a_previous_campaign_with_a_users_file_beside_it_is_refused(tmp_path, monkeypatch,
                                                                   capsys):
    # before the fix the user's file was moved into the staging folder ("carried over")
    out = tmp_path / "camp"
    programme.campaign(None, out, reduced=True, systems=("motor",), seed=0)
    (out / "notes.txt").write_text("mine")
    for i in range(5):
        (out / f"extra_{i}.csv").write_text("1,2\n")
    before = digest(out)
    reduced(monkeypatch)
    assert main(["simulate", "campaign", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    # the first three named, and how many in all
    assert "holds 6 file(s)" in err and "(extra_0.csv, extra_1.csv, extra_2.csv, ... " \
        "(6 in all))" in err
    assert digest(out) == before


def test_rewriting_a_previous_campaign_works_with_and_without_its_written_list(
        tmp_path, monkeypatch):
    out = tmp_path / "camp"
    programme.campaign(None, out, reduced=True, systems=("motor",), seed=0)
    listed = (out / WRITTEN_LIST).read_text().splitlines()
    # the list names every file the campaign wrote, and nothing else
    assert set(listed[1:]) == {p.name for p in out.iterdir()} - {WRITTEN_LIST}
    programme.campaign(None, out, reduced=True, systems=("motor",), seed=1)
    assert "base seed 1" in (out / "README.md").read_text()
    # a campaign written before the list existed: recognised by its runs.toml
    (out / WRITTEN_LIST).unlink()
    programme.campaign(None, out, reduced=True, systems=("motor",), seed=2)
    assert "base seed 2" in (out / "README.md").read_text()
    assert (out / WRITTEN_LIST).is_file() and staging_left(out) == []


def test_a_staging_folder_holding_a_foreign_file_is_left_alone(tmp_path, monkeypatch):
    # before the fix the next writer removed every `.DIR.staging-*` folder whole: with
    # the old carry-over, a killed writer had moved 282 of a user's files into one
    out = tmp_path / "camp"
    killed = tmp_path / ".camp.staging-killed1"  # this version's, with its written list
    killed.mkdir()
    (killed / WRITTEN_LIST).write_text(
        "# files vibelab wrote into this folder (vibelab.io.output.staged_folder)\n"
        "daq_validation_motor_01.tdms\n")
    (killed / "daq_validation_motor_01.tdms").write_bytes(b"half a run")
    (killed / "user.txt").write_text("mine")
    legacy = tmp_path / ".camp.staging-legacy2"  # an older writer's: no list at all
    legacy.mkdir()
    (legacy / "measurement_0042.tdms").write_bytes(b"a user's recording")
    clean = tmp_path / ".camp.staging-clean3"  # only what vibelab wrote: removed
    clean.mkdir()
    (clean / WRITTEN_LIST).write_text(
        "# files vibelab wrote into this folder (vibelab.io.output.staged_folder)\n"
        "runs.toml\n")
    (clean / "runs.toml").write_text("x")
    (clean / ".runs.toml.ab12cd34.tmp").write_text("torn")  # its killed atomic write
    with pytest.warns(UserWarning) as caught:
        programme.campaign(None, out, reduced=True, systems=("motor",), seed=0)
    said = sorted(str(w.message) for w in caught)
    assert len(said) == 2
    assert re.search(r"staging-killed1: a staging folder left by an earlier writer; it "
                     r"holds 1 file\(s\) vibelab did not write \(user\.txt\), so it was "
                     r"left alone", said[0])
    assert "staging-legacy2" in said[1] and "(measurement_0042.tdms)" in said[1]
    assert (killed / "user.txt").read_text() == "mine"
    assert not (killed / "daq_validation_motor_01.tdms").exists()  # vibelab's own: gone
    assert (legacy / "measurement_0042.tdms").read_bytes() == b"a user's recording"
    assert not clean.exists()
    assert all((out / r.file).is_file() for r in vio.load_runs(out))


def test_a_file_that_appears_while_the_campaign_is_written_is_kept(tmp_path):
    from vibelab.io.output import staged_folder, write_text

    out = tmp_path / "c"
    with staged_folder(out) as stage:
        write_text(stage / "a.txt", "one")
    with pytest.raises(ParameterError, match=r"holds 1 file\(s\) vibelab did not write "
                                             r"\(late\.txt\)"):
        with staged_folder(out) as stage:
            write_text(stage / "b.txt", "two")
            (out / "late.txt").write_text("the user's")  # while the writer runs
    assert (out / "late.txt").read_text() == "the user's"
    assert (out / "a.txt").read_text() == "one" and not (out / "b.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [".c.lock", "c"]


def test_a_written_list_cannot_point_outside_its_folder(tmp_path):
    from vibelab.io.output import _remove_written

    outside = tmp_path / "keep.txt"
    outside.write_text("mine")
    (tmp_path / "empty_dir").mkdir()
    stale = tmp_path / "inner" / ".c.staging-x"
    stale.mkdir(parents=True)
    (stale / WRITTEN_LIST).write_text(
        "# files vibelab wrote into this folder (vibelab.io.output.staged_folder)\n"
        f"../../keep.txt\n{outside}\n../../empty_dir/x\nrun.tdms\n")
    (stale / "run.tdms").write_bytes(b"x")
    assert _remove_written(stale) == []
    assert outside.read_text() == "mine" and (tmp_path / "empty_dir").is_dir()
    assert not stale.exists()
