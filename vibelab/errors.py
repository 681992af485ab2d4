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

__all__ = [
    "VibelabError",
    "FileFormatError",
    "ChannelError",
    "TimebaseError",
    "ConfigError",
    "ParameterError",
    "SimulationError",
]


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
        """The error as ``<file>: <what is wrong> (<what to do>)``."""
        text = self.message
        if self.path is not None:
            text = f"{self.path}: {text}"
        if self.hint:
            text = f"{text} ({self.hint})"
        return text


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
