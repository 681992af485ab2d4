"""The report, and the pipeline copying cached figures, read only what the output folder
holds: regular files inside it, by relative path, never through a link, bounded, and a
figure only when it is a PNG. Everything else is refused with one warning, quickly.
"""

from __future__ import annotations

import base64
import json
import os
import signal
import warnings
from contextlib import contextmanager

import pytest
from test_pipeline import DOUBLES, _subset  # the tests folder
from test_report import PNG, _folder

from vibelab import pipeline
from vibelab.errors import FileFormatError
from vibelab.io import FileFormatWarning
from vibelab.io.safe_read import PNG_SIGNATURE, read_inside
from vibelab.report import render_report

SECRET = b"root:x:0:0:secret-of-the-host:/root:/bin/bash\n"


@contextmanager
def deadline(seconds: int):
    """Fail (instead of hanging the suite) if the block takes longer than ``seconds``."""
    def boom(*_):
        raise TimeoutError(f"took more than {seconds} s: a read blocked")
    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _set_figure(out, value):
    doc = json.loads((out / "details.json").read_text())
    doc["runs"][0]["figure"] = value
    (out / "details.json").write_text(json.dumps(doc))


def _render_warned(out):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with deadline(20):
            page = render_report(out)
    return page, [w for w in caught if issubclass(w.category, FileFormatWarning)]


@pytest.fixture()
def outside(tmp_path):
    """A file outside the output folder: a host secret that happens to be a valid PNG
    (so that only the path rules, not the signature check, can keep it out)."""
    path = tmp_path / "secret.png"
    path.write_bytes(PNG + SECRET)
    return path


def _leaked(page: str) -> bool:
    return SECRET in b"".join(base64.b64decode(s) for s in
                              __import__("re").findall(r"base64,([A-Za-z0-9+/=]+)", page))


@pytest.mark.parametrize("kind", ["absolute", "dotdot", "dev-zero", "symlink-file",
                                  "symlink-dir", "fifo", "not-png", "folder"])
def test_a_figure_that_is_not_a_png_inside_out_is_refused(tmp_path, outside, kind):
    out = _folder(tmp_path)
    if kind == "absolute":
        _set_figure(out, str(outside))
    elif kind == "dotdot":
        _set_figure(out, "../secret.png")
    elif kind == "dev-zero":
        _set_figure(out, "/dev/zero")
    elif kind == "symlink-file":
        (out / "fig" / "run000.png").unlink()
        (out / "fig" / "run000.png").symlink_to(outside)
    elif kind == "symlink-dir":
        (outside.parent / "elsewhere").mkdir()
        (outside.parent / "elsewhere" / "run000.png").write_bytes(outside.read_bytes())
        (out / "fig" / "run000.png").unlink()
        (out / "fig2").symlink_to(outside.parent / "elsewhere")
        _set_figure(out, "fig2/run000.png")
    elif kind == "fifo":
        os.mkfifo(out / "fig" / "pipe.png")
        _set_figure(out, "fig/pipe.png")
    elif kind == "not-png":
        (out / "fig" / "run000.png").write_bytes(SECRET)
    elif kind == "folder":
        _set_figure(out, "fig")
    page, caught = _render_warned(out)
    assert len(caught) == 1, [str(w.message) for w in caught]
    assert "leaves it out" in str(caught[0].message)
    assert "was refused" in page
    assert not _leaked(page) and b"secret-of-the-host" not in page.encode()
    # the other figure (the system's) is still there
    assert page.count("data:image/png;base64,") == 1


def test_a_genuine_figure_is_inlined_without_a_warning(tmp_path):
    page, caught = _render_warned(_folder(tmp_path))
    assert not caught
    assert base64.b64encode(PNG).decode() in page


def test_the_ppf_file_named_by_results_is_read_only_inside_out(tmp_path):
    out = _folder(tmp_path)
    doc = json.loads((out / "results.json").read_text())
    doc["systems"]["motor"]["ppf_file"] = "/dev/zero"
    (out / "results.json").write_text(json.dumps(doc))
    page, caught = _render_warned(out)
    assert len(caught) == 1 and "/dev/zero" in str(caught[0].message)
    assert "55.12" not in page  # the configuration was not read


def test_read_inside_bounds(tmp_path):
    (tmp_path / "a.png").write_bytes(PNG)
    assert read_inside(tmp_path, "a.png", signature=PNG_SIGNATURE) == PNG
    assert read_inside(tmp_path, "./a.png", max_bytes=len(PNG)) == PNG
    with pytest.raises(FileFormatError, match=r"a\.png: is \d+ bytes, more than the 10"):
        read_inside(tmp_path, "a.png", max_bytes=10)
    big = tmp_path / "big.png"  # sparse: refused from its size, before a byte is read
    with open(big, "wb") as fh:
        fh.write(PNG_SIGNATURE)
        fh.truncate(1 << 40)
    with deadline(5), pytest.raises(FileFormatError, match="more than the"):
        read_inside(tmp_path, "big.png")
    for bad, match in [("", "not a relative file name"), ("/etc/passwd", "not a path inside"),
                       ("a/../../x", "not a path inside"), (3, "must be a string"),
                       ("nothere.png", "cannot be read"), ("a.png/x", "not a folder inside")]:
        with pytest.raises(FileFormatError, match=match):
            read_inside(tmp_path, bad)
    with pytest.raises(FileFormatError, match="not the expected format"):
        read_inside(tmp_path, "a.png", signature=b"GIF8")
    with pytest.raises(FileFormatError, match="cannot open the folder"):
        read_inside(tmp_path / "none", "a.png")


def test_pipeline_does_not_copy_a_cached_figure_that_is_a_link(tmp_path, outside):
    """A ``.cache/*.png`` replaced by a link to a file outside is not copied into fig/
    nor into the report; the rerun refuses that cache entry with one warning naming it
    (the run is analysed again and its figure drawn anew)."""
    camp = _subset(tmp_path / "camp", {"single_step": 1, "daq_validation": 1})
    out = tmp_path / "out"
    pipeline.identify_campaign(camp, out, jobs=1, **DOUBLES)
    pngs = sorted(p for p in (out / ".cache").glob("*.png"))
    assert len(pngs) == 2
    pngs[0].unlink()
    pngs[0].symlink_to(outside)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with deadline(60):
            pipeline.identify_campaign(camp, out, jobs=1, **DOUBLES)
    mine = [w for w in caught if issubclass(w.category, pipeline.CacheWarning)
            and "refused" in str(w.message)]
    assert len(mine) == 1 and pngs[0].name in str(mine[0].message)
    for p in (out / "fig").iterdir():
        assert not p.is_symlink() and SECRET not in p.read_bytes()
    assert not _leaked((out / "report.html").read_text())


def test_read_inside_refuses_what_is_not_a_regular_file(tmp_path, monkeypatch):
    os.mkfifo(tmp_path / "pipe")
    with deadline(5), pytest.raises(FileFormatError, match="pipe: is not a regular file"):
        read_inside(tmp_path, "pipe")
    (tmp_path / "dev").symlink_to("/dev/zero")
    with pytest.raises(FileFormatError, match=r"dev: cannot be read \(.*links are not followed"):
        read_inside(tmp_path, "dev")
    (tmp_path / "sub").mkdir()
    (tmp_path / "via").symlink_to(tmp_path / "sub")
    (tmp_path / "sub" / "a.png").write_bytes(PNG)
    assert read_inside(tmp_path, "sub/a.png") == PNG
    with pytest.raises(FileFormatError, match="'via' is not a folder inside"):
        read_inside(tmp_path, "via/a.png")
    # a file that grows between its size check and its read is refused too
    real_fstat = os.fstat

    def shrunk(fd):
        st = real_fstat(fd)
        return os.stat_result((st.st_mode, st.st_ino, st.st_dev, st.st_nlink, st.st_uid,
                               st.st_gid, 1, st.st_atime, st.st_mtime, st.st_ctime))
    monkeypatch.setattr(os, "fstat", shrunk)
    with pytest.raises(FileFormatError, match="grew beyond the 10 bytes"):
        read_inside(tmp_path, "sub/a.png", max_bytes=10)
