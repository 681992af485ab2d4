"""Former name of :mod:`vibelab.modal.predict`: deprecated, removed in vibelab 0.2.

Every name is :mod:`vibelab.modal.predict`'s; new code imports from there (the rig's
modes) or from :mod:`vibelab.mechanics` (the formulas). Importing this module warns
(:class:`DeprecationWarning`).
"""

import warnings

from .predict import *  # noqa: F403
from .predict import __all__ as __all__  # noqa: F401

warnings.warn("vibelab.modal.theory is deprecated and is removed in vibelab 0.2; import "
              "vibelab.modal.predict (a rig's modes) or vibelab.mechanics (the formulas)",
              DeprecationWarning, stacklevel=2)
