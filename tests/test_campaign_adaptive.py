"""The adaptive programme: ``simulate campaign`` plans its PPF tuning and step responses
from what its own earlier runs identified (thesis section 4.2.3), never from the truth.

Before the fix ``drive/programme.py`` fixed PPF tuning at omega_max 40-60 rad/s and the
step responses' PPF at 50 rad/s, so on a rig slower than the thesis's (the thesis rig's
drive stalls near 28 rad/s) every drive ppf_tuning run asked for more than the rig can do.
"""

from __future__ import annotations

import json
import tomllib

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
    assert ppf == [pytest.approx(0.95 * lowest, abs=0.006)]
    assert ppf[0] < 40.0
    # the step responses ran with the PPF tuned from the runs: the twin check may lower
    # the full scale from the practical maximum, never raise it
    assert len(step) == 1 and step[0] <= ppf[0] + 0.006


def test_analyse_must_be_callable(tmp_path):
    with pytest.raises(ParameterError, match="analyse must be callable or None"):
        programme.campaign(None, tmp_path / "c", reduced=True, analyse=3)


def test_tune_needs_analyse(tmp_path):
    with pytest.raises(ParameterError, match="tune must be a callable given with analyse"):
        programme.campaign(None, tmp_path / "c", reduced=True, tune=lambda *a: None)
    assert not (tmp_path / "c").exists()  # refused before the folder is touched


def test_the_step_responses_run_with_the_ppf_tuned_from_the_campaigns_own_runs(tmp_path):
    """Thesis 4.2.3: the PPF tuned first, the controllers tested with it. A stand-in
    tuning (not the truth) sees every earlier run of the system, identified from its
    file, and the step responses run with what it returns, recording it."""
    seen = {}
    fake_ppf = {"motor": (30.0, 6.0, [[3.0, 7.5]]), "drive": (24.0, 12.0, [[0.5, 4.5],
                                                                           [7.0, 11.0]])}

    def analyse(path, rig):
        return {"stalled": True, "stall_velocity_rad_s": 35.0 if "motor" in path.name
                else 25.0, "from_file": path.name}

    def tune(system, run_dicts, rig):
        seen[system] = run_dicts
        om, ar, bands = fake_ppf[system]
        return {"omega_max_rad_s": om, "alpha_rate": ar, "dead_zone": 35.0,
                "dead_zone_kp": 5.0, "avoid_bands_rad_s": bands, "verified": True,
                "basis": "stand-in"}

    res = programme.campaign(None, tmp_path / "c", reduced=True, analyse=analyse, tune=tune)
    for system, (om, ar, bands) in fake_ppf.items():
        before = [r for r in res.runs if r["system"] == system
                  and r["experiment"] != "step_response"]
        # every run written before the step responses, in order, each identified from its
        # file (the thesis's order: limits, max jumps, then PPF tuning)
        assert [d["file"] for d in seen[system]] == [r["file"] for r in before]
        assert all(d["result"]["from_file"] == d["file"] for d in seen[system])
        exps = [d["experiment"] for d in seen[system]]
        assert exps.index("max_acceleration") < exps.index("ppf_tuning")
        assert "step_response" not in exps
        (step,) = [r for r in res.runs if r["system"] == system
                   and r["experiment"] == "step_response"]
        p = step["params"]
        assert (p["omega_max_rad_s"], p["alpha_rate"]) == (om, ar)
        # reduced programme: P, kp 5, the gain the dead zone was tuned for
        assert p["kp"] == 5.0 and p["dead_zone"] == 35.0
        assert p["ppf_avoid_bands_rad_s"] == [x for b in bands for x in b]
        assert res.plan[system]["step_response_ppf"]["avoid_bands_rad_s"] == bands
    manifest = tomllib.loads((tmp_path / "c" / "runs.toml").read_text())
    (m,) = [r for r in manifest["runs"] if r["file"] == "step_response_drive_01.tdms"]
    assert m["params"]["ppf_avoid_bands_rad_s"] == [0.5, 4.5, 7.0, 11.0]  # numbers, not text
    from vibelab.io import read

    rec = read(tmp_path / "c" / "step_response_drive_01.tdms")
    rec = rec if not isinstance(rec, dict) else next(iter(rec.values()))
    props = rec.meta["file_properties"]
    assert props["omega_max_rad_s"] == 24.0 and props["alpha_rate"] == 12.0
    assert json.loads(props["ppf_avoid_bands_rad_s"]) == [0.5, 4.5, 7.0, 11.0]
    readme = (tmp_path / "c" / "README.md").read_text()
    assert "| drive | 24.00 | 12 | 35 (kp 5) | 0.50-4.50, 7.00-11.00 | yes | stand-in |" in readme


@pytest.mark.parametrize("kp", [1.0, 2.5, 4.0, 5.0, 7.0, 10.0])
def test_each_step_response_gets_the_dead_zone_of_its_own_gain(kp):
    """The dead zone tuned for kp 5 scales to the run's kp: the chatter dead zone of that
    gain, ceil(kp (c_p / 2 + 1)) (vibelab.identify.ppf.chatter_dead_zone), on the thesis
    rig's 2400-count encoder and 200-step motor."""
    from vibelab.identify.ppf import chatter_dead_zone

    tuned = {"omega_max_rad_s": 30.0, "alpha_rate": 6.0, "avoid_bands_rad_s": [],
             "dead_zone": chatter_dead_zone(5.0)["counts"], "dead_zone_kp": 5.0}
    got = programme._step_response_ppf(tuned, kp)
    assert got["dead_zone"] == chatter_dead_zone(kp)["counts"]
    assert "avoid_bands_rad_s" not in got  # no band: the PPF's own (none)
    # a dead zone not tied to a gain is the same for every run
    assert programme._step_response_ppf({**tuned, "dead_zone_kp": None}, kp)[
        "dead_zone"] == tuned["dead_zone"]


def test_the_full_programme_tests_every_controller_with_the_tuned_ppf():
    """The full programme's eight controllers each run through the tuned PPF, for 4 s
    (the tuned full scale is below the thesis's 80 rad/s, so its loop is slower; see
    TUNED_STEP_RESPONSE_S), with the dead zone of their own kp; without a tuned PPF
    the grid is as before (2 s, the practical maximum, dead zone 500)."""
    from vibelab.identify.ppf import chatter_dead_zone

    tuned = {"omega_max_rad_s": 33.85, "alpha_rate": 4.0, "dead_zone": 35.0,
             "dead_zone_kp": 5.0, "avoid_bands_rad_s": [[3.01, 7.8]]}
    runs = programme._step_response_runs("motor", False, 35.26, tuned)
    assert len(runs) == len(programme.CONTROLLERS) == 8
    for (_, p), (kind, kp, kd) in zip(runs, programme.CONTROLLERS, strict=True):
        assert (p["controller"], p["kp"], p["kd"]) == (kind, kp, kd)
        assert p["duration_s"] == programme.TUNED_STEP_RESPONSE_S == 4.0
        assert (p["omega_max_rad_s"], p["alpha_rate"]) == (33.85, 4.0)
        assert p["avoid_bands_rad_s"] == ((3.01, 7.8),)
        assert p["dead_zone"] == chatter_dead_zone(kp)["counts"]
    plain = programme._step_response_runs("motor", False, 35.26)
    assert all(p["duration_s"] == 2.0 and p["omega_max_rad_s"] == 35.26
               and "dead_zone" not in p for _, p in plain)


def test_a_tune_that_returns_too_little_is_refused_and_none_keeps_the_plain_grid():
    with pytest.raises(ParameterError, match="tune returned no alpha_rate, dead_zone"):
        programme._tuned(lambda *a: {"omega_max_rad_s": 30.0}, "motor", [], None)
    ppf, why = programme._tuned(lambda *a: None, "motor", [], None)
    assert ppf is None and "no PPF to tune" in why


def test_a_tuned_k_ppf_reaches_the_step_responses_and_the_default_adds_no_parameter():
    """The tune's K_PPF (thesis eq. 3.14) goes through _tuned into every step response as
    ``ppf_gain``; the firmware's default gain (1) adds nothing, so a campaign tuned at
    K_PPF = 1 records the same parameters as before."""
    base = {"omega_max_rad_s": 30.0, "alpha_rate": 6.0, "dead_zone": 35.0,
            "avoid_bands_rad_s": []}
    ppf, _ = programme._tuned(lambda *a: {**base, "k_ppf": 1.5}, "motor", [], None)
    assert ppf["k_ppf"] == 1.5
    assert programme._step_response_ppf(ppf, 5.0)["ppf_gain"] == 1.5
    ppf, _ = programme._tuned(lambda *a: {**base, "k_ppf": 1.0}, "motor", [], None)
    assert "ppf_gain" not in programme._step_response_ppf(ppf, 5.0)
    ppf, _ = programme._tuned(lambda *a: dict(base), "motor", [], None)
    assert ppf["k_ppf"] is None and "ppf_gain" not in programme._step_response_ppf(ppf, 5.0)
