"""``data/thesis-rig.toml``: the thesis bench's twin calibrated to the thesis's measurements.

The file is ``vibelab calibrate --thesis --rig data/rig.toml`` 's output. These tests keep
it honest as the code moves on: it reads as a rig, it differs from the sourced rig only in
the fitted values (each inside its stated bounds), and the twin it describes still gives
the values its own closing comments record (a change to the simulator that moves them
means the file must be regenerated, with the command in docs/simulator.md 7.9).
"""

from __future__ import annotations

import re
import tomllib
import warnings
from pathlib import Path

import pytest

import vibelab.io as vio
from vibelab.twin.calibrate import PARAMETERS, simulate_targets, thesis_targets

DATA = Path(__file__).resolve().parents[1] / "data"
THESIS_RIG = DATA / "thesis-rig.toml"
SOURCED_RIG = DATA / "rig.toml"
FITTED = {(p.section, p.key) for p in PARAMETERS.values()}


def _tables(path: Path) -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8"))


def test_it_is_the_sourced_rig_with_only_the_fitted_values_changed():
    cal, src = _tables(THESIS_RIG), _tables(SOURCED_RIG)
    assert cal.keys() == src.keys()
    changed = set()
    for section, table in src.items():
        # a fitted value the sourced rig leaves to its fallback is written out
        added = {(section, k) for k in cal[section].keys() - table.keys()}
        assert table.keys() <= cal[section].keys() and added <= FITTED, section
        changed |= added
        for key, value in table.items():
            if cal[section][key] != value:
                changed.add((section, key))
    assert changed and changed <= FITTED, changed - FITTED
    vio.load_rig(THESIS_RIG)  # and it reads as a rig


def test_every_fitted_value_lies_inside_its_bounds():
    rig = vio.load_rig(THESIS_RIG)
    # the keys the header says were fitted (a parameter added to PARAMETERS after the
    # file was written is not among them until the file is regenerated)
    head = next(line for line in THESIS_RIG.read_text(encoding="utf-8").splitlines()
                if line.startswith("# Fitted: "))
    fitted = set(re.findall(r"\[(\w+)\] (\w+)", head.split(";")[0]))
    assert fitted and fitted <= FITTED, fitted - FITTED
    sourced = vio.load_rig(SOURCED_RIG)
    for p in PARAMETERS.values():
        value = getattr(getattr(rig, p.section), p.key)
        if (p.section, p.key) not in fitted:  # then it is the sourced rig's, unchanged
            assert value == getattr(getattr(sourced, p.section), p.key), p.key
            continue
        lo, hi = p.bounds(sourced)  # the bounds the fit had
        # the file prints 6 significant figures: a value at its bound rounds across it
        assert lo * (1 - 1e-6) <= value <= hi * (1 + 1e-6), (p.key, value, lo, hi)


def _recorded(name: str, system: str, at: float | None) -> float:
    """The calibrated twin's value the file's closing comment records for a target."""
    where = f" ({system})" if at is None else f" ({system} at {at:g} rad/s)"
    line = next(line for line in THESIS_RIG.read_text(encoding="utf-8").splitlines()
                if line.startswith(f"# {name}{where}:"))
    return float(re.search(r"-> ([-+0-9.e]+);", line).group(1))


@pytest.mark.parametrize(("name", "system", "at"), [
    ("stall_velocity_rad_s", "drive", None),
    ("max_jump_rad_s", "motor", 8.0),
    ("velocity_shortfall_rad_s", "motor", 30.0)])
def test_the_twin_still_gives_what_the_file_records(name, system, at):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # targets the twin cannot simulate are named once
        target = next(t for t in thesis_targets()
                      if t.name == name and t.system == system and t.at == at)
    (value,) = simulate_targets(THESIS_RIG, [target])
    # the comment prints 4 significant figures: agreement to that rounding
    assert value == pytest.approx(_recorded(name, system, at), rel=6e-4)
