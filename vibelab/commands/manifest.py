"""``vibelab manifest``: a ``runs.toml`` draft for a folder of recorded runs.

::

    vibelab manifest DIR [--rig R] [--out FILE]

Each run's experiment, system and parameters are read from the file's properties and
its name (:func:`vibelab.identify.manifest.draft_manifest`); a run the files do not tell
completely is written as a comment saying what is missing. The draft goes to
``DIR/runs.toml`` (or ``--out``), which must not exist yet: a manifest is never replaced.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the ``manifest`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :func:`vibelab.cli.build_parser`'s ``add_subparsers()`` returned:
        ``manifest`` is added to it.
    """
    p = subparsers.add_parser(
        "manifest",
        help="draft a runs.toml for a folder of recorded runs, from what the files say",
        description="Read every run file of DIR (properties, channel and file names) and "
        "write a runs.toml draft; runs whose experiment or parameters the files do not "
        "tell are comments that say what is missing.",
    )
    # not "directory": the CLI would protect DIR/runs.toml, the file this command writes;
    # the handler protects the run files and the rig itself
    p.add_argument("folder", metavar="DIR", help="the folder of recorded runs")
    p.add_argument("--rig", default=None, help="the bench's rig.toml (default DIR/rig.toml "
                   "if there is one)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="where to write the draft (default DIR/runs.toml)")
    p.set_defaults(func=handler)


def handler(args) -> int:
    """Draft the manifest, write it, and say how many runs it tells completely."""
    from ..identify.manifest import draft_manifest
    from ..io.output import write_text

    folder = Path(args.folder)
    out = Path(args.out) if args.out else folder / "runs.toml"
    if out.exists():
        raise ConfigError("the manifest already exists: a draft never replaces it",
                          path=out, hint="move it away, or give --out FILE")
    text, runs = draft_manifest(folder, args.rig)
    inputs = [folder / r.file for r in runs] + [folder / "rig.toml"]
    if args.rig:
        inputs.append(Path(args.rig))
    write_text(out, text, protect=inputs)
    told = sum(1 for r in runs if not r.missing)
    print(f"wrote {out}: {len(runs)} runs, {told} told completely by their files"
          + ("" if told == len(runs) else
             f", {len(runs) - told} as comments saying what is missing"))
    return 0
