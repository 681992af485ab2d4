"""Figures of spectra, peaks, excitation lines and order tracking.

The ``.plot()`` methods of :mod:`vibelab.spectral`'s results call these (as
python-control's ``freqplot`` does for its responses); they draw, and compute nothing
the result does not hold.
"""

from __future__ import annotations

import numpy as np

from .tables import side_table

__all__ = ["spectrum_plot", "excitation_plot", "peaks_plot", "orders_plot"]


def spectrum_plot(spectrum, ax=None, *, db: bool | None = None):
    """Plot on ``ax`` (a new figure if None); returns the axes.

    Amplitude and PSD on a log magnitude axis (``db=True``: in dB re 1 unit), a
    spectrogram as an image, an FRF as its magnitude.

    Parameters
    ----------
    spectrum : vibelab.spectral.Spectrum
        The spectrum drawn.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default None: a new figure with one axes
        (:func:`matplotlib.pyplot.subplots`).
    db : bool, optional
        True: ``|values|`` in dB re 1 :attr:`unit` on a linear axis (``10 log10`` for
        a power quantity, ``20 log10`` otherwise). Default None (as False):
        ``|values|`` on a log axis. A spectrogram is always drawn in dB
        (``10 log10``) with a colour bar.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, or the new axes, drawn on.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    label = f"{spectrum.channel} {spectrum.kind} ({spectrum.scaling})"
    if spectrum.values.ndim == 2:
        vals = 10 * np.log10(np.maximum(spectrum.values, np.finfo(float).tiny))
        mesh = ax.pcolormesh(spectrum.times, spectrum.frequencies, vals, shading="auto")
        ax.figure.colorbar(mesh, ax=ax, label=f"dB re 1 {spectrum.unit}")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("frequency [Hz]")
        ax.set_title(label)
        return ax
    mag = np.abs(spectrum.values)
    if db:
        factor = 10 if spectrum.is_power else 20
        ax.plot(spectrum.frequencies, factor * np.log10(np.maximum(mag, np.finfo(float).tiny)),
                label=label)
        ax.set_ylabel(f"dB re 1 {spectrum.unit}")
    else:
        ax.semilogy(spectrum.frequencies, np.maximum(mag, np.finfo(float).tiny), label=label)
        ax.set_ylabel(f"{spectrum.kind} ({spectrum.scaling}) [{spectrum.unit}]")
    ax.set_xlabel("frequency [Hz]")
    ax.legend(fontsize=7, loc="lower left")
    # y tick labels a little further out: the lowest one and the x axis's first
    # ("0 Hz") otherwise touch in the corner of a narrow axes
    ax.tick_params(axis="y", pad=8)
    ax.set_xlim(left=0.0)  # no negative frequencies (nor their tick labels)
    return ax


def excitation_plot(lines, ax=None):
    """Vertical lines on ``ax`` (new figure if None); returns the axes.

    One dotted line per excitation frequency [Hz], labelled at the top; meant to be
    drawn over a spectrum plotted on the same axes.

    Parameters
    ----------
    lines : vibelab.spectral.ExcitationLines
        The lines drawn.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default None: a new figure with one axes
        (:func:`matplotlib.pyplot.subplots`).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, or the new axes, drawn on.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    for f, lab in zip(lines.frequencies, lines.labels, strict=True):
        ax.axvline(f, color="0.6", lw=0.8, ls=":")
        ax.annotate(lab, (f, 1.0), xycoords=("data", "axes fraction"), rotation=90,
                    va="top", fontsize=7)
    ax.set_xlabel("frequency [Hz]")
    return ax


def peaks_plot(peaks, ax=None):
    """The spectrum with accepted peaks (o) and excluded lines (x); returns the axes.

    :func:`spectrum_plot` of :attr:`spectrum` (when there is one), the accepted peaks
    as ``o`` and the excluded ones as ``x`` at (frequency [Hz], amplitude), and a
    table of them beside the axes.

    Parameters
    ----------
    peaks : vibelab.spectral.Peaks
        The peaks drawn (with their spectrum).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default None: a new figure with one axes
        (:func:`matplotlib.pyplot.subplots`).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, or the new axes, drawn on.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    if peaks.spectrum is not None:
        spectrum_plot(peaks.spectrum, ax=ax)
    for p in peaks.peaks:
        ax.plot(p.frequency_hz, p.amplitude, "o", color="C3")
    for p in peaks.excluded:
        ax.plot(p.frequency_hz, p.amplitude, "x", color="0.4")
    rows = [f"{p.frequency_hz:9.4g} Hz  {p.amplitude:9.3g}"
            + ("" if p.damping_ratio is None else f"  zeta {p.damping_ratio:.3g}")
            for p in peaks.peaks]
    rows += [f"{p.frequency_hz:9.4g} Hz  x {p.label}" for p in peaks.excluded]
    side_table(ax, "peaks (o), lines left out (x)", rows)
    return ax


def orders_plot(result, ax=None):
    """Order amplitudes and overall level against shaft speed; returns the axes.

    The overall RMS and each order's amplitude in [unit] against the block shaft
    speed [rad/s], on linear axes.

    Parameters
    ----------
    result : vibelab.spectral.OrderResult
        The order tracking drawn.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default None: a new figure with one axes
        (:func:`matplotlib.pyplot.subplots`).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, or the new axes, drawn on.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    ax.plot(result.speed, result.overall, "k-", label="overall (rms)")
    for j, o in enumerate(result.orders):
        ax.plot(result.speed, result.amplitudes[:, j], label=f"order {o:g} ({result.scaling})")
    ax.set_xlabel("shaft speed [rad/s]")
    ax.set_ylabel(f"{result.channel} [{result.unit}]")
    ax.legend()
    return ax
