"""Former home of the rig model and its parser, kept importable for existing callers.

The model (``Rig``, the specs, the vocabularies) is :mod:`vibelab.rig`; the
``rig.toml`` / ``runs.toml`` formats are :mod:`vibelab.io.manifests`. This module
binds exactly their public names.
"""

from .. import rig as _model
from ..rig import *  # noqa: F403
from . import manifests as _manifests
from .manifests import *  # noqa: F403

__all__ = [*_model.__all__, *_manifests.__all__]
