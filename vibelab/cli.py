"""The ``vibelab`` console script: parses arguments and calls the library.

Each sub-command lives in a module of :mod:`vibelab.commands` that defines
``register(subparsers)``; the module adds its parser and sets ``func(args) -> int``.
This file only builds the parser, dispatches, and turns what goes wrong into what a
user should see:

* a :class:`~vibelab.errors.VibelabError` -> one line on stderr,
  ``vibelab: error: <file>: <what is wrong> (<what to do>)``, exit code 2;
* a usage error -> one line, ``vibelab: error: <what argparse found> (see 'vibelab
  COMMAND --help')``, exit code 2;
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
import sys
import warnings
from pathlib import Path

from . import __version__
from .errors import VibelabError

__all__ = ["build_parser", "command_inputs", "main"]

# Sub-command modules, in the order `vibelab --help` lists them.
COMMAND_MODULES = (
    "vibelab.commands.info",
    "vibelab.commands.signal",
    "vibelab.commands.modal",
    "vibelab.commands.levels",
    "vibelab.commands.simulate",
    "vibelab.commands.identify_run",
    "vibelab.commands.identify",
    "vibelab.commands.report",
)

#: Argument names that hold a command's inputs (files it reads and must never replace).
INPUT_ARGS = ("path", "directory", "rig", "manifest", "runs")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr, exit code 2."""

    def error(self, message):  # noqa: D102 - argparse's hook
        text = " ".join(str(message).split())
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

    def __init__(self, path):
        self.path = None if path is None else os.fspath(path)
        self.seen: set[str] = set()

    def __call__(self, message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        path = getattr(message, "path", None) or self.path
        if path is not None and not text.startswith(f"{os.fspath(path)}:"):
            text = f"{os.fspath(path)}: {text}"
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


def _run(args) -> int:
    """Call the handler with its inputs protected and warnings turned into lines."""
    from .io.output import protecting

    printer = _WarningPrinter(getattr(args, "path", None) or getattr(args, "directory", None))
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
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits on --help, --version and usage errors
        return int(exc.code or 0)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return _run(args)
    except VibelabError as exc:
        print(f"vibelab: error: {exc.one_line()}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `vibelab info f | head`
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
