"""Exceptions raised by vibelab.

Every error vibelab raises on purpose is a :class:`VibelabError`, itself a
:class:`ValueError`, so callers that do not know vibelab can still catch it.
An error carries three parts, which the CLI prints on one line as
``vibelab: error: <file>: <what is wrong> (<what to do>)``:

* ``path``: the file (or manifest) the problem is in, or ``None``;
* ``message``: what is wrong;
* ``hint``: what to do about it, or ``None``.
"""

from __future__ import annotations

import os
import re

__all__ = [
    "printable",
    "VibelabError",
    "FileFormatError",
    "ChannelError",
    "TimebaseError",
    "ConfigError",
    "ParameterError",
    "SimulationError",
]


#: What :func:`printable` escapes: the C0 controls (ESC, CR, LF, TAB ...), DEL, the C1
#: controls (CSI, NEL ...), the Unicode line and paragraph separators, and the
#: bidirectional embeddings, overrides and isolates that reorder a line on a terminal.
_UNPRINTABLE = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069]")
_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(match: re.Match) -> str:
    c = match[0]
    code = ord(c)
    return _NAMED.get(c) or (f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}")


def printable(text) -> str:
    """``text`` with every control character escaped, so it prints as one plain line.

    Text that comes from a file (a TDMS group, channel or property, a CSV header, a file
    name, an error message quoting them) may hold terminal controls: ``\\x1b[2J`` clears
    the screen, ``\\r`` overwrites a line, ``\\n`` forges a second one. Each such
    character is written as Python writes it in a string literal (``\\n``, ``\\r``,
    ``\\t``, ``\\x1b``, ``\\u202e``); everything else, non-ASCII letters included, is
    kept. Applying it twice changes nothing.

    Parameters
    ----------
    text : object
        What to print (converted with :class:`str`).

    Returns
    -------
    str
        The escaped text: no control character, no line break.
    """
    return _UNPRINTABLE.sub(_escape, str(text))


class VibelabError(ValueError):
    """Base class of every error vibelab raises on purpose.

    Parameters
    ----------
    message : str
        What is wrong.
    path : str or os.PathLike, optional
        The file the problem is in.
    hint : str, optional
        What the user can do about it.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | os.PathLike | None = None,
        hint: str | None = None,
    ):
        self.message = message
        self.path = None if path is None else os.fspath(path)
        self.hint = hint
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """The error as ``<file>: <what is wrong> (<what to do>)``, always one line.

        Control characters in any part (a line break in a message, a file name or a
        group name holding terminal escapes) are escaped by :func:`printable`.
        """
        text = str(self.message)
        if self.path is not None:
            text = f"{self.path}: {text}"
        if self.hint:
            text = f"{text} ({self.hint})"
        return printable(text)


class FileFormatError(VibelabError):
    """A data file cannot be read: wrong format, truncated, inconsistent."""


class ChannelError(VibelabError, KeyError):
    """A channel that was asked for is not there (the message lists those that are)."""

    # KeyError.__str__ quotes its argument; keep the readable message.
    __str__ = VibelabError.__str__


class TimebaseError(VibelabError):
    """The sample clock is missing, not uniform, or inconsistent."""


class ConfigError(VibelabError):
    """A ``rig.toml`` or ``runs.toml`` is invalid (the message names the key)."""


class ParameterError(VibelabError):
    """A function argument is out of range or inconsistent with the data."""


class SimulationError(VibelabError):
    """The simulator was asked for something it cannot do (or diverged)."""
