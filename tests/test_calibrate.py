"""The twin's calibration: targets, the twin's measurements, the fit, the rig it writes.

The measurements are checked against independent references: the simulator's own
``max_jump`` search (a second implementation of the same question), the closed-form
natural frequency of the rotor on its magnetic spring, and the identification of a
simulated max_velocity run read back from its file. The fit is checked on simulated rigs
whose true parameters are known (recovered within the tolerances stated per test).
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from vibelab import thesis_data
from vibelab.cli import main
from vibelab.drive import DriveParams, SimOptions, max_jump, simulate_batch
from vibelab.drive.experiments import command_program, run_experiment
from vibelab.errors import ConfigError, ParameterError
from vibelab.identify import analyse_file
from vibelab.io.manifests import load_rig, parse_rig
from vibelab.pipeline import simulation_executor
from vibelab.twin.calibrate import (
    PARAMETERS,
    CalibrationWarning,
    Target,
    calibrate,
    calibrated_rig_text,
    campaign_targets,
    low_speed_band,
    simulate_targets,
    thesis_targets,
)

RIG = "data/rig.toml"


@pytest.fixture(scope="module")
def rig():
    return load_rig(RIG)


# --------------------------------------------------------------------------- targets
def test_target_from_dict_and_defaults():
    t = Target.from_dict({"name": "max_jump_rad_s", "system": "drive", "value": 40,
                          "sigma": 0.5, "at": 8, "source": "Table 5-3"})
    assert (t.value, t.sigma, t.at, t.source) == (40.0, 0.5, 8.0, "Table 5-3")
    assert t.label == "max_jump_rad_s (drive at 8 rad/s)"
    # resolution 0.5 rad/s of the bisection in quadrature with the sigma
    assert t.combined_sigma() == pytest.approx(math.hypot(0.5, 0.5))


@pytest.mark.parametrize("kw, match", [
    (dict(name="stall_rpm", system="motor", value=1.0, sigma=1.0), "not one the twin"),
    (dict(name="stall_velocity_rad_s", system="carriage", value=1.0, sigma=1.0),
     "not 'motor' or 'drive'"),
    (dict(name="stall_velocity_rad_s", system="motor", value=float("nan"), sigma=1.0),
     "value must be a finite number"),
    (dict(name="stall_velocity_rad_s", system="motor", value=1.0, sigma=0.0),
     "sigma must be > 0"),
    (dict(name="max_jump_rad_s", system="motor", value=1.0, sigma=1.0), "needs 'at'"),
    (dict(name="ring_frequency_hz", system="motor", value=1.0, sigma=1.0, at=3.0),
     "takes no 'at'"),
    (dict(name="max_jump_rad_s", system="motor", value=1.0, sigma=1.0, at=-1.0),
     "at must be a velocity"),
    (dict(name="ring_frequency_hz", system="motor", value=1.0, sigma=1.0, params=3),
     "params must be a mapping"),
])
def test_target_refuses(kw, match):
    with pytest.raises(ParameterError, match=match):
        Target(**kw)


def test_target_from_dict_refuses():
    with pytest.raises(ParameterError, match="must be a mapping"):
        Target.from_dict([1, 2])
    with pytest.raises(ParameterError, match="unknown key"):
        Target.from_dict({"name": "ring_frequency_hz", "system": "motor", "value": 1,
                          "sigma": 1, "unit": "Hz"})
    with pytest.raises(ParameterError, match="no \\['sigma'\\]"):
        Target.from_dict({"name": "ring_frequency_hz", "system": "motor", "value": 1})


def _results():
    return {
        "runs": [
            {"file": "ss1.tdms", "experiment": "single_step", "system": "motor",
             "status": "ok", "result": {"natural_frequency_hz": 238.0,
                                        "natural_frequency_std_hz": 0.3,
                                        "damping_ratio": 0.004, "damping_ratio_std": 0.001}},
            {"file": "ss2.tdms", "experiment": "single_step", "system": "motor",
             "status": "ok", "result": {"natural_frequency_hz": 240.0,
                                        "natural_frequency_std_hz": 0.4,
                                        "damping_ratio": 0.006, "damping_ratio_std": 0.001}},
            {"file": "mv1.tdms", "experiment": "max_velocity", "system": "motor",
             "status": "ok", "params": {"ramp_rate_rad_s2": 5.0, "seed": 3},
             "result": {"stalled": True, "stall_velocity_rad_s": 37.0,
                        "stall_velocity_uncertainty_rad_s": 0.03}},
            {"file": "mv2.tdms", "experiment": "max_velocity", "system": "motor",
             "status": "failed", "result": {}},
            {"file": "vv.tdms", "experiment": "velocity_validation", "system": "drive",
             "status": "ok", "result": {"setpoint_velocity_rad_s": 20.0,
                                        "shortfall_rad_s": 0.24, "window_s": [0.5, 1.0],
                                        "in_step": True}},
            {"file": "vv2.tdms", "experiment": "velocity_validation", "system": "drive",
             "status": "ok", "result": {"setpoint_velocity_rad_s": 60.0,
                                        "shortfall_rad_s": 40.0, "window_s": [0.5, 1.0],
                                        "in_step": False}},
        ],
        "systems": {
            "motor": {"stall_velocity_rad_s": 37.0, "max_jump_curve": [
                {"initial_velocity_rad_s": 0.0, "max_survived_jump_rad_s": 36.0,
                 "min_stalled_jump_rad_s": 37.0},
                {"initial_velocity_rad_s": 8.0, "max_survived_jump_rad_s": 23.0,
                 "min_stalled_jump_rad_s": None}]},
            "drive": {"stall_velocity_rad_s": 27.7},
        },
    }


def test_campaign_targets_from_results(tmp_path):
    path = tmp_path / "results.json"
    path.write_text(json.dumps(_results()))
    ts = {t.label: t for t in campaign_targets(tmp_path)}  # the folder, as identify writes
    ring = ts["ring_frequency_hz (motor)"]
    # mean of the runs; sigma: rms of the fit errors and the runs' spread in quadrature
    assert ring.value == 239.0
    assert ring.sigma == pytest.approx(math.hypot(math.sqrt((0.09 + 0.16) / 2),
                                                  np.std([238, 240], ddof=1)))
    assert ts["ring_decay_ratio (motor)"].value == pytest.approx(0.005)
    stall = ts["stall_velocity_rad_s (motor)"]
    assert (stall.value, stall.sigma, stall.source) == (37.0, 0.03, "mv1.tdms")
    assert dict(stall.params) == {"ramp_rate_rad_s2": 5.0}  # the run's, seed left out
    # half the bracket; 0.5 rad/s without a stalled jump
    assert ts["max_jump_rad_s (motor at 0 rad/s)"].sigma == 0.5
    assert ts["max_jump_rad_s (motor at 8 rad/s)"].value == 23.0
    # the drive's stall from its summary (no ramp run), 1 %
    assert ts["stall_velocity_rad_s (drive)"].sigma == pytest.approx(0.277)
    short = ts["velocity_shortfall_rad_s (drive at 20 rad/s)"]
    assert short.sigma == pytest.approx(2 * math.pi / 2400 / 0.5)  # one count per window
    assert "velocity_shortfall_rad_s (drive at 60 rad/s)" not in ts  # not in step
    # the summaries alone
    only = campaign_targets(_results()["systems"])
    assert sorted(t.label for t in only) == [
        "max_jump_rad_s (motor at 0 rad/s)", "max_jump_rad_s (motor at 8 rad/s)",
        "stall_velocity_rad_s (drive)", "stall_velocity_rad_s (motor)"]


def test_campaign_targets_take_the_runs_parameters(tmp_path):
    # the manifest's parameters (a reduced campaign's 20 rad/s^2 ramp) reach the target,
    # so the twin runs the experiment the bench ran
    (tmp_path / "runs.toml").write_text(
        '[[runs]]\nfile = "mv1.tdms"\nexperiment = "max_velocity"\nsystem = "motor"\n'
        '[runs.params]\nramp_rate_rad_s2 = 20.0\nstart_velocity_rad_s = 30.0\n')
    doc = _results()
    ts = {t.label: t for t in campaign_targets(doc, tmp_path)}
    assert dict(ts["stall_velocity_rad_s (motor)"].params) == {
        "ramp_rate_rad_s2": 20.0, "start_velocity_rad_s": 30.0}


def test_target_with_params_to_dict_round_trips():
    # a campaign's targets carry their runs' parameters (a read-only mapping):
    # dataclasses.asdict could not deep-copy it
    t = Target("stall_velocity_rad_s", "motor", 37.0, 0.03, source="mv1.tdms",
               params={"ramp_rate_rad_s2": 20.0})
    d = json.loads(json.dumps(t.to_dict()))
    assert d["params"] == {"ramp_rate_rad_s2": 20.0}
    assert Target.from_dict(d) == t


def test_campaign_targets_refuses(tmp_path):
    with pytest.raises(ParameterError, match="no target the twin can simulate"):
        campaign_targets({"runs": [], "systems": {}})
    with pytest.raises(ConfigError, match="cannot read the identification results"):
        campaign_targets(tmp_path / "missing.json")
    bad = tmp_path / "results.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="not a JSON file"):
        campaign_targets(bad)
    with pytest.raises(ParameterError, match="results must be a mapping or a path"):
        campaign_targets(3)


def test_thesis_targets(monkeypatch):
    monkeypatch.setattr(thesis_data, "CALIBRATION_TARGETS", (
        {"name": "stall_velocity_rad_s", "system": "motor", "value": 56.7, "sigma": 1.0,
         "source": "section 5.2.1"},
        {"name": "low_speed_band_rad_s", "system": "motor", "value": 13.0, "sigma": 1.0},
        {"name": "max_jump_rad_s", "system": "drive", "value": 40.5, "sigma": 1.0,
         "at": 0.0, "source": "Table 5-3"}), raising=False)
    with pytest.warns(CalibrationWarning, match="low_speed_band_rad_s"):
        ts = thesis_targets()
    assert [t.label for t in ts] == ["stall_velocity_rad_s (motor)",
                                     "max_jump_rad_s (drive at 0 rad/s)"]
    monkeypatch.setattr(thesis_data, "CALIBRATION_TARGETS", (), raising=False)
    with pytest.raises(ParameterError, match="no CALIBRATION_TARGETS"):
        thesis_targets()
    monkeypatch.setattr(thesis_data, "CALIBRATION_TARGETS", (
        {"name": "low_speed_band_rad_s", "system": "motor", "value": 13.0, "sigma": 1.0},),
        raising=False)
    with pytest.warns(CalibrationWarning), \
            pytest.raises(ParameterError, match="none of the thesis's"):
        thesis_targets()


# --------------------------------------------------------------------------- the twin's runs
def test_twin_max_jump_is_the_simulators_search(rig):
    # the lock-step batch search must give exactly what drive.max_jump's sequential
    # search gives (same trials, same physics, same verdicts): equality, no tolerance
    # the bisection resolves the target's own bracket: to 1 rad/s for a sigma of 1 or
    # more, to the sigma below it (a campaign's 1 rad/s grid: 0.5), at least 0.25
    ts = [Target("max_jump_rad_s", "motor", 1.0, sigma, at=v0)
          for v0, sigma in ((0.0, 1.0), (8.0, 1.0), (8.0, 0.5), (8.0, 0.1))]
    got = simulate_targets(rig, ts, threads=2)
    for t, v in zip(ts, got, strict=True):
        tol = min(1.0, max(0.25, t.sigma))
        ref = max_jump(rig, "motor", t.at, tolerance_rad_s=tol).max_jump_rad_s
        assert v == ref, t
    # from 8 rad/s the finer search moves the answer off the 1 rad/s grid (23 -> 23.5
    # on the sourced rig, docs/simulator.md 4: 23.5 at 0.5 rad/s bisection)
    assert got[2] != got[1] or got[3] != got[1]


def test_twin_ring_frequency_closed_form(rig):
    # omega_n = sqrt(N_r (T_pk - 4 T_d) / J) for the motor alone; the fit of the
    # quantised ring-down recovers it within 0.3 % (docs/simulator.md 7.2: 238.7 vs
    # 238.6 Hz on the true angle; the encoder's counts add ~0.1 %)
    d = DriveParams.from_rig(rig, "motor")
    for j in (4.8e-5, 9.6e-5):
        f, = simulate_targets(rig, [Target("ring_frequency_hz", "motor", 1.0, 1.0)],
                              {"rotor_inertia_kg_m2": j})
        k = d.rotor_teeth * (d.peak_static_torque_nm - 4 * d.detent_torque_nm)
        assert f == pytest.approx(math.sqrt(k / j) / (2 * math.pi), rel=3e-3)


def test_twin_stall_matches_the_kernels_first_slip(rig):
    # the motor alone has no slip on its approach, so the twin's stall (its own lag test
    # past the ramp's start, on a run stopped early) must be the set-point at the
    # kernel's first pole slip of the full max_velocity experiment: within one ramp
    # increment of the 1 kHz output grid (20 rad/s^2 x 1 ms = 0.02 rad/s) plus the set-point
    # update, 0.05 rad/s
    params = {"start_velocity_rad_s": 30.0, "end_velocity_rad_s": 60.0,
              "ramp_rate_rad_s2": 20.0, "approach_rate_rad_s2": 100.0}
    run = run_experiment("max_velocity", rig, "motor", params, SimOptions(noise=False))
    k = np.searchsorted(run.pulses.command_times, run.stall_time, side="right") - 1
    ref = float(run.pulses.command_velocity[k])
    twin, = simulate_targets(rig, [Target("stall_velocity_rad_s", "motor", 1.0, 1.0,
                                          params=params)])
    assert 33.0 < ref < 45.0  # the mid-band stall, not an approach slip
    assert twin == pytest.approx(ref, abs=0.05)


def test_twin_displacement_band_matches_the_experiment(rig):
    # the highest velocity with every 200-step move perfect, bisected to 0.25 rad/s: the
    # full displacement_validation experiment (its true angle at the end of the settle)
    # is perfect there and fails one bisection step above. The motor's edge is its
    # low-speed resonance (docs/simulator.md 7.3: slips at 6.75-7.25 rad/s)
    v, = simulate_targets(rig, [Target("displacement_perfect_below_rad_s", "motor", 22.8,
                                       1.0)])
    assert 5.0 < v < 7.5

    def error_steps(vel):
        run = run_experiment("displacement_validation", rig, "motor",
                             {"velocity_rad_s": vel}, SimOptions(noise=False,
                                                                 include_truth=True))
        th = run.truth["motor_angle"]
        return (th[-1] - th[0]) / run.step_angle_rad - 200

    assert abs(error_steps(v)) < 1.0
    assert abs(error_steps(v + 0.25)) >= 1.0


def test_campaign_displacement_bands_are_targets_the_twin_reproduces(rig, tmp_path):
    # a campaign's displacement_validation moves (200 steps each) on a grid through the
    # motor's low-speed resonance (docs/simulator.md 7.3: it slips at 6.75-7.25 rad/s)
    # and past its largest jump from rest (36.5 rad/s), written and identified from
    # their files as a bench's would be
    grid = (2.0, 5.0, 7.0, 10.0, 20.0, 30.0, 40.0, 50.0)
    runs, held = [], []
    for i, v in enumerate(grid):
        run = run_experiment("displacement_validation", rig, "motor", {"velocity_rad_s": v},
                             SimOptions(include_truth=True), seed=10 + i)
        th = run.truth["motor_angle"]
        held.append(abs((th[-1] - th[0]) / run.step_angle_rad - 200) < 1.0)
        a = analyse_file(run.write(tmp_path / f"dv{i}.tdms"), rig=rig).to_dict()
        runs.append({**a, "status": "ok", "params": {"velocity_rad_s": v, "steps": 200}})
    # the band the true angles give (thesis Fig. 5-4's rule), independent of the encoder
    first_fail = held.index(False)
    last_held = max(i for i, h in enumerate(held) if h)
    assert 0 < first_fail and last_held + 1 < len(grid), held  # both edges inside
    ts = {t.name: t for t in campaign_targets({"runs": runs, "systems": {}})
          if t.name.startswith(("displacement_", "low_speed_"))}
    below, above = ts["displacement_perfect_below_rad_s"], ts["displacement_fails_above_rad_s"]
    assert below.value == grid[first_fail - 1] and above.value == grid[last_held + 1]
    # sigma: half the grid's gap across each edge
    assert below.sigma == 0.5 * (grid[first_fail] - grid[first_fail - 1])
    assert above.sigma == 0.5 * (grid[last_held + 1] - grid[last_held])
    assert below.params["velocities_rad_s"] == grid and below.params["steps"] == 200
    # the low-speed band: the failing moves below the last perfect one (the resonance)
    low = [v for v, h in zip(grid, held, strict=True) if not h and v < grid[last_held]]
    assert low and max(low) < 10.0, held  # the 7 rad/s resonance, not the high-speed limit
    lo, hi = ts["low_speed_band_low_rad_s"], ts["low_speed_band_high_rad_s"]
    assert (lo.value, hi.value) == (min(low), max(low))
    # sigma: half the gap to the perfect move beyond each edge
    i_lo, i_hi = grid.index(min(low)), grid.index(max(low))
    assert lo.sigma == 0.5 * (grid[i_lo] - grid[i_lo - 1])
    assert hi.sigma == 0.5 * (grid[i_hi + 1] - grid[i_hi])
    # the twin makes the campaign's moves and reads them by the same rule
    four = [below, above, lo, hi]
    assert simulate_targets(rig, four) == [t.value for t in four]


def test_low_speed_band_rule():
    # failures below the last perfect move are the band (one, lowest to highest); a
    # failure above every perfect move is the high-speed limit
    assert low_speed_band([1, 5, 7, 10, 20, 40], [True, False, True, False, True, False]) \
        == (5.0, 10.0)
    assert low_speed_band([1, 5, 40], [True, True, False]) is None
    assert low_speed_band([1, 5, 40], [False, True, False]) == (1.0, 1.0)
    assert low_speed_band([1, 5], [False, False]) is None


def test_twin_displacement_fails_above_is_bisected(rig):
    # without a grid (a published band): the first velocity failing after the last
    # perfect one, bisected to 0.25 rad/s: the experiment fails there and holds one
    # bisection step below it
    v, = simulate_targets(rig, [Target("displacement_fails_above_rad_s", "motor", 28.6,
                                       0.05)])
    assert 30.0 < v < 40.0  # past the largest jump from rest, 36.5 rad/s

    def error_steps(vel):
        run = run_experiment("displacement_validation", rig, "motor",
                             {"velocity_rad_s": vel}, SimOptions(noise=False,
                                                                 include_truth=True))
        th = run.truth["motor_angle"]
        return (th[-1] - th[0]) / run.step_angle_rad - 200

    assert abs(error_steps(v)) >= 1.0
    assert abs(error_steps(v - 0.25)) < 1.0


def test_twin_displacement_bands_do_not_depend_on_the_targets_order(rig):
    # the band targets share one set of moves; its grid (without a campaign's) must reach
    # every target's edge whichever is listed first: a low-speed band's edge (2 rad/s)
    # listed first made the grid stop at 12 rad/s, so the twin's "fails above" read 12
    # instead of the 37 it gives in the other order
    pb = Target("displacement_perfect_below_rad_s", "motor", 22.8, 1.0)
    fa = Target("displacement_fails_above_rad_s", "motor", 28.6, 1.0)
    lo = Target("low_speed_band_low_rad_s", "motor", 2.0, 0.5)
    a = simulate_targets(rig, [pb, fa, lo], threads=2)
    b = simulate_targets(rig, [lo, pb, fa], threads=2)
    assert a[1] > 30.0  # past the largest jump from rest, 36.5 rad/s
    assert b == [a[2], a[0], a[1]]


def test_twin_takes_any_drive_override(rig):
    # not only the fitted fields: a 36 V supply raises the motor's stall from 37 to
    # ~45.5 rad/s (docs/simulator.md section 4 table); a screw field leaves the motor alone
    t = [Target("stall_velocity_rad_s", "motor", 1.0, 1.0)]
    base, = simulate_targets(rig, t)
    hi, = simulate_targets(rig, t, {"supply_voltage_v": 36.0})
    assert hi == pytest.approx(45.5, abs=1.5) and base == pytest.approx(37.1, abs=0.5)
    same, = simulate_targets(rig, t, {"carriage_mass_kg": 9.0})
    assert same == base
    with pytest.raises(ParameterError, match="unknown DriveParams field"):
        simulate_targets(rig, t, {"stiffness": 1.0})


# --------------------------------------------------------------------------- the fit
def _truth_targets(rig, names, truth, rel_sigma=0.002):
    vals = simulate_targets(rig, names, truth)
    return [Target(t.name, t.system, v, rel_sigma * abs(v), at=t.at)
            for t, v in zip(names, vals, strict=True)]


def test_fit_recovers_the_rotor_inertia(rig):
    # truth J = 7e-5 (the rig says 4.8e-5): the ring frequency goes as J^-1/2, so a
    # 0.5 % frequency resolution gives J to ~1 %; recovered within 3 % and within three
    # of its stated standard uncertainties
    truth = {"rotor_inertia_kg_m2": 7.0e-5}
    ts = _truth_targets(rig, [Target("ring_frequency_hz", "motor", 1.0, 1.0),
                              Target("stall_velocity_rad_s", "motor", 1.0, 1.0)], truth)
    cal = calibrate(rig, ts, parameters=["rotor_inertia_kg_m2"], scan_points=8,
                    local_starts=1, max_iterations=5)
    (p,) = cal.parameters
    assert p.value == pytest.approx(7.0e-5, rel=0.03)
    assert abs(p.value - 7.0e-5) <= 3 * p.std
    assert p.at_bound is None and p.start == 4.8e-5
    assert cal.cost < cal.start_cost
    assert all(f.met for f in cal.targets)
    # the uncalibrated column is the rig's own twin, exactly (the stall is chaotic: a
    # round-off change of the parameters moves it by ~2 %)
    assert [f.start for f in cal.targets] == simulate_targets(rig, ts)


def test_fit_two_parameters_meets_the_targets(rig):
    # current x0.8 and J x1.3: the twin fitted to ring frequency, stall and the jump from
    # rest must reproduce each within 5 % (the round trip's criterion)
    truth = {"current_a": 2.4, "rotor_inertia_kg_m2": 6.24e-5}
    names = [Target("ring_frequency_hz", "motor", 1.0, 1.0),
             Target("stall_velocity_rad_s", "motor", 1.0, 1.0),
             Target("max_jump_rad_s", "motor", 1.0, 1.0, at=0.0)]
    ts = _truth_targets(rig, names, truth, rel_sigma=0.01)
    cal = calibrate(rig, ts, parameters=["current_a", "rotor_inertia_kg_m2"],
                    scan_points=16, local_starts=1, max_iterations=6, threads=2)
    again = simulate_targets(rig, names, cal.overrides)
    for t, v in zip(ts, again, strict=True):
        assert v == pytest.approx(t.value, rel=0.05)


def test_fit_glides_along_the_ring_manifold(rig):
    # current, inertia and detent all set the single step's ring (frequency and decay,
    # fitted to 0.2 %): the parameter sets that ring as the truth does form a curve,
    # along which only the stall and the jumps (rough answers) tell them apart. An axis
    # step leaves the curve by hundreds of sigmas, so a descent plus a compass search
    # stops wherever the scan landed on it: without the glide (``_SMOOTH`` emptied) this
    # fit ended at cost 678 with the inertia x2.25, the current x1.14 and the detent x0.32
    # of the truth's. Gliding along the curve, it recovers each within 4 % (the jump
    # targets' 0.5 rad/s bracket and the stall's 1 % resolution leave a few % of slack
    # along the curve) and meets every target.
    truth = {"current_a": 2.1, "rotor_inertia_kg_m2": 7.68e-5, "detent_torque_nm": 0.189}
    names = [Target("ring_frequency_hz", "motor", 1.0, 1.0),
             Target("ring_decay_ratio", "motor", 1.0, 1.0),
             Target("stall_velocity_rad_s", "motor", 1.0, 1.0),
             Target("max_jump_rad_s", "motor", 1.0, 1.0, at=0.0),
             Target("max_jump_rad_s", "motor", 1.0, 1.0, at=4.0)]
    vals = simulate_targets(rig, names, truth)
    ts = [Target(t.name, t.system, v, 0.5 if t.name == "max_jump_rad_s" else 0.002 * abs(v),
                 at=t.at) for t, v in zip(names, vals, strict=True)]
    cal = calibrate(rig, ts, parameters=list(truth), scan_points=8, local_starts=1,
                    max_iterations=4, threads=2)
    for p in cal.parameters:
        assert p.value == pytest.approx(truth[p.name], rel=0.04), p.name
    assert all(f.met for f in cal.targets)


def test_fit_recovers_the_screw_bearing_damping(rig):
    # truth C_BB = 5e-3 N m s/rad, ten times the rig's assumed 5e-4, nothing else
    # changed: the drive's single-step damping ratio rises ~linearly with C_BB (0.0127
    # -> 0.0307; d zeta / d C_BB ~ 3.9 per N m s/rad), so a 0.2 % sigma on it gives C_BB
    # to ~0.3 %; recovered within 3 % (the descent's finest step, 0.0125 in u, is 7 %
    # of a value in the 1e-4 - 4e-2 log-range: the 3 % says the least squares refined
    # past the grid) and within three of its stated standard uncertainties
    name = "screw_bearing_viscous_nm_s_per_rad"
    truth = {name: 5e-3}
    names = [Target("ring_decay_ratio", "drive", 1.0, 1.0),
             Target("ring_frequency_hz", "drive", 1.0, 1.0)]
    ts = _truth_targets(rig, names, truth)
    # the truth differs from the rig's twin: the drive's decay by more than 100 sigma
    assert abs(ts[0].value - simulate_targets(rig, names)[0]) > 100 * ts[0].sigma
    cal = calibrate(rig, ts, parameters=[name], scan_points=8, local_starts=1,
                    max_iterations=5)
    (p,) = cal.parameters
    assert (p.section, p.key, p.start) == ("screw", "bearing_viscous_nm_s_per_rad", 5e-4)
    assert (p.lower, p.upper) == (1e-4, 4e-2)  # docs/simulator.md section 7.8's scan
    assert p.value == pytest.approx(5e-3, rel=0.03)
    assert abs(p.value - 5e-3) <= 3 * p.std and p.at_bound is None
    assert all(f.met for f in cal.targets)
    # the rig written with it reads back: the key reaches the simulator
    text = calibrated_rig_text(open(RIG, encoding="utf-8").read(), cal)
    back = parse_rig(text)
    assert back.screw.bearing_viscous_nm_s_per_rad == pytest.approx(p.value, rel=1e-5)
    assert DriveParams.from_rig(back, "drive").screw_bearing_viscous_nm_s_per_rad \
        == back.screw.bearing_viscous_nm_s_per_rad


def test_screw_damping_is_fitted_only_with_drive_targets(rig):
    # the motor runs alone: C_BB cannot change its decay (bit for bit), so a motor-only
    # campaign leaves it out of the default set and refuses it by name
    motor = [Target("ring_decay_ratio", "motor", 1.0, 1.0)]
    name = "screw_bearing_viscous_nm_s_per_rad"
    assert simulate_targets(rig, motor, {name: 1e-2}) == simulate_targets(rig, motor)
    cal = calibrate(rig, [Target("ring_frequency_hz", "motor", 238.8, 1.0)], scan_points=1,
                    local_starts=1, max_iterations=1)
    assert name not in [p.name for p in cal.parameters]
    assert "carriage_mass_kg" not in [p.name for p in cal.parameters]
    with pytest.raises(ParameterError, match=rf"no target involves \['{name}'\]"):
        calibrate(rig, motor, parameters=[name])


def test_a_rig_with_zero_screw_damping_starts_at_the_lower_bound(rig, tmp_path):
    # C_BB = 0 is a valid rig (the thesis's undamped screw): its start is the floor of
    # the log-box, not log(0) (which warned and relied on the clip of -inf)
    zero = dataclasses.replace(rig, screw=dataclasses.replace(
        rig.screw, bearing_viscous_nm_s_per_rad=0.0))
    ts = [Target("ring_decay_ratio", "drive", 0.02, 0.001)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        cal = calibrate(zero, ts, parameters=["screw_bearing_viscous_nm_s_per_rad"],
                        scan_points=1, local_starts=1, max_iterations=1)
    (p,) = cal.parameters
    assert p.start == 0.0 and p.lower <= p.value <= p.upper


def test_fit_at_bound_is_said(rig, tmp_path):
    # the thesis's 35 Hz ring needs J ~ 2.2e-3 kg m^2, far above 4 x 4.8e-5
    ts = [Target("ring_frequency_hz", "motor", 35.0, 0.5)]
    cal = calibrate(rig, ts, parameters=["rotor_inertia_kg_m2"], scan_points=4,
                    local_starts=1, max_iterations=3)
    (p,) = cal.parameters
    # "at the bound" is within 0.005 of the log-range of it: ln(4 / 0.5) x 0.005 = 1 %
    assert p.at_bound == "upper" and p.value == pytest.approx(p.upper, rel=0.011)
    assert [f.target.label for f in cal.unmet] == ["ring_frequency_hz (motor)"]
    text = calibrated_rig_text(open(RIG, encoding="utf-8").read(), cal, source="test")
    assert "AT ITS UPPER BOUND" in text and "NOT MET" in text
    assert "# the model cannot meet: ring_frequency_hz (motor)" in text
    got = parse_rig(text)
    assert got.motor.rotor_inertia_kg_m2 == pytest.approx(p.value, rel=1e-5)


@pytest.mark.parametrize("kw, match", [
    (dict(parameters=["stiffness"]), "unknown or repeated"),
    (dict(parameters=["current_a", "current_a"]), "cannot fit"),
    (dict(parameters="current_a"), "sequence of names"),
    (dict(parameters=["carriage_mass_kg"]), "no target involves"),
    (dict(scan_points=0), "scan_points must be"),
    (dict(max_iterations=True), "max_iterations must be"),
])
def test_calibrate_refuses(rig, kw, match):
    ts = [Target("ring_frequency_hz", "motor", 200.0, 1.0)]
    with pytest.raises(ParameterError, match=match):
        calibrate(rig, ts, **kw)


def test_calibrate_refuses_targets(rig, tmp_path):
    with pytest.raises(ParameterError, match="no targets"):
        calibrate(rig, [])
    with pytest.raises(ParameterError, match="sequence of Target"):
        calibrate(rig, Target("ring_frequency_hz", "motor", 200.0, 1.0))
    motor_only = tmp_path / "motor.toml"
    text = open(RIG, encoding="utf-8").read()
    motor_only.write_text(text[:text.index("[screw]")] + text[text.index("[daq]"):])
    with pytest.raises(ParameterError, match="drive targets need the rig's \\[screw\\]"):
        calibrate(motor_only, [Target("ring_frequency_hz", "drive", 100.0, 1.0)])
    with pytest.raises(ParameterError, match="rig must be a Rig or a path"):
        simulate_targets(3, [Target("ring_frequency_hz", "motor", 200.0, 1.0)])


def test_parameter_bounds_hold_the_rig_values(rig):
    # every bound is a plausible range around the rig's own value
    for p in PARAMETERS.values():
        lo, hi = p.bounds(rig)
        assert 0 < lo < p.start(rig) < hi, p.name
        assert p.source


# --------------------------------------------------------------------------- the rig file
def _fake(values, rig):
    from vibelab.twin.calibrate import Calibration, FittedParameter, TargetFit

    params = []
    for name, (v, std, edge) in values.items():
        p = PARAMETERS[name]
        lo, hi = p.bounds(rig)
        params.append(FittedParameter(name, p.section, p.key, v, std, p.start(rig), lo, hi,
                                      p.source, edge))
    t = Target("ring_frequency_hz", "motor", 200.0, 1.0)
    return Calibration(tuple(params), (TargetFit(t, 201.0, 238.0, 1.0, 0.9, True),),
                       0.4, 700.0, 10, 1.0, {})


def test_rig_text_replaces_inserts_and_appends(rig):
    text = open(RIG, encoding="utf-8").read()
    cal = _fake({"motor_viscous_nm_s_per_rad": (3e-3, 4e-4, None),
                 "current_a": (2.5, 0.1, None),
                 "carriage_mass_kg": (2.0, math.inf, None)}, rig)
    out = calibrated_rig_text(text, cal)
    new = parse_rig(out)
    assert new.motor.damping_nm_s_per_rad == 3e-3  # replaced in [motor]
    assert new.driver.current_a == 2.5  # inserted into [driver]
    assert new.screw.carriage_mass_kg == 2.0
    assert "not determined by the targets" in out
    assert "+/- 0.0004" in out and "was 2.1e-05" in out
    # untouched values and the channel map are kept
    assert new.motor.holding_torque_nm == rig.motor.holding_torque_nm
    assert new.channels.keys() == rig.channels.keys()
    # a rig without [driver]: the section is appended
    bare = text.replace("[driver]                      # TB6560 board\nmicrosteps = 1\n"
                        "standstill_current_fraction = 1.0\n", "")
    assert "[driver]" not in bare
    assert parse_rig(calibrated_rig_text(bare, cal)).driver.current_a == 2.5
    with pytest.raises(ConfigError):
        calibrated_rig_text("[motor]\nsteps_per_rev = 'x'\n", cal)


# --------------------------------------------------------------------------- the executor
def test_simulation_executor(rig):
    with pytest.raises(ParameterError, match="jobs must be a whole number"):
        with simulation_executor(0):
            pass
    with simulation_executor(1) as ex:
        assert ex is None
    d = DriveParams.from_rig(rig, "motor")
    pulses, t_end, _ = command_program("max_acceleration", {"target_velocity_rad_s": 20.0},
                                       rig)
    here = simulate_batch([d, d], pulses.to_schedule(), t_end, threads=1)
    with simulation_executor(2) as ex:
        assert isinstance(ex, ProcessPoolExecutor)
        there = simulate_batch([d, d], pulses.to_schedule(), t_end, executor=ex)
    for a, b in zip(here, there, strict=True):  # the pool's runs are bit-identical
        assert np.array_equal(a.motor_angle, b.motor_angle)


# --------------------------------------------------------------------------- the command
def test_cli_calibrates_to_results(tmp_path, capsys):
    res = tmp_path / "ident"
    res.mkdir()
    (res / "results.json").write_text(json.dumps({"runs": [], "systems": {"motor": {
        "max_jump_curve": [{"initial_velocity_rad_s": 0.0, "max_survived_jump_rad_s": 33.0,
                            "min_stalled_jump_rad_s": 34.0}]}}}))
    out = tmp_path / "cal.toml"
    rc = main(["calibrate", str(res), "--rig", RIG, "--out", str(out), "--jobs", "1",
               "--scan-points", "4", "--max-iterations", "2", "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["out"] == str(out)
    assert {p["name"] for p in doc["parameters"]} == {
        "motor_viscous_nm_s_per_rad", "detent_torque_nm", "current_a", "rotor_inertia_kg_m2"}
    assert [t["name"] for t in doc["targets"]] == ["max_jump_rad_s"]
    rig = load_rig(out)  # readable by vibelab.io
    assert rig.motor.holding_torque_nm == load_rig(RIG).motor.holding_torque_nm


@pytest.mark.parametrize("argv, match", [
    (["calibrate", "--rig", RIG, "--out", "X.toml"], "no DIR to calibrate to"),
    (["calibrate", "nowhere", "--rig", RIG, "--out", "X.toml"], "no such folder"),
    (["calibrate", "data", "--rig", RIG, "--out", "X.toml", "--jobs", "0"],
     "--jobs must be >= 1"),
    (["calibrate", "data", "--thesis", "--rig", RIG, "--out", "X.toml"], "takes no DIR"),
    (["calibrate", "data", "--rig", RIG, "--out", "X.txt"], "is not a .toml file"),
    (["calibrate", "data", "--rig", RIG, "--out", "X.toml", "--scan-points", "0"],
     "--scan-points must be >= 1"),
    (["calibrate", "data", "--rig", RIG, "--out", "X.toml", "--jobs", "two"],
     "invalid int value"),
    (["calibrate", "data", "--rig", RIG, "--out", "X.toml"],
     "neither results.json nor runs.toml"),
    (["calibrate", "data", "--out", "X.toml"], "--rig"),
    (["calibrate", "data", "--rig", "missing.toml", "--out", "X.toml"], "missing.toml"),
    (["calibrate", "data", "--rig", RIG, "--out", RIG], "data/rig.toml"),
])
def test_cli_refuses(argv, match, capsys, tmp_path, monkeypatch):
    argv = [a if a != "X.toml" else str(tmp_path / "x.toml") for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("vibelab: error:") and match in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.toml").exists()


def test_cli_thesis(tmp_path, capsys, monkeypatch):
    monkeypatch.delattr(thesis_data, "CALIBRATION_TARGETS", raising=False)
    out = tmp_path / "thesis-rig.toml"
    assert main(["calibrate", "--thesis", "--rig", RIG, "--out", str(out)]) == 2
    assert "no CALIBRATION_TARGETS" in capsys.readouterr().err
    monkeypatch.setattr(thesis_data, "CALIBRATION_TARGETS", (
        {"name": "stall_velocity_rad_s", "system": "motor", "value": 40.0, "sigma": 1.0,
         "source": "test"},), raising=False)
    assert main(["calibrate", "--thesis", "--rig", RIG, "--out", str(out), "--jobs",
                 "1", "--scan-points", "4", "--max-iterations", "2"]) == 0
    text = out.read_text()
    assert "the thesis's published measurements" in text
    assert "stall_velocity_rad_s (motor): 40 +/- 1" in text
    assert load_rig(out).motor.rotor_inertia_kg_m2 is not None


def test_progress_never_stands_at_full_before_the_fit_ends(rig):
    # a ring frequency the twin cannot reach keeps the target unmet, so the extra basins
    # and the glide run past the first estimate of the parameter sets: the bar's total
    # grows instead of the count standing at it
    ts = [Target("ring_frequency_hz", "motor", 5000.0, 1.0)]
    seen = []
    calibrate(rig, ts, parameters=["rotor_inertia_kg_m2"], scan_points=2, local_starts=1,
              max_iterations=1, threads=2, progress=lambda d, t, s: seen.append((d, t, s)))
    assert seen[-1][0] == seen[-1][1] and seen[-1][2] == "done"
    assert all(d < t for d, t, _ in seen[:-1]), seen
    assert all(a[1] <= b[1] for a, b in zip(seen[:-1], seen[1:], strict=True)), seen
    assert seen[-1][1] > seen[0][1]  # it ran past the first estimate
