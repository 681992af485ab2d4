"""One run: read it, merge its parameters, and dispatch to the experiment's analysis.

Parameters come from the file's properties (simulated runs carry them, docs/formats.md
*File contracts*) and are overridden by the ``params`` argument (a manifest's
``[runs.params]``, or ``--param`` flags); the experiment and system likewise.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from ..errors import ParameterError
from ..experiments import get as _experiment
from ..experiments import role_table
from ..recording import Recording
from ..rig import EXPERIMENTS, SYSTEMS  # the vocabularies, from the registry
from ._base import _RESULT_TYPES, RunAnalysis, RunResult

__all__ = ["EXPERIMENTS", "analyse_run", "analyse_file", "run_properties", "result_type",
           "result_types"]

def _analysers():
    """The analysers by experiment: the registry's ``analyse`` role (a live view).

    The modules that register one are imported here, on first use, so that reading a
    run's experiment name needs no analysis.
    """
    from . import limits, motor, ppf, step_response, sweep, validation  # noqa: F401

    return role_table("analyse")


def result_type(experiment: str) -> type:
    """The typed result of an experiment's runs.

    Parameters
    ----------
    experiment : str
        The experiment's name.

    Returns
    -------
    type
        The :class:`~vibelab.identify.RunResult` subclass declared beside its analyser
        (the analysers' modules are imported first); ``RunResult`` itself, the generic
        holder, for an experiment without one.
    """
    _analysers()
    return _RESULT_TYPES.get(experiment, RunResult)


def result_types() -> Mapping[str, type]:
    """Every declared result type by experiment (the analysers' modules imported).

    Returns
    -------
    Mapping of str to type
        Read-only: experiment name -> its :class:`~vibelab.identify.RunResult` subclass.
    """
    _analysers()
    return MappingProxyType(_RESULT_TYPES)


def run_properties(recordings) -> dict:
    """The file properties of a run (``meta["file_properties"]`` of its first clock).

    Parameters
    ----------
    recordings : Recording or mapping of str to Recording
        One clock of a run, or all of them (as :func:`vibelab.io.read_all` gives).

    Returns
    -------
    dict
        A copy of the first clock's file properties that has any; empty without.
    """
    if isinstance(recordings, Recording):
        recs = [recordings]
    elif isinstance(recordings, Mapping):
        recs = list(recordings.values())
    else:
        raise ParameterError(
            f"recordings must be a Recording or a dict of them, got {type(recordings).__name__}",
            hint="pass vibelab.io.read(...) or vibelab.io.read_all(...)")
    for rec in recs:
        props = rec.meta.get("file_properties")
        if props:
            return dict(props)
    return {}


def analyse_run(recordings, *, experiment: str | None, system: str | None,
                params: Mapping | None = None, rig=None, channel: str | None = None,
                path=None) -> RunAnalysis:
    """Analyse one run's recordings.

    Parameters
    ----------
    recordings : Recording or dict of Recording
        SI, canonical channel names (read with the rig).
    experiment, system : str or None
        None: from the file properties; a system neither gives is the experiment's
        default (:data:`vibelab.experiments.REGISTRY`: ``drive`` for vibration_sweep,
        else ``motor``).
    params : mapping, optional
        Override the file properties.
    rig : Rig, optional
        The apparatus (step angle, encoder resolution, motor constants).
    channel : str, optional
        The response channel of a step_response run (default ``motor_angle``).
    path : str, optional
        The file, for messages and the result.

    Raises
    ------
    ParameterError
        An unknown experiment or system, or one that cannot be told from the file.
    """
    props = run_properties(recordings)
    merged = {**props, **dict(params or {})}
    experiment = experiment or merged.get("experiment")
    system = system or merged.get("system")
    if experiment is None:
        raise ParameterError("the run does not say which experiment it is", path=path,
                             hint=f"give --experiment, one of {list(EXPERIMENTS)}")
    if experiment not in EXPERIMENTS:
        raise ParameterError(f"unknown experiment {experiment!r}", path=path,
                             hint=f"experiments are {list(EXPERIMENTS)}")
    if system is None:
        system = _experiment(experiment).default_system
    if system not in SYSTEMS:
        raise ParameterError(f"system must be 'motor' or 'drive', got {system!r}", path=path)
    analysers = _analysers()
    if experiment not in analysers:
        raise ParameterError(f"the {experiment} analysis is not available in this version",
                             path=path, hint=f"analysable: {sorted(analysers)}")
    from .command import with_command

    spath = None if path is None else str(path)
    recordings, cmd_info, cmd_warnings, _ = with_command(recordings, experiment, merged,
                                                         rig, spath)
    kw = {"system": system, "params": merged, "rig": rig, "path": spath}
    if experiment == "step_response" and channel is not None:
        kw["channel"] = channel
    out = analysers[experiment](recordings, **kw)
    if cmd_info is None:
        return out
    if cmd_info["rebuilt_channels"]:
        cmd_warnings = [f"no {', '.join(cmd_info['rebuilt_channels'])} channel(s): rebuilt "
                        "from the run's parameters and aligned to the encoder's first "
                        f"step (offset {1e3 * cmd_info['offset_s']:.2f} +/- "
                        f"{1e3 * cmd_info['offset_uncertainty_s']:.2f} ms)",
                        *cmd_warnings]
    return RunAnalysis(out.experiment, out.system, out.result,
                       {**out.evidence, "command": cmd_info},
                       (*cmd_warnings, *out.warnings), out.file, out.plotter)


def analyse_file(path, *, experiment: str | None = None, system: str | None = None,
                 params: Mapping | None = None, rig=None,
                 channel: str | None = None, group: str | None = None,
                 fs: float | None = None, time_unit: str | None = None) -> RunAnalysis:
    """Read a run (TDMS/CSV) with the rig and analyse it (:func:`analyse_run`).

    Parameters
    ----------
    path : str or os.PathLike
        The run's file (every clock is read, :func:`vibelab.io.read_all`).
    experiment, system : str or None
        None: from the file properties.
    params : mapping, optional
        Override the file properties.
    rig : Rig or str or os.PathLike, optional
        The apparatus, or its ``rig.toml``; None means the thesis rig (a warning in the
        result says so).
    channel : str, optional
        The response channel of a step_response run (default ``motor_angle``).
    group : str, optional
        Read only this clock (TDMS group) instead of every clock.
    fs : float, optional
        Sample rate for data without a usable time base (:func:`vibelab.io.read`'s
        ``fs=``). [Hz]
    time_unit : {"s", "ms", "us", "ns"}, optional
        Unit of a text file's time column when its header does not say.

    Returns
    -------
    RunAnalysis
        As :func:`analyse_run`.
    """
    from .. import io

    warn = None
    if rig is None:
        rig = io.thesis_rig()
        warn = "no rig given: read with the thesis rig"
    elif not hasattr(rig, "channels"):
        rig = io.load_rig(rig)
    if group is not None:
        rec = io.read(path, rig=rig, group=group, fs=fs, time_unit=time_unit)
        recs = {str(rec.meta.get("group") or group): rec}
    else:
        recs = io.read_all(path, rig=rig, fs=fs, time_unit=time_unit)
    out = analyse_run(recs, experiment=experiment, system=system, params=params, rig=rig,
                      channel=channel, path=str(path))
    if warn is not None:
        out = RunAnalysis(out.experiment, out.system, out.result, out.evidence,
                          (*out.warnings, warn), out.file, out.plotter)
    return out
