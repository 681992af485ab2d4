"""Every public function documents every parameter in a numpydoc "Parameters" section.

Modelled on python-control's ``doc/test/docstrings_test.py``: for each name in a
module's ``__all__`` that is a function defined in vibelab, the parameters of
:func:`inspect.signature` are compared with the names the docstring's ``Parameters``
section lists (``name : type`` lines; ``a, b : type`` documents both; ``*args`` and
``**options`` by their starred or bare name): every parameter is documented, and the
section documents no name the signature lacks.

The same holds for the public methods of those classes: every function in a class's
own ``vars`` whose name does not start with ``_`` (so no dunders and none of the
methods a dataclass generates), static and class methods unwrapped, properties left
out (they take no parameters).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import vibelab

# private modules (a component starting with "_") state no public surface
MODULES = ["vibelab"] + [info.name for info in
                         pkgutil.walk_packages(vibelab.__path__, prefix="vibelab.")
                         if not any(part.startswith("_") for part in info.name.split("."))]

_HEADER = re.compile(r"^\s*Parameters\s*\n\s*-{3,}\s*\n", re.M)
_SECTION_END = re.compile(r"^\s*([A-Z][A-Za-z ]+)\s*\n\s*-{3,}\s*$", re.M)


def documented(doc: str) -> set[str] | None:
    """The parameter names the Parameters section lists, or None without a section."""
    m = _HEADER.search(doc or "")
    if not m:
        return None
    body = doc[m.end():]
    end = _SECTION_END.search(body)
    body = body[: end.start()] if end else body
    lines = body.splitlines()
    indent = min((len(ln) - len(ln.lstrip()) for ln in lines if ln.strip()), default=0)
    names = set()
    for ln in lines:
        if not ln.strip() or len(ln) - len(ln.lstrip()) != indent:
            continue  # a description line
        head = ln.strip().split(" : ")[0].rstrip(":")
        for part in head.split(","):
            names.add(part.strip().lstrip("*"))
    return names


def _public_functions():
    seen = {}
    for name in MODULES:
        mod = importlib.import_module(name)
        for attr in getattr(mod, "__all__", ()):
            obj = getattr(mod, attr, None)
            if (inspect.isfunction(obj) and obj.__module__.startswith("vibelab")
                    and not any(p.startswith("_") for p in obj.__module__.split("."))):
                seen.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
    return seen


FUNCTIONS = _public_functions()


def _public_methods():
    seen = {}
    for name in MODULES:
        mod = importlib.import_module(name)
        for attr in getattr(mod, "__all__", ()):
            cls = getattr(mod, attr, None)
            # a class defined in a private module (identify._base) but exported by a
            # public one is public surface too
            if not (inspect.isclass(cls) and cls.__module__.startswith("vibelab")):
                continue
            for meth, obj in vars(cls).items():
                if meth.startswith("_"):
                    continue
                if isinstance(obj, staticmethod | classmethod):
                    obj = obj.__func__
                if inspect.isfunction(obj):
                    seen.setdefault(f"{cls.__module__}.{cls.__qualname__}.{meth}", obj)
    return seen


METHODS = _public_methods()


def missing(func) -> list[str]:
    params = [p for p in inspect.signature(func).parameters if p not in ("self", "cls")]
    if not params:
        return []
    have = documented(inspect.getdoc(func) or "")
    if have is None:
        return ["(no Parameters section)"]
    return [p for p in params if p not in have]


def extra(func) -> list[str]:
    """Names the Parameters section documents that the signature does not have (a
    renamed or removed parameter whose description stayed)."""
    have = documented(inspect.getdoc(func) or "") or set()
    params = set(inspect.signature(func).parameters)
    return sorted(have - params)


def test_the_functions_are_found():
    # the walk must see the packages' public functions, or the checks below are vacuous
    assert len(FUNCTIONS) > 150
    assert {"vibelab.signal.butter_filter", "vibelab.kinematics.derivative.velocity",
            "vibelab.spectral.peaks.find_peaks", "vibelab.mechanics.screw.screw_inertia"} <= set(
        FUNCTIONS)


def test_the_methods_are_found():
    # the walk must see the public classes' methods (about a hundred), or the checks
    # below are vacuous
    assert len(METHODS) > 80
    assert {"vibelab.spectral.estimators.Spectrum.plot", "vibelab.recording.Recording.slice_time",
            "vibelab.recording.Recording.from_frame"} <= set(METHODS)
    # properties and dunders are not methods the walk checks
    assert "vibelab.recording.Recording.duration" not in METHODS
    assert not any(q.rsplit(".", 1)[1].startswith("_") for q in METHODS)


def test_the_parser_reads_numpydoc():
    doc = """Summary.

    Parameters
    ----------
    x, y : float
        Two. [m]
    *args
        Rest.
    **options : dict
        More.
    flag : bool, optional

    Returns
    -------
    float
    """
    assert documented(doc) == {"x", "y", "args", "options", "flag"}
    assert documented("No section.") is None


def test_the_checks_see_a_missing_and_an_extra_name():
    def f(a, b, *rest, **options):
        """Summary.

        Parameters
        ----------
        a, gone : float
            One documented, one that is no parameter.
        *rest
            More.
        """

    assert missing(f) == ["b", "options"]
    assert extra(f) == ["gone"]


@pytest.mark.parametrize("qualname", sorted(FUNCTIONS))
def test_every_parameter_is_documented(qualname):
    assert not missing(FUNCTIONS[qualname]), \
        f"{qualname}: undocumented {missing(FUNCTIONS[qualname])}"


@pytest.mark.parametrize("qualname", sorted(FUNCTIONS))
def test_no_parameter_is_documented_that_does_not_exist(qualname):
    assert not extra(FUNCTIONS[qualname]), \
        f"{qualname}: documents {extra(FUNCTIONS[qualname])}, which it does not take"


@pytest.mark.parametrize("qualname", sorted(METHODS))
def test_every_method_parameter_is_documented(qualname):
    assert not missing(METHODS[qualname]), \
        f"{qualname}: undocumented {missing(METHODS[qualname])}"


@pytest.mark.parametrize("qualname", sorted(METHODS))
def test_no_method_parameter_is_documented_that_does_not_exist(qualname):
    assert not extra(METHODS[qualname]), \
        f"{qualname}: documents {extra(METHODS[qualname])}, which it does not take"
