"""Every output flag of every command against every input: inputs are never replaced.

Each case is run through ``main([...])`` and checked for exit code 2, exactly one
stderr line, nothing created, and every input file unchanged by hash. Before the fix
``modes RUN --plot RUN.tdms`` and ``--plot rig.toml`` replaced the input with a PNG and
``velocity RUN --rig R --out R`` replaced the rig, all with exit code 0.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter
from test_cli_signal import RIG  # the test bench's channel map

from vibelab.cli import main
from vibelab.io.manifests import THESIS_RIG_TOML

REPO = Path(__file__).resolve().parents[1]
FS = 2000.0


def write_run(path: Path, n: int = 8000) -> Path:
    """A 4 s TDMS run: a 60 Hz accelerometer tone (V) and a 600 PPR X4 encoder (counts)."""
    t = np.arange(n) / FS
    accel = 0.5 * 0.00977 * np.sin(2 * np.pi * 60.0 * t)
    counts = np.floor((5.0 * t) / (2 * np.pi / 2400))
    props = {"wf_increment": 1.0 / FS, "wf_start_offset": 0.0}
    with TdmsWriter(str(path)) as w:
        w.write_segment([
            RootObject({"name": "run"}), GroupObject("Data"),
            ChannelObject("Data", "Dev1/ai0", accel, {**props, "unit_string": "V"}),
            ChannelObject("Data", "Motor Encoder", counts, {**props, "unit_string": "counts"}),
        ])
    return path


def digest(folder: Path) -> dict:
    """Every file under ``folder`` (hidden ones too) -> its SHA-256."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture()
def bench(tmp_path):
    """A folder with a run and the same rig under several names (suffixes the flags take)."""
    write_run(tmp_path / "run.tdms")
    for name in ("rig.toml", "rig.png", "rig.csv", "rig.tdms"):
        (tmp_path / name).write_text(RIG, encoding="utf-8")
    (tmp_path / "sub").mkdir()
    os.symlink(tmp_path / "rig.png", tmp_path / "link.png")
    os.symlink(tmp_path / "run.tdms", tmp_path / "link.tdms")
    return tmp_path


def _velocity(d, rig, out):
    return ["velocity", str(d / "run.tdms"), "--channel", "motor_angle", "--rig", str(d / rig),
            "--cutoff", "20", "--out", out]


def _spectrum(d, rig, out):
    return ["spectrum", str(d / "run.tdms"), "--channel", "accel_bearing_y", "--rig",
            str(d / rig), "--plot", out]


def _modes(d, rig, out):
    return ["modes", str(d / "run.tdms"), "--rig", str(d / rig), "--plot", out]


# (command, rig name to pass, --out/--plot target relative to the bench, what refuses it)
CASES = [
    # velocity --out: the data file, the rig (by a .csv/.tdms name), spelled other ways
    (_velocity, "rig.toml", "run.tdms", "refusing to write over an input"),
    (_velocity, "rig.csv", "rig.csv", "refusing to write over an input"),
    (_velocity, "rig.tdms", "rig.tdms", "refusing to write over an input"),
    (_velocity, "rig.toml", "sub/../run.tdms", "refusing to write over an input"),
    (_velocity, "rig.toml", "link.tdms", "refusing to write over an input"),
    (_velocity, "rig.toml", "rig.toml", "must end in .tdms or .csv"),
    # spectrum --plot and modes --plot: data, rig by an image name, symlink, suffixes
    (_spectrum, "rig.png", "rig.png", "refusing to write over an input"),
    (_spectrum, "rig.png", "link.png", "refusing to write over an input"),
    (_spectrum, "rig.toml", "run.tdms", "cannot write a figure as '.tdms'"),
    (_spectrum, "rig.toml", "rig.toml", "cannot write a figure as '.toml'"),
    (_modes, "rig.png", "rig.png", "refusing to write over an input"),
    (_modes, "rig.png", "sub/../rig.png", "refusing to write over an input"),
    (_modes, "rig.toml", "run.tdms", "cannot write a figure as '.tdms'"),
    (_modes, "rig.toml", "rig.toml", "cannot write a figure as '.toml'"),
]


@pytest.mark.parametrize("argv, rig, target, match", CASES,
                         ids=[f"{c[0].__name__[1:]}-{c[2]}-{c[1]}" for c in CASES])
def test_no_output_flag_replaces_an_input(bench, argv, rig, target, match, capsys):
    before = digest(bench)
    assert main(argv(bench, rig, str(bench / target))) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith("vibelab: error:") and captured.err.count("\n") == 1
    assert match in captured.err
    assert captured.out == ""
    assert digest(bench) == before  # nothing changed, nothing created


@pytest.mark.parametrize("target", ["bench.csv", "bench.tdms"])
def test_simulate_out_refuses_its_rig(tmp_path, target, capsys):
    rig = tmp_path / target
    rig.write_text(THESIS_RIG_TOML, encoding="utf-8")
    before = digest(tmp_path)
    for spelled in (rig, tmp_path / "x" / ".." / target):
        (tmp_path / "x").mkdir(exist_ok=True)
        assert main(["simulate", "single_step", "--rig", str(rig), "--out", str(spelled)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "refusing to overwrite the rig file" in err
    (tmp_path / "x").rmdir()
    assert digest(tmp_path) == before


def test_simulate_campaign_out_refuses_its_rig_and_keeps_it_in_its_folder(tmp_path,
                                                                         monkeypatch, capsys):
    from vibelab.drive import programme

    real = programme.campaign
    monkeypatch.setattr(programme, "campaign",
                        lambda *a, **k: real(*a, **{**k, "reduced": True,
                                                    "systems": ("motor",)}))
    rig = tmp_path / "rig.toml"
    rig.write_text(THESIS_RIG_TOML, encoding="utf-8")
    assert main(["simulate", "campaign", "--rig", str(rig), "--out", str(rig)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    # the campaign folder may hold the --rig itself: its bytes stay (the campaign writes
    # them, not a re-rendering); a user's other file there is refused, never carried
    # over (before: moved into the new campaign's folder)
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["simulate", "campaign", "--rig", str(rig), "--out", str(tmp_path)]) == 2
    assert "(notes.txt)" in capsys.readouterr().err
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert not (tmp_path / "runs.toml").exists()
    camp = tmp_path / "camp"
    camp.mkdir()
    rig = camp / "rig.toml"
    rig.write_text("# my bench\n" + THESIS_RIG_TOML, encoding="utf-8")
    sha = hashlib.sha256(rig.read_bytes()).hexdigest()
    assert main(["simulate", "campaign", "--rig", str(rig), "--out", str(camp)]) == 0
    assert hashlib.sha256(rig.read_bytes()).hexdigest() == sha
    assert (camp / "runs.toml").is_file()


# ----------------------------------------------------------------- bad output paths
@pytest.mark.parametrize("argv, match", [
    (lambda d: _spectrum(d, "rig.toml", str(d / "p.xyz")), "cannot write a figure as '.xyz'"),
    (lambda d: _spectrum(d, "rig.toml", str(d / "p")), "a file without a suffix"),
    (lambda d: _modes(d, "rig.toml", str(d / "missing_dir" / "m.png")),
     "the folder to write into does not exist"),
    (lambda d: _modes(d, "rig.toml", str(d / "sub")), "a file without a suffix"),
    (lambda d: _modes(d, "rig.toml", str(d / "sub.png")), None),  # made a folder below
    (lambda d: _velocity(d, "rig.toml", str(d / "v.xlsx")), "must end in .tdms or .csv"),
    (lambda d: _velocity(d, "rig.toml", str(d / "nodir" / "v.csv")),
     "the folder to write into does not exist"),
])
def test_bad_output_paths_are_one_line_before_the_work(bench, argv, match, capsys,
                                                      monkeypatch):
    # checked before the data are read: reading is made to fail loudly
    import vibelab.io as vio

    (bench / "sub.png").mkdir()
    monkeypatch.setattr(vio, "read", lambda *a, **k: pytest.fail("read before checking"))
    before = digest(bench)
    assert main(argv(bench)) == 2
    err = capsys.readouterr().err
    assert err.startswith("vibelab: error:") and err.count("\n") == 1
    assert match is None and "is a folder" in err or match in err
    assert digest(bench) == before


def _without_dac_override():
    """preexec_fn: drop the capabilities that let root write into any folder.

    ``prctl(PR_CAPBSET_DROP, CAP_DAC_OVERRIDE / CAP_DAC_READ_SEARCH)``: after ``exec``
    even root obeys the folder's mode bits, so a 0555 folder is read-only for it.
    """
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
        if libc.prctl(24, cap, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def run_without_write_permission(args, cwd, code=False):
    """Run vibelab in a subprocess for which a 0555 folder is really read-only."""
    cmd = [sys.executable, "-c", args] if code else [sys.executable, "-m", "vibelab", *args]
    kw = {"preexec_fn": _without_dac_override} if os.geteuid() == 0 else {}
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    try:
        return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                              timeout=120, **kw)
    except subprocess.SubprocessError as exc:  # no CAP_SETPCAP: cannot make the folder ro
        pytest.skip(f"cannot drop root's write override here ({exc})")


@pytest.fixture()
def ro_bench(tmp_path):
    write_run(tmp_path / "run.tdms")
    (tmp_path / "rig.toml").write_text(RIG, encoding="utf-8")
    (tmp_path / "ro").mkdir()
    (tmp_path / "ro").chmod(0o555)
    yield tmp_path
    (tmp_path / "ro").chmod(0o755)


def test_plot_into_a_read_only_folder_is_one_line(ro_bench):
    proc = run_without_write_permission(["modes", "run.tdms", "--rig", "rig.toml",
                              "--plot", "ro/m.png"], ro_bench)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1
    assert "ro/m.png: cannot write into the folder (permission denied)" in proc.stderr
    assert list((ro_bench / "ro").iterdir()) == []


def test_campaign_into_a_read_only_folder_fails_before_simulating(ro_bench):
    # before the fix the whole campaign was simulated (minutes) and the write failed
    # at the end with a PermissionError traceback; the campaign is replaced by a
    # function that fails the run if it is ever called
    code = ("import sys\n"
            "from vibelab.drive import programme\n"
            "def never(*a, **k):\n"
            "    raise SystemExit('simulated although the folder cannot be written')\n"
            "programme.campaign = never\n"
            "from vibelab.cli import main\n"
            "sys.exit(main(['simulate', 'campaign', '--out', 'ro/camp']))\n")
    proc = run_without_write_permission(code, ro_bench, code=True)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1
    assert "ro/camp: cannot write into the folder that holds it" in proc.stderr
    assert list((ro_bench / "ro").iterdir()) == []


# ----------------------------------------------------------------- the helpers themselves
def test_staged_folder_refusals(tmp_path, monkeypatch):
    from vibelab.errors import ParameterError
    from vibelab.io.output import folder_lock, protecting, staged_folder

    (tmp_path / "f").write_text("x")
    with pytest.raises(ParameterError, match="is a file, not a folder"):
        with staged_folder(tmp_path / "f"):
            pass
    with pytest.raises(ParameterError, match="cannot create the folder"):
        with staged_folder(tmp_path / "f" / "sub" / "c"):  # a parent is a file
            pass
    with protecting([tmp_path / "data"]):
        with pytest.raises(ParameterError, match="refusing to write over an input"):
            with staged_folder(tmp_path / "data"):
                pass
    with pytest.raises(ParameterError, match="cannot write into the folder that holds it "
                                             r"\(No such file or directory\)"):
        with folder_lock(tmp_path / "missing" / "c"):
            pass
    # the current folder (or one holding it) would be removed under this process
    (tmp_path / "here" / "deeper").mkdir(parents=True)
    monkeypatch.chdir(tmp_path / "here" / "deeper")
    for where in (".", "..", tmp_path / "here"):
        with pytest.raises(ParameterError, match="is the current folder or holds it"):
            with staged_folder(where):
                pass
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(os, "access", lambda *a, **k: False)
    with pytest.raises(ParameterError, match=r"holds it \(permission denied\)"):
        with staged_folder(tmp_path / "c"):
            pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f", "here"]  # nothing made


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "two-renames"])
def test_staged_folder_replaces_the_old_folder_whole(tmp_path, monkeypatch, exchange):
    from vibelab.io import output
    from vibelab.io.output import staged_folder, write_text

    if not exchange:  # the fallback where renameat2(RENAME_EXCHANGE) is not available
        monkeypatch.setattr(output, "_exchange", lambda a, b: False)

    out = tmp_path / "c"
    listed = output.WRITTEN_LIST  # the list of what vibelab wrote goes with the folder
    with staged_folder(out) as stage:
        write_text(stage / "a.txt", "one")
    assert sorted(p.name for p in out.iterdir()) == [listed, "a.txt"]
    with pytest.raises(RuntimeError):
        with staged_folder(out) as stage:
            write_text(stage / "b.txt", "two")
            raise RuntimeError("the writer failed")
    assert sorted(p.name for p in out.iterdir()) == [listed, "a.txt"]  # the old one
    with staged_folder(out) as stage:
        write_text(stage / "b.txt", "two")
    assert sorted(p.name for p in out.iterdir()) == [listed, "b.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [".c.lock", "c"]


def test_figure_format_names_the_formats():
    from vibelab.errors import ParameterError
    from vibelab.io.output import figure_format

    assert figure_format("a/b.PNG") == "png" and figure_format("x.svg") == "svg"
    with pytest.raises(ParameterError, match=r"cannot write a figure as '\.xyz'.*\.png"):
        figure_format("p.xyz")


def test_a_campaign_given_as_input_protects_its_manifest_rig_and_runs(tmp_path, monkeypatch,
                                                                       capsys):
    # a command reading a campaign folder (as `identify DIR --out ...` does) must not
    # write over any file of it; a stand-in command writes its --out through io.output
    import argparse

    from vibelab import cli
    from vibelab.io.output import write_text

    camp = tmp_path / "camp"
    camp.mkdir()
    (camp / "bench.toml").write_text(RIG, encoding="utf-8")
    write_run(camp / "r1.tdms")
    (camp / "runs.toml").write_text('rig = "bench.toml"\n[[runs]]\nfile = "r1.tdms"\n'
                                    'experiment = "max_velocity"\nsystem = "motor"\n')

    def build():
        parser = cli._Parser(prog="vibelab")
        sub = parser.add_subparsers(dest="command")
        p = sub.add_parser("identify")
        p.add_argument("directory")
        p.add_argument("--out")
        p.set_defaults(func=lambda args: write_text(args.out, "result") and 0)
        return parser

    monkeypatch.setattr(cli, "build_parser", build)
    assert isinstance(build(), argparse.ArgumentParser)
    before = digest(camp)
    for target in ("runs.toml", "bench.toml", "r1.tdms", "r1.tdms_index"):
        if target == "r1.tdms_index":
            (camp / target).write_bytes(b"index")
            before = digest(camp)
        assert cli.main(["identify", str(camp), "--out", str(camp / target)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "refusing to write over an input" in err, target
    assert digest(camp) == before
    assert cli.main(["identify", str(camp), "--out", str(camp / "result.txt")]) == 0
