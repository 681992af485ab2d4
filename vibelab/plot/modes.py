"""Figures of measured and predicted modes, run-ups and a run's modal analysis.

The ``.plot()`` methods of :mod:`vibelab.modal`'s results call these; they draw, and
compute nothing the result does not hold.
"""

from __future__ import annotations

import numpy as np

from .spectra import spectrum_plot
from .tables import side_table

__all__ = ["modal_estimate_plot", "runup_plot", "run_analysis_plot", "modes_vs_position_plot",
           "drive_modes_plot", "mark_modes", "tone_tag"]


def tone_tag(tone) -> str:
    """A tone's short label for a figure: ``"tone, full-step x2"``, ``"tone"``, ``"line"``.

    Parameters
    ----------
    tone : vibelab.modal.estimate.Mode
        A line set apart (kind ``"tone"`` or ``"unresolved line"``).

    Returns
    -------
    str
        The label.
    """
    if tone.kind != "tone":
        return "line, unresolved"
    note = tone.note
    if note.startswith("on the ") and note.endswith(" excitation line"):
        return "tone, " + note[len("on the "): -len(" excitation line")].split(" (")[0]
    return "tone"


def mark_modes(ax, modes, tones):
    """Modes as dashed lines and tones as dotted ones on ``ax``, listed beside it.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes holding the spectrum.
    modes, tones : sequence of vibelab.modal.estimate.Mode
        The modes and the lines set apart.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    for m in modes:
        ax.axvline(m.frequency_hz, color="C3", lw=0.8, ls="--")
    for t in tones:
        ax.axvline(t.frequency_hz, color="0.6", lw=0.8, ls=":")
    several = len({m.channel for m in (*modes, *tones)}) > 1
    rows = [f"{m.frequency_hz:7.4g} Hz zeta "
            + (" n/a  " if m.damping_ratio is None else f"{m.damping_ratio:.4f}")
            + f" {m.kind}" + (f" [{m.channel}]" if several else "") for m in modes]
    rows += [f"{t.frequency_hz:7.4g} Hz {tone_tag(t)}"
             + (f" [{t.channel}]" if several else "") for t in tones]
    side_table(ax, "modes (--), tones (:)", rows)
    return ax


def modal_estimate_plot(estimate, ax=None):
    """The spectrum with the identified modes marked; returns the axes.

    :meth:`vibelab.spectral.Spectrum.plot` of :attr:`spectrum`, the modes as dashed
    and the tones as dotted vertical lines, and a table of them beside the axes.

    Parameters
    ----------
    estimate : vibelab.modal.estimate.ModalEstimate
        The modes drawn with their spectrum.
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
    spectrum_plot(estimate.spectrum, ax=ax)
    mark_modes(ax, estimate.modes, estimate.tones)
    return ax


def runup_plot(result, ax=None):
    """Level, baseline, threshold and avoid bands against speed; returns the axes.

    Log level [unit] against shaft speed [rad/s]: the overall level, its baseline,
    baseline + ``threshold_db``, each tracked order, the avoid bands shaded and the
    resonances as dashed lines, with a table of them beside the axes.

    Parameters
    ----------
    result : vibelab.modal.estimate.RunupResult
        The run-up drawn.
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
    ax.semilogy(result.speed_rad_s, result.level, "k-", label="overall level (rms)")
    ax.semilogy(result.speed_rad_s, result.baseline, "0.5", ls="--", label="baseline")
    ax.semilogy(result.speed_rad_s, result.baseline * 10 ** (result.threshold_db / 20), "0.5",
                ls=":", label=f"baseline + {result.threshold_db:g} dB")
    for j, o in enumerate(result.orders):
        ax.semilogy(result.speed_rad_s, result.order_amplitudes[:, j], lw=0.8,
                    label=f"order {o:g}")
    for lo, hi in result.avoid_bands_rad_s:
        ax.axvspan(lo, hi, color="C3", alpha=0.15)
    for r in result.resonances:
        ax.axvline(r.velocity_rad_s, color="C3", lw=0.8, ls="--")
    rows = [f"{r.velocity_rad_s:7.3g} rad/s"
            + ("" if r.speed_resolution_rad_s is None
               else f" +/- {0.5 * r.speed_resolution_rad_s:.2g}")
            + ("" if r.order is None else f" order {r.order:g}")
            for r in result.resonances]
    rows += [f"{e.velocity_rad_s:7.3g} rad/s edge maximum, not a resonance"
             for e in result.edge_maxima]
    rows += [f"avoid [{lo:.3g}, {hi:.3g}] rad/s" for lo, hi in result.avoid_bands_rad_s]
    side_table(ax, "resonances (--), avoid bands (shaded)", rows)
    ax.set_xlabel("shaft speed [rad/s]")
    ax.set_ylabel(f"level [{result.unit}]")
    ax.tick_params(axis="y", pad=8)  # clear of the first x tick label in the corner
    ax.legend(fontsize=7, loc="lower right")
    return ax


def run_analysis_plot(analysis, fig=None):
    """Spectra with modes (top) and, with an encoder, level vs speed (bottom).

    Parameters
    ----------
    analysis : vibelab.modal.estimate.RunAnalysis
        The run's analysis drawn.
    fig : matplotlib.figure.Figure, optional
        Figure to add the axes to (one row, two with a run-up); default None: a new
        :func:`matplotlib.pyplot.figure` 8 in wide and 3.5 in per row.
        :meth:`figure` passes a bare :class:`~matplotlib.figure.Figure`.

    Returns
    -------
    matplotlib.figure.Figure
        ``fig``, or the new figure, laid out (``tight_layout``).
    """
    import matplotlib.pyplot as plt

    rows = 2 if analysis.runup is not None else 1
    if fig is None:
        fig = plt.figure(figsize=(8, 3.5 * rows))
    ax = fig.add_subplot(rows, 1, 1)
    for est in analysis.estimates.values():
        spectrum_plot(est.spectrum, ax=ax)
    mark_modes(ax, analysis.modes, analysis.tones)
    from pathlib import PurePath

    source = PurePath(str(analysis.parameters.get("source") or "")).name or "run"
    channels = ", ".join(analysis.parameters.get("accel_channels") or ())
    ax.set_title(f"{source}: modes of {channels}", fontsize=9, loc="left")
    if analysis.runup is not None:
        ax2 = fig.add_subplot(rows, 1, 2)
        runup_plot(analysis.runup, ax=ax2)
        ax2.set_title(f"{source}: level of {analysis.parameters.get('level_channel')} "
                      f"against {analysis.parameters.get('angle_channel')} speed", fontsize=9,
                      loc="left")
    fig.tight_layout()
    return fig


def modes_vs_position_plot(result, ax=None):
    """Predicted curves (lines) with measured modes (markers); returns the axes.

    Each measured mode as an ``x`` at its nut position [m] and frequency [Hz], over
    :meth:`vibelab.modal.predict.DriveModes.plot` of :attr:`predicted` when there
    is one.

    Parameters
    ----------
    result : vibelab.modal.estimate.ModesVsPosition
        The measured modes drawn over the predicted.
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
    if result.predicted is not None:
        drive_modes_plot(result.predicted, ax=ax)
    df = result.to_frame()
    ax.plot(df["nut_position_m"], df["frequency_hz"], "kx", ms=6, label="measured")
    ax.set_xlabel("nut position [m]")
    ax.set_ylabel("frequency [Hz]")
    ax.legend(fontsize=7)
    return ax


def drive_modes_plot(modes, ax=None):
    """Predicted frequencies against nut position; lateral modes as lines.

    Axial (eq. 2.1) and drive-line torsional frequencies [Hz] against nut position
    [m] on a log frequency axis; the lateral (bending) modes and the rotor's natural
    frequency (when finite), which do not depend on the nut position, as horizontal
    lines.

    Parameters
    ----------
    modes : vibelab.modal.predict.DriveModes
        The predicted modes drawn.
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
    x = modes.nut_positions_m
    ax.plot(x, modes.axial_frequencies_hz, "o-", label="axial (eq. 2.1)")
    for i in range(modes.torsional_frequencies_hz.shape[1]):
        ax.plot(x, modes.torsional_frequencies_hz[:, i], "--",
                label=f"drive-line mode {i + 1}")
    for i, f in enumerate(modes.lateral_frequencies_hz):
        ax.axhline(f, color="k", lw=0.8, ls=":")
        ax.annotate(f"lateral {i + 1}", (x[0], f), fontsize=7, va="bottom")
    if np.isfinite(modes.motor_natural_frequency_hz):
        ax.axhline(modes.motor_natural_frequency_hz, color="r", lw=0.8,
                   label="rotor sqrt(N T/J)")
    ax.set_xlabel("nut position [m]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_yscale("log")
    ax.set_title(f"{modes.rig_name}: predicted modes ({modes.mounting})")
    ax.legend(fontsize=7)
    return ax
