"""Modal analysis of the feed drive: predicted modes (predict) and measured ones (estimate).

``predict`` computes a rig's lateral (bending), axial and torsional modes, its
permissible speed and its stepper resonance from the formulas in
:mod:`vibelab.mechanics`, taking a :class:`vibelab.rig.Rig`; ``estimate`` finds modes,
critical speeds and the velocities to avoid in recorded or simulated runs.
``theory``, the former name of ``predict``, is deprecated (removed in vibelab 0.2): it
is imported only when asked for, and warns.
"""

from . import predict

__all__ = ["predict"]


def __getattr__(name):
    if name == "theory":  # deprecated: imported (and warning) only when asked for
        import importlib

        return importlib.import_module(".theory", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
