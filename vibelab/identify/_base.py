"""What every identification module shares: the run's channels, parameters and results.

A run is analysed from a :class:`~vibelab.recording.Recording` (or the ``{clock:
Recording}`` dict that :func:`vibelab.io.read_all` gives) in SI units with canonical
channel names. :class:`RunAnalysis` is the one result type of a run: the numbers
(``result``), what they were found from (``evidence``), ``warnings``, and a figure.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .._json import json_safe
from ..errors import ChannelError, ParameterError
from ..recording import Recording

__all__ = ["RunAnalysis", "fit_title", "json_safe", "channel", "pick_recording", "number_param",
           "step_angle", "counts_per_rev"]


@dataclass(frozen=True, eq=False)
class RunAnalysis:
    """The identification of one run.

    Attributes
    ----------
    experiment, system : str
        Experiment name and ``"motor"`` or ``"drive"``.
    result : mapping
        The numbers, SI, the unit in each key's name.
    evidence : mapping
        Which samples, thresholds and intermediate values gave them.
    warnings : tuple of str
        Valid-but-odd things about the run (a fallback used, a short record).
    file : str or None
        The file analysed.
    plotter : callable, optional
        ``plotter(ax)`` draws the evidence (the run's arrays stay in the closure, out of
        :meth:`to_dict`).
    """

    experiment: str
    system: str
    result: Mapping
    evidence: Mapping = field(default_factory=dict)
    warnings: tuple = ()
    file: str | None = None
    plotter: Callable | None = None

    def __post_init__(self):
        object.__setattr__(self, "result", MappingProxyType(dict(self.result)))
        object.__setattr__(self, "evidence", MappingProxyType(dict(self.evidence)))
        object.__setattr__(self, "warnings", tuple(str(w) for w in self.warnings))

    def to_dict(self) -> dict:
        """``{"file", "experiment", "system", "result", "evidence", "warnings"}``, JSON-safe."""
        return {"file": self.file, "experiment": self.experiment, "system": self.system,
                "result": json_safe(self.result), "evidence": json_safe(self.evidence),
                "warnings": list(self.warnings)}

    def to_frame(self):
        """The result as a one-row DataFrame (list values kept as objects)."""
        import pandas as pd

        row = {"file": self.file, "experiment": self.experiment, "system": self.system}
        row.update(json_safe(self.result))
        return pd.DataFrame([row])

    def plot(self, ax=None):
        """The run's evidence figure, titled with the file and the experiment.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on. None (default): a new 8 x 4.5 in figure.

        Returns
        -------
        matplotlib.axes.Axes
            The axes, with what :attr:`plotter` draws (nothing without one), the title
            ``"<file name>: <experiment> (<system>)"`` and a legend if anything is
            labelled.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4.5))
        if self.plotter is not None:
            self.plotter(ax)
        name = self.file.replace("\\", "/").rsplit("/", 1)[-1] if self.file else "run"
        fit_title(ax, f"{name}: {self.experiment} ({self.system})")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
        return ax


#: Average advance of a character of DejaVu Sans (matplotlib's default), in ems, with
#: a little to spare: underscores and lower case run at 0.55-0.62 em.
_EM_PER_CHAR = 0.64


def fit_title(ax, text: str, *, fontsize: float = 11.0, min_fontsize: float = 6.5):
    """Set ``text`` as the axes' title at a size that keeps it inside the axes' width.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes (its position in the figure must be final).
    text : str
        The title; when one line would need less than ``min_fontsize``, it is broken
        after its first ``": "`` into two lines.
    fontsize : float, optional
        The largest size used [pt].
    min_fontsize : float, optional
        The smallest size used [pt].

    Returns
    -------
    matplotlib.text.Text
        The title.

    Notes
    -----
    The width of a line of ``n`` characters at size ``s`` is taken as
    ``0.64 n s`` [pt] (DejaVu Sans averages 0.55-0.62 em per character), so the size is
    ``min(fontsize, w / (0.64 n))`` for an axes ``w`` points wide; two lines are also
    kept inside the margin above the axes (line height 1.25 em, 6 pt pad).
    """
    fig = ax.figure
    pos = ax.get_position()
    width_pt = pos.width * fig.get_figwidth() * 72.0
    top_pt = (1.0 - pos.y1) * fig.get_figheight() * 72.0

    def size_for(lines):
        return width_pt / (_EM_PER_CHAR * max(1, max(len(line) for line in lines)))

    lines = [text]
    size = size_for(lines)
    if size < min_fontsize and ": " in text:
        lines = text.split(": ", 1)
        lines[0] += ":"
        size = min(size_for(lines), (top_pt - 6.0) / (2 * 1.25))
    return ax.set_title("\n".join(lines), fontsize=max(min_fontsize, min(fontsize, size)))


def pick_recording(recordings, needed: tuple[str, ...], path=None) -> Recording:
    """The recording (clock) that holds the ``needed`` channels.

    Raises
    ------
    ChannelError
        No clock holds them all; the message lists what the run has.
    """
    if isinstance(recordings, Recording):
        recs = {"": recordings}
    elif isinstance(recordings, Mapping):
        recs = dict(recordings)
    else:
        raise ParameterError(
            f"recordings must be a Recording or a dict of them, got {type(recordings).__name__}",
            hint="pass vibelab.io.read(...) or vibelab.io.read_all(...)")
    for rec in recs.values():
        if all(c in rec.channels for c in needed):
            return rec
    have = sorted({c for r in recs.values() for c in r.channels})
    missing = sorted({c for c in needed if not any(c in r.channels for r in recs.values())})
    if missing:
        raise ChannelError(f"the run has no {', '.join(missing)} channel", path=path,
                           hint=f"it has {have}; map the file's channels with a rig.toml")
    raise ChannelError(f"no clock of the run holds all of {list(needed)}", path=path,
                       hint="they must be sampled on one clock (resample one explicitly)")


def channel(rec: Recording, name: str, path=None) -> np.ndarray:
    """A channel's samples as a float array, or a ChannelError naming what there is."""
    if name not in rec.channels:
        raise ChannelError(f"the run has no {name} channel", path=path,
                           hint=f"it has {list(rec.channels)}")
    return np.asarray(rec[name], dtype=np.float64)


def number_param(params: Mapping, name: str, default=None, *, required=False,
                 positive=False, path=None) -> float | None:
    """A numeric run parameter, checked."""
    v = params.get(name, default)
    if v is None:
        if required:
            raise ParameterError(f"the run needs the parameter {name}", path=path,
                                 hint=f"give it with --param {name}=VALUE or in runs.toml")
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ParameterError(f"parameter {name} must be a number, got {v!r}",
                             path=path) from None
    if not math.isfinite(x) or (positive and x <= 0):
        need = "a finite number > 0" if positive else "a finite number"
        raise ParameterError(f"parameter {name} must be {need}, got {v!r}", path=path)
    return x


def step_angle(rig) -> float:
    """One full step of the rig's motor (200 steps/rev without a motor). [rad]"""
    spr = rig.motor.steps_per_rev if rig is not None and rig.motor is not None else 200
    return 2.0 * math.pi / spr


def counts_per_rev(rig, name: str = "motor_angle") -> float | None:
    """Counts per revolution of the rig's encoder channel ``name`` (None: unknown)."""
    if rig is None:
        return None
    spec = rig.channels.get(name)
    return float(spec.counts_per_rev) if spec is not None and spec.counts_per_rev else None


def check_length(rec: Recording, min_samples: int, what: str, path=None) -> None:
    """Refuse a record shorter than ``min_samples``."""
    if rec.n_samples < min_samples:
        raise ParameterError(
            f"the run is too short for {what}: {rec.n_samples} samples, "
            f"needs at least {min_samples}", path=path,
            hint="record longer, or check the file is complete")
