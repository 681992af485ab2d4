"""``vibelab report``: the self-contained HTML report of an identified campaign.

::

    vibelab report OUT [--html FILE] [--pdf FILE]

``OUT`` is the output folder of ``vibelab identify``; the report (default
``OUT/report.html``) is formatted from its files by :func:`vibelab.report.write_report`;
``--pdf`` also prints it to an A4 PDF through headless Chromium
(:func:`vibelab.report.write_pdf`).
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
    p.add_argument("--pdf", metavar="FILE",
                   help="also print the report to this A4 PDF (needs Chromium)")
    p.set_defaults(func=handler)


def handler(args) -> int:
    """Write the report and say where it is."""
    from ..report import find_browser, write_pdf, write_report
    from ..report.pdf import INSTALL_HINT

    if args.pdf and find_browser() is None:  # before writing anything
        from ..errors import ParameterError

        raise ParameterError(f"--pdf {args.pdf}: no headless Chromium to print with",
                             hint=INSTALL_HINT)
    path = write_report(args.out, args.html)
    print(f"report: {path}")
    if args.pdf:
        print(f"pdf: {write_pdf(args.out, args.pdf)}")
    return 0
