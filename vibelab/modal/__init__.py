"""Modal analysis of the feed drive: predicted modes (theory) and measured ones (estimate).

``theory`` holds pure SI array functions for the lateral (bending), axial and
torsional modes of the ball screw, the manufacturers' permissible speed, the DN
limit and buckling, and the stepper rotor's natural frequency, with thin wrappers
taking a :class:`vibelab.io.rig.Rig`. ``estimate`` finds modes, critical speeds and
the velocities to avoid in recorded or simulated runs.
"""

from . import theory

__all__ = ["theory"]
