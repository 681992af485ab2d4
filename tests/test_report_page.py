"""What an engineer reads before flashing: the answer per system first, every structured
value as a table or a sentence, each experiment summarised with its runs collapsed.

The folders are written by hand (tests/test_report.py's ``_folder``), so every value the
page must show is known; ``extras=True`` adds the fields the twin check (``ppf_check``)
and the run planner (``next_runs``) write, ``extras=False`` leaves them out.
"""

from __future__ import annotations

import html
import json
import re

import pytest
from test_report import NEXT_RUNS, PPF_CHECK, _folder

from vibelab.cli import main
from vibelab.io.manifests import thesis_rig
from vibelab.report import render_report


def _text(page: str) -> str:
    """The page's visible text, tags removed, entities decoded, style left out."""
    body = re.sub(r"<style>.*?</style>", "", page, flags=re.S)
    return html.unescape(re.sub(r"<[^>]+>", " ", body))


#: ``key = value; key = value``: how structured values used to be dumped.
DUMP = re.compile(r"[\w\]]+ = [^;=]+; [\w ]+ = ")


def _rich(tmp_path, **kw):
    """A folder whose summary holds nested values of every shape."""
    out = _folder(tmp_path, **kw)
    doc = json.loads((out / "results.json").read_text())
    doc["systems"]["motor"]["dead_zone"] = {
        "counts": 930.0, "velocity_rad_s": 1.0, "criterion": "the lowest perfect move",
        "evidence": {"velocities_rad_s": [1.0, 5.0, 40.0], "perfect": [True, True, False],
                     "raised_out_of_band_rad_s": None}}
    doc["systems"]["motor"]["best_controller"] = {
        "controller": "pd", "kp": 4.0, "kd": 1.0, "feedback_rate_hz": 50.0,
        "settling_time_s": 1.076, "overshoot_percent": 1.9, "file": "step_04.tdms",
        "criterion": "stable, overshoot <= 5 %, then the shortest settling time"}
    doc["runs"][0]["result"]["window_s"] = [0.5, 1.0]
    doc["runs"][0]["result"]["nested"] = {"a_hz": 1.0, "b": [{"x": 1, "y": 2}]}
    (out / "results.json").write_text(json.dumps(doc))
    det = json.loads((out / "details.json").read_text())
    det["systems"]["motor"]["summary"] = {
        "stall_velocities_rad_s": [61.23456, 61.9], "stall_velocity_spread_rad_s": 0.33,
        "margin": 0.05, "acceleration_rad_s_per_step": 12.0,
        "max_jump_fit": {"degree": 2, "coefficients": [-0.002, -0.94, 35.9]},
        "rules": {"stall_velocity": "lowest set-point at loss of synchronism",
                  "acceleration": "parabola on the largest survived jumps"},
        "controller_table": [
            {"controller": "p", "kp": 5.0, "kd": 0.0, "settling_time_s": 0.23,
             "file": "step_03.tdms"},
            {"controller": "pd", "kp": 4.0, "kd": 1.0, "settling_time_s": 1.076,
             "file": "step_04.tdms"}],
        "displacement_bands": {"perfect_below_rad_s": 35.0, "fails_above_rad_s": 40.0,
                               "unreliable_rad_s": [35.0, 40.0]},
        "ppf_runs": [{"omega_max_rad_s": 40.0, "measured_max_velocity_rad_s": 35.9,
                      "stalled": False}, {"omega_max_rad_s": 50.0, "stalled": True}],
        "rotor": {"natural_frequency_hz": 242.3, "damping_ratio": 0.0042}}
    (out / "details.json").write_text(json.dumps(det))
    return out


def test_no_key_value_dumps_anywhere(tmp_path):
    """Every dict and list renders as a table, a list or a sentence."""
    text = _text(render_report(_rich(tmp_path, extras=True)))
    assert not DUMP.findall(text), DUMP.findall(text)[:3]
    assert "[[" not in text and "{'" not in text and '{"' not in text
    # the detector does find the old form
    assert DUMP.search("controller = pd; kp = 4; kd = 1")


def test_the_headline_comes_first_with_the_twin_check_and_next_runs(tmp_path):
    page = render_report(_rich(tmp_path, extras=True))
    head = page[page.index("id='system-motor'"):page.index("id='evidence-motor'")]
    assert page.index("id='system-motor'") < page.index("<section id='experiments'")
    # the configuration to flash, with units, from the TOML
    assert "flash <code>ppf_motor.toml</code> / <code>ppf_motor.h</code>" in head
    assert re.search(r"full-scale velocity ω_max.*?<td>55\.12</td><td>rad/s</td>", head)
    # its verification, as the twin check wrote it
    assert "Verified on the twin <code>4962ef4979311d53&hellip;</code>: held 2 of 2" in head
    assert "<td>reversal at full scale</td><td><span class='ok'>yes</span></td><td>3.25" in head
    assert "ω_max 59.5&nbsp;rad/s (configured 55.12&nbsp;rad/s)" in head
    assert "α 19" in head
    # stall and practical maximum with their spread, acceleration, bands as ranges
    assert "lowest of 2 max_velocity runs (61.23, 61.9 rad/s); spread 0.33&nbsp;rad/s" in head
    assert "<td>practical maximum<sup>1</sup></td><td>58.17&nbsp;rad/s</td>" in head
    assert "868.3&nbsp;rad/s²" in head and "12&nbsp;rad/s per step" in head
    assert "12&ndash;14.5</span>&nbsp;rad/s" in head
    # the dead zone: counts and velocity, the criterion in a footnote
    assert "930&nbsp;counts (1&nbsp;rad/s)" in head
    assert re.search(r"<p class='foot'><sup>\d</sup> the lowest perfect move</p>", head)
    # the best controller as a sentence
    assert ("PD kp 4, kd 1 at 50&nbsp;Hz feedback: settles in 1.076&nbsp;s, overshoot "
            "1.9&nbsp;%") in head
    # what to record next, with why
    assert "<code>max_velocity_motor_03.tdms</code> (max_velocity: ramp rate 2.5&nbsp;rad/s²)"\
        in head and NEXT_RUNS[0]["why"] in head


def test_without_the_twin_check_or_next_runs(tmp_path):
    page = render_report(_rich(tmp_path, extras=False))
    assert "Not verified: no twin check was run." in page
    assert "Record next" not in page and "Verified on" not in page


def test_a_failed_twin_check_says_why(tmp_path):
    out = _folder(tmp_path)
    doc = json.loads((out / "results.json").read_text())
    doc["systems"]["motor"]["ppf_check"] = dict(
        PPF_CHECK, verified=False, reason="the reversal slipped 4 steps",
        motions=[dict(PPF_CHECK["motions"][0], held=False)])
    (out / "results.json").write_text(json.dumps(doc))
    page = render_report(out)
    assert ("Not verified on the twin <code>4962ef4979311d53&hellip;</code>: the reversal "
            "slipped 4 steps (held 0 of 1 motions).") in page
    assert "<span class='failed'>no</span>" in page


def test_the_evidence_as_tables(tmp_path):
    page = render_report(_rich(tmp_path))
    ev = page[page.index("id='evidence-motor'"):]
    # the dead zone's evidence, and the max-jump curve, read left to right
    assert re.search(r"<th>velocity \[rad/s\]</th><td>1</td><td>5</td><td>40</td>", ev)
    assert "<td><span class='failed'>not perfect</span></td>" in ev
    assert re.search(r"<th>largest survived jump \[rad/s\]</th><td>36</td>", ev)
    # a nested summary value: a table, not a dump
    assert "<th>coefficients</th><td class='num'>-0.002, -0.94, 35.9</td>" in ev


def test_each_experiment_summary_first_runs_collapsed(tmp_path):
    page = render_report(_rich(tmp_path))
    sec = page[page.index("<section id='exp-max_velocity'"):]
    sec = sec[:sec.index("</section>")]
    lead = sec[:sec.index("<details class='runs'>")]
    assert "1 runs, 1 ok." in lead
    assert "stall at 61.23&nbsp;rad/s (runs: 61.23, 61.9 rad/s; spread 0.33&nbsp;rad/s)" in lead
    runs = sec[sec.index("<details class='runs'>"):]
    assert "<summary>The 1 runs: their table and 1 evidence figures</summary>" in runs
    assert "<th>stall velocity [rad/s]</th>" in runs  # a column per result key
    assert "<details class='zoom'><summary><img" in runs  # a thumbnail that opens
    # the controllers as a table, the best row marked
    sr = page[page.index("<section id='exp-ppf_tuning'"):]
    assert "<tr class='best'>" not in sr  # ppf_tuning has no controller table


def test_the_controller_table_marks_the_best(tmp_path):
    out = _rich(tmp_path)
    doc = json.loads((out / "results.json").read_text())
    doc["runs"][1]["experiment"] = "step_response"
    (out / "results.json").write_text(json.dumps(doc))
    page = render_report(out)
    sec = page[page.index("<section id='exp-step_response'"):]
    best = re.findall(r"<tr class='best'>(.*?)</tr>", sec)
    assert len(best) == 1 and "step_04.tdms" in best[0]


def test_beside_the_thesis_only_on_the_thesis_bench(tmp_path):
    out = _rich(tmp_path)
    assert "id='thesis'" not in render_report(out)
    doc = json.loads((out / "results.json").read_text())
    doc["rig"]["name"] = thesis_rig().name
    (out / "results.json").write_text(json.dumps(doc))
    page = render_report(out)
    sec = page[page.index("<section id='thesis'"):page.index("<section id='experiments'")]
    # the thesis's values as vibelab.thesis_data holds them (section 5.2.1, Table 5-2)
    assert "<td>motor: stall velocity</td><td>61.23&nbsp;rad/s</td><td>56.7&nbsp;rad/s</td>" \
        in sec
    assert "docs/simulator.md §7" in sec
    assert re.search(r"<th>max jump, thesis \[rad/s\]</th><td>30</td><td>38</td>", sec)
    assert re.search(r"<th>largest survived jump, here \[rad/s\]</th><td>36</td>", sec)
    # the PPF values and the controllers (Tables 5-4 to 5-9)
    assert "<td>motor: PPF full-scale velocity ω_max</td><td>55.12&nbsp;rad/s</td><td>80" \
        "&nbsp;rad/s (measured 58&nbsp;rad/s)</td><td>Table 5-4</td>" in sec
    assert "P kp 7: settles in 1.095&nbsp;s" in sec
    assert "<h4>motor: PD (Table 5-8)</h4>" in sec and sec.count("<tr>") > 30


def test_print_stylesheet(tmp_path):
    page = render_report(_folder(tmp_path))
    css = page[page.index("<style>"):page.index("</style>")]
    assert "@page{size:A4" in css
    printed = css[css.index("@media print"):]
    assert "break-inside:avoid" in printed and "details::details-content" in printed
    expanded = render_report(_folder(tmp_path / "x"), expanded=True)
    assert "<details class='runs' open>" in expanded and "<details class='runs'>" not in expanded


def test_pdf_without_a_browser_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    out = _folder(tmp_path)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.delenv("VIBELAB_CHROMIUM", raising=False)
    assert main(["report", str(out), "--pdf", str(tmp_path / "r.pdf")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "apt-get install -y chromium" in err and "--pdf" in err
    assert not (out / "report.html").exists() and not (tmp_path / "r.pdf").exists()


@pytest.mark.parametrize("name", ["results.json", "fig/run000.png"])
def test_pdf_never_replaces_an_input(tmp_path, capsys, monkeypatch, name):
    out = _folder(tmp_path)
    fake = tmp_path / "chromium"
    fake.write_text("#!/bin/sh\nfor a; do case $a in --print-to-pdf=*) "
                    "printf '%%PDF-1.4 fake' > \"${a#--print-to-pdf=}\";; esac; done\n")
    fake.chmod(0o755)
    monkeypatch.setenv("VIBELAB_CHROMIUM", str(fake))
    before = (out / name).read_bytes()
    assert main(["report", str(out), "--pdf", str(out / name)]) == 2
    assert "refusing to write over an input" in capsys.readouterr().err
    assert (out / name).read_bytes() == before
    assert main(["report", str(out), "--pdf", str(tmp_path / "ok.pdf")]) == 0
    assert (tmp_path / "ok.pdf").read_bytes() == b"%PDF-1.4 fake"


@pytest.mark.parametrize("script, match", [
    ("#!/bin/sh\necho 'cannot open display' >&2\nexit 1\n",
     r"printed no PDF \(cannot open display\)"),
    ("#!/bin/sh\nsleep 5\n", r"took more than 0\.5 s"),
    ("#!/nonexistent/interpreter\n", r"cannot run .*chromium"),
])
def test_pdf_when_the_browser_fails(tmp_path, monkeypatch, script, match):
    from vibelab.errors import ParameterError
    from vibelab.report import write_pdf

    out = _folder(tmp_path)
    fake = tmp_path / "chromium"
    fake.write_text(script)
    fake.chmod(0o755)
    monkeypatch.setenv("VIBELAB_CHROMIUM", str(fake))
    with pytest.raises(ParameterError, match=match):
        write_pdf(out, tmp_path / "r.pdf", timeout_s=0.5)
    assert not (tmp_path / "r.pdf").exists()
