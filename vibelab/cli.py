"""The ``vibelab`` console script: parses arguments and calls the library.

Each sub-command lives in a module of :mod:`vibelab.commands` that defines
``register(subparsers)``; the module adds its parser and sets ``func(args) -> int``.
This file only builds the parser, dispatches, and turns what goes wrong into what a
user should see:

* a :class:`~vibelab.errors.VibelabError` -> one line on stderr,
  ``vibelab: error: <file>: <what is wrong> (<what to do>)``, exit code 2; control
  characters in it (text from a file: a group name with a line break, a terminal
  escape) are escaped by :func:`vibelab.errors.printable`, as in warnings;
* a usage error -> one line, ``vibelab: error: <what argparse found> (see 'vibelab
  COMMAND --help')``, exit code 2 (an unknown flag points to the command's help);
* the Python keywords of the library's hints (``group=``, ``fs=``, ``time_unit=``) are
  shown as the command's flags (:func:`command_line_text`);
* a Python warning raised during the command (a damaged file read anyway, a timing
  oddity) -> one line per distinct warning, ``vibelab: warning: <file>: <what>``,
  never Python's printout with its source line; npTDMS's own log lines are silenced
  (the readers turn what matters in them into warnings);
* anything else is a bug and keeps its traceback (exit code 1).

Every command runs inside :func:`vibelab.io.output.protecting` with its inputs (the
data file, ``--rig``, a campaign manifest and the files it lists), so no output flag
can replace an input, whatever path it is spelled with.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import re
import sys
import warnings
from pathlib import Path

from . import __version__
from .errors import VibelabError, printable

__all__ = ["build_parser", "command_inputs", "command_line_text", "main"]

# Sub-command modules, in the order `vibelab --help` lists them.
COMMAND_MODULES = (
    "vibelab.commands.info",
    "vibelab.commands.signal",
    "vibelab.commands.modal",
    "vibelab.commands.levels",
    "vibelab.commands.simulate",
    "vibelab.commands.identify_run",
    "vibelab.commands.identify",
    "vibelab.commands.calibrate",
    "vibelab.commands.manifest",
    "vibelab.commands.report",
)

#: Argument names that hold a command's inputs (files it reads and must never replace).
INPUT_ARGS = ("path", "directory", "rig", "manifest", "runs")


#: Python keywords of the library's hints and the command-line flag that sets each.
KEYWORD_FLAGS = {"group": "--group", "fs": "--fs", "time_unit": "--time-unit",
                 "channels": "--channel", "rig": "--rig"}

_HINT_REWRITES = (
    # "fs= (or --fs HZ on the command line)", "time_unit='ms' (--time-unit ms)",
    # "group= (or --group)": the flag the parenthesis already names
    (re.compile(r"\b(\w+)=(?:'[^']*'|\S*?)\s*\((?:or )?(--[\w-]+(?: (?:HZ|ms|us|ns|s))?)"
                r"(?: on the command line)?\)"), r"\2"),
    (re.compile(r"\bleave time_unit out \(--time-unit\)"), "leave --time-unit out"),
    (re.compile(r"\btime_unit='(\w+)'"), r"--time-unit \1"),
    (re.compile(r",? or (?:use )?vibelab\.io\.read_all"), ""),
)
_KEYWORD = re.compile(r"(?<![\w.-])(" + "|".join(KEYWORD_FLAGS) + r")=(?=[\s),;]|$)")


def command_line_text(text: str, parser: argparse.ArgumentParser | None = None) -> str:
    """A library message with its Python keywords (``group=``, ``fs=``...) put as the
    command's flags (``--group``, ``--fs``...).

    A keyword is rewritten only when ``parser`` (the sub-command's) has its flag, so a
    hint never names a flag the command lacks; without a parser every known keyword is.

    Parameters
    ----------
    text : str
        An error's or warning's one line.
    parser : argparse.ArgumentParser, optional
        The sub-command's parser.

    Returns
    -------
    str
        The line as the command line should show it.
    """
    flags = None if parser is None else set(parser._option_string_actions)
    out = text
    for pattern, repl in _HINT_REWRITES:
        def sub(m, repl=repl):
            named = re.search(r"--[\w-]+", m.expand(repl)) if repl else None
            flag = named.group(0) if named else ""
            return m.group(0) if flags is not None and flag and flag not in flags else \
                m.expand(repl)
        out = pattern.sub(sub, out)

    def keyword(m):
        flag = KEYWORD_FLAGS[m.group(1)]
        return flag if flags is None or flag in flags else m.group(0)

    return _KEYWORD.sub(keyword, out)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr, exit code 2."""

    def error(self, message):  # noqa: D102 - argparse's hook
        text = printable(" ".join(str(message).split()))
        self.exit(2, f"vibelab: error: {text} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = _Parser(
        prog="vibelab",
        description="Vibration and signal analysis of stepper-driven ball-screw feed drives.",
    )
    parser.add_argument("--version", action="version", version=f"vibelab {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def _command_parser(parser, command):
    """The sub-command's parser (None for none)."""
    for action in parser._subparsers._group_actions if parser._subparsers else ():
        if isinstance(action, argparse._SubParsersAction):
            return action.choices.get(command)
    return None


def _manifest_files(manifest: Path) -> list[Path]:
    """The run files and the rig a ``runs.toml`` names (best effort: none for a bad one)."""
    import tomllib

    from .io.manifests import TOML_MAX_BYTES

    try:
        if manifest.stat().st_size > TOML_MAX_BYTES:  # load_runs refuses it, naming it
            return []
        doc = tomllib.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    runs = doc.get("runs") if isinstance(doc, dict) else None
    out = [manifest.parent / doc["rig"]] if isinstance(doc.get("rig"), str) else []
    for run in runs if isinstance(runs, list) else []:
        if isinstance(run, dict) and isinstance(run.get("file"), str):
            out.append(manifest.parent / run["file"])
    return out


def command_inputs(args) -> list[Path]:
    """The files a parsed command reads: what its outputs must never replace.

    The arguments of :data:`INPUT_ARGS` that name existing paths; for a TDMS file its
    ``.tdms_index``; for a campaign (a folder, or a ``runs.toml``) the manifest, its
    ``rig.toml``, the rig it names and every run file it lists.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (of :func:`build_parser`).
    """
    found: list[Path] = []
    for name in INPUT_ARGS:
        value = getattr(args, name, None)
        if not isinstance(value, str | os.PathLike):
            continue
        p = Path(value)
        if not p.exists():
            continue  # e.g. ``--rig thesis``, the built-in rig
        found.append(p)
        manifest = p / "runs.toml" if p.is_dir() else p
        if p.is_dir():
            found += [manifest, p / "rig.toml"]
        if manifest.name.endswith(".toml") and manifest.is_file():
            found += _manifest_files(manifest)
    return found + [p.with_name(p.name + "_index") for p in found
                    if p.suffix.lower() == ".tdms"]


class _WarningPrinter:
    """``warnings.showwarning`` for the command line: one line per distinct warning."""

    def __init__(self, path, parser=None):
        self.path = None if path is None else os.fspath(path)
        self.parser = parser
        self.seen: set[str] = set()

    def __call__(self, message, category, filename, lineno, file=None, line=None):
        text = command_line_text(" ".join(str(message).split()), self.parser)
        path = getattr(message, "path", None) or self.path
        if path is not None and not text.startswith(f"{os.fspath(path)}:"):
            text = f"{os.fspath(path)}: {text}"
        text = printable(text)  # a file's text may hold terminal controls
        if text in self.seen:
            return
        self.seen.add(text)
        print(f"vibelab: warning: {text}", file=sys.stderr)


def _nptdms_console_handler():
    """npTDMS's own stderr handler, if npTDMS is importable."""
    try:
        from nptdms.log import log_manager
    except ImportError:  # pragma: no cover - a dependency
        return None
    return getattr(log_manager, "console_handler", None)


def _run(args, parser=None) -> int:
    """Call the handler with its inputs protected and warnings turned into lines."""
    from .io.output import protecting

    printer = _WarningPrinter(getattr(args, "path", None) or getattr(args, "directory", None),
                              parser)
    # npTDMS prints decoding problems through its own stderr handler, attached to each
    # of its module loggers ("[nptdms.types WARNING] Error decoding string ..."), and
    # they propagate to the root's handlers: both are cut off for the command. Logger
    # levels are left alone, so handlers of a reader that turn npTDMS's records into
    # warnings still see every record.
    nptdms_log = logging.getLogger("nptdms")
    saved = nptdms_log.propagate
    console = _nptdms_console_handler()
    console_level = None if console is None else console.level
    nptdms_log.propagate = False
    if console is not None:
        console.setLevel(logging.CRITICAL + 1)
    try:
        with warnings.catch_warnings(), protecting(command_inputs(args)):
            if not sys.warnoptions:  # the user's own -W / PYTHONWARNINGS win
                warnings.simplefilter("always")  # dedup is the printer's
                for category in (DeprecationWarning, PendingDeprecationWarning,
                                 ImportWarning, ResourceWarning):
                    warnings.simplefilter("ignore", category)  # a developer's business
            warnings.showwarning = printer
            return int(args.func(args) or 0)
    finally:
        nptdms_log.propagate = saved
        if console is not None:
            console.setLevel(console_level)


def main(argv: list[str] | None = None) -> int:
    """Run the ``vibelab`` command line; returns the exit code.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``vibelab``; ``sys.argv[1:]`` when None.
    """
    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(argv)
        sub = _command_parser(parser, getattr(args, "command", None))
        if extra:  # an unknown flag: the command's own usage, not vibelab's
            (sub or parser).error(f"unrecognized arguments: {' '.join(extra)}")
    except SystemExit as exc:  # argparse exits on --help, --version and usage errors
        return int(exc.code or 0)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return _run(args, sub)
    except VibelabError as exc:
        # one line whatever the message holds (a group name with a line break, ESC)
        print(f"vibelab: error: {printable(command_line_text(exc.one_line(), sub))}",
              file=sys.stderr)
        return 2
    except BrokenPipeError:  # `vibelab info f | head`
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
