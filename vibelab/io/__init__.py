"""File formats: the only part of vibelab that knows TDMS, LabVIEW text and CSV.

Public entry points:

* :func:`load_rig`, :func:`load_runs` -- ``rig.toml`` and ``runs.toml`` (:mod:`vibelab.io.rig`);
* :func:`check_timing` -- timing diagnostics of a time column (:mod:`vibelab.timing`).
"""

from ..timing import TimingReport, check_timing
from .rig import Campaign, Rig, RunSpec, load_rig, load_runs, thesis_rig

__all__ = [
    "Campaign",
    "Rig",
    "RunSpec",
    "TimingReport",
    "check_timing",
    "load_rig",
    "load_runs",
    "thesis_rig",
]
