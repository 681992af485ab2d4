"""Figures of the velocity of an encoder angle and of the cutoff chosen for it.

The ``.plot()`` methods of :mod:`vibelab.kinematics`'s results call these.
"""

from __future__ import annotations

__all__ = ["cutoff_plot", "velocity_plot"]


def cutoff_plot(selection, ax=None):
    """Why this cutoff: the residual curve with its noise line, or the PSD and its floor.

    Residual method: ``R(fc)`` against the candidate cutoffs [Hz], the fitted noise
    line, its intercept and fit range shaded; spectrum methods: the PSD on a log
    axis with the noise floor. A vertical line marks :attr:`cutoff_hz` in both.

    Parameters
    ----------
    selection : vibelab.kinematics.CutoffSelection
        The cutoff selection drawn.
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
    if selection.method == "residual":
        ax.plot(selection.cutoffs, selection.residuals, "k-", label="residual R(fc)")
        slope, icpt = selection.fit
        ax.plot(selection.cutoffs, icpt + slope * selection.cutoffs, "b--", label="noise line")
        ax.axhline(icpt, color="b", lw=0.8, label=f"intercept a = {icpt:.3g}")
        ax.axvspan(*selection.fit_range, color="0.9", label="fit range")
        ax.set_xlabel("cutoff [Hz]")
        ax.set_ylabel("RMS residual")
    else:
        ax.semilogy(selection.frequencies, selection.psd, "k-", label="PSD")
        ax.axhline(selection.noise_floor, color="b", ls="--", label="noise floor")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("PSD")
    ax.axvline(selection.cutoff_hz, color="C3", label=f"cutoff {selection.cutoff_hz:.4g} Hz")
    ax.set_title(f"cutoff selection ({selection.method})")
    ax.legend(fontsize=7)
    return ax


def velocity_plot(estimate, ax=None):
    """The estimate with its +/- bound band; returns the axes.

    :attr:`values` against :attr:`time` [s], with ``values +/- bound`` shaded;
    y in [rad/s] (``order=1``) or [rad/s^2] (``order=2``).

    Parameters
    ----------
    estimate : vibelab.kinematics.VelocityEstimate
        The estimate drawn.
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
    t = estimate.time
    ax.plot(t, estimate.values, "k-", lw=0.8, label="estimate")
    ax.fill_between(t, estimate.values - estimate.bound, estimate.values + estimate.bound,
                    color="C0", alpha=0.3, label="quantisation bound")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("rad/s" if estimate.order == 1 else "rad/s^2")
    ax.legend()
    return ax
