"""Control characters from a file never reach the terminal raw, and errors stay one line.

A TDMS file's group, channel and property text can hold anything: ``\\x1b[2J`` clears a
terminal, ``\\r`` overwrites the line, ``\\nvibelab: error: forged`` forges a line of its
own. Before the fix ``vibelab info`` printed them as they were, and an error quoting a
group name with a line break was two lines. Now every such character is escaped
(:func:`vibelab.errors.printable`), in ``info`` and in the one-line error printer.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

from vibelab.cli import main
from vibelab.errors import ParameterError, VibelabError, printable

FORGED = "\nvibelab: error: forged"
#: every C0 control but the ones printable names, DEL, C1 (CSI 0x9b), bidi override
RAW = re.compile("[\x00-\x1f\x7f-\x9f\u202e]")


def hostile_tdms(path, group="Enc\x1b[2Joders", channel="Motor\rEncoder"):
    root = RootObject(properties={"description": f"bench run{FORGED}",
                                  "note\x1b]0;title\x07": "x\u202ey", "csi": "a\x9bb"})
    grp = GroupObject(group, properties={})
    ch = ChannelObject(group, channel, np.arange(100, dtype=np.float64),
                       properties={"wf_increment": 0.001, "wf_start_offset": 0.0,
                                   "unit_string": "V\x1b[31m"})
    with TdmsWriter(path) as w:
        w.write_segment([root, grp, ch])
    return path


def test_printable_escapes_controls_and_keeps_text():
    assert printable("a\x1b[2Jb") == "a\\x1b[2Jb"
    assert printable("1\r\n2\t3") == "1\\r\\n2\\t3"
    assert printable("\x00\x7f\x85\x9b") == "\\x00\\x7f\\x85\\x9b"
    assert printable("r\u202eevil\u2028") == "r\\u202eevil\\u2028"
    assert printable("Motordrehzahl ü, 電動機, µs") == "Motordrehzahl ü, 電動機, µs"
    once = printable("x\x1b\ny")
    assert printable(once) == once  # idempotent
    assert printable(3.5) == "3.5"


def test_info_prints_no_control_character_from_the_file(tmp_path, capsys):
    path = hostile_tdms(tmp_path / "run.tdms")
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert not RAW.search(out.replace("\n", ""))
    # every line is one of info's own: the forged one is part of the property's line
    assert not any(line.startswith("vibelab: error") for line in out.splitlines())
    assert "bench run\\nvibelab: error: forged" in out
    assert "[Enc\\x1b[2Joders]" in out and "Motor\\rEncoder" in out
    assert "note\\x1b]0;title\\x07" in out and "x\\u202ey" in out and "a\\x9bb" in out
    assert "V\\x1b[31m" in out


def test_info_columns_align_after_escaping(tmp_path, capsys):
    path = tmp_path / "two.tdms"
    chans = [ChannelObject("G", name, np.zeros(10), properties={"wf_increment": 0.01})
             for name in ("a\x1bb", "longer_name")]
    with TdmsWriter(path) as w:
        w.write_segment([RootObject(), GroupObject("G"), *chans])
    assert main(["info", str(path)]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "<-" in ln]
    assert len(lines) == 2 and len({ln.index("<-") for ln in lines}) == 1


def test_an_error_quoting_a_group_name_with_a_line_break_is_one_line(tmp_path, capsys):
    path = hostile_tdms(tmp_path / "run.tdms", group="Encoders\nvibelab: error: forged",
                        channel="Motor\x1b[2JEncoder")
    # the channel asked for is not there: the error lists the file's channels
    assert main(["spectrum", str(path), "--channel", "nosuch"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("vibelab: error: ")
    assert not RAW.search(err[:-1])
    assert "Encoders\\nvibelab: error: forged" in err and "Motor\\x1b[2JEncoder" in err


def test_an_error_message_with_a_raw_line_break_is_one_line(capsys):
    # the library's own messages that quote a file may carry a line break
    err = VibelabError("line one\nline two\r", path="f\x1b.tdms", hint="fix\tit")
    assert err.one_line() == "f\\x1b.tdms: line one\\nline two\\r (fix\\tit)"
    assert "\n" not in str(err)
    with pytest.raises(ParameterError, match=r"bad \\nthing"):
        raise ParameterError("bad \nthing")


def test_a_warning_quoting_a_file_is_escaped(capsys):
    from vibelab.cli import _WarningPrinter

    _WarningPrinter("f.tdms")("channel 'a\x1b[2J' has\x9b no unit", UserWarning, "x", 1)
    err = capsys.readouterr().err
    assert err == "vibelab: warning: f.tdms: channel 'a\\x1b[2J' has\\x9b no unit\n"
