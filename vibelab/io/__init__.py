"""File formats: the only part of vibelab that knows TDMS, LabVIEW text, CSV, MATLAB, .npz.

Public entry points:

* :func:`load_rig`, :func:`load_runs` -- ``rig.toml`` and ``runs.toml``
  (:mod:`vibelab.io.manifests`);
* :func:`check_timing` -- timing diagnostics of a time column (:mod:`vibelab.timing`);
* :func:`read`, :func:`read_all`, :func:`iter_chunks`, :func:`write`, :func:`describe`
  -- recorded runs in TDMS, LabVIEW text, CSV, MATLAB .mat and NumPy .npz
  (:mod:`vibelab.io.core`; the formats are :mod:`vibelab.io.formats`);
* :class:`Run` -- every clock of a file (:func:`read_all`), :mod:`vibelab.io.run`.
"""

from ..rig import Campaign, Rig, RunSpec
from ..timing import TimingReport, check_timing
from ._common import FileFormatWarning, RigMatchWarning, TimingWarning
from .core import FileSummary, describe, iter_chunks, read, read_all, write
from .manifests import load_rig, load_runs, thesis_rig
from .run import Run
from .tdms import TruncatedFileWarning

__all__ = [
    "Campaign",
    "FileFormatWarning",
    "FileSummary",
    "Rig",
    "RigMatchWarning",
    "Run",
    "RunSpec",
    "TimingReport",
    "TimingWarning",
    "TruncatedFileWarning",
    "check_timing",
    "describe",
    "iter_chunks",
    "load_rig",
    "load_runs",
    "read",
    "read_all",
    "thesis_rig",
    "write",
]
