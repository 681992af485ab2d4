"""``vibelab simulate``: run a thesis experiment on the simulated rig and write the run.

::

    vibelab simulate EXPERIMENT [--rig R] [--system motor|drive] [--param key=value ...]
                     [--seed N] [--no-noise] [--truth] [--with-command] [--chopper averaged]
                     [--ppf FILE] [--max-samples N] [--max-steps N] [--json] --out PATH
    vibelab simulate campaign [--rig R] [--seed N] [--format tdms|csv] [--with-command]
                              [--json] --out DIR

A run holds what a bench's DAQ records: the encoders and the accelerometers, with the
parameters as file properties; ``--with-command`` also writes the firmware's state (the
set-point, ``command_steps``, ``control_signal``), ``--truth`` the true state.

``PATH`` is a ``.tdms`` or ``.csv`` file (format by suffix). ``--rig`` is a rig.toml
(default: the thesis rig, also spelled ``thesis``). ``--param`` takes the experiment's
parameters and ``daq_rate_hz``; an unknown one is an error that lists the valid ones,
a value must be a plain decimal number (text for ``controller``), and each is given
once; numbers must be finite. ``--seed`` is a whole number >= 0 (numpy's seeds).
A run whose record would exceed ``--max-samples`` DAQ samples (default 5e7) or that
would issue more than ``--max-steps`` step pulses or feedback updates (default 1e7) is
refused before anything is simulated, naming the parameter that asks for it
(``duration_s=1e+09``, ``step_interval_s=1e-12``).
``--out`` is checked before anything is simulated: its folder must exist and be
writable, and it must not be the rig file (inputs are never overwritten); the file is
written atomically by :func:`vibelab.io.write`. A campaign's ``DIR`` is a new or empty
folder or one holding a simulated campaign and nothing else (a user's file in it, a
bench's ``runs.toml``/``rig.toml``, is refused, never moved or replaced); the folder
that holds it must be writable (checked first),
the campaign is built in a hidden staging folder next to it and swapped into place when
complete, and a second ``simulate campaign`` into the same ``DIR`` is refused while
the first runs (:func:`vibelab.drive.programme.campaign`). The campaign adapts to the
rig as the thesis's programme did: its PPF tuning and step response grids are built on
the practical maximum velocity identified from its own max_velocity ramps
(:func:`identify_written_run`). Options that do not apply
(``--system``/``--truth``/``--no-noise`` for a campaign, a ``--format`` against the
suffix) are refused rather than ignored. Every error is one line, exit code 2.
A progress bar (tqdm, on stderr) appears for simulations that take more than half a
second, only when stderr is a terminal (a log gets no control characters); it is
cleared before the summary line. The first simulation after installing (or after the
simulator's source changed) compiles its kernel, about 10 s, and says so in one line
on stderr first. ``--json`` prints the summary as JSON: for a run
``{"path", "experiment", "system", "samples", "fs_hz", "stall_time_s"}``, for a
campaign ``{"directory", "runs": [{"file", "experiment", "system", "stalled"}],
"files", "seed", "elapsed_s"}``. The handler only parses and calls
:mod:`vibelab.drive.experiments`.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
from pathlib import Path

from ..errors import ParameterError, VibelabError

__all__ = ["register", "identify_written_run"]


def register(subparsers) -> None:
    """Add the ``simulate`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :func:`vibelab.cli.build_parser`'s ``add_subparsers()`` returned: ``simulate``
        is added to it.
    """
    p = subparsers.add_parser(
        "simulate",
        help="simulate a thesis experiment (or the whole campaign) and write the run(s)",
        description="Run an experiment of the thesis programme on the simulated rig and "
        "write it as a recorded run (.tdms or .csv), or write the whole campaign.",
    )
    from ..experiments import REGISTRY  # light: the parser must not import the simulator
    from ..rig import EXPERIMENTS, SYSTEMS

    choices = (*EXPERIMENTS, "campaign")
    by_system = {s: [n for n in EXPERIMENTS if REGISTRY[n].default_system == s]
                 for s in SYSTEMS}
    fewer = min(by_system, key=lambda s: len(by_system[s]))
    more = max(by_system, key=lambda s: len(by_system[s]))
    default_system = f"{more}; {fewer} for {', '.join(by_system[fewer])}" \
        if by_system[fewer] else more
    p.add_argument("experiment", choices=choices, metavar="EXPERIMENT",
                   help=f"one of {', '.join(choices)}")
    p.add_argument("--rig", default="thesis",
                   help="rig.toml of the bench (default: the thesis rig, 'thesis')")
    p.add_argument("--system", choices=SYSTEMS, default=None,
                   help="the motor alone or the motor with the ball screw "
                   f"(default: {default_system})")
    p.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                   help="an experiment parameter, e.g. --param target_velocity_rad_s=35 "
                   "(repeatable; daq_rate_hz too)")
    p.add_argument("--seed", type=int, default=None, help="seed of the sensor noise")
    p.add_argument("--no-noise", action="store_true",
                   help="no accelerometer noise, DAQ jitter or random loss")
    p.add_argument("--truth", action="store_true",
                   help="also write the true state as true_<name> channels")
    p.add_argument("--with-command", action="store_true",
                   help="also write the firmware's command channels (set-point, "
                   "command_steps, control_signal); a bench records only the sensors")
    p.add_argument("--chopper", choices=("averaged", "switching", "ideal"),
                   default="averaged", help="current-regulation model of the driver")
    p.add_argument("--format", choices=("tdms", "csv"), default=None,
                   help="file format of a campaign's runs (default tdms); a single run's "
                   "format is the suffix of --out")
    p.add_argument("--out", required=True,
                   help="output file (.tdms or .csv), or the campaign's folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--max-samples", type=float, default=None, metavar="N",
                   help="refuse a run whose record exceeds N samples, before simulating "
                   "(default 5e7)")
    p.add_argument("--max-steps", type=float, default=None, metavar="N",
                   help="refuse a run of more than N step pulses or feedback updates "
                   "(default 1e7)")
    p.add_argument("--ppf", metavar="FILE", default=None,
                   help="ppf_<system>.toml: run ppf_tuning / step_response with this PPF "
                   "configuration (ppf_tuning then holds its full-scale control signal "
                   "unless --param control_signal is given)")
    p.set_defaults(func=handler)


#: A plain decimal number, as a user types it. Python's ``float``/``int`` also accept
#: ``0_5`` (= 5) and full-width digits, which are typos here; those are refused.
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def _parse_params(items, experiment: str | None = None) -> dict:
    """``KEY=VALUE`` strings to a dict: plain numbers to int/float, the rest as text.

    A value that is not a plain decimal number is an error for a parameter whose
    default (:data:`vibelab.experiments.REGISTRY`) is a number; each key may be given once.
    """
    from ..experiments import REGISTRY

    defaults = REGISTRY[experiment].defaults() if experiment in REGISTRY else {}
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ParameterError(f"--param {item!r} is not KEY=VALUE",
                                 hint="write e.g. --param ramp_rate_rad_s2=2.5")
        if key in out:
            raise ParameterError(f"--param {key} given twice",
                                 hint="give each parameter once")
        value = value.strip()
        if value.isascii() and _NUMBER.fullmatch(value):
            out[key] = int(value) if value.lstrip("+-").isdigit() else float(value)
            if not math.isfinite(out[key]):  # 1e400 reads as inf
                raise ParameterError(f"parameter {key} must be a finite number, got {value!r}",
                                     hint="write a plain decimal number, e.g. 0.5 or 2e-3")
        elif isinstance(defaults.get(key), str) or (key not in defaults
                                                    and key != "daq_rate_hz"):
            out[key] = value  # text parameter, or unknown (refused, with the valid list)
        else:
            raise ParameterError(f"parameter {key} must be a number, got {value!r}",
                                 hint="write a plain decimal number, e.g. 0.5 or 2e-3")
    return out


def _rig(arg):
    from ..io.manifests import load_rig, thesis_rig

    if arg == "thesis" and not Path(arg).exists():
        return thesis_rig()
    return load_rig(arg)


class _Bar:
    """A tqdm bar on stderr driven by a fraction, shown only for runs longer than 0.5 s.

    Only on a terminal: redirected to a file or a pipe, stderr gets no bar (its carriage
    returns and redraws would fill a log). On close the bar is erased and the cursor
    left at the start of an empty line, so the summary line stands on its own.
    """

    def __init__(self, desc):
        from tqdm import tqdm

        stream = sys.stderr
        isatty = getattr(stream, "isatty", None)
        self.bar = None
        if callable(isatty) and isatty():
            self.bar = tqdm(total=1000, desc=desc, file=stream, delay=0.5, leave=False,
                            bar_format="{l_bar}{bar}| {elapsed}<{remaining}")

    def __call__(self, fraction, what=None):
        if self.bar is None:
            return
        n = int(round(1000 * min(max(float(fraction), 0.0), 1.0)))
        if what is not None:
            self.bar.set_postfix_str(str(what), refresh=False)
        self.bar.update(n - self.bar.n)

    def close(self):
        if self.bar is not None:
            self.bar.close()  # leave=False: erased, cursor at column 0
            self.bar.fp.flush()


def _check_seed(seed) -> None:
    # numpy's generators take non-negative seeds only (np.random.default_rng(-1) raises
    # a bare ValueError deep in the simulation); say so before anything runs
    if seed is not None and seed < 0:
        raise ParameterError(f"--seed must be a whole number >= 0, got {seed}",
                             hint="numpy random generators take non-negative seeds")


def _check_out_file(out: Path, rig) -> None:
    """Refuse an ``--out`` that cannot be written, before minutes of simulation."""
    if out.suffix.lower() not in (".tdms", ".csv"):
        raise ParameterError(f"--out {str(out)!r} must end in .tdms or .csv",
                             hint="the suffix chooses the file format")
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise ParameterError("the folder to write into does not exist", path=out,
                             hint="create the folder first")
    if out.is_dir():
        raise ParameterError("is a folder; cannot write a file over it", path=out,
                             hint="give the path of a file inside it")
    rig_path = getattr(rig, "path", None)
    if rig_path is not None and out.resolve() == Path(rig_path).resolve():
        raise ParameterError("refusing to overwrite the rig file with the run", path=out,
                             hint="write the run to another path; inputs are never modified")
    from ..io.output import check_target

    check_target(out, protect=[rig_path])  # inputs, permissions


def _check_out_folder(out: Path, rig_spec=None) -> None:
    """The campaign's ``--out``: new, empty, or holding a simulated campaign only.

    :func:`vibelab.drive.programme.check_campaign_folder` refuses a folder with any file
    vibelab did not write (a bench's ``runs.toml``/``rig.toml``, a user's README or
    recordings: never moved, never replaced); the ``--rig`` file itself may be the
    folder's rig.toml. The folder that holds it must be writable. Both are checked
    before minutes of simulation.
    """
    from ..drive.programme import check_campaign_folder

    check_campaign_folder(out, rig_spec)
    holder = out.resolve().parent
    while not holder.exists() and holder != holder.parent:
        holder = holder.parent  # missing parents are created
    if not os.access(holder, os.W_OK | os.X_OK):
        # the campaign is built next to DIR and swapped into place: checked before minutes
        # of simulation, not after
        raise ParameterError("cannot write into the folder that holds it (permission denied)",
                             path=out, hint="write the campaign somewhere you may write")


def identify_written_run(path, rig) -> dict:
    """What identification concludes from a run the campaign has just written.

    The adaptive programme's eyes (:func:`vibelab.drive.programme.campaign`'s
    ``analyse``): the file is read with the rig and analysed as a recorded run would be
    (:func:`vibelab.identify.analyse_file`), so the later grids come from the data, never
    from the simulator's truth.

    Parameters
    ----------
    path : pathlib.Path
        The run's file.
    rig : Rig
        The campaign's rig.

    Returns
    -------
    dict
        The analysis's ``result``.
    """
    from ..identify import analyse_file

    return dict(analyse_file(path, rig=rig).result)


def tune_written_runs(system: str, run_dicts: list, rig) -> dict | None:
    """The PPF ``vibelab identify`` would propose from a campaign's runs so far.

    ``vibelab simulate campaign`` calls it (:func:`vibelab.drive.programme.campaign`'s
    ``tune``) once a system's PPF tuning runs are written, and runs the step responses
    with the PPF it returns (thesis section 4.2.3: the PPF tuned first, the controllers
    tested with it).

    Parameters
    ----------
    system : {"motor", "drive"}
        The system.
    run_dicts : list of dict
        The system's runs written so far, each identified from its file
        (:func:`identify_written_run`): ``file``, ``experiment``, ``system``,
        ``params``, ``result``.
    rig : Rig
        The campaign's rig: the twin the proposal is checked on.

    Returns
    -------
    dict or None
        ``omega_max_rad_s`` [rad/s], ``alpha_rate`` [1], ``dead_zone`` [1] (for
        ``dead_zone_kp``, the controller it was derived for), ``avoid_bands_rad_s``
        ([[lo, hi], ...] [rad/s]), ``verified`` and ``basis``; None when the runs
        identify no stall velocity (no PPF to propose).

    Notes
    -----
    The proposal of :func:`vibelab.identify.summarise_system` (full scale at the
    practical maximum, ``alpha_rate`` from the safe jump and the in-step ppf_tuning
    acceleration, the chatter dead zone of a P loop with kp 5 at 50 Hz, the sweep's
    bands), then checked and adjusted on the rig's twin
    (:func:`vibelab.twin.verify_ppf`, with the single-step ring frequency identified
    from the runs), as ``vibelab identify`` does before it writes ``ppf_<system>.toml``.
    """
    from ..identify import summarise_system
    from ..twin import verify_ppf

    summary = summarise_system(system, run_dicts, rig=rig)
    cfg = summary.ppf
    if cfg is None:
        return None
    rotor = summary.values.get("rotor") or {}
    try:
        check = verify_ppf(cfg, rig, system,
                           natural_frequency_hz=rotor.get("natural_frequency_hz"))
    except VibelabError as exc:  # the rig's parameters cannot be simulated: as proposed
        from ..twin import PpfCheck

        check = PpfCheck(False, None, reason=str(exc).splitlines()[0])
    use = check.config if check.config is not None else cfg
    kp = (check.evidence.get("controller") or {}).get("kp", 5.0)
    basis = ("vibelab identify's proposal from these runs, checked on the rig's twin: "
             + check.summary() if check.config is not None else
             f"vibelab identify's proposal from these runs, not verified ({check.reason})")
    return {"omega_max_rad_s": use.omega_max_rad_s, "alpha_rate": use.alpha_rate,
            "dead_zone": use.dead_zone, "dead_zone_kp": float(kp), "k_ppf": use.k_ppf,
            "avoid_bands_rad_s": [list(b) for b in use.avoid_bands_rad_s],
            "verified": bool(check.verified), "basis": basis}


def _say_if_compiling() -> None:
    """One line on stderr when the simulator's kernel is not in numba's cache yet."""
    from ..drive import kernel_cached

    if not kernel_cached():
        print("vibelab: compiling the simulator's kernel (first run only, 10-30 s; "
              "cached for later runs)", file=sys.stderr, flush=True)


def handler(args) -> int:
    """Parse the arguments and call :mod:`vibelab.drive.experiments`."""
    from ..drive import experiments as ex
    from ..drive import programme
    from ..experiments import REGISTRY

    _check_seed(args.seed)
    rig = _rig(args.rig)
    params = _parse_params(args.param, args.experiment)
    if args.experiment == "campaign":
        if params:
            raise ParameterError("simulate campaign takes no --param",
                                 hint="the campaign runs the thesis programme as it is")
        for flag, given in (("--system", args.system is not None), ("--truth", args.truth),
                            ("--no-noise", args.no_noise), ("--ppf", args.ppf is not None),
                            ("--max-samples", args.max_samples is not None),
                            ("--max-steps", args.max_steps is not None)):
            if given:
                raise ParameterError(
                    f"simulate campaign takes no {flag}",
                    hint="the campaign runs both systems, with noise, like a bench campaign",
                )
        _check_out_folder(Path(args.out), rig)
        _say_if_compiling()
        bar = _Bar("campaign")
        try:
            res = programme.campaign(rig, args.out,
                                     seed=0 if args.seed is None else args.seed,
                                     suffix="." + (args.format or "tdms"),
                                     chopper=args.chopper, progress=bar,
                                     analyse=identify_written_run,
                                     tune=tune_written_runs,
                                     with_command=args.with_command)
        except MemoryError as exc:
            raise ParameterError(f"the campaign is too large for memory ({exc})",
                                 hint="free memory and run it again") from None
        finally:
            bar.close()
        if args.json:
            files = ["runs.toml", "README.md"] + (
                ["rig.toml"] if (Path(res.directory) / "rig.toml").exists() else [])
            print(json.dumps({
                "directory": str(res.directory),
                "runs": [{k: r[k] for k in ("file", "experiment", "system", "stalled")}
                         for r in res.runs],
                "files": files, "seed": 0 if args.seed is None else args.seed,
                "elapsed_s": res.elapsed_s}))
            return 0
        print(f"wrote {len(res.runs)} runs, runs.toml and README.md to {res.directory} "
              f"in {res.elapsed_s:.1f} s")
        return 0
    out = Path(args.out)
    _check_out_file(out, rig)
    if args.format is not None and out.suffix.lower() != "." + args.format:
        raise ParameterError(
            f"--format {args.format} contradicts the suffix of --out {str(out)!r}",
            hint="a single run's format is its suffix; drop --format",
        )
    system = args.system or REGISTRY[args.experiment].default_system
    if args.ppf is not None:
        from ..identify.ppf import load_ppf, simulation_params

        params = simulation_params(load_ppf(args.ppf), args.experiment, params)
    _say_if_compiling()
    bar = _Bar(args.experiment)
    try:
        limits = {k: v for k, v in (("max_samples", args.max_samples),
                                    ("max_steps", args.max_steps)) if v is not None}
        options = ex.SimOptions(noise=not args.no_noise, include_truth=args.truth,
                                with_command=args.with_command,
                                chopper=args.chopper, progress=bar, **limits)
        run = ex.run_experiment(args.experiment, rig, system, params, options,
                                seed=args.seed)
    except MemoryError as exc:
        # an over-sized request (daq_rate_hz, duration_s) is the user's to change
        raise ParameterError(
            f"the run is too large for memory ({exc})",
            hint="lower daq_rate_hz or the run's duration",
        ) from None
    except OverflowError as exc:
        # e.g. velocity_rad_s=1e308: a pulse count or time beyond any integer or float
        raise ParameterError(
            f"the parameters ask for numbers too large to simulate ({exc})",
            hint="give physical values, e.g. velocities of tens of rad/s",
        ) from None
    finally:
        bar.close()
    path = run.write(out)
    rec = run.recording
    if args.json:
        print(json.dumps({"path": str(path), "experiment": args.experiment, "system": system,
                          "samples": rec.n_samples, "fs_hz": rec.fs,
                          "stall_time_s": run.stall_time}))
        return 0
    stall = "no stall" if run.stall_time is None else f"stalled at {run.stall_time:.4f} s"
    print(f"wrote {path}: {args.experiment} ({system}), {rec.n_samples} samples at "
          f"{rec.fs:g} Hz, {stall}")
    return 0
