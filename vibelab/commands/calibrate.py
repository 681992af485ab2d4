"""``vibelab calibrate``: fit the rig's twin to what a campaign (or the thesis) measured.

::

    vibelab calibrate DIR --rig R --out rig_calibrated.toml [--jobs N] [--scheduler ADDRESS]
                      [--scan-points N] [--max-iterations N] [--json]
    vibelab calibrate --thesis --rig data/rig.toml --out data/thesis-rig.toml [--json]

``DIR`` is an ``identify`` output folder (its ``results.json``), or a campaign folder
(its ``runs.toml``: identified first, in a temporary folder). The targets
(:func:`vibelab.twin.calibrate.campaign_targets`, or the thesis's published values with
``--thesis``) are fitted by :func:`vibelab.twin.calibrate.calibrate`, its simulations on
``--jobs`` worker processes or the Dask scheduler ``identify`` would use. The output is
the rig with the fitted values replaced, each with its uncertainty, and the residual of
every target (:func:`vibelab.twin.calibrate.calibrated_rig_text`). A progress bar appears
on stderr when it is a terminal.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

from ..errors import ConfigError, ParameterError, printable

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the ``calibrate`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :func:`vibelab.cli.build_parser`'s ``add_subparsers()`` returned:
        ``calibrate`` is added to it.
    """
    p = subparsers.add_parser(
        "calibrate",
        help="fit the rig's unknown parameters so that its simulated twin reproduces a "
        "campaign (or the thesis)",
        description="Fit the rotor damping, detent torque, effective phase current, rotor "
        "and load inertia so that the simulated twin reproduces what DIR measured (an "
        "identify output folder, or a campaign folder identified first), or the thesis's "
        "published values (--thesis); write the rig with the fitted values, their "
        "uncertainties and each target's residual.",
    )
    p.add_argument("directory", metavar="DIR", nargs="?", default=None,
                   help="identify output folder (results.json) or campaign folder "
                   "(runs.toml)")
    p.add_argument("--thesis", action="store_true",
                   help="calibrate to the thesis's published measurements instead of DIR")
    p.add_argument("--rig", required=True, metavar="R", help="the rig.toml to calibrate")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="the calibrated rig.toml to write (never over an input)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes (default: the cores); 1 runs in this process")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="tcp://HOST:PORT or tls://HOST:PORT of a Dask scheduler, or "
                   "'local' for a Dask LocalCluster of --jobs workers")
    p.add_argument("--scan-points", type=int, default=64, metavar="N",
                   help="points of the coarse scan of the parameter box (default 64)")
    p.add_argument("--max-iterations", type=int, default=8, metavar="N",
                   help="Jacobian evaluations per local descent (default 8)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=handler)


def _targets(args, rig_path: Path):
    """The targets and what they came from (identifying a campaign folder first)."""
    from ..twin.calibrate import campaign_targets, thesis_targets

    if args.thesis:
        if args.directory is not None:
            raise ParameterError(f"--thesis takes no DIR (got {args.directory!r})",
                                 hint="drop DIR, or drop --thesis to calibrate to DIR")
        return thesis_targets(), "the thesis's published measurements (vibelab.thesis_data)"
    if args.directory is None:
        raise ParameterError("no DIR to calibrate to",
                             hint="give an identify output folder or a campaign folder, "
                                  "or --thesis")
    d = Path(args.directory)
    if not d.exists():
        raise ConfigError("no such folder", path=d,
                          hint="give an identify output folder (results.json) or a "
                               "campaign folder (runs.toml)")
    if d.is_file() and d.suffix == ".json":
        return campaign_targets(d, _identified_campaign(d.parent)), str(d)
    if (d / "results.json").is_file():
        return (campaign_targets(d / "results.json", _identified_campaign(d)),
                str(d / "results.json"))
    if not (d / "runs.toml").is_file():
        raise ConfigError("the folder holds neither results.json nor runs.toml", path=d,
                          hint="run vibelab identify DIR --out OUT and calibrate OUT, or "
                               "give the campaign folder")
    from ..pipeline import identify_campaign

    print(f"vibelab: identifying {printable(str(d))} first (vibelab identify DIR --out "
          "OUT keeps the results for later calibrations)", file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="vibelab-calibrate-") as tmp:
        res = identify_campaign(d, Path(tmp) / "out", rig=rig_path, jobs=args.jobs,
                                scheduler=args.scheduler, report=False)
        return campaign_targets(res.results, d), f"{d} (identified)"


def _identified_campaign(out: Path):
    """The runs.toml an identify output folder names in its details.json, if it is still
    there (its runs' parameters make the twin run the same experiments); else None."""
    try:
        doc = json.loads((out / "details.json").read_text(encoding="utf-8"))
        path = Path(doc["provenance"]["manifest"]["path"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return path if path.is_file() else None


def handler(args) -> int:
    """Calibrate, write the rig, and print the fitted values and the unmet targets."""
    from ..io.manifests import load_rig
    from ..io.output import check_target, write_text
    from ..pipeline import simulation_executor
    from ..twin.calibrate import calibrate, calibrated_rig_text

    if args.jobs is not None and args.jobs < 1:
        raise ParameterError(f"--jobs must be >= 1, got {args.jobs}",
                             hint="give the number of worker processes, e.g. --jobs 2")
    for flag, value in (("--scan-points", args.scan_points),
                        ("--max-iterations", args.max_iterations)):
        if value < 1:
            raise ParameterError(f"{flag} must be >= 1, got {value}",
                                 hint=f"e.g. {flag} 8")
    rig_path = Path(args.rig)
    out = Path(args.out)
    if out.suffix != ".toml":
        raise ParameterError(f"--out {args.out!r} is not a .toml file",
                             hint="e.g. --out rig_calibrated.toml")
    check_target(out, protect=[rig_path])
    rig = load_rig(rig_path)
    rig_text = rig_path.read_text(encoding="utf-8")
    targets, source = _targets(args, rig_path)
    bar = None

    def progress(done, total, stage):
        nonlocal bar
        if not sys.stderr.isatty():
            return
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=total, desc="calibrate", unit="set", file=sys.stderr,
                       leave=False)
        if bar.total != total:  # the fit ran past its estimate
            bar.total = total
        bar.set_postfix_str(stage, refresh=False)
        bar.update(done - bar.n)

    try:
        with simulation_executor(args.jobs, args.scheduler) as executor:
            cal = calibrate(rig, targets, executor=executor,
                            threads=None if executor is not None else args.jobs,
                            scan_points=args.scan_points,
                            max_iterations=args.max_iterations, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    text = calibrated_rig_text(rig_text, cal, source=source)
    write_text(out, text, protect=[rig_path])
    if args.json:
        print(json.dumps({"out": str(out), "source": source, **cal.to_dict()}, indent=1,
                         allow_nan=False))
        return 0
    print(f"calibrate: {len(targets)} targets from {printable(source)}; "
          f"{cal.evaluations} parameter sets in {cal.elapsed_s:.1f} s; cost "
          f"{cal.cost:.3g} (uncalibrated {cal.start_cost:.3g})")
    for p in cal.parameters:
        std = f"+/- {p.std:.3g}" if p.std is not None and math.isfinite(p.std) \
            else "not determined"
        edge = f", AT ITS {p.at_bound.upper()} BOUND" if p.at_bound else ""
        print(f"  [{p.section}] {p.key} = {p.value:.4g} {std} (was {p.start:.4g}{edge})")
    for f in cal.targets:
        if not f.met:
            print(f"  not met: {f.target.label}: {f.target.value:.4g}, twin {f.model:.4g}")
    print(f"wrote {out}")
    return 0
