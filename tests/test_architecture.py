"""The package's layers: which part of vibelab may import which (docs/architecture.md).

Every module under ``vibelab`` is imported (so each one imports on its own) and its
source parsed with ``ast``; every ``import`` and ``from ... import`` statement, at
module level or inside a function, is an edge from the module to the vibelab module it
names. The rules are checked on those edges; cycles are looked for among the
module-level edges only (a function-level import runs after both modules exist), and
again counting the function-level ones. Two kinds of rule: RULES, the edges the layering
forbids, and the allow-list, the table "Who may import what" of docs/architecture.md,
read from the page, outside which every edge fails.

Two rules on names complete the layers: each public module and package states its
surface in ``__all__`` (a package's ``__init__`` binds nothing public beyond it), and an
underscored name is used only inside the package that defines it.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import vibelab

# Each rule: (layer that imports, layers it must not import, why).
RULES = (
    ("mechanics", ("io", "drive", "commands", "cli", "modal", "identify", "signal",
                   "spectral", "kinematics", "rig"),
     "the formulas are the bottom layer: pure SI functions of numbers"),
    ("signal", ("io", "drive", "commands", "cli"), "analysis knows no file or simulator"),
    ("spectral", ("io", "drive", "commands", "cli"), "analysis knows no file or simulator"),
    ("kinematics", ("io", "drive", "commands", "cli"), "analysis knows no file or simulator"),
    ("modal", ("io", "drive", "commands", "cli"), "analysis knows no file or simulator"),
    ("io", ("signal", "spectral", "kinematics", "modal", "identify", "drive", "commands",
            "cli"), "reading and writing files needs no analysis"),
    ("drive", ("modal", "identify", "commands", "cli"),
     "the simulator takes its physics from mechanics, never from the predictions"),
    ("rig", ("io", "drive", "modal", "identify", "commands", "cli", "signal", "spectral",
             "kinematics"), "the rig model sits below everything that uses a rig"),
    ("_validation", ("rig", "io", "drive", "modal", "identify", "commands", "cli", "signal",
                     "spectral", "kinematics", "mechanics", "recording", "units"),
     "the shared argument checks are a foundation: they import only the errors"),
)

def _modules() -> dict[str, Path]:
    found = {"vibelab": Path(vibelab.__file__)}
    for info in pkgutil.walk_packages(vibelab.__path__, prefix="vibelab."):
        mod = importlib.import_module(info.name)
        found[info.name] = Path(mod.__file__)
    return found


MODULES = _modules()


def _resolve(module: str, is_package: bool, level: int, target: str | None) -> str:
    if level == 0:
        return target or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def _edges() -> list[tuple[str, str, bool, int]]:
    """(importer, imported vibelab module, at module level, line) for every import."""
    out = []
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        is_pkg = path.name == "__init__.py"
        top = {id(n) for n in tree.body}
        # statements directly in the module body or in module-level if/try blocks
        for node in tree.body:
            if isinstance(node, ast.If | ast.Try):
                top |= {id(n) for n in ast.walk(node) if isinstance(n, ast.stmt)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(name, is_pkg, node.level, node.module)
                # `from pkg import sub` imports the submodule pkg.sub when there is one
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                           for a in node.names]
            else:
                continue
            for t in targets:
                if t == "vibelab" or t.startswith("vibelab."):
                    out.append((name, t, id(node) in top, node.lineno))
    return out


EDGES = _edges()


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _violations(edges=None) -> set[tuple[str, str]]:
    bad = set()
    for src, dst, _, _ in (EDGES if edges is None else edges):
        for layer, forbidden, _why in RULES:
            if _layer(src) == layer and _layer(dst) in forbidden:
                bad.add((src, dst))
    return bad


def _cycles(module_level_only: bool = True) -> set[tuple[str, ...]]:
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for src, dst, top, _ in EDGES:
        if (top or not module_level_only) and dst in graph and dst != src:
            graph[src].add(dst)
    # Tarjan's strongly connected components: every component of more than one module
    # is a cycle.
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found = set()

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.add(tuple(sorted(comp)))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_every_module_is_found_and_parsed():
    # the walk must see the layers the rules name, or the rules would pass vacuously
    layers = {_layer(m) for m in MODULES}
    assert {"mechanics", "io", "drive", "modal", "rig", "signal", "spectral"} <= layers
    assert any(_layer(s) == "drive" and _layer(d) == "mechanics" for s, d, _, _ in EDGES)


def test_no_forbidden_import_edge():
    bad = sorted(_violations())
    assert not bad, "forbidden imports (importer -> imported): " + ", ".join(
        f"{s} -> {d}" for s, d in bad)


def test_no_import_cycle():
    assert not _cycles(), f"module-level import cycles: {sorted(_cycles())}"


def test_no_cycle_even_through_function_level_imports():
    # signal, spectral, kinematics and drive.firmware import each other inside functions
    # no more: the package is a DAG even counting the lazy imports
    found = _cycles(module_level_only=False)
    assert not found, f"cycles through function-level imports: {sorted(found)}"


# --------------------------------------------------------------------------- allow-list
# RULES above say what a layer must not import; the table "Who may import what" of
# docs/architecture.md says what each layer may import, and every other edge is
# forbidden. The test reads the table from the page, so the page and the test are one
# source: a layer with no row, or an edge the row does not allow, fails.

DOC = Path(__file__).resolve().parent.parent / "docs" / "architecture.md"
#: the package ``vibelab/__init__.py`` itself, whose layer name is empty
PACKAGE = "vibelab"


def _names(cell: str) -> set[str]:
    return set(re.findall(r"`([^`]+)`", cell))


def _allowed_from_doc(text: str) -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """(layer -> layers it may import, layer -> layers it may import inside functions
    only) from the table after the heading "Who may import what"."""
    section = text.split("## Who may import what", 1)[1].split("\n#", 1)[0]
    rows = [ln for ln in section.splitlines() if ln.startswith("|")][2:]  # header, rule
    everything = {_layer(m) or PACKAGE for m in MODULES}
    allowed: dict[str, set[str]] = {}
    lazy: dict[str, set[str]] = {}
    for row in rows:
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        layers, may, in_functions = _names(cells[0]), cells[1], cells[2]
        for layer in layers:
            assert layer not in allowed, f"{layer} has two rows in {DOC.name}"
            allowed[layer] = everything if may == "everything" else _names(may)
            lazy[layer] = _names(in_functions)
    return allowed, lazy


ALLOWED, ALLOWED_IN_FUNCTIONS = _allowed_from_doc(DOC.read_text(encoding="utf-8"))


def _outside_allowed(edges=None) -> list[tuple[str, str]]:
    bad = set()
    for src, dst, top, _ in (EDGES if edges is None else edges):
        a, b = _layer(src) or PACKAGE, _layer(dst) or PACKAGE
        if a == b or b in ALLOWED.get(a, set()):
            continue
        if not top and b in ALLOWED_IN_FUNCTIONS.get(a, set()):
            continue
        bad.add((src, dst))
    return sorted(bad)


def test_every_layer_has_a_row_in_the_table():
    layers = {_layer(m) or PACKAGE for m in MODULES}
    assert sorted(layers - set(ALLOWED)) == [], f"layers with no row in {DOC.name}"
    assert sorted(set(ALLOWED) - layers) == [], f"rows of {DOC.name} naming no layer"
    named = set().union(*ALLOWED.values(), *ALLOWED_IN_FUNCTIONS.values())
    assert named <= layers, f"{DOC.name} allows imports of {sorted(named - layers)}"


def test_layers_import_only_what_they_may():
    bad = _outside_allowed()
    assert not bad, f"imports outside the allowed layers ({DOC.name}): {bad}"


def test_the_table_allows_no_forbidden_edge():
    # the allow-list and the rules of the issue say the same: no allowed edge is forbidden
    clash = [(layer, b) for layer, forbidden, _ in RULES
             for b in ALLOWED[layer] | ALLOWED_IN_FUNCTIONS[layer] if b in forbidden]
    assert not clash, clash


def test_signal_is_the_leaf_of_the_analysis():
    # signal imports no other analysis module, nor anything above it, even in a function
    above = {"spectral", "kinematics", "modal", "identify", "pipeline", "report", "rig",
             "recording", "mechanics", "drive", "io", "commands", "cli"}
    assert not (ALLOWED["signal"] | ALLOWED_IN_FUNCTIONS["signal"]) & above
    assert not (ALLOWED["modal"] | ALLOWED_IN_FUNCTIONS["modal"]) & {
        "identify", "pipeline", "report", "drive", "io"}


def test_the_allow_list_sees_an_edge_it_does_not_name():
    fake = [("vibelab.signal", "vibelab.modal.predict", False, 3),
            ("vibelab.modal.predict", "vibelab.identify.run", True, 1),
            ("vibelab.recording", "vibelab.signal", False, 9),  # in a function: allowed
            ("vibelab.recording", "vibelab.kinematics", True, 9),  # at module level: not
            ("vibelab.commands.x", "vibelab.pipeline", True, 1),
            ("vibelab.spectral", "vibelab.signal", True, 1)]
    assert _outside_allowed(fake) == [("vibelab.modal.predict", "vibelab.identify.run"),
                                      ("vibelab.recording", "vibelab.kinematics"),
                                      ("vibelab.signal", "vibelab.modal.predict")]
    allowed, lazy = _allowed_from_doc(
        "## Who may import what\n\n| layer | may | in functions | why |\n|---|---|---|---|\n"
        "| `a`, `b` | `errors`, `units` | `c` | because |\n| `cli` | everything | - | top |\n")
    assert allowed["a"] == allowed["b"] == {"errors", "units"} and lazy["a"] == {"c"}
    assert "mechanics" in allowed["cli"] and lazy["cli"] == set()


def test_drive_imports_no_modal():
    # the rule the restructuring was for, stated on its own
    assert not [(s, d) for s, d, _, _ in EDGES if _layer(s) == "drive" and _layer(d) == "modal"]


def test_the_checker_sees_a_forbidden_edge():
    # a function-level import from io in a mechanics-like module is an edge the rules see
    tree = ast.parse("def f():\n    from ..io.output import write_text\n")
    node = tree.body[0].body[0]
    assert _resolve("vibelab.mechanics.beam", False, node.level, node.module) == \
        "vibelab.io.output"
    fake = [("vibelab.mechanics.beam", "vibelab.io.output", False, 2),
            ("vibelab.drive.rig", "vibelab.modal.predict", True, 1),
            ("vibelab.drive.rig", "vibelab.mechanics.beam", True, 1)]
    assert _violations(fake) == {("vibelab.mechanics.beam", "vibelab.io.output"),
                                 ("vibelab.drive.rig", "vibelab.modal.predict")}


@pytest.mark.parametrize("module,is_pkg,level,target,expected", [
    ("vibelab.drive.rig", False, 1, "_kernel", "vibelab.drive._kernel"),
    ("vibelab.drive", True, 1, "rig", "vibelab.drive.rig"),
    ("vibelab.modal.predict", False, 2, "mechanics.beam", "vibelab.mechanics.beam"),
    ("vibelab.rig", False, 1, "errors", "vibelab.errors"),
])
def test_relative_imports_resolve(module, is_pkg, level, target, expected):
    assert _resolve(module, is_pkg, level, target) == expected


# --------------------------------------------------------------------------- public surface
# A package or a public module states its public surface in ``__all__``; a package's
# ``__init__`` binds no other public name (its submodules, bound by importing them,
# excepted). Private modules (a component starting with "_") and ``__main__`` state none.

def _is_private(name: str) -> bool:
    return any(p.startswith("_") for p in name.split(".")[1:])


def _surface_problems(name: str, module) -> set[tuple[str, str]]:
    import __future__

    import types

    names = getattr(module, "__all__", None)
    if names is None:
        return {(name, "no __all__")}
    out = {(name, f"__all__ lists {n} it lacks") for n in names if not hasattr(module, n)}
    if Path(module.__file__).name == "__init__.py":
        for n, v in vars(module).items():
            if n.startswith("_") or n in names:
                continue
            if isinstance(v, types.ModuleType) and v.__name__ == f"{name}.{n}":
                continue  # a submodule, bound by importing it
            if isinstance(v, __future__._Feature):
                continue  # ``from __future__ import annotations``: a compiler directive
            out.add((name, f"binds {n} outside __all__"))
    return out


def _all_surface_problems() -> set[tuple[str, str]]:
    found = set()
    for name in MODULES:
        if not _is_private(name):
            found |= _surface_problems(name, importlib.import_module(name))
    return found


SURFACE_PROBLEMS = _all_surface_problems()


def test_every_public_module_states_its_surface():
    bad = sorted(SURFACE_PROBLEMS)
    assert not bad, "public surface: " + "; ".join(f"{m}: {p}" for m, p in bad)


def test_the_surface_check_sees_a_problem():
    # a package that re-exports a name it does not list, and one that lists a name it
    # lacks, are both reported; a submodule bound by its import is not
    import types

    pkg = types.ModuleType("vibelab.fake")
    pkg.__file__ = "/x/vibelab/fake/__init__.py"
    pkg.__all__ = ["there", "gone"]
    pkg.there = 1
    pkg.extra = 2
    pkg.sub = types.ModuleType("vibelab.fake.sub")
    assert _surface_problems("vibelab.fake", pkg) == {
        ("vibelab.fake", "__all__ lists gone it lacks"),
        ("vibelab.fake", "binds extra outside __all__")}
    del pkg.__all__
    assert _surface_problems("vibelab.fake", pkg) == {("vibelab.fake", "no __all__")}


# --------------------------------------------------------------------------- private names
# An underscored name (function, class, constant, or a private module) is used only
# inside the package that defines it. The units are vibelab's packages (``io``,
# ``drive`` ...) and its top-level modules (``signal``, ``kinematics`` ...); the
# top-level private modules (``_validation``, ``_kernels``, ``_hints``) are shared by
# design, so importing a public name from them crosses no boundary, but their own
# underscored names stay inside them.

def _private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def _crosses(src: str, dotted: str) -> bool:
    """Whether module ``src`` naming ``dotted`` (a module or module.attribute) reaches
    an underscored name of another unit."""
    if _layer(src) == _layer(dotted):
        return False
    parts = dotted.split(".")
    # parts[1] is the unit; a top-level private module (vibelab._validation) is shared
    first = 2 if len(parts) > 1 and _private(parts[1]) and \
        ".".join(parts[:2]) in MODULES else 1
    return any(_private(p) for p in parts[first:])


_REFLECTION = ("getattr", "hasattr", "setattr", "delattr")


def _star_names(module: str) -> list[str]:
    """The names ``from module import *`` binds: its ``__all__``, else its public names."""
    mod = importlib.import_module(module)
    return list(getattr(mod, "__all__", [n for n in vars(mod) if not n.startswith("_")]))


def _private_uses(name: str, source: str, is_pkg: bool) -> set[tuple[str, str]]:
    """(module, dotted private name of another unit) for each use of one.

    Seen: an import of one (``import``, ``from ... import``, a star import whose
    ``__all__`` lists one); an attribute read ``X._y`` or ``X.a._y`` through a name ``X``
    an import bound to a vibelab module, class, function or constant; a constant-string
    ``getattr``/``hasattr``/``setattr``/``delattr`` of ``"_y"`` on such a name; and
    ``importlib.import_module("vibelab....")`` (or ``__import__``) of a private module.
    Dunder names are never private, and ``self._x`` (a name no import binds) is the
    object's own. Not seen: a private attribute of an instance (``rec._x`` where
    ``rec = Recording(...)``), which needs types, not syntax.
    """
    tree = ast.parse(source)
    bound: dict[str, str] = {}  # local name -> the vibelab module or object it is bound to
    out = set()

    def use(dotted: str) -> None:
        if _crosses(name, dotted):
            out.add((name, dotted))

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "vibelab" or a.name.startswith("vibelab."):
                    use(a.name)
                    bound[a.asname or "vibelab"] = a.name if a.asname else "vibelab"
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(name, is_pkg, node.level, node.module)
            if not (base == "vibelab" or base.startswith("vibelab.")):
                continue
            for a in node.names:
                if a.name == "*":
                    for n in _star_names(base):
                        use(f"{base}.{n}")
                        bound[n] = f"{base}.{n}"
                    continue
                full = f"{base}.{a.name}"
                use(full)
                bound[a.asname or a.name] = full
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            chain, value = [], node
            while isinstance(value, ast.Attribute):
                chain.append(value.attr)
                value = value.value
            if isinstance(value, ast.Name) and value.id in bound:
                use(".".join([bound[value.id], *reversed(chain)]))
        elif isinstance(node, ast.Call) and node.args:
            func = node.func
            fname = func.id if isinstance(func, ast.Name) else (
                func.attr if isinstance(func, ast.Attribute) else "")
            first = node.args[0]
            if fname in _REFLECTION and len(node.args) > 1 and \
                    isinstance(node.args[1], ast.Constant) and \
                    isinstance(node.args[1].value, str):
                target, attr = first, node.args[1].value
                chain = []
                while isinstance(target, ast.Attribute):
                    chain.append(target.attr)
                    target = target.value
                if isinstance(target, ast.Name) and target.id in bound:
                    use(".".join([bound[target.id], *reversed(chain), attr]))
            elif fname in ("import_module", "__import__") and \
                    isinstance(first, ast.Constant) and isinstance(first.value, str) and \
                    (first.value == "vibelab" or first.value.startswith("vibelab.")):
                use(first.value)
    return out


PRIVATE_USES = set().union(*(
    _private_uses(n, p.read_text(encoding="utf-8"), p.name == "__init__.py")
    for n, p in MODULES.items()))


def test_no_private_name_crosses_a_package():
    bad = sorted(PRIVATE_USES)
    assert not bad, "private names used outside their package: " + ", ".join(
        f"{s} uses {d}" for s, d in bad)


@pytest.mark.parametrize("module,source,expected", [
    # a private function of another top-level module, by a relative import
    ("vibelab.kinematics", "from .signal import _check_window\n",
     {("vibelab.kinematics", "vibelab.signal._check_window")}),
    # a private module of another package, then an attribute through an alias
    ("vibelab.drive.rig", "import vibelab.io.core as m\nm._find_clock()\n",
     {("vibelab.drive.rig", "vibelab.io.core._find_clock")}),
    ("vibelab.modal.predict", "from ..mechanics._validate import positive\n",
     {("vibelab.modal.predict", "vibelab.mechanics._validate.positive")}),
    ("vibelab.commands.x", "def f():\n    from ..io import core\n    core._y\n",
     {("vibelab.commands.x", "vibelab.io.core._y")}),
    # public names of a shared private module, private names inside one's own package,
    # and dunders are fine
    ("vibelab.signal", "from ._validation import check_fs\n", set()),
    ("vibelab.io.core", "from ._common import _clock\nfrom . import _common\n", set()),
    ("vibelab.cli", "import vibelab\nvibelab.__version__\n", set()),
    # an underscored name of a shared private module is still private to it
    ("vibelab.signal", "from ._validation import _finite\n",
     {("vibelab.signal", "vibelab._validation._finite")}),
    # reflection with a constant name, on a module bound by an import
    ("vibelab.drive.rig", "from ..io import core\ngetattr(core, '_find_clock')()\n",
     {("vibelab.drive.rig", "vibelab.io.core._find_clock")}),
    ("vibelab.drive.rig", "import vibelab.io.core as c\nhasattr(c.x, '_y')\n",
     {("vibelab.drive.rig", "vibelab.io.core.x._y")}),
    # a private module of another package reached by importlib, either spelling
    ("vibelab.commands.x", "import importlib\nimportlib.import_module('vibelab.io._clock')\n",
     {("vibelab.commands.x", "vibelab.io._clock")}),
    ("vibelab.commands.x", "from importlib import import_module\n"
     "import_module('vibelab.drive._kernel')\n",
     {("vibelab.commands.x", "vibelab.drive._kernel")}),
    # a private attribute of a class (or any object) imported from another package
    ("vibelab.io.core", "from ..recording import Recording\nRecording._from_buffer()\n",
     {("vibelab.io.core", "vibelab.recording.Recording._from_buffer")}),
    ("vibelab.modal.predict", "from ..drive.rig import DriveParams as P\nP._vector\n",
     {("vibelab.modal.predict", "vibelab.drive.rig.DriveParams._vector")}),
    ("vibelab.io.core", "from ..recording import Recording\n"
     "getattr(Recording, '_from_buffer')\n",
     {("vibelab.io.core", "vibelab.recording.Recording._from_buffer")}),
    # a star import binds the module's __all__, whose names are then followed
    ("vibelab.commands.x", "from ..recording import *\nRecording._from_buffer\n",
     {("vibelab.commands.x", "vibelab.recording.Recording._from_buffer")}),
    # not private: a dunder of an imported class, self's own attribute, a non-constant
    # getattr, an import_module of a public module, and a class of one's own package
    ("vibelab.io.core", "from ..recording import Recording\nRecording.__init__\n"
     "class A:\n    def f(self):\n        self._x = getattr(Recording, name)\n"
     "import importlib\nimportlib.import_module('vibelab.io.tdms')\n", set()),
    ("vibelab.drive.stepper", "from .rig import DriveParams\nDriveParams._vector\n", set()),
])


def test_the_private_check_sees_what_it_should(module, source, expected):
    assert _private_uses(module, source, False) == expected


def test_a_star_import_of_a_private_name_is_seen(monkeypatch):
    # a module whose __all__ lists an underscored name leaks it through ``import *``
    import sys

    monkeypatch.setattr(sys.modules[__name__], "_star_names", lambda module: ["ok", "_leak"])
    assert _private_uses("vibelab.commands.x", "from ..io.core import *\n", False) == {
        ("vibelab.commands.x", "vibelab.io.core._leak")}
