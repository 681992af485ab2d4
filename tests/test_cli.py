"""The console-script shell: --version, usage errors, and the one-line error contract."""

import argparse

import pytest

import vibelab
from vibelab import cli
from vibelab.errors import FileFormatError


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"vibelab {vibelab.__version__}"


def test_no_command_prints_help_and_exits_2(capsys):
    assert cli.main([]) == 2
    assert "usage: vibelab" in capsys.readouterr().err


def test_unknown_command_is_a_usage_error(capsys):
    assert cli.main(["no-such-command"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def _parser_with(handler):
    parser = argparse.ArgumentParser(prog="vibelab")
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("boom").set_defaults(func=handler)
    return parser


def test_vibelab_error_is_one_line_exit_2(monkeypatch, capsys):
    def handler(args):
        raise FileFormatError("ends mid-segment", path="run.tdms", hint="re-export the file")

    monkeypatch.setattr(cli, "build_parser", lambda: _parser_with(handler))
    assert cli.main(["boom"]) == 2
    err = capsys.readouterr().err
    assert err == "vibelab: error: run.tdms: ends mid-segment (re-export the file)\n"


def test_internal_bug_keeps_its_traceback(monkeypatch):
    def handler(args):
        raise ZeroDivisionError("bug")

    monkeypatch.setattr(cli, "build_parser", lambda: _parser_with(handler))
    with pytest.raises(ZeroDivisionError):
        cli.main(["boom"])
