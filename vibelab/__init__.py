"""vibelab: vibration and signal analysis of stepper-driven ball-screw feed drives.

Ingest encoder and accelerometer logs (TDMS, LabVIEW text, CSV) into
:class:`~vibelab.recording.Recording` objects in SI units, filter and differentiate
them, compute spectra and modes, simulate the rig, and identify the stepper's
pre-processing filter. See ``README.md`` and ``docs/architecture.md`` for the layout.
"""

from importlib import metadata as _metadata

from .errors import VibelabError
from .recording import Recording

try:
    __version__ = _metadata.version("vibelab")
except _metadata.PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0+unknown"

__all__ = ["Recording", "VibelabError", "__version__"]
