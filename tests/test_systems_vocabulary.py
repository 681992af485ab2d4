"""The two systems (``"motor"``, ``"drive"``) are named once, :data:`vibelab.rig.SYSTEMS`
(from the experiment registry); every other module imports them."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from vibelab.cli import build_parser
from vibelab.errors import ParameterError
from vibelab.identify.next_runs import next_runs
from vibelab.identify.system import summarise_system
from vibelab.rig import SYSTEMS

ROOT = Path(__file__).resolve().parents[1]
#: The home of the vocabulary.
HOME = {"vibelab/experiments.py"}


def retyped_systems(source: str) -> list[int]:
    """Lines of a literal tuple, list or set of exactly the strings "motor" and "drive"."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Tuple | ast.List | ast.Set) and node.elts and all(
                isinstance(e, ast.Constant) and isinstance(e.value, str) for e in node.elts):
            if sorted(e.value for e in node.elts) == ["drive", "motor"]:
                lines.append(node.lineno)
    return lines


def test_the_checker_sees_a_retyped_pair_and_not_a_docstring():
    assert retyped_systems('x = ("motor", "drive")\ny = {"drive", "motor"}\n') == [1, 2]
    assert retyped_systems('def f():\n    """system : {"motor", "drive"}"""\n') == []
    assert retyped_systems('x = ("motor", "drive", "x")\n') == []


def test_no_module_retypes_the_systems():
    found = []
    for path in sorted((ROOT / "vibelab").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel in HOME:
            continue
        found += [f"{rel}:{n}" for n in retyped_systems(path.read_text(encoding="utf-8"))]
    assert not found, "use vibelab.rig.SYSTEMS instead of spelling the systems: " + \
        ", ".join(found)


def test_identify_run_offers_the_systems():
    sub = build_parser()._subparsers._group_actions[0].choices["identify-run"]
    (action,) = [a for a in sub._actions if a.dest == "system"]
    assert tuple(action.choices) == SYSTEMS == ("motor", "drive")


@pytest.mark.parametrize("call", [
    lambda: next_runs({"axis": {}}),
    lambda: summarise_system("axis", []),
])
def test_an_unknown_system_names_the_systems(call):
    with pytest.raises(ParameterError, match="system must be 'motor' or 'drive', got 'axis'"):
        call()
