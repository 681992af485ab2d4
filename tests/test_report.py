"""The HTML report formats an output folder: escaped, self-contained, computing nothing.

The folders here are written by hand, so what the report must show is known exactly
and does not depend on the identification.
"""

from __future__ import annotations

import base64
import json
import re

import pytest

from vibelab.cli import main
from vibelab.errors import FileFormatError, ParameterError
from vibelab.report import SECTION_IDS, load_output, render_report, write_report

HOSTILE = "<script>alert('x')</script>&.tdms"
# a 1x1 PNG
PNG = base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8Dw"
                       "HwAFBQIAX8jx0gAAAABJRU5ErkJggg==")


PPF_CHECK = {"verified": True, "twin": "4962ef4979311d539b2ba2caa3037e39d21767fc4b737ca8",
             "motions": [{"name": "reversal at full scale", "held": True,
                          "min_margin_steps": 3.25},
                         {"name": "dead-zone creep", "held": True, "min_margin_steps": 1.5}],
             "limits": {"omega_max_rad_s": 59.5, "alpha_rate": 19.0}}
NEXT_RUNS = [{"file": "max_velocity_motor_03.tdms", "experiment": "max_velocity",
              "system": "motor", "params": {"ramp_rate_rad_s2": 2.5},
              "why": "two stall set-points differ by more than the ramp resolution"}]


def _folder(tmp_path, *, ppf_text='[ppf]\nsystem = "motor"\nomega_max_rad_s = 55.125\n',
            extras=False):
    """An output folder written by hand; ``extras``: with ``ppf_check`` and
    ``next_runs`` (the fields the twin check and the run planner add)."""
    out = tmp_path / "out"
    (out / "fig").mkdir(parents=True)
    (out / "fig" / "run000.png").write_bytes(PNG)
    (out / "fig" / "motor_max_jump.png").write_bytes(PNG)
    results = {
        "vibelab_version": "9.9", "created": "2026-01-01T00:00:00Z",
        "rig": {"name": "bench <1>", "path": "rig.toml", "sha256": "ab" * 32},
        "runs": [
            {"file": "mv.tdms", "experiment": "max_velocity", "system": "motor",
             "status": "ok", "error": None,
             "result": {"stall_velocity_rad_s": 61.23456, "stalled": True}, "elapsed_s": 0.5},
            {"file": HOSTILE, "experiment": "ppf_tuning", "system": "motor",
             "status": "failed", "error": "bad <b>header</b> & more", "result": {},
             "elapsed_s": 0.0},
        ],
        "systems": {"motor": {
            "stall_velocity_rad_s": 61.23456, "practical_max_velocity_rad_s": 58.17,
            "max_jump_curve": [{"initial_velocity_rad_s": 0.0, "max_survived_jump_rad_s": 36.0,
                                "min_stalled_jump_rad_s": 37.0}],
            "acceleration_rad_s2": 868.3, "dead_zone": 500, "avoid_bands_rad_s": [[12.0, 14.5]],
            "best_controller": {"controller": "pd", "kp": 4.0}, "ppf_file": "ppf_motor.toml"}},
    }
    details = {
        "experiments": ["max_velocity", "ppf_tuning"],
        "cache": {"hits": 1, "analysed": 1},
        "runs": [{"figure": "fig/run000.png", "warnings": ["w <1>"], "history": ["read mv"]},
                 {"figure": None, "warnings": [], "history": ["read <x>: failed"]}],
        "systems": {"motor": {"figures": {"max_jump": "fig/motor_max_jump.png"},
                              "summary": {"fit": "parabola"}, "ppf": {"toml": "ppf_motor.toml",
                                                                      "header": "ppf_motor.h"}}},
        "provenance": {"files": [{"file": "mv.tdms", "sha256": "cd" * 32, "size_bytes": 10}],
                       "manifest": {"path": "runs.toml", "sha256": "ef" * 32},
                       "python": "3.11", "numpy": "2", "scipy": "1"},
    }
    if extras:
        results["systems"]["motor"]["ppf_check"] = PPF_CHECK
        results["next_runs"] = NEXT_RUNS
    (out / "results.json").write_text(json.dumps(results))
    (out / "details.json").write_text(json.dumps(details))
    (out / "ppf_motor.toml").write_text(ppf_text)
    return out


def test_all_text_is_escaped(tmp_path):
    page = render_report(_folder(tmp_path))
    assert "<script" not in page and "<b>" not in page
    assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt;&amp;.tdms" in page
    assert "bad &lt;b&gt;header&lt;/b&gt; &amp; more" in page
    assert "bench &lt;1&gt;" in page and "w &lt;1&gt;" in page


def test_self_contained(tmp_path):
    page = render_report(_folder(tmp_path))
    srcs = re.findall(r"""src=['"]([^'"]*)""", page)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert not re.search(r"https?://", page)
    assert "<link" not in page
    assert "default-src 'none'" in page  # the browser may fetch nothing


def test_sections_in_order_and_values_as_written(tmp_path):
    page = render_report(_folder(tmp_path))
    ids = [m for m in re.findall(r"<section id='([^']+)'", page)]
    fixed = [i for i in ids if i in SECTION_IDS]
    assert fixed == list(SECTION_IDS)
    assert ids.index("exp-max_velocity") < ids.index("failed")
    # numbers as the files hold them, to 4 significant digits; nothing derived
    assert "61.23" in page and "58.17" in page and "55.12" in page  # 55.125 from the TOML
    assert "12&ndash;14.5</span>&nbsp;rad/s" in page  # the band as a range, with its unit
    assert "PD kp 4" in page  # the best controller as a sentence


def test_report_follows_the_files(tmp_path):
    out = _folder(tmp_path)
    doc = json.loads((out / "results.json").read_text())
    doc["systems"]["motor"]["stall_velocity_rad_s"] = 12.5
    (out / "results.json").write_text(json.dumps(doc))
    row = "<td>stall velocity</td><td>{}&nbsp;rad/s</td>"
    assert row.format("61.23") in render_report(_folder(tmp_path / "a"))
    page = render_report(out)
    assert row.format("12.5") in page and row.format("61.23") not in page


def test_missing_figure_is_said_not_fatal(tmp_path):
    out = _folder(tmp_path)
    (out / "fig" / "run000.png").unlink()
    assert "figure fig/run000.png is missing" in render_report(out)


def test_without_details_json(tmp_path):
    out = _folder(tmp_path)
    (out / "details.json").unlink()
    page = render_report(out)
    assert "No details.json" in page and "mv.tdms" in page


@pytest.mark.parametrize("damage, error, match", [
    ("no-results", ParameterError, "holds no results.json"),
    ("results", FileFormatError, "results.json: not valid JSON"),
    ("details", FileFormatError, "details.json: not valid JSON"),
    ("ppf", FileFormatError, "ppf_motor.toml: not valid TOML"),
])
def test_unreadable_folder(tmp_path, damage, error, match):
    out = _folder(tmp_path)
    if damage == "no-results":
        (out / "results.json").unlink()
    else:
        name = {"results": "results.json", "details": "details.json", "ppf": "ppf_motor.toml"}
        (out / name[damage]).write_text("{[ not")
    with pytest.raises(error, match=match):
        load_output(out)


def test_write_report_and_cli(tmp_path, capsys):
    out = _folder(tmp_path)
    path = write_report(out)
    assert path == out / "report.html" and path.read_text().startswith("<!DOCTYPE html>")
    assert main(["report", str(out), "--html", str(tmp_path / "r.html")]) == 0
    assert capsys.readouterr().out.strip() == f"report: {tmp_path / 'r.html'}"
    assert (tmp_path / "r.html").read_text() == path.read_text()


@pytest.mark.parametrize("name", ["results.json", "details.json", "ppf_motor.toml",
                                  "fig/run000.png"])
def test_report_never_replaces_what_it_is_made_from(tmp_path, capsys, name):
    out = _folder(tmp_path)
    before = (out / name).read_bytes()
    with pytest.raises(ParameterError, match="refusing to write over an input"):
        write_report(out, out / name)
    assert main(["report", str(out), "--html", str(out / name)]) == 2
    assert "vibelab: error:" in capsys.readouterr().err
    assert (out / name).read_bytes() == before
    # its own earlier page is no input: writing it again is allowed
    assert write_report(out, out / "report.html") == out / "report.html"
