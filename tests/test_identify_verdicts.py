"""Sound verdicts: slipped step responses, max-jump survival, approach slips, step metrics
that the record cannot resolve.

The truth is the simulator's true rotor angle (``SimOptions(include_truth=True)``): a
pole slip is the true rotor 4 full steps (one electrical cycle) off the commanded angle,
which no identification function computes from the truth.
"""

import math

import numpy as np
import pytest

from vibelab.cli import main
from vibelab.drive import experiments as ex
from vibelab.errors import ParameterError
from vibelab.identify import analyse_run
from vibelab.identify.limits import max_acceleration
from vibelab.identify.step_response import best_controller, step_response_run
from vibelab.io import read_all, thesis_rig
from vibelab.recording import Recording

ALPHA = 2 * math.pi / 200
TRUTH = ex.SimOptions(include_truth=True, with_command=True)


def _analyse(run, tmp_path, name, rig=None):
    rig = rig or thesis_rig()
    return analyse_run(read_all(run.write(tmp_path / name), rig=rig), experiment=None,
                       system=None, rig=rig)


def _true_slips(run, t_from=0.0):
    """Whether the true rotor slipped a pole pitch after ``t_from`` [s]: the true lag
    ``commanded - rotor`` moved 4 full steps from its pole at ``t_from``."""
    t = np.asarray(run.truth["t"])
    lag = (np.asarray(run.truth["commanded_angle"]) - np.asarray(run.truth["motor_angle"])) \
        / run.step_angle_rad
    k = int(np.searchsorted(t, t_from))
    pre = lag[max(0, k - int(0.02 / (t[1] - t[0]))):k + 1]
    pole = 4 * round(float(np.mean(pre)) / 4)
    return bool(np.any(np.abs(lag[k:] - pole) >= 4))


# --------------------------------------------------------------------------- step responses
def test_slipped_step_response_is_a_stall_even_when_the_loop_made_up_the_steps(tmp_path):
    # the example campaign's controller: omega_max 50 rad/s on a motor that pulls out at
    # 37 rad/s. The rotor slips, the encoder-fed loop makes the steps up and ends at the
    # set-point: the old verdict was "stable" (with a "loop recovered" warning)
    run = ex.step_response(thesis_rig(), "motor", TRUTH, seed=1, omega_max_rad_s=50.0,
                           kp=5.0, setpoint_rad=20.0)
    assert _true_slips(run)
    a = _analyse(run, tmp_path, "slip.tdms")
    r = a.result
    assert r["stability"] == "stall" and r["stable"] is False
    assert "slipped a pole pitch" in r["stall_reason"]
    # the slip is where the truth has it, to two DAQ samples (1 kHz)
    assert a.evidence["stall_time_s"] == pytest.approx(run.stall_time, abs=2e-3)
    runs = [{"experiment": "step_response", "file": "slip", "result": r}]
    assert best_controller(runs) is None


def test_step_response_in_step_is_stable_and_best(tmp_path):
    run = ex.step_response(thesis_rig(), "motor", TRUTH, seed=1, omega_max_rad_s=30.0,
                           kp=5.0, setpoint_rad=5.0, dead_zone=100.0, duration_s=3.0)
    assert not _true_slips(run)
    r = _analyse(run, tmp_path, "ok.tdms").result
    assert r["stability"] == "stable" and r["stall_reason"] is None
    # positioned within a full step of the set-point
    assert abs(r["steady_state_error_steps"]) <= 1.0
    best = best_controller([{"experiment": "step_response", "file": "ok", "result": r}])
    assert best is not None and best["file"] == "ok"


def _settling_move(final, n=2000, fs=1000.0, steps=None):
    """A first-order move to ``final`` [rad] that settles well within the record."""
    t = np.arange(n) / fs
    y = final * (1 - np.exp(-t / 0.05))
    cols, names, units = [y], ["motor_angle"], ["rad"]
    if steps is not None:
        cols.append(steps(t, y))
        names.append("command_steps")
        units.append("step")
    return Recording(np.column_stack(cols), fs, tuple(names), tuple(units))


def test_stop_short_of_the_setpoint_is_a_stall_without_command_steps():
    # the rotor settles at 5.39 rad of a 20 rad set-point (the example): 2325
    # full steps short, a settled curve that the old code called stable
    rec = _settling_move(5.39)
    a = step_response_run(rec, system="motor", params={"setpoint_rad": 20.0})
    assert a.result["stability"] == "stall" and a.result["stable"] is False
    assert "stopped short" in a.result["stall_reason"]
    assert a.result["steady_state_error_steps"] == pytest.approx((20 - 5.39) / ALPHA, rel=1e-3)
    # within a full step: stable
    ok = step_response_run(_settling_move(20.0 - 0.5 * ALPHA), system="motor",
                           params={"setpoint_rad": 20.0})
    assert ok.result["stability"] == "stable"


def test_offset_in_step_is_not_stable_and_not_best():
    # the encoder follows every commanded step, but the commands stop 10 steps short
    # (a dead zone): no slip, yet not positioned: "offset"
    final = 20.0 - 10 * ALPHA
    rec = _settling_move(final, steps=lambda t, y: np.round(y / ALPHA))
    a = step_response_run(rec, system="motor", params={"setpoint_rad": 20.0})
    assert a.result["stability"] == "offset" and a.result["stall_reason"] is None
    assert best_controller([{"experiment": "step_response", "file": "x",
                             "result": a.result}]) is None


def test_best_controller_skips_old_results_that_called_a_slip_stable():
    # a cached result of the old analysis: stable True, but 2237 steps short
    old = {"controller": "p", "kp": 5.0, "kd": 0.0, "feedback_rate_hz": 50.0,
           "settling_time_s": 0.23, "overshoot_percent": 0.34,
           "overshoot_saturation_corrected_percent": 0.34, "stable": True,
           "stability": "stable", "steady_state_error_steps": 2237.0}
    good = dict(old, kp=2.5, settling_time_s=1.0, steady_state_error_steps=0.4)
    runs = [{"experiment": "step_response", "file": "slipped", "result": old},
            {"experiment": "step_response", "file": "good", "result": good}]
    assert best_controller(runs)["file"] == "good"
    assert "final error <= 1 full step" in best_controller(runs)["criterion"]


# --------------------------------------------------------------------------- unresolvable metrics
def test_setpoint_zero_gives_null_metrics_with_the_reason(tmp_path, capsys):
    # a record that never moves (the encoder's quantisation aside), analysed against a
    # set-point of 0: the old code printed an overshoot of thousands of per cent
    rng = np.random.default_rng(0)
    q = 2 * math.pi / 2400
    y = q * rng.integers(-1, 2, 1000)
    rec = Recording(y[:, None], 1000.0, ("motor_angle",), ("rad",))
    a = step_response_run(rec, system="motor", params={"setpoint_rad": 0.0})
    r = a.result
    for key in ("overshoot_percent", "rise_time_s", "peak_time_s", "settling_time_s"):
        assert r[key] is None
        assert "no move to measure" in r["not_measurable"][key]
    assert any("not measurable" in w for w in a.warnings)
    # the CLI the issue used
    run = ex.step_response(thesis_rig(), "motor", seed=1, setpoint_rad=20.0, duration_s=0.5)
    f = run.write(tmp_path / "sr.tdms")
    assert main(["identify-run", str(f), "--experiment", "step_response", "--param",
                 "setpoint_rad=0", "--rig", "data/rig.toml", "--json"]) == 0
    out = capsys.readouterr().out
    assert '"overshoot_percent": null' in out and "not_measurable" in out


def test_rise_time_below_one_sample_is_null():
    # a move that is done between two samples (a jump): the interpolated 10-90 % rise
    # time is a fraction of the 1 ms sample period, which the record cannot resolve
    y = np.r_[np.zeros(10), np.full(990, 1.0)]
    rec = Recording(y[:, None], 1000.0, ("motor_angle",), ("rad",))
    r = step_response_run(rec, system="motor", params={"setpoint_rad": 1.0}).result
    assert r["rise_time_s"] is None
    assert "shorter than one sample" in r["not_measurable"]["rise_time_s"]
    assert r["overshoot_percent"] == 0.0  # measurable: the move is 32 steps


# --------------------------------------------------------------------------- max_acceleration
#: Borderline jumps of the thesis rig's motor (the example campaign's max-jump table puts
#: the edge at 36-37 rad/s from every initial velocity): (v0, v1) pairs on both sides,
#: among them jumps that slip a pole pitch and lock in again (4 -> 36, 8 -> 33), and
#: jumps in step whose lag swings more than two steps across the end window (4 -> 35,
#: 24 -> 37): the end-sample comparison judged those four wrongly.
BORDERLINE = [(0.0, 36.0), (0.0, 37.0), (4.0, 35.0), (4.0, 36.0), (8.0, 33.0),
              (12.0, 35.0), (12.0, 37.0), (16.0, 37.0), (16.0, 38.0), (24.0, 37.0),
              (24.0, 38.0)]


def _jump_time(run):
    v0 = run.params["initial_velocity_rad_s"]
    t0 = 0.05 + (v0 / run.params["approach_rate_rad_s2"] if v0 > 0 else 0.0)
    return t0 + run.params["hold_initial_s"]


def test_max_jump_verdicts_agree_with_the_true_pole_slips(tmp_path):
    agree, truths = [], []
    for i, (v0, v1) in enumerate(BORDERLINE):
        run = ex.max_acceleration(thesis_rig(), "motor", TRUTH, seed=3,
                                  initial_velocity_rad_s=v0, target_velocity_rad_s=v1)
        truth = not _true_slips(run, _jump_time(run))
        a = _analyse(run, tmp_path, f"j{i}.tdms")
        agree.append(a.result["survived"] == truth)
        truths.append(truth)
        if not truth:
            # the slip is found after the jump
            assert a.result["slip_time_s"] >= _jump_time(run)
    assert all(agree), [b for b, ok in zip(BORDERLINE, agree, strict=True) if not ok]
    # both kinds are among them: the test would pass with a constant verdict otherwise
    assert 0 < sum(truths) < len(truths)


def test_a_cut_hold_is_a_failed_run(tmp_path):
    run = ex.max_acceleration(thesis_rig(), "motor", ex.SimOptions(with_command=True),
                              seed=3, initial_velocity_rad_s=0.0, target_velocity_rad_s=30.0)
    recs = read_all(run.write(tmp_path / "j.tdms"), rig=thesis_rig())
    rec = next(iter(recs.values())) if isinstance(recs, dict) else recs
    t_jump = _jump_time(run)
    cut = rec.slice_time(rec.t0, t_jump + 0.05)  # 50 ms of its 300 ms hold
    with pytest.raises(ParameterError, match=r"short of its hold_target_s = 0\.3 s"):
        max_acceleration(cut, system="motor", params=run.params, rig=thesis_rig())
    # the whole record is judged
    whole = max_acceleration(rec, system="motor", params=run.params, rig=thesis_rig())
    assert whole.result["survived"] is True


# --------------------------------------------------------------------------- approach vs ramp
def _pull_out_truth(run, start):
    """The true pull-out: first sample on the ramp 4 steps off the pole the rotor runs
    the ramp's first 20 ms at. [rad/s of set-point]"""
    t = np.asarray(run.truth["t"])
    lag = (np.asarray(run.truth["commanded_angle"]) - np.asarray(run.truth["motor_angle"])) \
        / run.step_angle_rad
    cmd = run.pulses.command_at(t)
    kr = int(np.flatnonzero(cmd >= start)[0])
    pole = 4 * round(float(np.mean(lag[kr:kr + int(0.02 / (t[1] - t[0]))])) / 4)
    hit = np.flatnonzero((np.abs(lag[kr:] - pole) >= 4) & (cmd[kr:] > 0))
    return float(cmd[kr + hit[0]])


def test_an_approach_slip_is_not_the_stall(tmp_path):
    # rotor inertia 7.2e-5 kg m^2 at 36 V: the rotor slips crossing a low-speed
    # resonance on the 100 rad/s^2 approach to the ramp's 30 rad/s start, locks in
    # again and pulls out on the ramp (the old summary reported the 5.9 rad/s slip as the
    # stall and wrote omega_max = 5.58)
    opts = ex.SimOptions(include_truth=True, drive_overrides={
        "rotor_inertia_kg_m2": 7.2e-5, "supply_voltage_v": 36.0})
    run = ex.max_velocity(thesis_rig(), "motor", opts, seed=1, ramp_rate_rad_s2=10.0)
    v_first = float(run.pulses.command_at(run.stall_time))
    assert v_first < 30.0  # the truth: the first slip is on the approach
    a = _analyse(run, tmp_path, "mv.tdms")
    r = a.result
    assert r["slip_phase"] == "ramp" and r["stalled"]
    # the pull-out to the stated uncertainty (ramp rate / fs = 0.01 rad/s) plus one
    # sample of the truth's own grid
    assert r["stall_velocity_rad_s"] == pytest.approx(_pull_out_truth(run, 30.0),
                                                      abs=2 * r["stall_velocity_uncertainty_rad_s"]
                                                      + 1e-9)
    assert r["stall_velocity_rad_s"] > 40.0
    slip = r["approach_slip"]
    assert slip["velocity_rad_s"] == pytest.approx(v_first, abs=0.2)  # 2 ms x 100 rad/s^2
    lo, hi = slip["band_rad_s"]
    assert lo <= v_first + 0.2 and hi >= v_first - 0.2 and hi - lo < 5.0
    assert any("low-speed resonance" in w for w in a.warnings)


def test_an_approach_slip_that_never_locks_in_gives_no_stall():
    # synthetic: the approach (100 rad/s^2 to 30 rad/s) then the ramp (10 rad/s^2); the
    # rotor follows the steps to 6 rad/s and then stands still
    fs = 1000.0
    t = np.arange(int(3.0 * fs)) / fs
    sp = np.where(t < 0.3, 100.0 * t, 30.0 + 10.0 * (t - 0.3))
    steps = np.floor(np.cumsum(sp) / fs / ALPHA)
    k6 = int(np.searchsorted(sp, 6.0))
    angle = np.minimum(steps, steps[k6]) * ALPHA
    rec = Recording(np.column_stack([angle, sp, steps]), fs,
                    ("motor_angle", "command_velocity", "command_steps"),
                    ("rad", "rad/s", "step"))
    from vibelab.identify.limits import max_velocity

    a = max_velocity(rec, system="motor", params={"start_velocity_rad_s": 30.0,
                                                  "ramp_rate_rad_s2": 10.0})
    r = a.result
    assert r["stalled"] is False and r["stall_velocity_rad_s"] is None
    assert r["slip_phase"] == "approach"
    # four steps lost at 6 rad/s take 4 alpha / 6 = 21 ms, 2.1 rad/s of the approach
    assert 6.0 <= r["approach_slip"]["velocity_rad_s"] <= 6.0 + 2.2
    assert any("no stall velocity" in w and "low-speed resonance in" in w for w in a.warnings)


# --------------------------------------------------------------------------- acceleration rule
def test_safe_jump_is_not_set_by_the_velocity_ceiling():
    from vibelab.identify.system import safe_jump_for_range

    # every jump runs into the same 37 rad/s ceiling (the pull-out): survived = 36 - v0.
    # The thesis's rule (the lowest survived jump) gives 12 rad/s at v0 = 24, which is the
    # ceiling, not an acceleration limit; a ramp to omega_max = 35 never jumps from 24 by
    # more than 11, and from 0 a jump of 35 is shown to survive
    v0 = np.arange(0.0, 25.0, 4.0)
    jump, binding = safe_jump_for_range(v0, 36.0 - v0, 35.0)
    assert jump == 35.0 and binding == []  # nothing limits: full scale in one update
    # a real acceleration limit below the ceiling binds: 10 rad/s at v0 = 8 (a resonance)
    s = 36.0 - v0
    s[2] = 10.0
    assert safe_jump_for_range(v0, s, 35.0) == (10.0, [8.0])
    # ... but not a PPF that runs only to 17 rad/s: from 8 it jumps at most 9
    assert safe_jump_for_range(v0, s, 17.0) == (17.0, [])
    # a velocity without any survived jump shows no jump safe from it
    s[1] = np.nan
    assert safe_jump_for_range(v0, s, 35.0) == (None, [4.0, 8.0])
    assert safe_jump_for_range([], [], 35.0) == (None, [])


def test_acceleration_rule_uses_only_in_step_ppf_runs():
    from vibelab.identify.system import summarise_system

    def run(file, exp, result):
        return {"file": file, "experiment": exp, "system": "motor", "result": result}

    runs = [run("mv", "max_velocity", {"stalled": True, "stall_velocity_rad_s": 37.0,
                                       "stall_velocity_uncertainty_rad_s": 0.01}),
            # in step at 40 rad/s omega_max: a measured 288 rad/s^2 over +/-36 rad/s
            run("p1", "ppf_tuning", {"omega_max_rad_s": 40.0, "stalled": False,
                                     "measured_max_velocity_rad_s": 35.9,
                                     "measured_acceleration_rad_s2": 288.0}),
            # stalled for its velocity (omega_max above the pull-out), and with a large
            # encoder "acceleration" of a rotor that is slipping: neither is evidence
            run("p2", "ppf_tuning", {"omega_max_rad_s": 50.0, "stalled": True,
                                     "measured_max_velocity_rad_s": 30.0,
                                     "measured_acceleration_rad_s2": 2608.0}),
            run("p3", "ppf_tuning", {"omega_max_rad_s": 30.0, "stalled": True,
                                     "measured_max_velocity_rad_s": 29.0,
                                     "measured_acceleration_rad_s2": 3270.0})]
    d = summarise_system("motor", runs).to_dict()
    ev = d["ppf_acceleration_evidence"]
    assert ev["acceleration_rad_s2"] == 288.0 and ev["runs_used"] == ["p1"]
    reasons = {e["file"]: e["reason"] for e in ev["runs_excluded"]}
    assert "stalled for its velocity" in reasons["p2"]
    assert "slipping rotor" in reasons["p3"]
    # the ramp's acceleration is at most the in-step one (old rule: 0.95 x 2608 = 2478)
    assert d["acceleration_rad_s2"] <= 288.0
    # measured only to 25 rad/s: the PPF's range to 35 is beyond the evidence, said so
    runs[1]["result"]["measured_max_velocity_rad_s"] = 25.0
    d = summarise_system("motor", runs).to_dict()
    assert "beyond the evidence" in d["ppf_acceleration_evidence"]["note"]
    jumps = [run(f"j{v}", "max_acceleration", {"initial_velocity_rad_s": v,
                                               "jump_rad_s": 10.0, "survived": True})
             for v in (0.0, 4.0, 8.0)]
    d = summarise_system("motor", runs[:1] + jumps).to_dict()
    assert d["acceleration_range"]["covers_ppf_range"] is False
    assert "beyond the evidence" in d["rules"]["acceleration"]


# --------------------------------------------------------------------------- encoder scale
def _rig_with_cpr(cpr, tmp_path):
    from vibelab.io.manifests import parse_rig

    text = open("data/rig.toml").read()
    head, sep, tail = text.partition("[channels.motor_angle]")
    tail = tail.replace("counts_per_rev = 2400", f"counts_per_rev = {cpr}", 1)
    path = tmp_path / f"rig_{cpr}.toml"
    path.write_text(head + sep + tail)
    return parse_rig(path.read_text(), path), path


@pytest.mark.parametrize("cpr", [2424, 2000, 2880])
def test_a_wrong_encoder_scale_is_one_error_naming_counts_per_rev(cpr, tmp_path):
    from vibelab.errors import ConfigError
    from vibelab.identify.validation import displacement_validation

    # the bench's encoder has 2400 counts/rev; the rig says cpr
    run = ex.displacement_validation(thesis_rig(), "motor", ex.SimOptions(with_command=True),
                                     seed=2, steps=200, velocity_rad_s=1.0)
    f = run.write(tmp_path / "d.tdms")
    rig, _ = _rig_with_cpr(cpr, tmp_path)
    recs = read_all(f, rig=rig)
    with pytest.raises(ConfigError, match=rf"counts_per_rev = {cpr} in the rig is wrong; "
                                          r"the encoder's likely value is about 2400"):
        displacement_validation(recs, system="motor", params=run.params, rig=rig)
    # the right scale passes, in step and perfect
    ok = displacement_validation(read_all(f, rig=thesis_rig()), system="motor",
                                 params=run.params, rig=thesis_rig())
    assert ok.result["outcome"] == "perfect"
    assert ok.evidence["encoder_scale"]["ratio"] == pytest.approx(1.0, abs=2e-3)


def test_a_slip_is_not_taken_for_a_scale_error():
    from vibelab.identify.validation import encoder_scale_check

    # a rotor that follows 400 steps and loses a pole pitch halfway: not proportional
    c = np.arange(401.0)
    x = (c - 4.0 * (c > 200)) * ALPHA
    out = encoder_scale_check(x, c, ALPHA, 2400.0)
    assert out["max_residual_steps"] >= 1.0 and not out["in_step"]  # a slip: no error
    # a rotor that keeps slipping, a pole pitch every 50 steps: a staircase, not a scale
    stair = (c - 4.0 * np.floor(c / 50.0)) * ALPHA
    assert not encoder_scale_check(stair, c, ALPHA, 2400.0)["in_step"]
    # also after the 20 ms moving mean (here 20 samples, 20 steps) of a 1 kHz record
    assert not encoder_scale_check(stair, c, ALPHA, 2400.0, fs=1000.0)["in_step"]
    # a stalled rotor does not advance: ratio 0, not a scale
    assert not encoder_scale_check(np.zeros_like(c), c, ALPHA, 2400.0)["in_step"]
    # a 100-step move cannot show 0.5 %: no verdict
    assert encoder_scale_check(c[:101] * ALPHA * 1.01, c[:101], ALPHA, 2400.0) is None


def test_the_pipeline_exits_3_on_a_wrong_encoder_scale(tmp_path):
    from vibelab.pipeline import identify_campaign

    run = ex.displacement_validation(thesis_rig(), "motor", seed=2, steps=200,
                                     velocity_rad_s=1.0)
    run.write(tmp_path / "d.tdms")
    _, rig_path = _rig_with_cpr(2424, tmp_path)
    (tmp_path / "runs.toml").write_text(
        f'rig = "{rig_path.name}"\n[[runs]]\nfile = "d.tdms"\n'
        'experiment = "displacement_validation"\nsystem = "motor"\n')
    res = identify_campaign(tmp_path, out=tmp_path / "out", jobs=1)
    assert res.exit_code == 3
    (failed,) = res.failed
    assert "counts_per_rev = 2424" in failed.error and "2400" in failed.error


# --------------------------------------------------------------------------- single-step inertia
def test_backbone_is_the_pendulum_elliptic_integral_without_detent():
    from scipy.special import ellipk

    from vibelab.identify.motor import backbone_ratio

    # x'' = -w0^2 sin x: T = 4 K(sin^2(X/2)) / w0 (scipy's K takes m = k^2)
    X = np.array([1e-3, 0.3, 1.0, math.pi / 2, 2.5])
    closed = math.pi / (2 * ellipk(np.sin(X / 2) ** 2))
    # 96-node Gauss-Legendre on a regular integrand: to 1e-9 away from the separatrix
    np.testing.assert_allclose(backbone_ratio(X, 0.0), closed, rtol=1e-9)
    # the detent of a two-phase-on rest (rho = -T_d / T_pk) stiffens the well at half a
    # step and its small-signal limit is 1 by construction
    r = backbone_ratio([1e-4, math.pi / 4], -0.05)
    assert r[0] == pytest.approx(1.0, abs=1e-8) and r[1] > 1.03


def _fine_rig(j, volts):
    import dataclasses

    base = thesis_rig()
    motor = dataclasses.replace(base.motor, rotor_inertia_kg_m2=j, supply_voltage_v=volts)
    ch = dict(base.channels)
    ch["motor_angle"] = dataclasses.replace(ch["motor_angle"], counts_per_rev=40000.0)
    return dataclasses.replace(base, motor=motor, channels=ch)


@pytest.mark.parametrize("j, volts, fine", [(2e-5, 18.0, True), (3e-4, 18.0, True),
                                            (3e-4, 36.0, True), (7.2e-5, 36.0, False)])
def test_single_step_inertia_within_5_percent(j, volts, fine, tmp_path):
    # corners of the grid (benchmarks/verdicts_accuracy.py runs all 20, on a 40000-count
    # encoder) and the rotor on the thesis's 2400-count encoder (-21 % before):
    # a full step rings at 0.1-1 step, where the frequency is off its small-signal
    # value by up to 6 %
    import dataclasses

    rig = _fine_rig(j, volts)
    if not fine:
        rig = dataclasses.replace(rig, channels=thesis_rig().channels)
    run = ex.single_step(rig, "motor", seed=1, daq_rate_hz=20000.0)
    r = _analyse(run, tmp_path, "s.tdms", rig=rig).result
    # 5 %: the target; the estimator's own error on these rigs is < 0.5 %
    assert r["rotor_inertia_kg_m2"] == pytest.approx(j, rel=0.05)
