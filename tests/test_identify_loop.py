"""The loop closed: runs -> identify -> ppf_<system>.toml -> simulate --ppf -> identify.

A few simulated runs of the thesis rig's motor are identified, summarised into a PPF
configuration, written as ``ppf_motor.toml``, and run back through ``vibelab simulate
ppf_tuning --ppf``: at full scale it reaches its practical maximum without a slip; with
``omega_max`` 10 % above the stall velocity it slips.
"""

import dataclasses
import json
import math

import pytest

from vibelab.cli import main
from vibelab.drive import experiments as ex
from vibelab.drive.firmware import achieved_velocity
from vibelab.errors import ParameterError
from vibelab.identify import analyse_file, load_ppf, summarise_system, write_ppf
from vibelab.identify.ppf import simulation_params
from vibelab.io import thesis_rig


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    d = tmp_path_factory.mktemp("loop")
    rig = thesis_rig()
    # the ramp starts at 20 rad/s, below the largest jump from rest (36.5 rad/s for this
    # rig), so the slip it finds is the loss of synchronism on the ramp, not a failed start
    runs = [ex.max_velocity(rig, "motor", seed=1, start_velocity_rad_s=20.0,
                            end_velocity_rad_s=60.0, ramp_rate_rad_s2=20.0)]
    for v0, v1 in ((0.0, 30.0), (0.0, 40.0), (8.0, 30.0), (8.0, 40.0), (16.0, 40.0),
                   (16.0, 52.0)):
        runs.append(ex.max_acceleration(rig, "motor", seed=2, initial_velocity_rad_s=v0,
                                        target_velocity_rad_s=v1))
    runs.append(ex.ppf_tuning(rig, "motor", seed=3, hold_s=0.5))
    for v in (1.0, 10.0):
        runs.append(ex.displacement_validation(rig, "motor", seed=4, velocity_rad_s=v,
                                               steps=20))
    dicts = []
    for i, r in enumerate(runs):
        path = r.write(d / f"run{i:02d}.tdms")
        dicts.append(analyse_file(path, rig=rig).to_dict())
    summary = summarise_system("motor", dicts, rig=rig)
    toml = d / "ppf_motor.toml"
    write_ppf(summary.ppf, toml, d / "ppf_motor.h", provenance={"runs_dir": str(d)})
    return d, summary, toml


def _simulate_and_identify(d, toml, name, capsys):
    out = d / name
    assert main(["simulate", "ppf_tuning", "--ppf", str(toml), "--param", "hold_s=0.5",
                 "--seed", "5", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["identify-run", str(out), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_identified_ppf_reaches_its_practical_maximum_without_a_slip(identified, capsys):
    d, summary, toml = identified
    cfg = load_ppf(toml)
    s = summary.to_dict()
    assert cfg.omega_max_rad_s == pytest.approx(s["practical_max_velocity_rad_s"])
    assert cfg.provenance["runs_dir"] == str(d)
    doc = _simulate_and_identify(d, toml, "check.tdms", capsys)
    r = doc["result"]
    assert r["stalled"] is False
    # the measured velocity is the practical maximum less the firmware's timing shortfall
    # (18 us overhead + 4 us rounding per step: 3.5 % at 70 rad/s, thesis Table 5-1's
    # trend), which firmware.achieved_velocity computes on its own; to one encoder count
    # (2.6 mrad) over the 20 ms velocity window, 0.13 rad/s
    achieved = float(achieved_velocity(cfg.omega_max_rad_s, 2 * math.pi / 200))
    assert r["measured_max_velocity_rad_s"] == pytest.approx(achieved,
                                                              abs=2 * math.pi / 2400 / 0.02)
    assert r["measured_max_velocity_rad_s"] < cfg.omega_max_rad_s


def test_omega_max_ten_percent_above_the_stall_slips(identified, capsys, tmp_path):
    d, summary, _ = identified
    stall = summary.to_dict()["stall_velocity_rad_s"]
    hot = dataclasses.replace(summary.ppf, omega_max_rad_s=1.1 * stall,
                              practical_max_velocity_rad_s=1.1 * stall)
    toml = tmp_path / "ppf_hot.toml"
    write_ppf(hot, toml)
    doc = _simulate_and_identify(tmp_path, toml, "hot.tdms", capsys)
    assert doc["result"]["stalled"] is True


def test_simulation_params_refusals(identified):
    _, summary, _ = identified
    with pytest.raises(ParameterError, match="applies to ppf_tuning and step_response"):
        simulation_params(summary.ppf, "max_velocity")
    with pytest.raises(ParameterError, match="given besides --ppf"):
        simulation_params(summary.ppf, "ppf_tuning", {"alpha_rate": 3})
    odd = dataclasses.replace(summary.ppf, ramp_period_s=0.02)
    with pytest.raises(ParameterError, match="ramp_period_s"):
        simulation_params(odd, "step_response")
    p = simulation_params(summary.ppf, "step_response", {"kp": 5})
    assert p["kp"] == 5 and "control_signal" not in p


def test_simulate_refuses_ppf_for_a_campaign(tmp_path, identified, capsys):
    _, _, toml = identified
    assert main(["simulate", "campaign", "--ppf", str(toml), "--out",
                 str(tmp_path / "c")]) == 2
    assert "simulate campaign takes no --ppf" in capsys.readouterr().err


def test_step_response_runs_with_the_identified_ppf(identified, tmp_path, capsys):
    _, _, toml = identified
    out = tmp_path / "sr.tdms"
    assert main(["simulate", "step_response", "--ppf", str(toml), "--param", "kp=5",
                 "--param", "duration_s=4", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["identify-run", str(out), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)["result"]
    assert r["omega_max_rad_s"] == pytest.approx(load_ppf(toml).omega_max_rad_s)
    # the verdict is the truth's: this unverified PPF (no low-speed bands, no twin check)
    # lets the rotor slip in the move, which the encoder-fed loop makes up; that is a
    # stall, not stable (it was called stable while the slip went unnoticed)
    params = simulation_params(load_ppf(toml), "step_response",
                               {"kp": 5, "duration_s": 4})
    run = ex.step_response(thesis_rig(), "motor", ex.SimOptions(include_truth=True),
                           **params)
    truth_path = run.write(tmp_path / "sr_truth.tdms")
    assert main(["identify-run", str(truth_path), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)["result"]
    assert (r["stability"] == "stall") == run.stalled
    assert r["stable"] is (not run.stalled)
