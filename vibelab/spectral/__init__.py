"""Spectra whose scaling is stated: amplitude spectrum, Welch PSD, spectrogram, FRF, peaks, orders.

Every spectrum comes back as a :class:`Spectrum` that names its ``kind``
(``"amplitude"``, ``"psd"``, ``"spectrogram"``, ``"frf"``), its ``scaling``
(``"peak"``, ``"rms"``, ``"density"``, ``"H1"``, ``"H2"``), the window and the
frequency resolution, so nobody has to reverse-engineer a factor of 2 or sqrt(2).

Array functions take ``(x, fs, ...)`` with ``fs`` in Hz
and know nothing of files. The building blocks other modules use
(:mod:`vibelab.modal.estimate`) are

* :func:`find_peaks` / :func:`peaks_from_arrays` -- peaks with sub-bin frequency,
  half-power damping, SNR and prominence thresholds, excitation lines left out;
* :class:`ExcitationLines` -- labelled lines to leave out of the peak search (a
  stepper's, at a shaft speed, from :func:`vibelab.modal.excitation.excitation_lines`);
* :func:`order_analysis` -- order amplitudes and overall level against shaft speed
  for a run-up, with the encoder angle as the tachometer;
* overall levels: :func:`rms`, :func:`peak`, :func:`peak_to_peak`, :func:`crest_factor`
  (time domain) and :func:`band_rms` (from the spectrum, with the window's equivalent
  noise bandwidth).

The package is split along its seams: :mod:`~vibelab.spectral.estimators` (the
spectra), :mod:`~vibelab.spectral.peaks` (peaks and their criteria),
:mod:`~vibelab.spectral.levels` (overall levels) and :mod:`~vibelab.spectral.orders`
(excitation lines and order tracking); every name is imported from
:mod:`vibelab.spectral` as before. The figures are in :mod:`vibelab.plot.spectra`.
"""

from __future__ import annotations

from .estimators import (
    Spectrum,
    amplitude_spectrum,
    envelope_spectrum,
    frf,
    power_unit,
    spectrogram,
    stored_spectrum,
    welch_psd,
)
from .levels import band_rms, crest_factor, derived_peak, peak, peak_to_peak, rms
from .orders import ExcitationLines, OrderResult, order_analysis
from .peaks import (  # noqa: F401
    _ENV_NEAR,
    _ENV_POINTS,
    Peak,
    PeakCriteria,
    Peaks,
    _leakage_envelope,
    find_peaks,
    peaks_from_arrays,
    snr_threshold_db,
)

__all__ = [
    "Spectrum", "Peak", "Peaks", "PeakCriteria", "ExcitationLines", "OrderResult",
    "amplitude_spectrum", "envelope_spectrum", "welch_psd", "spectrogram", "frf", "find_peaks",
    "peaks_from_arrays", "snr_threshold_db", "order_analysis",
    "power_unit", "stored_spectrum", "rms", "peak", "derived_peak", "peak_to_peak",
    "crest_factor", "band_rms",
]


#: Names that moved to a layer above, and their new home: the spectral layer knows no
#: stepper (steps per revolution, microsteps).
_MOVED = {"excitation_lines": "vibelab.modal.excitation.excitation_lines"}


def __getattr__(name):
    if name in _MOVED:  # dropped in 0.1 (a deprecated alias would import modal, above)
        raise AttributeError(f"vibelab.spectral.{name} moved to {_MOVED[name]} in vibelab "
                             f"0.1; import it from there")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
