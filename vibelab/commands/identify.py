"""``vibelab identify``: identify a whole campaign folder and write its results.

::

    vibelab identify DIR [--rig R] --out OUT [--jobs N] [--scheduler ADDRESS] [--force]
                     [--allow-outside] [--twin RIG]

Reads ``DIR/runs.toml`` and the rig it names (or ``--rig``), analyses every run, and
writes ``OUT/results.json``, ``OUT/details.json``, ``OUT/ppf_<system>.toml`` and ``.h``,
``OUT/report.html`` and the figures under ``OUT/fig/`` (see :mod:`vibelab.pipeline`).
Each proposed PPF is checked on the simulated twin of the campaign's rig, or of
``--twin RIG`` (a calibrated rig, e.g. from ``vibelab calibrate``); the runs are
identified with the campaign's rig either way.
A progress bar over the runs appears on stderr when it is a terminal. Each failed run is
one line on stderr, ``vibelab: run failed: <file>: <error>``; the last line on stdout
says how many runs there were, how many came from the cache and where the results are.

Exit code: 0 when every run (and every system's summary) is fine, 3 when some failed
(the others' results are written), 2 when nothing could be done (no manifest, a bad
rig, a bad option; one line ``vibelab: error: ...``).
"""

from __future__ import annotations

import sys

from ..errors import printable

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the ``identify`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :func:`vibelab.cli.build_parser`'s ``add_subparsers()`` returned: ``identify``
        is added to it.
    """
    p = subparsers.add_parser(
        "identify",
        help="identify a campaign folder: every run, each system's limits and PPF config, "
        "an HTML report",
        description="Analyse every run of DIR/runs.toml by its experiment, summarise each "
        "system (stall velocity, max-jump curve, acceleration, dead zone, bands to avoid, "
        "best controller), write its PPF configuration and an HTML report. Exit code 0: "
        "all fine; 3: some runs failed (listed on stderr and in results.json); 2: nothing "
        "could be done.",
    )
    p.add_argument("directory", metavar="DIR", help="campaign folder holding runs.toml")
    p.add_argument("--rig", metavar="R", help="rig.toml (default: the one runs.toml names)")
    p.add_argument("--out", required=True, metavar="OUT",
                   help="output folder (created); its .cache makes reruns fast")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes (default: the cores); 1 runs in this process")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="tcp://HOST:PORT or tls://HOST:PORT of a Dask scheduler (trusted "
                   "with the data and the code; docs/cli.md, Scheduler trust), or 'local' to "
                   "start a Dask LocalCluster of --jobs workers")
    p.add_argument("--force", action="store_true",
                   help="analyse every run again, ignoring the cache")
    p.add_argument("--allow-outside", action="store_true",
                   help="read run files that lead outside DIR (../x, an absolute path, a "
                   "symbolic link to elsewhere); refused by default")
    p.add_argument("--twin", metavar="RIG", default=None,
                   help="rig.toml whose simulated twin checks the proposed PPF (e.g. "
                   "the rig_calibrated.toml of vibelab calibrate); default the "
                   "campaign's rig")
    p.set_defaults(func=handler)


def handler(args) -> int:
    """Run :func:`vibelab.pipeline.identify_campaign` and print its outcome."""
    from ..pipeline import identify_campaign

    bar = None
    terminal = sys.stderr.isatty()

    said = False

    def progress(done, total, file):
        nonlocal bar, said
        if done == total and not said:
            # every run is analysed: the PPF check simulates the rig's twin next, and the
            # first run after installing compiles the simulator's kernel (said, not waited
            # through in silence; nothing is said for a command refused before any run)
            from .simulate import _say_if_compiling

            said = True
            _say_if_compiling()
        if not terminal:
            return
        if bar is None:  # created at the first run, when the total is known
            from tqdm import tqdm

            bar = tqdm(total=total, desc="identify", unit="run", file=sys.stderr,
                       leave=False)
        bar.set_postfix_str(file, refresh=False)
        bar.update(done - bar.n)

    try:
        res = identify_campaign(args.directory, args.out, rig=args.rig, jobs=args.jobs,
                                scheduler=args.scheduler, force=args.force,
                                progress=progress, allow_outside=args.allow_outside,
                                twin=args.twin)
    finally:
        if bar is not None:
            bar.close()
    for run in res.failed:
        kind = " (internal error, please report it)" if run.bug else ""
        # a VibelabError's line starts with the file's path already; name it once
        text = run.error if run.file in (run.error or "") else f"{run.file}: {run.error}"
        # the file's name and the error quote the manifest: escaped, one line each
        print(f"vibelab: run failed{kind}: {printable(text)}", file=sys.stderr)
    for system, error in res.system_errors.items():
        print(f"vibelab: summary failed: {printable(system)}: {printable(error)}",
              file=sys.stderr)
    n = len(res.runs)
    print(f"identify: {n} runs, {n - len(res.failed)} ok, {len(res.failed)} failed; "
          f"cache: {res.cache_hits} hits, {res.analysed} analysed; {res.elapsed_s:.1f} s")
    for system, entry in res.results["systems"].items():
        v = entry.get("stall_velocity_rad_s")
        print(f"  {printable(system)}: stall velocity "
              f"{'none' if v is None else f'{v:.2f} rad/s'}, practical max "
              f"{_num(entry.get('practical_max_velocity_rad_s'))}, PPF "
              f"{printable(entry.get('ppf_file') or 'none')}" + _check(entry.get("ppf_check")))
    twin = res.details.get("provenance", {}).get("twin") or {}
    if twin.get("file") is not None:
        print(printable(f"twin: calibrated file {twin['file']} (sha256 "
                        f"{(twin.get('sha256') or '')[:16]}...)"))
    print(f"results: {res.out / 'results.json'}; report: {res.out / 'report.html'}")
    return res.exit_code


def _check(check) -> str:
    """`` (twin: held; fails at ...)`` from ``systems.<s>.ppf_check``, or nothing."""
    if not isinstance(check, dict):
        return ""
    which = "the rig's twin" if check.get("twin_file") is None else "the calibrated twin"
    # the reason may quote the rig file: escaped like the rest of the line
    if check.get("verified"):
        return printable(f" (checked on {which}: {check.get('summary') or 'held'})")
    return printable(f" (NOT verified on {which}: {check.get('reason')})")


def _num(v) -> str:
    return "none" if v is None else f"{v:.2f} rad/s"
