"""Former name of :mod:`vibelab.io.text`, kept importable for existing callers.

Every name is :mod:`vibelab.io.text`'s (the LabVIEW measurement and CSV reader and the
CSV writer); new code imports from there.
"""

from . import text as _text
from .text import *  # noqa: F403

__all__ = list(_text.__all__)
