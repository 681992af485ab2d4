"""The examples in vibelab's docstrings run and give what they show.

Every module under ``vibelab`` is imported and its doctests (``>>>`` examples, found by
:class:`doctest.DocTestFinder`) run with :class:`doctest.DocTestRunner`; a module's test
fails when any example's output differs. Examples marked ``# doctest: +SKIP`` (those
that need a file) are not run.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import numpy as np
import pytest

import vibelab

MODULES = ["vibelab"] + [info.name for info in
                         pkgutil.walk_packages(vibelab.__path__, prefix="vibelab.")]
_FINDER = doctest.DocTestFinder(exclude_empty=True)


def _tests(name):
    mod = importlib.import_module(name)
    # only the docstrings written in this module (not those of names it imports)
    return [t for t in _FINDER.find(mod, name) if t.examples]


WITH_EXAMPLES = [m for m in MODULES if _tests(m)]


def test_the_examples_are_found():
    # the finder must see the modules known to hold examples, or the test below is vacuous
    assert {"vibelab.units", "vibelab.spectral.peaks", "vibelab.recording",
            "vibelab.mechanics.beam"} <= set(WITH_EXAMPLES)


@pytest.mark.parametrize("name", WITH_EXAMPLES)
def test_docstring_examples_run(name):
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    failed = []
    with np.printoptions(legacy=False):
        for test in _tests(name):
            result = runner.run(test, out=lambda s: failed.append(s))
            assert result.failed == 0, "".join(failed)
