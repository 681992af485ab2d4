"""``vibelab report``: the self-contained HTML report of an identified campaign.

::

    vibelab report OUT [--html FILE]

``OUT`` is the output folder of ``vibelab identify``; the report (default
``OUT/report.html``) is formatted from its files by :func:`vibelab.report.write_report`.
"""

from __future__ import annotations

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the ``report`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :func:`vibelab.cli.build_parser`'s ``add_subparsers()`` returned: ``report``
        is added to it.
    """
    p = subparsers.add_parser(
        "report",
        help="write the HTML report of an identified campaign (vibelab identify's --out)",
        description="Format results.json, details.json, the PPF files and the figures of "
        "a `vibelab identify` output folder as one self-contained HTML page.",
    )
    p.add_argument("out", metavar="OUT", help="output folder of vibelab identify")
    p.add_argument("--html", metavar="FILE", help="HTML file to write (default OUT/report.html)")
    p.set_defaults(func=handler)


def handler(args) -> int:
    """Write the report and say where it is."""
    from ..report import write_report

    path = write_report(args.out, args.html)
    print(f"report: {path}")
    return 0
