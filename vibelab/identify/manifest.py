"""A ``runs.toml`` draft for a folder of recorded runs, from what the files say.

Each file's experiment comes from its ``experiment`` property, else from its name (the
experiment's name or a short form of it, ``max_velocity_motor_01.tdms``,
``maxvel_drive_2.tdms``); its system from the ``system`` property, the name
(``motor`` / ``drive``) or a ``screw_angle`` channel; its parameters from the
properties named as the experiment's parameters. A run whose experiment cannot be told,
or which lacks a parameter its identification needs, is written as a comment that says
what is missing: a draft to complete, never a guess.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: section 4.2 (the procedures and
their parameters).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ConfigError, VibelabError
from ..io.formats import REGISTRY as FORMATS
from ..rig import EXPERIMENTS, SYSTEMS

__all__ = ["DraftRun", "draft_manifest", "RUN_SUFFIXES"]

#: File suffixes taken as runs: those of every registered file format, but a TDMS index
#: (it accompanies its ``.tdms`` file).
RUN_SUFFIXES = tuple(s for fmt in FORMATS.values() for s in fmt.suffixes
                     if s != ".tdms_index")

#: Short forms of the experiments' names in file names (besides the names themselves).
_ALIASES = {
    "daq_validation": ("daqval", "daq"),
    "displacement_validation": ("dispval", "displacement", "disp"),
    "velocity_validation": ("velval", "velocity_val"),
    "max_velocity": ("maxvel", "max_vel", "pullout"),
    "max_acceleration": ("maxacc", "max_acc", "jump"),
    "vibration_sweep": ("sweep",),
    "single_step": ("singlestep", "ringdown"),
    "ppf_tuning": ("ppf", "mippf"),
    "step_response": ("stepresp", "step_resp"),
}

#: What each analysis needs when the run has its command channels; without them the
#: command is rebuilt from every parameter of the experiment.
_NEEDED_WITH_COMMAND = {
    "daq_validation": ("step_interval_s",), "displacement_validation": (),
    "velocity_validation": (), "max_velocity": ("start_velocity_rad_s",),
    "max_acceleration": ("hold_target_s",), "vibration_sweep": (), "single_step": (),
    "ppf_tuning": ("omega_max_rad_s",), "step_response": ("setpoint_rad",),
}
_COMMAND_CHANNELS = ("command_velocity", "command_steps", "control_signal")


@dataclass
class DraftRun:
    """What a file says about its run.

    Attributes
    ----------
    file : str
        The file's name in the folder.
    experiment, system : str or None
        None: the file does not tell.
    params : dict
        The experiment's parameters the file's properties give (SI).
    missing : list of str
        What the draft cannot tell (the experiment, the system, parameters).
    source : dict
        Where the experiment and the system were read (``property``, ``name``,
        ``channels``).
    """

    file: str
    experiment: str | None
    system: str | None
    params: dict = field(default_factory=dict)
    missing: list = field(default_factory=list)
    source: dict = field(default_factory=dict)


def _from_name(stem: str) -> str | None:
    """The experiment the file name spells (its own name or a short form), or None."""
    s = stem.lower().replace("-", "_").replace(" ", "_")
    names = sorted(((n, e) for e in EXPERIMENTS for n in (e, *_ALIASES.get(e, ()))),
                   key=lambda p: -len(p[0]))
    for n, e in names:
        if re.search(rf"(^|_){re.escape(n)}(_|\d|$)", s):
            return e
    return None


def _draft_one(path: Path, rig) -> DraftRun:
    from .. import io
    from ..drive.experiments import EXPERIMENT_PARAMS

    try:
        summary = io.describe(path, rig=rig).to_dict()
    except VibelabError as exc:
        return DraftRun(path.name, None, None, missing=[f"the file cannot be read ({exc})"])
    props = dict(summary.get("file_properties") or {})
    channels = {c["name"] for r in summary["recordings"] for c in r["channels"]}
    run = DraftRun(path.name, None, None)
    exp = props.get("experiment")
    if isinstance(exp, str) and exp in EXPERIMENTS:
        run.experiment, run.source["experiment"] = exp, "property"
    else:
        exp = _from_name(path.stem)
        if exp is not None:
            run.experiment, run.source["experiment"] = exp, "name"
    sysp = props.get("system")
    tokens = set(re.split(r"[_\W]+", path.stem.lower()))
    if sysp in SYSTEMS:
        run.system, run.source["system"] = sysp, "property"
    elif len(tokens & set(SYSTEMS)) == 1:
        run.system, run.source["system"] = (tokens & set(SYSTEMS)).pop(), "name"
    elif "screw_angle" in channels:
        run.system, run.source["system"] = "drive", "channels"
    if run.experiment is None:
        run.missing.append("the experiment (no 'experiment' property, and the name does "
                           "not say)")
    if run.system is None:
        run.missing.append("the system (no 'system' property, no motor/drive in the "
                           "name, no screw_angle channel)")
    if run.experiment is None:
        return run
    defaults = EXPERIMENT_PARAMS[run.experiment]
    run.params = {k: props[k] for k in (*defaults, "daq_rate_hz", "timer_resolution_s",
                                        "loop_overhead_s") if k in props}
    has_command = bool(channels & set(_COMMAND_CHANNELS))
    needed = _NEEDED_WITH_COMMAND[run.experiment] if has_command else tuple(defaults)
    lacking = [k for k in needed if k not in run.params]
    if lacking:
        why = ("" if has_command else
               " (the run has no command channel: its command is rebuilt from them)")
        run.missing.append(f"parameter(s) {', '.join(lacking)}{why}")
    return run


def draft_manifest(directory, rig=None) -> tuple[str, list[DraftRun]]:
    """The text of a ``runs.toml`` draft for the runs in ``directory``.

    Parameters
    ----------
    directory : str or os.PathLike
        The folder of recorded runs (its files with a suffix of :data:`RUN_SUFFIXES`).
    rig : str or os.PathLike, optional
        The rig.toml, written as the manifest's ``rig`` (relative to the folder when it
        is inside it); None: the folder's ``rig.toml`` if there is one.

    Returns
    -------
    text : str
        The manifest: a ``[[runs]]`` table per run the files tell completely, a comment
        per run they do not (the table to complete, and what is missing).
    runs : list of DraftRun
        What each file said, in file-name order.

    Raises
    ------
    ConfigError
        The folder does not exist or holds no run file.
    """
    from .. import io
    from ..io.manifests import toml_value

    d = Path(directory)
    if not d.is_dir():
        raise ConfigError("campaign folder not found", path=d,
                          hint="give the folder that holds the recorded runs")
    files = sorted(p for p in d.iterdir()
                   if p.is_file() and p.suffix.lower() in RUN_SUFFIXES)
    if not files:
        raise ConfigError("the folder holds no run file", path=d,
                          hint=f"runs are files ending in {', '.join(RUN_SUFFIXES)}")
    rig_line = None
    rig_obj = None
    if rig is not None:
        rig_obj = io.load_rig(rig)
        rp = Path(rig)
        try:
            rig_line = rp.resolve().relative_to(d.resolve()).as_posix()
        except ValueError:
            rig_line = str(rp.resolve())
    elif (d / "rig.toml").is_file():
        rig_obj = io.load_rig(d / "rig.toml")
        rig_line = "rig.toml"
    runs = [_draft_one(p, rig_obj) for p in files]
    ok = [r for r in runs if not r.missing]
    lines = ["# runs.toml draft written by vibelab manifest from what the files say; "
             "check it, complete the commented runs, then run vibelab identify", ""]
    if rig_line is not None:
        lines += [f"rig = {toml_value(rig_line)}", ""]
    else:
        lines += ['# rig = "rig.toml"   # no rig given: name the bench\'s rig.toml here', ""]
    lines.append(f"# {len(ok)} of {len(runs)} runs told completely by their files")
    lines.append("")
    for r in runs:
        table = ["[[runs]]", f"file = {toml_value(r.file)}",
                 f"experiment = {toml_value(r.experiment or '?')}",
                 f"system = {toml_value(r.system or '?')}", "[runs.params]",
                 *[f"{k} = {toml_value(v)}" for k, v in r.params.items()]]
        if r.missing:
            lines.append(f"# {r.file}: missing {'; '.join(r.missing)}")
            lines += [f"# {x}" for x in table]
        else:
            lines += table
        lines.append("")
    return "\n".join(lines), runs
