"""Shared test configuration.

Hypothesis explores new examples on every developer run (and keeps the failures it
finds in its database); on CI (``CI`` set) it is derandomised, so a submission's result
does not depend on the luck of the draw.
"""

import os

import matplotlib
from hypothesis import settings

matplotlib.use("Agg")

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
