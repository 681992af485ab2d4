"""Former home of the rig model and its parser: deprecated, removed in vibelab 0.2.

The model (``Rig``, the specs, the vocabularies) is :mod:`vibelab.rig`; the
``rig.toml`` / ``runs.toml`` formats (``load_rig``, ``thesis_rig``,
``THESIS_RIG_TOML``) are :mod:`vibelab.io.manifests`. This module binds exactly their
public names, and importing it warns (:class:`DeprecationWarning`).
"""

import warnings

from .. import rig as _model
from ..rig import *  # noqa: F403
from . import manifests as _manifests
from .manifests import *  # noqa: F403

__all__ = [*_model.__all__, *_manifests.__all__]

warnings.warn("vibelab.io.rig is deprecated and is removed in vibelab 0.2; import "
              "vibelab.rig (the rig model) or vibelab.io.manifests (rig.toml, runs.toml)",
              DeprecationWarning, stacklevel=2)
