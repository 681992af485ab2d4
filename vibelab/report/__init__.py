"""The HTML report of an identified campaign: one self-contained file, no network.

:func:`render_report` formats what ``vibelab identify`` wrote into its output folder
(``results.json``, ``details.json``, ``ppf_<system>.toml``, the figures under ``fig/``)
as one HTML page: a summary per system first (the PPF configuration, the maximum
velocity, the acceleration curve, the bands to avoid, the best controller), then a
section per experiment with its runs and their evidence figures, the failed runs with
their errors, the provenance (files with their SHA-256, rig, versions) and each result's
processing history. :func:`write_pdf` prints the same page (every section expanded) to
an A4 PDF through headless Chromium. Figures are inlined as base64 PNG; all text is
escaped. The report computes nothing: every number in it is read from those files.
"""

from .page import SECTION_IDS, load_output, render_report, write_report
from .pdf import find_browser, write_pdf

__all__ = ["SECTION_IDS", "find_browser", "load_output", "render_report", "write_pdf",
           "write_report"]
