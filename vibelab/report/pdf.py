"""The report as a PDF: the page, every section expanded, printed by headless Chromium.

Engineers attach the PDF to the firmware's change request. The page's print stylesheet
(A4, the headline on page 1, no figure cut across pages) does the layout; Chromium's
``--print-to-pdf`` does the printing, from a temporary copy of the page with every
``<details>`` open. No script runs and nothing is fetched (the page's
Content-Security-Policy forbids the network).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import ParameterError
from ..io.output import protecting, write_bytes, write_text

__all__ = ["BROWSER_NAMES", "INSTALL_HINT", "find_browser", "write_pdf"]

#: Executables tried, in order, after the ``VIBELAB_CHROMIUM`` environment variable.
BROWSER_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

#: What to do when no browser is found.
INSTALL_HINT = ("install Chromium (Debian/Ubuntu: apt-get install -y chromium) or set "
                "VIBELAB_CHROMIUM to a Chromium or Chrome executable")


def find_browser() -> str | None:
    """The headless browser to print with, or None.

    Returns
    -------
    str or None
        ``$VIBELAB_CHROMIUM`` when set, else the first of :data:`BROWSER_NAMES` on the
        ``PATH``.
    """
    explicit = os.environ.get("VIBELAB_CHROMIUM")
    if explicit:
        return shutil.which(explicit) or (explicit if os.access(explicit, os.X_OK) else None)
    return next((p for p in map(shutil.which, BROWSER_NAMES) if p), None)


def write_pdf(out, pdf_path, *, timeout_s: float = 180.0) -> Path:
    """Print the report of ``out`` to ``pdf_path`` (A4) through headless Chromium.

    Parameters
    ----------
    out : str or os.PathLike
        The output folder of ``vibelab identify``.
    pdf_path : str or os.PathLike
        The PDF file to write.
    timeout_s : float, optional
        Longest the browser may take [s].

    Returns
    -------
    pathlib.Path
        The file written (atomically, by :func:`vibelab.io.output.write_bytes`).

    Raises
    ------
    ParameterError
        No browser is found (the message says how to install one), the browser failed
        or took longer than ``timeout_s``, or ``pdf_path`` is a file of ``out``.
    """
    from .page import render_report

    out, target = Path(out), Path(pdf_path)
    browser = find_browser()
    if browser is None:
        raise ParameterError(f"--pdf {target}: no headless Chromium to print with",
                             hint=INSTALL_HINT)
    page = render_report(out, expanded=True)
    with tempfile.TemporaryDirectory(prefix="vibelab-pdf-") as tmp:
        html = write_text(Path(tmp) / "report.html", page)
        printed = Path(tmp) / "report.pdf"
        cmd = [browser, "--headless", "--disable-gpu", "--no-pdf-header-footer",
               "--disable-extensions", "--no-first-run", f"--user-data-dir={tmp}/profile",
               f"--print-to-pdf={printed}", html.as_uri()]
        if hasattr(os, "geteuid") and os.geteuid() == 0:  # Chromium refuses root otherwise
            cmd.insert(1, "--no-sandbox")
        try:
            done = subprocess.run(cmd, capture_output=True, timeout=timeout_s, check=False,
                                  stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            raise ParameterError(f"--pdf {target}: {browser} took more than {timeout_s:g} s",
                                 hint="try again, or print OUT/report.html from a "
                                 "browser") from None
        except OSError as exc:
            raise ParameterError(f"--pdf {target}: cannot run {browser}: {exc.strerror}",
                                 hint=INSTALL_HINT) from None
        data = printed.read_bytes() if printed.is_file() else b""
        if not data.startswith(b"%PDF"):
            last = (done.stderr or b"").decode("utf-8", "replace").strip().splitlines()
            why = last[-1][:200] if last else f"exit status {done.returncode}"
            raise ParameterError(f"--pdf {target}: {browser} printed no PDF ({why})",
                                 hint=INSTALL_HINT)
    # what identify wrote is the report's input; an earlier PDF or page is not
    inputs = [p for p in out.rglob("*") if p.is_file() and p.name != "report.html"
              and p.suffix.lower() != ".pdf"]
    with protecting(inputs):
        return write_bytes(target, data)
