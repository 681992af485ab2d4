"""The adaptive programme: ``simulate campaign`` plans its PPF tuning and step responses
from what its own earlier runs identified (thesis section 4.2.3), never from the truth.

Before the fix ``drive/programme.py`` fixed PPF tuning at omega_max 40-60 rad/s and the
step responses' PPF at 50 rad/s, so on a rig slower than the thesis's (the thesis rig's
drive stalls near 28 rad/s) every drive ppf_tuning run asked for more than the rig can do.
"""

from __future__ import annotations

import pytest

from vibelab.cli import main
from vibelab.commands.simulate import identify_written_run
from vibelab.drive import programme
from vibelab.errors import ParameterError
from vibelab.io.manifests import THESIS_RIG_TOML


def grids(res, system):
    ppf = [r["params"]["omega_max_rad_s"] for r in res.runs
           if r["experiment"] == "ppf_tuning" and r["system"] == system]
    step = [r["params"].get("omega_max_rad_s") for r in res.runs
            if r["experiment"] == "step_response" and r["system"] == system]
    return ppf, step


def test_the_grids_follow_what_the_identification_found_not_the_truth(tmp_path):
    # a stand-in identification that reports a stall of 22 rad/s on every drive ramp: the
    # programme must plan from it (0.95 x 22 = 20.9 rad/s), whatever the simulated rotor did
    seen = []

    def fake(path, rig):
        seen.append(path.name)
        assert path.is_file()  # the run is read back from the file just written
        return {"stalled": True, "stall_velocity_rad_s": 35.0 if "motor" in path.name else 22.0}

    res = programme.campaign(None, tmp_path / "c", reduced=True, analyse=fake)
    assert seen == ["max_velocity_motor_01.tdms", "max_velocity_motor_02.tdms",
                    "max_velocity_drive_01.tdms", "max_velocity_drive_02.tdms"]
    # the refinement ramp starts 5 % below the identified stall (35 -> 33.25 rad/s)
    ramp2 = next(r for r in res.runs if r["file"] == "max_velocity_motor_02.tdms")
    assert ramp2["params"]["start_velocity_rad_s"] == pytest.approx(0.95 * 35.0)
    assert grids(res, "drive") == ([20.9], [20.9])
    assert grids(res, "motor") == ([33.25], [33.25])
    assert res.plan["drive"]["practical_max_velocity_rad_s"] == pytest.approx(20.9)
    readme = (tmp_path / "c" / "README.md").read_text()
    assert "drive: practical maximum 20.90 rad/s: 95 % of the lowest stall" in readme


def test_the_practical_maximum_rules():
    pm = programme._practical_max
    # the lowest ramp stall, 95 % of it (thesis 5.2.1)
    assert pm([("a", 30.0, {"stalled": True, "stall_velocity_rad_s": 37.0}),
               ("b", 35.0, {"stalled": True, "stall_velocity_rad_s": 36.0})])[0] == \
        pytest.approx(0.95 * 36.0)
    # a slip below the ramp's start is an approach slip (a low-speed resonance), not the
    # pull-out: not used; without any ramp stall, 95 % of the highest set-point in step
    v, why = pm([("a", 30.0, {"stalled": True, "stall_velocity_rad_s": 5.9}),
                 ("b", 30.0, {"stalled": False, "max_setpoint_reached_rad_s": 100.0})])
    assert v == pytest.approx(95.0) and "no ramp stalled" in why
    v, why = pm([("a", 30.0, {"stalled": True, "stall_velocity_rad_s": 5.9})])
    assert v is None and "fixed grid" in why
    # with no practical maximum, the thesis rig's fixed grid
    fixed = programme._programme_tail("drive", False, None)
    assert [p["omega_max_rad_s"] for e, p in fixed if e == "ppf_tuning"] == \
        [40.0, 50.0, 60.0, 50.0, 50.0]


def test_a_slower_rig_gets_grids_below_its_own_stall(tmp_path, capsys, monkeypatch):
    # the thesis rig at 12 V instead of 24 V: a lower pull-out. Through the command line,
    # which identifies the ramps with vibelab.identify
    rig = tmp_path / "rig.toml"
    rig.write_text(THESIS_RIG_TOML.replace("supply_voltage_v = 24.0", "supply_voltage_v = 12.0"))
    assert "supply_voltage_v = 12.0" in rig.read_text()
    real = programme.campaign
    monkeypatch.setattr(programme, "campaign",
                        lambda *a, **k: real(*a, **{**k, "reduced": True,
                                                    "systems": ("drive",)}))
    out = tmp_path / "c"
    assert main(["simulate", "campaign", "--rig", str(rig), "--out", str(out)]) == 0
    from vibelab.io import load_rig, load_runs

    camp = load_runs(out)
    ramps = [r for r in camp if r.experiment == "max_velocity"]
    identified = [identify_written_run(r.path, load_rig(camp.rig)) for r in ramps]
    lowest = min(i["stall_velocity_rad_s"] for i in identified if i["stalled"])
    ppf = [r.params["omega_max_rad_s"] for r in camp if r.experiment == "ppf_tuning"]
    step = [r.params["omega_max_rad_s"] for r in camp if r.experiment == "step_response"]
    # planned on 95 % of the identified stall (rounded to 0.01 rad/s), below the fixed 40
    assert ppf == [pytest.approx(0.95 * lowest, abs=0.006)] and step == ppf
    assert ppf[0] < 40.0


def test_analyse_must_be_callable(tmp_path):
    with pytest.raises(ParameterError, match="analyse must be callable or None"):
        programme.campaign(None, tmp_path / "c", reduced=True, analyse=3)
