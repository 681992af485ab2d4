"""The thesis's programme (Cloutier 2014, section 4.2, Fig. 4-3) as a campaign folder.

:func:`campaign` runs every experiment of :mod:`vibelab.drive.experiments` over the
thesis's grids for both systems (:func:`_programme`, :data:`JUMP_GRID`) and writes the
files, a ``runs.toml`` manifest (:func:`vibelab.io.manifests.runs_toml_text`), the
``rig.toml`` and a README of the true parameters next to the thesis's published values
(:mod:`vibelab.thesis_data`).

The module is named ``programme`` because ``vibelab.drive.campaign`` is the function.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: procedures section 4.2, results
Tables 5-2 and 5-3.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import ParameterError, VibelabError
from ..experiments import PPF_DEFAULTS, register, role_table
from ..io.manifests import rig_toml_text, runs_toml_text
from ..io.output import write_text
from ..rig import SYSTEMS, Rig
from ..thesis_data import STALL_VELOCITY, TABLE_5_2, TABLE_5_3
from . import experiments as _ex
from .experiments import MAX_VELOCITY_APPROACH, SimOptions, SimulatedRun
from .firmware import RAMP_PERIOD_S, U_MAX, FirmwareTiming
from .rig import DriveParams
from .sensors import SensorModel

__all__ = ["CampaignResult", "campaign", "check_campaign_folder", "JUMP_GRID", "RUNS_TOML_HEADER"]


@dataclass(frozen=True)
class CampaignResult:
    """What :func:`campaign` wrote.

    Attributes
    ----------
    directory : Path
        The campaign folder (``runs.toml``, ``rig.toml``, ``README.md``, the runs).
    runs : tuple of dict
        ``{"file", "experiment", "system", "params", "stalled"}`` per run, in manifest order.
    truth : mapping
        Per system: ``setpoint_at_stall_rad_s`` (the velocity set-point at the
        max_velocity ramp's first pole slip, the rotor 4 full steps from the command)
        and ``true_velocity_at_stall_rad_s`` (the rotor's true velocity then, what its
        encoder shows: below the set-point by the firmware's loop overhead and timer
        resolution, about 0.7 rad/s near 37 rad/s; see :func:`_true_velocity_at_stall`)
        [rad/s], ``max_jump`` (list of :class:`~vibelab.drive.experiments.MaxJump`),
        ``drive_params``. ``stall_velocity_rad_s`` is the old name of
        ``setpoint_at_stall_rad_s``, kept for existing readers.
    elapsed_s : float
        Wall time. [s]
    simulated_s : float
        Total duration of the runs written (the max-jump searches not counted). [s]
    plan : mapping
        Per system, what the adaptive programme (``analyse`` given) built its PPF tuning
        and step response grids on: ``practical_max_velocity_rad_s`` [rad/s] (None: the
        fixed grid), ``basis`` (the rule, in words) and ``ramps`` (the max_velocity
        files it identified); with ``tune`` also ``step_response_ppf`` (the PPF the
        step responses ran with: ``omega_max_rad_s``, ``alpha_rate``, ``dead_zone``,
        ``dead_zone_kp``, ``avoid_bands_rad_s``, ``verified``; None: none tuned),
        ``step_response_basis`` (how, in words) and ``unanalysed`` (runs the
        identification refused: ``file``, ``reason``). Empty without ``analyse``.
    """

    directory: Path
    runs: tuple
    truth: Mapping
    elapsed_s: float
    simulated_s: float = 0.0
    plan: Mapping = field(default_factory=lambda: MappingProxyType({}))

    def to_frame(self):
        """One row per run: file, experiment, system, stalled, and the parameters."""
        import pandas as pd

        return pd.DataFrame([{k: v for k, v in r.items() if k != "params"} | dict(r["params"])
                             for r in self.runs])

    def plot(self, ax=None):
        """The max-jump curves (jump vs initial velocity) of the systems.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on. None (default): a new figure.

        Returns
        -------
        matplotlib.axes.Axes
            The axes drawn on: one curve per system of :attr:`truth`, the max jump
            [rad/s per step] against the initial velocity [rad/s] of each search that
            found one.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        for system, info in self.truth.items():
            mj = info.get("max_jump") or []
            ok = [m for m in mj if m.max_jump_rad_s is not None]
            if ok:  # a system without a max-jump curve draws nothing (and no legend entry)
                ax.plot([m.initial_velocity_rad_s for m in ok], [m.max_jump_rad_s for m in ok],
                        "o-", label=system)
        ax.set_xlabel("initial velocity [rad/s]")
        ax.set_ylabel("max jump [rad/s per step]")
        if ax.get_legend_handles_labels()[0]:
            ax.legend()
        return ax


#: The thesis's programme (section 4.2, Fig. 4-3) as run by :func:`campaign`.
#: ``reduced`` keeps one or two points per experiment, for tests.
def _programme(system: str, reduced: bool, practical_max_rad_s: float | None = None
               ) -> list[tuple[str, dict]]:
    return _programme_head(system, reduced) + _programme_tail(system, reduced,
                                                              practical_max_rad_s)


#: The experiments that need nothing identified first (validation, limits, sweep), in the
#: order the campaign runs them; each one's grid is its ``programme`` role
#: (:func:`vibelab.experiments.register`) below.
_PROGRAMME_HEAD = ("daq_validation", "single_step", "displacement_validation",
                  "velocity_validation", "max_velocity", "vibration_sweep")


def _programme_head(system: str, reduced: bool) -> list[tuple[str, dict]]:
    """The experiments that need nothing identified first: validation, limits, sweep."""
    grids = role_table("programme")
    return [(name, params) for name in _PROGRAMME_HEAD for params in grids[name](system, reduced)]


@register("daq_validation", role="programme")
def _daq_validation_grid(system: str, reduced: bool) -> list[dict]:
    rates = (1000.0, 333.3) if reduced else (1000.0, 333.3, 166.7)
    return [{"daq_rate_hz": r, "duration_s": 1.0 if reduced else 2.5} for r in rates]


@register("single_step", role="programme")
def _single_step_grid(system: str, reduced: bool) -> list[dict]:
    # the ring-down of the bare rotor is near 240 Hz: a 1 kHz DAQ gives four samples a
    # cycle, too few to fit its decay; the counter input samples the encoder at 20 kHz
    return [{"daq_rate_hz": 20000.0}]


@register("displacement_validation", role="programme")
def _displacement_validation_grid(system: str, reduced: bool) -> list[dict]:
    return [{"velocity_rad_s": float(v), "steps": 20 if reduced else 200}
            for v in ((1.0, 30.0) if reduced else (1.0, 5, 10, 15, 20, 25, 30, 35, 40, 50, 60))]


@register("velocity_validation", role="programme")
def _velocity_validation_grid(system: str, reduced: bool) -> list[dict]:
    return [{"velocity_rad_s": float(v), "hold_s": 0.3 if reduced else 1.0}
            for v in ((10.0,) if reduced else (2.0, 5, 10, 20, 30, 40))]


@register("max_velocity", role="programme")
def _max_velocity_grid(system: str, reduced: bool) -> list[dict]:
    return [{**MAX_VELOCITY_APPROACH[system], "end_velocity_rad_s": 100.0,
             "ramp_rate_rad_s2": 20.0 if reduced else 2.5}]


@register("vibration_sweep", role="programme")
def _vibration_sweep_grid(system: str, reduced: bool) -> list[dict]:
    if system != "drive":  # the motor alone has no structure to sweep
        return []
    return [{"end_velocity_rad_s": 10.0 if reduced else 50.0,
             "dwell_s": 0.2 if reduced else 0.5}]


#: PPF tuning grid of the adaptive programme: (omega_max as a fraction of the identified
#: practical maximum velocity, alpha_rate). The thesis (section 4.2.3) began from the
#: maximum velocity of the feedforward experiments, raised omega_max while the system
#: reached it without stalling and lowered it otherwise, then tried acceleration rates.
PPF_GRID = ((0.9, 25.0), (1.0, 25.0), (1.1, 25.0), (1.0, 10.0), (1.0, 50.0))

#: The controllers of the step responses (thesis section 4.2.3: kp 0 to 10, and PD).
CONTROLLERS = (("p", 1.0, 0.0), ("p", 2.5, 0.0), ("p", 5.0, 0.0), ("p", 7.0, 0.0),
               ("p", 10.0, 0.0), ("pd", 4.0, 1.0), ("pd", 4.0, 5.0), ("pd", 4.0, 10.0))


def _programme_tail(system: str, reduced: bool, practical_max_rad_s: float | None = None
                    ) -> list[tuple[str, dict]]:
    """PPF tuning and step responses.

    Given the practical maximum velocity identified from the campaign's own max_velocity
    runs, the grids are built around it (:data:`PPF_GRID`; the step responses' PPF
    runs at that full scale); None: the fixed grid of the thesis rig (omega_max 40 to
    60 rad/s, step responses at 50 rad/s), which stalls on slower rigs. A tuned PPF
    (:func:`_step_response_ppf`) replaces the step responses' PPF in :func:`campaign`.
    """
    return _ppf_tuning_runs(system, reduced, practical_max_rad_s) + _step_response_runs(
        system, reduced, practical_max_rad_s)


def _ppf_tuning_runs(system: str, reduced: bool, practical_max_rad_s: float | None = None
                     ) -> list[tuple[str, dict]]:
    """The PPF tuning runs of :func:`_programme_tail`."""
    return [r for r in _tail(system, reduced, practical_max_rad_s) if r[0] == "ppf_tuning"]


def _step_response_runs(system: str, reduced: bool, practical_max_rad_s: float | None = None,
                        ppf: Mapping | None = None) -> list[tuple[str, dict]]:
    """The step responses of :func:`_programme_tail`; ``ppf`` (a tuned PPF,
    :func:`_step_response_ppf`) gives each its PPF: ``omega_max_rad_s``,
    ``alpha_rate``, the avoid bands and the dead zone scaled to its own ``kp``."""
    runs = [r for r in _tail(system, reduced, practical_max_rad_s) if r[0] == "step_response"]
    if ppf is None:
        return runs
    longer = {} if reduced else {"duration_s": TUNED_STEP_RESPONSE_S}
    return [(e, {**p, **longer, **_step_response_ppf(ppf, p["kp"])}) for e, p in runs]


#: Record length of the step responses run with a tuned PPF. [s] The P loop approaches
#: the set-point with the time constant ``tau = 2 pi 32767 / (K_p K_PPF omega_max N_enc)``
#: (velocity ``K_PPF omega_max K_p e / 32767``, ``e`` in encoder counts): 0.51 s at kp 5
#: through the thesis rig's tuned 33.85 rad/s full scale with its 2400-count encoder,
#: 2.4 times the thesis's 0.21 s at its 80 rad/s (Table 5-4). The thesis's 2 s records
#: (settling up to 1.9 s, Table 5-6) thus become 4 s, in which the gains from kp 4 up come
#: within a full step of the set-point (from the 2 % band, 12.7 steps of a 20 rad move,
#: to one step takes ``tau ln 12.7``, 1.3 s at kp 5).
TUNED_STEP_RESPONSE_S = 4.0


def _step_response_ppf(ppf: Mapping, kp: float) -> dict:
    """A step response's PPF parameters from a tuned PPF (what :func:`campaign`'s ``tune``
    returns), its dead zone scaled to the run's gain.

    Notes
    -----
    The dead zone stops the closed loop chattering about the set-point (thesis sections
    3.3, 4.2.3): the loop rests once ``|K_p e| <= dz``, so the error band ``dz / K_p``
    must hold a pulse (``ceil(K_p (c_p / 2 + 1))``,
    :func:`vibelab.identify.ppf.chatter_dead_zone`), and the dead zone tuned for the
    gain ``K_ref`` (``dead_zone_kp``) is ``ceil(dz K_p / K_ref)`` for ``K_p``: the same
    error band, whatever the gain. Without ``dead_zone_kp`` every run gets ``dz``.
    """
    dz = float(ppf["dead_zone"])
    ref = ppf.get("dead_zone_kp")
    if ref:
        dz = float(math.ceil(dz * float(kp) / float(ref) - 1e-9))
    out = {"omega_max_rad_s": float(ppf["omega_max_rad_s"]),
           "alpha_rate": float(ppf["alpha_rate"]),
           "dead_zone": min(max(dz, 0.0), float(U_MAX - 1))}
    # K_PPF only when tuned away from the firmware's default: a run records the
    # parameters it was given, and the default needs no entry
    k_ppf = ppf.get("k_ppf")
    if k_ppf is not None and float(k_ppf) != PPF_DEFAULTS["k_ppf"]:
        out["ppf_gain"] = float(k_ppf)
    bands = [(float(lo), float(hi)) for lo, hi in ppf.get("avoid_bands_rad_s") or ()]
    if bands:
        out["avoid_bands_rad_s"] = tuple(bands)
    return out


def _tail(system: str, reduced: bool, practical_max_rad_s: float | None = None
          ) -> list[tuple[str, dict]]:
    runs: list[tuple[str, dict]] = []
    if practical_max_rad_s is None:
        ppf = ((50.0, 25.0),) if reduced else ((40.0, 25.0), (50.0, 25.0), (60.0, 25.0),
                                               (50.0, 10.0), (50.0, 50.0))
        step_omega: dict = {}
    else:
        om = float(practical_max_rad_s)
        grid = ((1.0, 25.0),) if reduced else PPF_GRID
        ppf = tuple((round(f * om, 2), ar) for f, ar in grid)
        step_omega = {"omega_max_rad_s": round(om, 2), "alpha_rate": 25.0}
    for om_, ar in ppf:
        runs.append(("ppf_tuning", {"omega_max_rad_s": om_, "alpha_rate": ar,
                                    "hold_s": 0.5 if reduced else 1.0}))
    ctrl = (("p", 5.0, 0.0),) if reduced else CONTROLLERS
    for kind, kp, kd in ctrl:
        runs.append(("step_response", {"controller": kind, "kp": kp, "kd": kd,
                                       "duration_s": 0.6 if reduced else 2.0,
                                       **step_omega}))
    return runs


#: Initial velocities of the max-jump grid: thesis Table 5-2 (motor) and 5-3 (drive).
JUMP_GRID = {"motor": (0.0, 4.0, 8.0, 12.0, 16.0, 20.0, 24.0),
             "drive": (0.0, 4.0, 8.0, 12.0, 16.0, 20.0, 24.0, 28.0, 32.0)}


#: First line of the ``runs.toml`` that :func:`campaign` writes: what tells a simulated
#: campaign's folder from a recorded one (``vibelab simulate campaign`` checks its start
#: before it writes into an existing folder).
RUNS_TOML_HEADER = "# Simulated campaign (vibelab.drive.experiments.campaign); see README.md."


def _manifest(entries, rig_file: str | None) -> str:
    return runs_toml_text(entries, rig_file, header=RUNS_TOML_HEADER)


#: Temporary files of campaign writers before :mod:`vibelab.io.output` (fixed names).
_OLD_TEMP_FILES = frozenset({"runs.toml.tmp", "rig.toml.tmp", "README.md.tmp"})


def _rig_input(folder: Path, rig) -> bool:
    """Whether the ``--rig`` file is the ``rig.toml`` of ``folder``."""
    rig_path = getattr(rig, "path", None) if isinstance(rig, Rig) else rig
    if not isinstance(rig_path, str | os.PathLike) or not (folder / "rig.toml").is_file():
        return False
    try:
        return Path(rig_path).resolve() == (folder / "rig.toml").resolve()
    except OSError:
        return False


def _campaign_files(folder: Path, rig=None) -> set[str]:
    """The files of ``folder`` a new campaign may replace, besides its written list.

    A folder written before vibelab kept a list of what it wrote
    (:data:`vibelab.io.output.WRITTEN_LIST`) is recognised by its ``runs.toml``, whose
    first line is :data:`RUNS_TOML_HEADER`: that manifest, the README, the rig copy, the
    runs it lists and the fixed-name temporary files of those writers. The ``--rig``
    file, when it is the folder's ``rig.toml``, is taken over too (the new campaign
    writes the same bytes in its place).
    """
    import tomllib

    own: set[str] = set()
    try:
        with open(folder / "runs.toml", encoding="utf-8") as fh:
            text = fh.read(16 << 20)
        if text.startswith(RUNS_TOML_HEADER):
            own |= {"runs.toml", "README.md", "rig.toml"} | _OLD_TEMP_FILES
            own |= {r["file"] for r in tomllib.loads(text).get("runs", [])
                    if isinstance(r, dict) and isinstance(r.get("file"), str)}
    except (OSError, ValueError):
        pass
    if _rig_input(folder, rig):
        own.add("rig.toml")
    return own


def check_campaign_folder(out_dir, rig=None) -> Path:
    """Refuse a campaign folder that holds files vibelab did not write, before any work.

    A campaign is written only into a new folder, an empty one, or one that holds a
    previous simulated campaign and nothing else (its
    :data:`vibelab.io.output.WRITTEN_LIST`, or for older campaigns the files their
    ``runs.toml`` lists); the ``--rig`` file may be the folder's ``rig.toml``. A user's
    files are never moved or deleted.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The campaign folder.
    rig : Rig, path or None
        The rig the campaign is simulated for (its file may be the folder's rig.toml).

    Returns
    -------
    pathlib.Path
        ``out_dir`` as a path.

    Raises
    ------
    ParameterError
        ``out_dir`` is a file, or holds files that are not part of a simulated campaign
        (the first few are named).
    """
    from ..io.output import foreign_files

    out = Path(os.fspath(out_dir))
    if out.exists() and not out.is_dir():
        raise ParameterError("is a file, not a folder; a campaign writes a folder of runs",
                             path=out, hint="give a new or existing folder")
    foreign = foreign_files(out, _campaign_files(out, rig))
    if foreign:
        shown = ", ".join(foreign[:3]) + (f", ... ({len(foreign)} in all)"
                                          if len(foreign) > 3 else "")
        raise ParameterError(
            f"holds {len(foreign)} file(s) that are not part of a simulated campaign "
            f"({shown}); a campaign is written only into a new or empty folder or over a "
            "previous simulated campaign, and never moves or deletes other files",
            path=out, hint="move those files out, or write the campaign to another folder",
        )
    return out


def _check_campaign_args(*, seed=0, suffix=".tdms", systems=SYSTEMS,
                         chopper="averaged", analyse=None, tune=None, **_) -> None:
    if tune is not None and (not callable(tune) or analyse is None):
        raise ParameterError(f"tune must be a callable given with analyse, got "
                             f"tune={tune!r} with analyse={analyse!r}",
                             hint="tune summarises the runs analyse identified: give both, "
                                  "or neither")
    _ex._check_seed(seed, allow_none=False)
    SimOptions(chopper=chopper)  # a bad chopper is refused before minutes of simulation
    suffix = suffix if suffix.startswith(".") else "." + suffix
    if suffix not in (".tdms", ".csv"):
        raise ParameterError(f"suffix must be '.tdms' or '.csv', got {suffix!r}")
    for s in systems:
        if s not in SYSTEMS:
            raise ParameterError(f"system must be 'motor' or 'drive', got {s!r}")


def _staged(write):
    """Run a campaign writer in a staging folder that replaces ``out_dir`` when complete.

    See :func:`vibelab.io.output.staged_folder`: readers of ``out_dir`` see the old
    campaign or the whole new one, never runs without their ``runs.toml``; a second
    writer of the same folder is refused; ``out_dir`` must be new, empty or hold only a
    previous simulated campaign (:func:`check_campaign_folder`), and only files vibelab
    wrote are ever deleted.
    """
    import dataclasses
    import functools

    from ..io.output import staged_folder, write_bytes

    @functools.wraps(write)
    def wrapper(rig=None, out_dir="campaign", **kwargs):
        _check_campaign_args(**kwargs)
        rig = _ex._rig(rig)  # a bad rig is refused before the folder is touched
        final = check_campaign_folder(out_dir, rig)
        with staged_folder(final, owned=lambda where: _campaign_files(where, rig)) as stage:
            result = write(rig, stage, **kwargs)
            if _rig_input(final, rig):
                # the --rig file is the folder's rig.toml: its bytes, not a re-rendering
                write_bytes(stage / "rig.toml", (final / "rig.toml").read_bytes())
        return dataclasses.replace(result, directory=final)

    return wrapper


@_staged
def campaign(rig=None, out_dir="campaign", *, systems: Sequence[str] = SYSTEMS,
             seed: int = 0, suffix: str = ".tdms", reduced: bool = False,
             chopper: str = "averaged", progress: Callable[[float, str], None] | None = None,
             jump_tolerance_rad_s: float = 1.0,
             analyse: Callable[[Path, Rig], Mapping] | None = None,
             with_command: bool = False,
             tune: Callable[[str, list, Rig], Mapping | None] | None = None
             ) -> CampaignResult:
    """The thesis's whole programme for both systems, written as a campaign folder.

    Parameters
    ----------
    rig : Rig, path or None
        The rig (None: the thesis rig).
    out_dir : str or os.PathLike
        Folder to write: new, empty, or holding a previous simulated campaign and
        nothing else (:func:`check_campaign_folder`; other files are refused, never
        moved). Built as a hidden staging folder next to it, which replaces it when the
        campaign is complete; a second writer of the same folder is refused
        (:func:`vibelab.io.output.staged_folder`).
    systems : sequence of {"motor", "drive"}
        Which systems.
    seed : int
        Base seed; the ``i``-th run of system ``s`` uses ``seed + 100000 s + i``, so the
        campaign is reproducible and a system's runs do not depend on the other's.
    suffix : {".tdms", ".csv"}
        File format of the runs.
    reduced : bool
        A small version (one or two points per experiment, short runs) for tests.
    chopper : str
        Chopper model.
    progress : callable, optional
        ``progress(fraction, what)`` after each run.
    jump_tolerance_rad_s : float
        Bisection tolerance of the max-jump search. [rad/s]
    analyse : callable, optional
        ``analyse(path, rig) -> result``: identifies a run the campaign has just written
        (its file, read as a recorded run) and returns the identification's result
        mapping (``vibelab simulate campaign`` passes
        :func:`vibelab.identify.analyse_file`'s ``.result``). Given, the programme
        adapts as the thesis's did: the max_velocity ramp's refinement starts 5 %
        below the stall *identified* from the first ramp, and the PPF tuning and step
        response grids are built around the practical maximum velocity identified from
        the ramps (:func:`_programme_tail`), never from the simulator's truth. None: the
        thesis rig's fixed grids, and the refinement from the simulated stall.
    with_command : bool
        Also write the firmware's state as channels (the set-point, ``command_steps``,
        ``control_signal``; :class:`~vibelab.drive.experiments.SimOptions`
        ``with_command``). False (default): the runs hold what a bench's DAQ records,
        the encoders and the accelerometer, with the parameters as file properties.
    tune : callable, optional
        ``tune(system, run_dicts, rig) -> ppf``, with ``analyse``: tunes the PPF from
        the system's runs written so far, every one identified with ``analyse``
        (``run_dicts``: ``file``, ``experiment``, ``system``, ``params``, ``result``;
        validation, single step, max velocity, vibration sweep, max acceleration and
        PPF tuning), and returns ``omega_max_rad_s`` [rad/s], ``alpha_rate`` [1],
        ``dead_zone`` [1], ``avoid_bands_rad_s`` (``[[lo, hi], ...]`` [rad/s]) and
        optionally ``dead_zone_kp`` (the gain the dead zone is for), ``verified`` and
        ``basis`` (in words), or None when the runs give no PPF. The step responses
        then run with it, as the thesis tested its controllers with the PPF it had
        tuned (section 4.2.3), each with the dead zone scaled to its own ``kp``
        (:func:`_step_response_ppf`); ``vibelab simulate campaign`` passes
        :func:`vibelab.commands.simulate.tune_written_runs` (the summary of
        ``vibelab identify`` and its check on the rig's twin). None: the step
        responses' PPF is the practical maximum at alpha_rate 25, the dead zone 500
        and no avoid band.

    Returns
    -------
    CampaignResult

    Notes
    -----
    Per system (thesis section 4.2, Fig. 4-3; grids in :func:`_programme`): DAQ
    validation at 1 kHz, 333.3 Hz and 166.7 Hz; one single step; displacement
    validation (200 steps) from 1 to 60 rad/s; velocity validation at 2 to 40 rad/s;
    one max-velocity ramp 30 -> 100 rad/s at 2.5 rad/s^2 (Fig. 5-8) and its refinement
    from 5 % below the stall found, at 1 rad/s^2 (section 4.2.2); the vibration sweep
    (drive); for each initial velocity of :data:`JUMP_GRID` the max-jump bracket found
    by :func:`~vibelab.drive.experiments.max_jump`, written as two max-acceleration
    runs (largest survived, smallest stalled target); PPF tuning at five (omega_max,
    alpha_rate) settings (with ``analyse``: 0.9, 1.0 and 1.1 times the identified
    practical maximum at alpha_rate 25, and alpha_rate 10 and 50 at the practical
    maximum, :data:`PPF_GRID`); step responses of P (kp 1 to 10) and PD (kp 4, kd 1 to
    10) controllers (with ``analyse``: through a PPF whose full scale is the identified
    practical maximum; with ``tune`` too: through the PPF tuned from every run before
    them). The order is the thesis's (Fig. 4-3): the limits, then the PPF, then the
    controllers tested with it.

    The practical maximum is 95 % of the lowest stall identified on a ramp (thesis
    section 5.2.1), the rule :func:`vibelab.identify.summarise_system` applies; a slip
    identified below the ramp's start velocity happened on the approach (a low-speed
    resonance), not at the pull-out, and is not used. Without any ramp stall the
    practical maximum is 95 % of the highest set-point reached in step.
    """
    t_wall = time.perf_counter()
    rig = _ex._rig(rig)  # arguments checked by _staged, before the folder is touched
    if analyse is not None and not callable(analyse):
        raise ParameterError(f"analyse must be callable or None, got {analyse!r}",
                             hint="pass e.g. lambda path, rig: "
                                  "vibelab.identify.analyse_file(path, rig=rig).result")
    suffix = suffix if suffix.startswith(".") else "." + suffix
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    grids = {s: (JUMP_GRID[s][:2] if reduced else JUMP_GRID[s]) for s in systems}
    total = (sum(len(_programme(s, reduced)) for s in systems)
             + sum(len(g) for g in grids.values()))
    done = 0
    entries = []
    counters: dict = {}
    truth: dict = {s: {} for s in systems}
    planned: dict = {}

    def emit(run: SimulatedRun) -> Path:
        key = (run.experiment, run.system)
        counters[key] = counters.get(key, 0) + 1
        name = f"{run.experiment}_{run.system}_{counters[key]:02d}{suffix}"
        run.write(out / name)
        entries.append({"file": name, "experiment": run.experiment, "system": run.system,
                        "params": dict(run.params), "stalled": run.stalled,
                        "duration_s": float(run.truth["t"][-1])})
        return out / name

    def tick(what):
        nonlocal done
        done += 1
        if progress is not None:
            progress(done / total, what)

    n_of = {s: 0 for s in systems}

    def next_seed(system):
        n_of[system] += 1
        return seed + 100000 * SYSTEMS.index(system) + n_of[system]

    if not isinstance(with_command, bool):
        raise ParameterError(f"with_command must be True or False, got {with_command!r}")
    # every run's options; the seed is each run's own
    options = SimOptions(chopper=chopper, with_command=with_command)
    for system in systems:
        ramps: list = []  # (file, start velocity, identified result) of each ramp
        analysed: list = []  # the run dicts the tuning summarises (with ``tune``)
        unanalysed: list = []  # (file, reason) of the runs the identification refused

        def identified(path, params, ramps=ramps, analysed=analysed):
            result = dict(analyse(path, rig) or {})
            ramps.append((path.name, float(params["start_velocity_rad_s"]), result))
            if tune is not None:
                analysed.append(_run_dict(path, entries[-1], result))
            v = result.get("stall_velocity_rad_s") if result.get("stalled") else None
            # a slip below the ramp's start happened on the approach, not at pull-out
            return None if v is None or v <= params["start_velocity_rad_s"] else float(v)

        def identify_for_tune(path, analysed=analysed, unanalysed=unanalysed):
            if tune is None:
                return
            try:
                result = dict(analyse(path, rig) or {})
            except VibelabError as exc:  # as identify: one run refused, the rest summarised
                unanalysed.append({"file": path.name, "reason": str(exc).splitlines()[0]})
                return
            analysed.append(_run_dict(path, entries[-1], result))

        for experiment, params in _programme_head(system, reduced):
            run = _ex.run_experiment(experiment, rig, system, params, options,
                                     seed=next_seed(system))
            path = emit(run)
            if experiment == "max_velocity":
                v_stall = (None if run.stall_time is None
                           else float(run.pulses.command_at(run.stall_time)))
                truth[system]["setpoint_at_stall_rad_s"] = v_stall
                truth[system]["true_velocity_at_stall_rad_s"] = _true_velocity_at_stall(run)
                truth[system]["stall_velocity_rad_s"] = v_stall  # old name of the set-point
                if analyse is not None:
                    v_stall = identified(path, run.params)
                if v_stall is not None and v_stall > 10.0:
                    # the thesis's refinement: start 5 % below the first estimate, ramp slower
                    refine = _ex.max_velocity(
                        rig, system, options, seed=next_seed(system),
                        start_velocity_rad_s=round(0.95 * v_stall, 3),
                        end_velocity_rad_s=round(1.15 * v_stall, 3),
                        ramp_rate_rad_s2=1.0 if not reduced else 10.0,
                        approach_rate_rad_s2=MAX_VELOCITY_APPROACH[system][
                            "approach_rate_rad_s2"])
                    path = emit(refine)
                    if analyse is not None:
                        identified(path, refine.params)
            else:
                identify_for_tune(path)
            tick(f"{experiment} ({system})")
        # the max-jump curve before the PPF is tuned (thesis Fig. 4-3: maximum velocity,
        # maximum acceleration, then PPF tuning and the controllers)
        jumps = []
        for v0 in grids[system]:
            mj = _ex.max_jump(rig, system, v0, options,
                              tolerance_rad_s=jump_tolerance_rad_s)
            jumps.append(mj)
            for v1 in (mj.survived_rad_s, mj.stalled_rad_s):
                if v1 is None or v1 <= v0:
                    continue  # no jump to write (a jump of zero is not a max_acceleration run)
                identify_for_tune(emit(_ex.max_acceleration(
                    rig, system, options, seed=next_seed(system),
                    initial_velocity_rad_s=v0, target_velocity_rad_s=round(v1, 6))))
            tick(f"max_acceleration v0={v0:g} ({system})")
        truth[system]["max_jump"] = jumps
        truth[system]["drive_params"] = DriveParams.from_rig(rig, system=system)
        practical = None
        if analyse is not None:
            practical, basis = _practical_max(ramps)
            planned[system] = {"practical_max_velocity_rad_s": practical, "basis": basis,
                               "ramps": [f for f, _, _ in ramps]}
        for experiment, params in _ppf_tuning_runs(system, reduced, practical):
            run = _ex.run_experiment(experiment, rig, system, params, options,
                                     seed=next_seed(system))
            identify_for_tune(emit(run))
            tick(f"{experiment} ({system})")
        ppf = None
        if tune is not None:
            ppf, why = _tuned(tune, system, analysed, rig)
            planned[system]["step_response_ppf"] = ppf
            planned[system]["step_response_basis"] = why
            planned[system]["unanalysed"] = unanalysed
        for experiment, params in _step_response_runs(system, reduced, practical, ppf):
            run = _ex.run_experiment(experiment, rig, system, params, options,
                                     seed=next_seed(system))
            emit(run)
            tick(f"{experiment} ({system})")
    rig_text = rig_toml_text(rig)
    if rig_text is not None:
        write_text(out / "rig.toml", rig_text)
    write_text(out / "runs.toml", _manifest(entries, "rig.toml" if rig_text is not None else None))
    elapsed = time.perf_counter() - t_wall
    write_text(out / "README.md", _readme(rig, truth, entries, seed, reduced, elapsed,
                                          planned, with_command))
    return CampaignResult(directory=out, runs=tuple(entries),
                          truth=MappingProxyType(truth), elapsed_s=elapsed,
                          simulated_s=sum(e["duration_s"] for e in entries),
                          plan=MappingProxyType(planned))


def _run_dict(path: Path, entry: Mapping, result: Mapping) -> dict:
    """A run written and identified, as the identification's summaries take it
    (:meth:`vibelab.identify.RunAnalysis.to_dict`: file, experiment, system, params,
    result)."""
    return {"file": path.name, "experiment": entry["experiment"], "system": entry["system"],
            "params": dict(entry["params"]), "result": dict(result)}


#: The keys a ``tune`` callable of :func:`campaign` returns (``dead_zone_kp``, ``k_ppf``,
#: ``verified`` and ``basis`` are optional).
TUNED_PPF_KEYS = ("omega_max_rad_s", "alpha_rate", "dead_zone", "avoid_bands_rad_s")


def _tuned(tune, system: str, run_dicts: list, rig) -> tuple[dict | None, str]:
    """The PPF ``tune`` identified from a system's runs, rounded as the runs record it.

    Returns ``(ppf, basis)``; ``ppf`` None (the step responses keep the practical
    maximum's PPF) when ``tune`` found none, with the reason in ``basis``.
    """
    got = tune(system, list(run_dicts), rig)
    if not got:
        return None, ("the runs gave no PPF to tune (no stall identified on a ramp): the "
                      "step responses run at the practical maximum, alpha_rate 25")
    missing = [k for k in TUNED_PPF_KEYS if k not in got]
    if missing:
        raise ParameterError(f"tune returned no {', '.join(missing)}",
                             hint="tune(system, run_dicts, rig) returns a mapping with "
                                  f"{', '.join(TUNED_PPF_KEYS)}")
    bands = [[round(float(lo), 4), round(float(hi), 4)]
             for lo, hi in got.get("avoid_bands_rad_s") or ()]
    ppf = {"omega_max_rad_s": round(float(got["omega_max_rad_s"]), 4),
           "alpha_rate": float(got["alpha_rate"]),
           "dead_zone": float(got["dead_zone"]),
           "dead_zone_kp": (None if got.get("dead_zone_kp") is None
                            else float(got["dead_zone_kp"])),
           "avoid_bands_rad_s": bands,
           "k_ppf": None if got.get("k_ppf") is None else float(got["k_ppf"]),
           "verified": got.get("verified")}
    basis = str(got.get("basis") or "the PPF identified from the runs before the step "
                                    "responses")
    return ppf, basis


def _practical_max(ramps, margin: float = 0.05) -> tuple[float | None, str]:
    """The practical maximum velocity the identified ramps give, and why. [rad/s]

    ``(1 - margin)`` x the lowest stall identified above its ramp's start (thesis
    5.2.1); without one, ``(1 - margin)`` x the highest set-point reached in step; None
    (the fixed grid) when the identification gave neither.
    """
    stalls = [(float(r["stall_velocity_rad_s"]), f) for f, v0, r in ramps
              if r.get("stalled") and r.get("stall_velocity_rad_s") is not None
              and float(r["stall_velocity_rad_s"]) > v0]
    if stalls:
        v, f = min(stalls)
        return (1 - margin) * v, (f"{100 * (1 - margin):g} % of the lowest stall identified "
                                  f"on a ramp, {v:.3f} rad/s ({f})")
    reached = [(float(r["max_setpoint_reached_rad_s"]), f) for f, _, r in ramps
               if not r.get("stalled") and r.get("max_setpoint_reached_rad_s") is not None]
    if reached:
        v, f = max(reached)
        return (1 - margin) * v, (f"no ramp stalled: {100 * (1 - margin):g} % of the highest "
                                  f"set-point reached in step, {v:.3f} rad/s ({f})")
    return None, ("the ramps gave no pull-out (a slip on the approach, or no result): the "
                  "thesis rig's fixed grid")


def _thesis_values(system: str) -> dict:
    """The thesis's stall velocity and max-jump table of a system (Tables 5-2, 5-3). [rad/s]"""
    table = {"motor": TABLE_5_2, "drive": TABLE_5_3}[system]
    return {"stall": STALL_VELOCITY[system]["stall_rad_s"],
            "jump": dict(zip(table["initial_velocity_rad_s"], table["difference_rad_s"],
                             strict=True))}


def _true_velocity_at_stall(run: SimulatedRun) -> float | None:
    """The rotor's true velocity at the stall of a ramp, from its true angle. [rad/s]

    Notes
    -----
    A quadratic ``theta(t) = c_0 + c_1 (t - t_s) + c_2 (t - t_s)^2`` is fitted by least
    squares to the true motor angle over ``[t_s - 0.1, t_s - 0.02]`` s, where the rotor
    still runs in synchronism (the last 20 ms hold the slip that defines the stall
    ``t_s``), and ``c_1`` is its velocity extrapolated to ``t_s``: the fit averages the
    ringing at the step rate and follows the ramp. None if there is no stall or less
    than 0.1 s of record before it.
    """
    ts = run.stall_time
    if ts is None:
        return None
    t = np.asarray(run.truth["t"])
    sel = (t >= ts - 0.1) & (t <= ts - 0.02)
    if ts < 0.1 or np.count_nonzero(sel) < 3:
        return None
    return float(np.polyfit(t[sel] - ts, np.asarray(run.truth["motor_angle"])[sel], 2)[1])


def _readme(rig: Rig, truth: Mapping, entries, seed, reduced, elapsed, planned=None,
            with_command: bool = False) -> str:
    channels = (
        "Every run is what the bench logs: the encoders as counts, the accelerometer in V, "
        "the velocity set-point in the rig's unit, plus `command_steps` (full steps "
        "commanded, cumulative) and, for PPF/feedback runs, `control_signal` (written "
        "with `--with-command`)." if with_command else
        "Every run is what the bench's DAQ records (thesis section 4.1.4): the encoders as "
        "counts and the accelerometer in V, with the run's parameters (and the firmware's "
        "`timer_resolution_s`, `loop_overhead_s`) as file properties; the firmware's "
        "command is not recorded: identification rebuilds it from the parameters "
        "(`vibelab simulate campaign --with-command` also writes it).")
    lines = [
        "# Simulated campaign: the thesis programme on the simulated rig",
        "",
        "Written by `vibelab.drive.campaign` (`vibelab simulate campaign`) "
        f"for the rig *{rig.name}*, base seed {seed}"
        + (" (reduced programme, for tests)" if reduced else "") + ".",
        f"{len(entries)} runs, listed in `runs.toml` (docs/formats.md, *File contracts*) "
        "with their parameters (also stored as file properties); read any of them with "
        "`vibelab.io.read(file, rig='rig.toml')`.",
        "",
        channels,
        "",
        "## What the campaign contains (thesis section 4.2)",
        "",
    ]
    counts: dict = {}
    for e in entries:
        counts[(e["experiment"], e["system"])] = counts.get((e["experiment"], e["system"]), 0) + 1
    lines += ["| experiment | system | runs |", "|---|---|---|"]
    lines += [f"| {ex} | {sy} | {n} |" for (ex, sy), n in counts.items()]
    lines += ["", "## How the programme adapted to the rig (thesis section 4.2.3)", ""]
    if planned:
        lines.append("The PPF tuning and step response grids were built from what this "
                     "campaign's own max_velocity ramps identified (read back from their "
                     "files and analysed as a recorded run would be), not from the "
                     "simulator's truth:")
        lines.append("")
        for system, info in planned.items():
            om = info.get("practical_max_velocity_rad_s")
            lines.append(f"- {system}: practical maximum "
                         f"{'none' if om is None else f'{om:.2f} rad/s'}: {info['basis']}")
        tuned = {s: i for s, i in planned.items() if "step_response_basis" in i}
        if tuned:
            lines += ["", "The step responses ran with the PPF tuned from every run of the "
                      "system before them (validation, single step, ramps, sweep, max "
                      "jumps, PPF tuning; each identified from its file, the basis says "
                      "how the PPF was tuned), as the thesis tested its controllers with "
                      "its tuned PPF; each run's dead zone is scaled to its own kp (the "
                      "same chatter band; the file properties `omega_max_rad_s`, "
                      "`alpha_rate`, `dead_zone` and `ppf_avoid_bands_rad_s` record it):",
                      "", "| system | omega_max [rad/s] | alpha_rate | dead zone (at kp) | "
                      "avoid bands [rad/s] | verified on the twin | basis |",
                      "|---|---|---|---|---|---|---|"]
            for system, info in tuned.items():
                ppf = info.get("step_response_ppf")
                if ppf is None:
                    lines.append(f"| {system} | - | - | - | - | - | "
                                 f"{info['step_response_basis']} |")
                    continue
                bands = ", ".join(f"{lo:.2f}-{hi:.2f}" for lo, hi in ppf["avoid_bands_rad_s"]
                                  ) or "none"
                kp = ppf.get("dead_zone_kp")
                dz = f"{ppf['dead_zone']:g}" + ("" if kp is None else f" (kp {kp:g})")
                ver = {True: "yes", False: "no", None: "-"}[ppf.get("verified")]
                lines.append(f"| {system} | {ppf['omega_max_rad_s']:.2f} | "
                             f"{ppf['alpha_rate']:g} | {dz} | {bands} | {ver} | "
                             f"{info['step_response_basis']} |")
    else:
        lines.append("Fixed grids (PPF tuning at omega_max 40 to 60 rad/s, step responses "
                     "at 50 rad/s): the campaign was written without an identification "
                     "of its ramps.")
    lines += ["", "## The truth the identification should recover", "",
              "Loss of synchronism (the stall) is the first pole slip: the rotor's true angle "
              "a whole electrical cycle, 4 full steps, from the commanded angle "
              "(`Trajectory.stall_time`). A rotor in step lags by at most about 2.7 full "
              "steps (up to 1 between a pulse and the excitation, under 2 behind it); a "
              "ramp held "
              "2 s at a set-point below the stall velocity does not slip, one above it does "
              "(`tests/test_drive_synchronism.py`). A max-jump survives when the rotor stays "
              "in step over the whole target hold: no pole slip from the jump on (one that "
              "slips and locks in again has lost four steps).", ""]
    for system, info in truth.items():
        th = _thesis_values(system)
        sv = info.get("setpoint_at_stall_rad_s")
        tv = info.get("true_velocity_at_stall_rad_s")
        lines += [f"### {system}", ""]
        lines.append(f"- set-point at stall (the max_velocity ramp's velocity set-point when "
                     f"the rotor stalled): {'none' if sv is None else f'{sv:.2f} rad/s'}")
        lines.append(f"- true velocity at stall (the rotor's true encoder velocity then, "
                     f"below the set-point by the firmware's loop overhead and 4 us timer): "
                     f"{'none' if tv is None else f'{tv:.2f} rad/s'}")
        lines.append(f"- thesis stall velocity (section 5.2.1): {th['stall']:g} rad/s")
        if sv is not None and sv < 10.0:
            lines.append("- the slip came on the approach to the ramp's start, at a low-speed "
                         "resonance (a full-step rate at the rotor's or drive line's natural "
                         "frequency; docs/simulator.md, section 7.3), not at the ramp's "
                         "pull-out")
        mj = info.get("max_jump") or []
        if mj:
            lines += ["", "| initial velocity [rad/s] | max jump, simulated [rad/s/step] | "
                      "first stalling target [rad/s] | thesis jump [rad/s/step] |",
                      "|---|---|---|---|"]
            for m in mj:
                thv = th["jump"].get(float(m.initial_velocity_rad_s))
                st = "-" if m.stalled_rad_s is None else f"{m.stalled_rad_s:.2f}"
                jump = ("initial velocity not held" if m.max_jump_rad_s is None
                        else f"{m.max_jump_rad_s:.2f}")
                lines.append(f"| {m.initial_velocity_rad_s:g} | {jump} | {st} "
                             f"| {'-' if thv is None else f'{thv:g}'} |")
        dp = info.get("drive_params")
        if dp is not None:
            lines += ["", "True drive parameters (`DriveParams.from_rig`, SI):", "", "```"]
            for k, v in asdict(dp).items():
                if v is not None:
                    lines.append(f"{k} = {v!r}")
            lines += ["```", ""]
            g = dp.averaged_decay_conductance_s
            lines.append(
                f"Derived: phase circuit resistance {dp.circuit_resistance_ohm:g} ohm (winding + "
                f"bridge); the averaged chopper's decay conductance g = {g:.4g} S, an "
                f"electrical damping K_m^2 g = {dp.torque_constant_nm_per_a ** 2 * g:.4g} "
                f"N m s/rad besides the viscous {dp.motor_viscous_nm_s_per_rad:g} (the "
                f"single-step ring-down decays at their sum over 2 J).")
            lines.append("")
    ft = FirmwareTiming()
    sm = SensorModel()
    lines += [
        "## Firmware and sensors",
        "",
        f"- FFC timing: timer resolution {ft.timer_resolution_s * 1e6:g} us, loop overhead "
        f"{ft.loop_overhead_s * 1e6:g} us per pulse (fitted to thesis Table 5-1).",
        "- PPF: velocity = gain * omega_max * u / 32767 outside the dead-zone; a jump of u is "
        f"ramped over alpha_rate updates of {RAMP_PERIOD_S * 1e3:g} ms.",
        "- Controllers: u = kp e (+ kd (e - e_prev)), e in motor-encoder counts, at "
        "feedback_rate_hz; set-point in motor rad.",
        f"- Accelerometer noise {sm.accel_noise_v_rms * 1e3:g} mV rms; ADC "
        f"+/-{rig.daq.ai_range_v:g} V, {rig.daq.ai_resolution_bits} bit.",
        "- DAQ validation runs lose samples evenly above a 500 Hz logging throughput (so 1 kHz "
        "files run fast, as the thesis saw); all other runs sample exactly.",
        "",
    ]
    return "\n".join(lines)
