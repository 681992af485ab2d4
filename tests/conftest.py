"""Shared test configuration.

Hypothesis explores new examples on every developer run (and keeps the failures it
finds in its database); on CI (``CI`` set) it is derandomised, so a submission's result
does not depend on the luck of the draw.
"""

import os
import tempfile

import matplotlib
from hypothesis import settings

matplotlib.use("Agg")

# the cache key of "this installation" (vibelab.pipeline.cache_key_file): one per test
# session, in a temporary folder, never the user's own ~/.cache/vibelab
os.environ.setdefault("VIBELAB_CACHE_KEY_FILE", os.path.join(
    tempfile.mkdtemp(prefix="vibelab-test-key-"), "cache-key"))

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
