"""Figures of vibelab's results, apart from the analysis that computes them.

Each result's ``.plot()`` method is a thin delegate to a function here (as
python-control's ``timeplot``/``freqplot``): :mod:`~vibelab.plot.spectra` (spectra,
peaks, excitation lines, orders), :mod:`~vibelab.plot.modes` (modal estimates, run-ups,
a run's analysis, predicted modes), :mod:`~vibelab.plot.velocity` (cutoff selection,
velocity with its bound) and :mod:`~vibelab.plot.tables` (the text beside an axes).
The functions take the result objects by their attributes and import none of the
analysis, so the analysis may import them; matplotlib is imported when drawing.
"""

from . import modes, spectra, tables, velocity

__all__ = ["modes", "spectra", "tables", "velocity"]
