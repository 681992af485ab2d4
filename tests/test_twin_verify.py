"""vibelab.twin.verify: a proposed PPF checked on the rig's simulated twin.

The truth is the simulator's own: its first pole slip (``Trajectory.stall_time``, the
kernel's record, not the verdict's lag arithmetic) and the pull-out set-point of a slow
FFC ramp on the same rig. A configuration verified held must show no pole slip in any
motion of the suite; one with ``omega_max`` above the pull-out must be judged not held,
and the simulator must agree.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from vibelab.drive.firmware import FfcProgram, FirmwareTiming, PulseTrain
from vibelab.drive.rig import simulate
from vibelab.errors import ParameterError
from vibelab.identify import PpfConfig
from vibelab.identify.ppf import chatter_dead_zone
from vibelab.twin import (
    Motion,
    MotionRun,
    Twin,
    check_config,
    dead_zone_check,
    judge_motion,
    motion_suite,
    run_motions,
    verify_ppf,
)
from vibelab.twin.verify import MARGIN_STEPS, POLE_SLIP_STEPS

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """data/rig.toml at 30 V (the thesis rig varied: a stall that is not the example's)."""
    text = (REPO / "data" / "rig.toml").read_text(encoding="utf-8")
    text = re.sub(r"supply_voltage_v = 24.0", "supply_voltage_v = 30.0", text)
    path = tmp_path_factory.mktemp("twin") / "rig.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def pull_out(rig):
    """The set-point at the first pole slip of a slow FFC ramp on the twin. [rad/s]"""
    twin = Twin.of(rig, "motor")
    prog = FfcProgram(twin.pulse_angle_rad, FirmwareTiming()).hold(20.0, 0.2).ramp(120.0, 5.0)
    train = prog.build()
    traj = simulate(twin.params, train.to_schedule(), train.t_end, fs_out=2000.0)
    assert traj.stall_time is not None
    return float(train.command_at(traj.stall_time))


@pytest.fixture(scope="module")
def checked(rig, pull_out):
    """A proposal as identification makes it (95 % of the stall, the thesis's ramp)."""
    proposal = PpfConfig(omega_max_rad_s=0.95 * pull_out, alpha_rate=25.0, dead_zone=35.0,
                         system="motor", practical_max_velocity_rad_s=0.95 * pull_out)
    return proposal, verify_ppf(proposal, rig, "motor", rig_sha256="abc")


def test_verified_recommendation_holds_by_the_simulators_own_slip_record(rig, checked):
    proposal, check = checked
    assert check.verified, check.reason
    twin = Twin.of(rig, "motor")
    runs = run_motions(twin, [(check.config, m) for m in motion_suite(check.config)])
    # the kernel's pole-slip record, independent of the verdict's lag criterion
    assert [r.stall_time for r in runs] == [None] * len(runs)
    for v in check.motions:
        assert v.held and v.min_margin_steps >= MARGIN_STEPS
    d = check.to_dict()
    assert {"verified", "motions", "limits", "twin"} <= set(d) and d["twin"] == "abc"
    assert {"name", "held", "min_margin_steps"} <= set(d["motions"][0])
    assert {"omega_max_rad_s", "alpha_rate"} <= set(d["limits"])
    assert check.config.provenance["ppf_check"]["verified"] is True
    assert check.summary().startswith("held; fails at omega_max")


def test_the_limit_found_is_the_rigs_pull_out(checked, pull_out):
    _, check = checked
    # the first omega_max that fails lies between the configuration and ~the FFC ramp's
    # pull-out: a PPF level held at full scale slips a little below a slow ramp's
    # set-point at slip (the ramp lags the set-point), so 15 % below to 5 % above it
    w = check.limits["omega_max_rad_s"]
    assert w is not None and 0.85 * pull_out <= w <= 1.05 * pull_out
    # the targets: omega_max within 10 % of the largest that held
    assert check.config.omega_max_rad_s >= check.limits["omega_max_held_rad_s"] / 1.10


def test_omega_max_above_the_stall_is_not_held_and_the_simulator_agrees(rig, checked,
                                                                          pull_out):
    _, check = checked
    bad = PpfConfig(omega_max_rad_s=1.25 * pull_out, alpha_rate=check.config.alpha_rate,
                    dead_zone=35.0, system="motor",
                    avoid_bands_rad_s=check.config.avoid_bands_rad_s)
    twin = Twin.of(rig, "motor")
    motions = motion_suite(bad)
    verdicts = check_config(bad, twin, motions)
    runs = run_motions(twin, [(bad, m) for m in motions])
    assert not all(v.held for v in verdicts)
    for v, r in zip(verdicts, runs, strict=True):
        assert v.held == (r.stall_time is None), v.name


def test_a_rig_that_cannot_be_simulated_is_not_verified_and_says_why(tmp_path):
    text = (REPO / "data" / "rig.toml").read_text(encoding="utf-8")
    no_motor = re.sub(r"\[motor\].*?(?=\n\[driver\])", "", text, flags=re.S)
    path = tmp_path / "rig.toml"
    path.write_text(no_motor, encoding="utf-8")
    check = verify_ppf(PpfConfig(omega_max_rad_s=30.0, system="motor"), path, "motor")
    assert not check.verified and check.config is None
    assert "[motor]" in check.reason
    assert check.to_dict()["reason"] == check.reason
    check = verify_ppf(PpfConfig(omega_max_rad_s=30.0, system="motor"), None, "motor")
    assert not check.verified and "no rig" in check.reason
    with pytest.raises(ParameterError, match=r"no \[motor\]"):
        Twin.of(path, "motor")


def test_verify_ppf_refuses_what_is_not_a_ppf_config():
    # the firmware's PpfConfig is identification's (one class): only another type is refused
    with pytest.raises(ParameterError, match="vibelab.identify.PpfConfig"):
        verify_ppf({"omega_max_rad_s": 30.0}, REPO / "data" / "rig.toml", "motor")


def _run(lag_steps, twin, setpoint=None):
    """A MotionRun whose rotor lags the commanded angle by ``lag_steps`` (full steps)."""
    t = np.linspace(0.0, 1.0, lag_steps.size)
    cmd = np.linspace(0.0, 10.0, t.size)
    train = PulseTrain(np.zeros(0), np.zeros(0), np.array([0.0]), np.array([1.0]),
                       twin.pulse_angle_rad, 1.0)
    return MotionRun(Motion("synthetic", 1.0, changes=((0.0, 1.0),)), PpfConfig(), t, cmd,
                     cmd - lag_steps * twin.step_angle_rad, np.ones_like(t), train,
                     setpoint_angle=setpoint)


def test_judge_motion_against_a_known_lag():
    twin = Twin.of(REPO / "data" / "rig.toml", "motor")
    lag = np.concatenate([np.linspace(0, 2.5, 50), np.linspace(2.5, 0.2, 50)])
    v = judge_motion(_run(lag, twin), twin)
    assert v.held and v.min_margin_steps == pytest.approx(POLE_SLIP_STEPS - 2.5)
    assert v.slip_time_s is None  # never past 3 full steps
    slipped = np.concatenate([np.linspace(0, 4.2, 50), np.full(50, 4.0)])
    v = judge_motion(_run(slipped, twin), twin)
    assert not v.held and v.max_lag_steps == pytest.approx(4.2)
    assert v.slip_time_s == pytest.approx(np.linspace(0, 1, 100)[36], abs=0.011)
    ends_off = np.concatenate([np.zeros(90), np.full(10, 1.5)])  # no slip, 1.5 steps off
    assert not judge_motion(_run(ends_off, twin), twin).held


def test_chatter_dead_zone_closed_form():
    # 2400 counts / 200 steps = 12 counts a pulse: kp (12 / 2 + 1)
    assert chatter_dead_zone(5.0)["counts"] == 35.0
    assert chatter_dead_zone(2.5)["counts"] == 18.0  # ceil(17.5)
    assert chatter_dead_zone(5.0, microsteps=2)["counts"] == 20.0  # 6 counts a pulse
    d = chatter_dead_zone(10.0, omega_max_rad_s=50.0)
    # g = kp K omega_max T N / (2 pi 32767) = 10 * 50 * 0.02 * 2400 / (2 pi 32767)
    assert d["loop_gain"] == pytest.approx(10 * 50 * 0.02 * 2400 / (2 * np.pi * 32767))
    assert d["thesis_counts"] == 500.0 and d["thesis_error_band_counts"] == 50.0
    assert "exceeds 2" in chatter_dead_zone(400.0, omega_max_rad_s=50.0)["criterion"]
    with pytest.raises(ParameterError, match="kp"):
        chatter_dead_zone(0.0)
    with pytest.raises(ParameterError, match="counts_per_rev"):
        chatter_dead_zone(5.0, counts_per_rev=-1)


def test_the_derived_dead_zone_stops_the_chatter_and_none_does_not(rig, checked):
    """The twin's closed loop: with the derived dead zone it stops within the band it
    promises; with none it keeps stepping across the set-point; the thesis's 500 stops
    it too, but far short (its loss of precision)."""
    from vibelab.drive.firmware import ControllerConfig

    _, check = checked
    twin = Twin.of(rig, "motor")
    ctrl = ControllerConfig(kind="p", kp=5.0, feedback_rate_hz=50.0)
    dz = chatter_dead_zone(5.0)
    base = check.config
    with_dz = dead_zone_check(_with(base, dead_zone=dz["counts"]), twin, ctrl)
    assert not with_dz["chatter"]
    # within the band: dz / kp counts plus the rotor's own half pulse, in full steps
    assert with_dz["final_error_steps"] <= (dz["error_band_counts"] + 6.0) / 12.0
    # the set-point, 20 rad = 7639 counts, lies 7 counts past one step and 5 before the
    # next: a band of 20 / 5 = 4 counts holds neither, so the loop hunts
    for small in (0.0, 20.0):
        assert dead_zone_check(_with(base, dead_zone=small), twin, ctrl)["chatter"], small
    thesis = dead_zone_check(_with(base, dead_zone=500.0), twin, ctrl)
    assert not thesis["chatter"] and thesis["final_error_steps"] > 3 * with_dz[
        "final_error_steps"] + 2.0


def _with(cfg, **kw):
    import dataclasses

    return dataclasses.replace(cfg, **kw)


def test_a_full_scale_inside_a_low_speed_band_is_not_verified(rig):
    """A stall read off a slip on the approach (a low-speed resonance) gives an
    omega_max the ramp can never reach: not verified, and the reason says why."""
    check = verify_ppf(PpfConfig(omega_max_rad_s=5.5, alpha_rate=25.0, dead_zone=35.0,
                                 system="motor", avoid_bands_rad_s=((3.0, 9.0),)),
                       rig, "motor")
    assert not check.verified
    assert "lies in the avoid band" in check.reason and "approach" not in check.summary()


def test_pipeline_hook_writes_not_verified_and_why_for_a_rig_without_motor(tmp_path):
    """identify never writes an unchecked PPF silently: with no [motor] to simulate,
    ppf_check says not verified and why, and so does the file's provenance."""
    from vibelab import pipeline
    from vibelab.io.manifests import load_rig

    text = (REPO / "data" / "rig.toml").read_text(encoding="utf-8")
    path = tmp_path / "rig.toml"
    path.write_text(re.sub(r"\[motor\].*?(?=\n\[driver\])", "", text, flags=re.S),
                    encoding="utf-8")
    entry = {"results": {}}
    full = {"best_controller": None, "rotor": None}
    config = pipeline._check_on_twin("motor", PpfConfig(omega_max_rad_s=30.0, system="motor"),
                                     full,
                                     load_rig(path), "sha", entry)
    check = entry["results"]["ppf_check"]
    assert check["verified"] is False and "[motor]" in check["reason"]
    assert check["twin"] == "sha" and check["motions"] == []
    assert config.provenance["ppf_check"] == {"verified": False, "twin": "sha",
                                              "reason": check["reason"]}
    from vibelab.identify.ppf import ppf_header

    assert "NOT verified" in ppf_header(config)
    # a summary without a PpfConfig (a stand-in summariser) is left alone
    assert pipeline._check_on_twin("motor", {"omega_max_rad_s": 1.0}, full, None, "s",
                                   entry) == {"omega_max_rad_s": 1.0}


def test_simulate_with_a_ppf_file_runs_its_avoid_bands(tmp_path):
    """`vibelab simulate ppf_tuning --ppf FILE` runs the PPF as written, bands included:
    no level of its ramp dwells in a band (the thesis's PPF, without them, does)."""
    from vibelab.drive import experiments as ex
    from vibelab.identify.ppf import simulation_params

    cfg = PpfConfig(omega_max_rad_s=20.0, alpha_rate=25.0, dead_zone=35.0, system="motor",
                    avoid_bands_rad_s=((6.5, 7.6),))
    params = simulation_params(cfg, "ppf_tuning", {"hold_s": 0.4})
    assert params["avoid_bands_rad_s"] == ((6.5, 7.6),)
    opts = ex.SimOptions(noise=False)
    run = ex.run_experiment("ppf_tuning", REPO / "data" / "rig.toml", "motor", params, opts)
    v = np.abs(run.pulses.command_velocity)
    assert v.max() == pytest.approx(20.0) and not np.any((v > 6.5) & (v < 7.6))
    assert run.params["ppf_avoid_bands_rad_s"] == [6.5, 7.6]  # flat [lo, hi, ...], numbers
    plain = {k: x for k, x in params.items() if k != "avoid_bands_rad_s"}
    v = np.abs(ex.run_experiment("ppf_tuning", REPO / "data" / "rig.toml", "motor", plain,
                                 opts).pulses.command_velocity)
    assert np.any((v > 6.5) & (v < 7.6))


def _varied_rig(tmp_path, **keys):
    """data/rig.toml with ``key = value`` lines replaced (each key is unique in it)."""
    text = (REPO / "data" / "rig.toml").read_text(encoding="utf-8")
    for key, value in keys.items():
        text, n = re.subn(rf"(?m)^{key}\s*=.*$", f"{key} = {value}", text)
        assert n == 1, key
    path = tmp_path / "rig.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _pole_slips(twin, runs):
    """The independent criterion: the simulator's own slip record, and the true rotor
    angle a pole pitch (4 full steps) off the commanded steps, from the arrays."""
    return [(r.stall_time is not None)
            or bool(np.max(np.abs(r.commanded_angle - r.motor_angle)) / twin.step_angle_rad
                    >= 4.0) for r in runs]


@pytest.mark.parametrize("case", ["inertia+50%_36V", "lead10mm_carriage3kg"])
def test_a_closed_loop_braking_below_the_old_scan_floor_holds(tmp_path, case):
    """The two rigs whose P-loop move slipped at 0.4-0.7 rad/s braking to its set-point,
    below the old dwell scan's floor (0.15 omega_1, where the subharmonic resonances
    f_n / k with k > 6 were never looked for): the scan now reaches the slowest level the
    PPF dwells at, the move holds by the twin's own pole-slip record, and every motion
    of the suite holds. Proposals as identification made them on those campaigns."""
    from vibelab.twin import dwell_floor, low_speed_bands

    if case == "inertia+50%_36V":
        rig = _varied_rig(tmp_path, rotor_inertia_kg_m2="7.2e-5", supply_voltage_v="36.0")
        system, f_n, bands = "motor", 195.08, ()
        proposal = PpfConfig(omega_max_rad_s=41.63, alpha_rate=12.0, dead_zone=35.0,
                             system=system, practical_max_velocity_rad_s=41.63)
    else:
        rig = _varied_rig(tmp_path, lead_m="0.010", carriage_mass_kg="3.0")
        system, f_n = "drive", 106.88
        bands = ((6.86, 11.24), (19.13, 21.52), (22.43, 24.35))  # the vibration sweep's
        proposal = PpfConfig(omega_max_rad_s=26.43, alpha_rate=26.0, dead_zone=35.0,
                             system=system, practical_max_velocity_rad_s=26.43,
                             avoid_bands_rad_s=bands)
    twin = Twin.of(rig, system)
    # the physics first: a plateau below the old floor loses step on this twin (the
    # lowest band of the new scan lies below 0.15 omega_1), so a band is there to find
    scan = low_speed_bands(twin, f_n, floor_rad_s=dwell_floor(proposal))
    old_floor = 0.15 * scan["predicted_rad_s"][0]
    assert scan["scanned_rad_s"][0] == pytest.approx(dwell_floor(proposal))
    low = scan["bands_rad_s"][0][0]
    assert low < old_floor
    slow = [v for v in np.geomspace(low, old_floor, 25)
            if any(a < v < b for a, b in scan["bands_scanned_rad_s"])]
    plateaus = [Motion(f"p{v:.3f}", 0.02 + max(0.3, 10 * twin.step_angle_rad / v),
                       hold_velocity_rad_s=float(v)) for v in slow]
    lag = [np.max(np.abs(r.commanded_angle - r.motor_angle)) / twin.step_angle_rad
           for r in run_motions(twin, [(None, m) for m in plateaus])]
    assert max(lag) > 2.0  # at least one of them comes within half a pole pitch of slipping

    check = verify_ppf(proposal, rig, system, natural_frequency_hz=f_n)
    assert check.verified, check.reason
    cfg = check.config
    runs = run_motions(twin, [(cfg, m) for m in motion_suite(cfg)])
    assert _pole_slips(twin, runs) == [False] * len(runs)
    move = runs[-1]
    assert move.motion.closed_loop
    # it ends at its set-point after braking through rest: within the dead zone's error
    # band dz / kp counts (12 counts a full step) plus the full step the rotor rests in
    band = (cfg.dead_zone / 5.0 / 12.0 + 1.0) * twin.step_angle_rad
    assert abs(move.setpoint_angle[-1] - move.motor_angle[-1]) < band

    # near the limits, by the same independent criterion: every whole alpha_rate up to
    # the configuration's, each on its own suite, and omega_max at the limits reported
    suite = motion_suite(cfg)
    held = []
    for a in range(1, int(cfg.alpha_rate) + 1):
        c = _with(cfg, alpha_rate=float(a))
        if not any(_pole_slips(twin, run_motions(twin, [(c, m) for m in motion_suite(c)]))):
            held.append(a)
    assert check.limits["alpha_rates_held"] == [float(a) for a in held]
    targets = check.limits["targets"]
    assert cfg.alpha_rate <= 1.5 * min(held) or targets["acceleration"]["why"]
    # every steeper ramp of the held set misses a margin, by the arrays: a failing divisor
    # within x1.25 of its acceleration, a lag within a full step of a pole slip (3 of
    # 4), or a slip at omega_max x1.05 or at the acceleration x1.25
    for a in (a for a in held if a < cfg.alpha_rate):
        steeper = _with(cfg, alpha_rate=float(a))
        own = motion_suite(steeper)
        lags = [np.max(np.abs(r.commanded_angle - r.motor_angle)) / twin.step_angle_rad
                for r in run_motions(twin, [(steeper, m) for m in own])]
        pushed = [_with(steeper, omega_max_rad_s=1.05 * cfg.omega_max_rad_s),
                  _with(steeper, alpha_rate=max(1.0, a / 1.25))]
        assert (any(a / 1.25 <= f < a for f in range(1, a) if f not in held)
                or max(lags) > 3.0
                or any(any(_pole_slips(twin, run_motions(twin, [(c, m) for m in own])))
                       for c in pushed)), a
    w_held, w_bad = check.limits["omega_max_held_rad_s"], check.limits["omega_max_rad_s"]
    assert not any(_pole_slips(twin, run_motions(
        twin, [(_with(cfg, omega_max_rad_s=w_held), m) for m in suite])))
    assert any(_pole_slips(twin, run_motions(
        twin, [(_with(cfg, omega_max_rad_s=w_bad), m) for m in suite])))
    assert cfg.omega_max_rad_s >= w_held / 1.10 or targets["omega_max"]["why"]


def test_the_alpha_rate_limit_is_searched_over_the_whole_held_set(tmp_path):
    """Holding is not monotone in alpha_rate: on this twin a ramp of 12 updates holds,
    6 slips, 3-5 hold again (the levels of each divisor are other velocities). The
    limits report the whole held set, equal to the one found independently (every whole
    divisor run, judged by the pole-slip criterion on the arrays), and the steepest ramp
    that holds is its smallest member, not the edge of the first failure met."""
    from vibelab.twin import ppf_limits

    rig = _varied_rig(tmp_path, rotor_inertia_kg_m2="7.2e-5", supply_voltage_v="36.0")
    twin = Twin.of(rig, "motor")
    cfg = PpfConfig(omega_max_rad_s=39.96, alpha_rate=12.0, dead_zone=35.0, system="motor",
                    avoid_bands_rad_s=((0.342, 8.147),))
    suite = motion_suite(cfg)
    held = [a for a in range(1, 13)
            if not any(_pole_slips(twin, run_motions(
                twin, [(_with(cfg, alpha_rate=float(a)), m) for m in suite])))]
    gaps = [a for a in range(min(held), 13) if a not in held]
    assert gaps, "the premise: a failing divisor between two that hold"
    lim = ppf_limits(cfg, twin, suite)
    assert lim["alpha_rates_held"] == [float(a) for a in held]
    assert lim["alpha_rates_failed"] == [float(a) for a in range(1, 13) if a not in held]
    assert lim["alpha_rate_held"] == min(held)  # below the gap
    assert lim["alpha_rate"] == max(gaps)  # the first failure going to steeper ramps


def test_low_speed_bands_refuses_a_floor_outside_the_scan():
    from vibelab.twin import low_speed_bands

    twin = Twin.of(REPO / "data" / "rig.toml", "motor")
    for bad in (0.0, -1.0, 1e3, "1"):
        with pytest.raises(ParameterError, match="floor_rad_s must be > 0"):
            low_speed_bands(twin, 200.0, floor_rad_s=bad)


def test_dwell_floor_is_the_dead_zone_edge_of_eq_3_13():
    from vibelab.twin import dwell_floor

    cfg = PpfConfig(omega_max_rad_s=40.0, dead_zone=35.0, k_ppf=0.725, system="motor")
    assert dwell_floor(cfg) == pytest.approx(0.725 * 40.0 * 35.0 / 32767.0)
    # without a dead zone the slowest level is one count of the 16-bit signal
    assert dwell_floor(_with(cfg, dead_zone=0.0)) == pytest.approx(0.725 * 40.0 / 32767.0)
