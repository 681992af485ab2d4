"""Former name of :mod:`vibelab.io.text`: deprecated, removed in vibelab 0.2.

Every name is :mod:`vibelab.io.text`'s (the LabVIEW measurement and CSV reader and the
CSV writer); new code imports from there. Importing this module warns
(:class:`DeprecationWarning`).
"""

import warnings

from . import text as _text
from .text import *  # noqa: F403

__all__ = list(_text.__all__)

warnings.warn("vibelab.io.csv is deprecated and is removed in vibelab 0.2; import "
              "vibelab.io.text", DeprecationWarning, stacklevel=2)
