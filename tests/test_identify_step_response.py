"""Step metrics against closed forms of second-order responses, and python-control."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from vibelab.errors import ParameterError
from vibelab.identify.step_response import best_controller, controller_table, step_metrics

WN = 2 * math.pi  # 1 Hz natural frequency [rad/s]
FS = 500.0  # [Hz]
DT = 1 / FS
# 1 % of the sample period: the bar for the times. Linear interpolation of a
# crossing errs by ~ dt^2 |z''| / (8 |z'|) <= 5e-6 s here, the 3-point parabola on the
# peak by less; so the bar leaves an order of magnitude.
TOL_T = 0.01 * DT


def unit_step(zeta, t):
    """Closed-form unit step response of w^2 / (s^2 + 2 zeta w s + w^2), zero initial state."""
    t = np.asarray(t, dtype=float)
    w = WN
    if zeta < 1:
        wd = w * math.sqrt(1 - zeta**2)
        return 1 - np.exp(-zeta * w * t) * (np.cos(wd * t)
                                            + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    if zeta == 1:
        return 1 - (1 + w * t) * np.exp(-w * t)
    r = math.sqrt(zeta**2 - 1)
    s1, s2 = -w * (zeta - r), -w * (zeta + r)
    return 1 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2)


def make_case(zeta, y0, y1, t_sat=0.0, t_end=12.0):
    """A move y0 -> y1: an optional saturated cruise (ramp at 60 % of the move per second)
    for ``t_sat`` s, then the second-order step of what is left. Returns f(t), d_sat."""
    move = y1 - y0
    v = 0.6 * move
    d = v * t_sat

    def f(t):
        t = np.asarray(t, dtype=float)
        ramp = y0 + v * np.minimum(t, t_sat)
        return np.where(t < t_sat, ramp, y0 + d + (move - d) * unit_step(zeta, t - t_sat))

    return f, d


def truth_of(f, y0, y1, t_sat, zeta, band=0.02):
    """Reference metrics from the closed form: peak analytically, crossings by brentq."""
    move = y1 - y0

    def z(t):
        return float((f(t) - y0) / move)

    grid = np.linspace(0, 12, 240001)  # 50 us grid to bracket the roots
    zg = (f(grid) - y0) / move

    def first(level):
        i = int(np.flatnonzero(zg >= level)[0])
        return brentq(lambda s: z(s) - level, grid[i - 1], grid[i], xtol=1e-13)

    rise = first(0.9) - first(0.1)
    if zeta < 1:
        tp = t_sat + math.pi / (WN * math.sqrt(1 - zeta**2))
        os_rem = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))  # of the remaining move
        d = 0.6 * move * t_sat
        os = 100 * os_rem * (move - d) / move
        os_corr = 100 * os_rem
    else:
        tp, os, os_corr = None, 0.0, 0.0
    out = np.flatnonzero(np.abs(zg - 1) > band)
    i = int(out[-1])
    edge = band if zg[i] > 1 else -band
    ts = brentq(lambda s: z(s) - 1 - edge, grid[i], grid[i + 1], xtol=1e-13)
    return {"rise": rise, "tp": tp, "os": os, "os_corr": os_corr, "ts": ts}


CASES = [(zeta, y0, y1, t_sat) for zeta in (0.1, 0.4, 0.7, 1.0, 1.2)
         for (y0, y1) in ((1.0, 3.0), (0.0, -2.0)) for t_sat in (0.0, 0.25)]


@pytest.mark.parametrize("zeta, y0, y1, t_sat", CASES)
def test_metrics_match_the_closed_form(zeta, y0, y1, t_sat):
    f, _ = make_case(zeta, y0, y1, t_sat)
    t = np.arange(0, 12, DT)
    y = f(t)
    sat = t < t_sat if t_sat > 0 else None
    m = step_metrics(t, y, final_value=y1, saturated=sat)
    ref = truth_of(f, y0, y1, t_sat, zeta)
    assert m.rise_time_s == pytest.approx(ref["rise"], abs=TOL_T)
    assert m.settling_time_s == pytest.approx(ref["ts"], abs=TOL_T)
    if ref["tp"] is None:
        assert m.peak_time_s is None and m.overshoot_percent == 0.0
    else:
        assert m.peak_time_s == pytest.approx(ref["tp"], abs=TOL_T)
        # the parabola's peak value errs by ~(w dt)^4 relative: 1e-4 points is ample
        assert m.overshoot_percent == pytest.approx(ref["os"], abs=1e-4)
    if t_sat > 0:
        assert m.overshoot_saturation_corrected_percent == pytest.approx(ref["os_corr"],
                                                                         abs=1e-4)
        # the cruise made d of the move: plain OS is smaller by (M - d) / M
        assert m.saturated_displacement == pytest.approx(0.6 * (y1 - y0) * t_sat, rel=1e-2)
    else:
        assert m.overshoot_saturation_corrected_percent is None
    assert m.stable is True and m.stability == "stable"
    assert m.initial_value == y0 and m.steady_state == y1


def test_step_time_and_estimated_final_value():
    # flat at 1 until 0.3 s, then the zeta = 0.4 move to 3; final value from the data
    t = np.arange(0, 12, DT)
    y = np.where(t < 0.3, 1.0, 1 + 2 * unit_step(0.4, t - 0.3))
    m = step_metrics(t, y, step_time_s=0.3)
    assert m.steady_state == pytest.approx(3.0, abs=1e-9)  # settled to < 1e-9 by 10.8 s
    assert m.peak_time_s == pytest.approx(math.pi / (WN * math.sqrt(0.84)), abs=TOL_T)
    assert m.overshoot_percent == pytest.approx(100 * math.exp(-0.4 * math.pi / math.sqrt(0.84)),
                                                abs=1e-4)


def test_python_control_agrees_where_it_is_right_and_not_from_one_to_three():
    control = pytest.importorskip("control")
    t = np.arange(0, 12, DT)
    y = unit_step(0.4, t)
    info = control.step_info(y, t)
    m = step_metrics(t, y)
    # python-control takes the first sample past each level, no interpolation: one
    # sample period is its resolution
    assert m.rise_time_s == pytest.approx(info["RiseTime"], abs=DT)
    assert m.peak_time_s == pytest.approx(info["PeakTime"], abs=DT)
    assert m.settling_time_s == pytest.approx(info["SettlingTime"], abs=DT)
    assert m.overshoot_percent == pytest.approx(info["Overshoot"], abs=1e-3)
    # the same response moved to start at 1 and end at 3
    info13 = control.step_info(1 + 2 * y, t)
    m13 = step_metrics(t, 1 + 2 * y)
    truth = 100 * math.exp(-0.4 * math.pi / math.sqrt(1 - 0.16))  # 25.38 %
    assert truth == pytest.approx(25.4, abs=0.05)
    assert m13.overshoot_percent == pytest.approx(truth, abs=1e-3)
    # control divides the overshoot by the final value 3, not by the move 2:
    # 25.4 x 2 / 3 = 16.9 %, the value its issue tracker reports
    assert info13["Overshoot"] == pytest.approx(truth * 2 / 3, abs=1e-2)
    assert info13["Overshoot"] == pytest.approx(16.9, abs=0.05)


def test_stability_verdicts():
    t = np.arange(0, 6, DT)
    base = 2 * unit_step(0.7, t)
    cyc = base + 0.3 * np.sin(2 * math.pi * 3 * t)
    assert step_metrics(t, cyc, final_value=2.0).stability == "limit cycle"
    grow = 2 + 0.01 * np.exp(1.5 * t) * np.sin(2 * math.pi * 2 * t)
    grow[0] = 0.0
    assert step_metrics(t, grow, final_value=2.0).stability == "divergent"
    assert step_metrics(t, base, stalled=True).stable is False
    slow = 2 * (1 - np.exp(-t / 5))
    m = step_metrics(t, slow, final_value=2.0)
    assert m.stability == "not settled" and m.stable is None and m.settling_time_s is None


@pytest.mark.parametrize("kw, match", [
    ({"settling_band": 0.0}, "settling_band"),
    ({"rise_limits": (0.9, 0.1)}, "rise_limits"),
    ({"final_fraction": 0.7}, "final_fraction"),
    ({"step_time_s": 100.0}, "fewer than 5 samples"),
    ({"saturated": [True]}, "one flag per sample"),
])
def test_bad_arguments(kw, match):
    t = np.arange(100) / 100
    with pytest.raises(ParameterError, match=match):
        step_metrics(t, unit_step(0.5, t), **kw)


def test_bad_data():
    t = np.arange(100) / 100
    with pytest.raises(ParameterError, match="no move"):
        step_metrics(t, np.ones(100))
    with pytest.raises(ParameterError, match="NaN"):
        step_metrics(t, np.full(100, np.nan))
    with pytest.raises(ParameterError, match="one length"):
        step_metrics(t, np.ones(99))
    with pytest.raises(ParameterError, match="at least 5"):
        step_metrics(t[:3], t[:3])


def _sr(kp, kd, ts, os, stable, kind="p"):
    return {"experiment": "step_response", "file": f"{kind}{kp}_{kd}",
            "result": {"controller": kind, "kp": kp, "kd": kd, "feedback_rate_hz": 50.0,
                       "peak_time_s": None, "settling_time_s": ts, "overshoot_percent": os,
                       "overshoot_saturation_corrected_percent": os, "stable": stable}}


def test_controller_table_and_best_gains():
    runs = [_sr(7, 0, 1.095, 0.0, True), _sr(10, 0, 1.059, 0.0, False),
            _sr(5, 0, 1.122, 0.0, True), _sr(4, 1, 1.19, 0.0, True, "pd"),
            _sr(12, 0, 0.9, 12.0, True), {"experiment": "max_velocity", "result": {}}]
    df = controller_table(runs)
    assert list(df["kp"]) == [5, 7, 10, 12, 4]
    best = best_controller(runs)
    # thesis Table 5-6: kp = 10 the fastest but unstable; kp = 12 here overshoots
    assert best["kp"] == 7 and "shortest settling" in best["criterion"]
    assert best_controller(runs, max_overshoot_percent=20)["kp"] == 12
    assert best_controller([]) is None
    with pytest.raises(ParameterError, match="max_overshoot_percent"):
        best_controller(runs, max_overshoot_percent=-1)


# --- verdicts on re-simulated closed-loop runs, judged against the true rotor angle ----

RIG = __import__("pathlib").Path(__file__).resolve().parent.parent / "data" / "rig.toml"
#: the thesis's procedure on the thesis rig: full scale at the practical maximum, alpha 25,
#: the firmware's dead zone 500, no avoid band (what the campaign ran before)
THESIS_PPF = {"motor": {"omega_max_rad_s": 35.26, "alpha_rate": 25.0, "dead_zone": 500.0},
              "drive": {"omega_max_rad_s": 26.33, "alpha_rate": 25.0, "dead_zone": 500.0}}
#: the PPF `vibelab identify` verifies on the same rig's twin (omega_max, alpha_rate, the
#: low-speed and sweep bands); the dead zone is the chatter dead zone of the run's kp
TUNED_PPF = {"motor": {"omega_max_rad_s": 33.85, "alpha_rate": 4.0,
                       "avoid_bands_rad_s": ((3.01, 7.80),)},
             "drive": {"omega_max_rad_s": 26.33, "alpha_rate": 10.0,
                       "avoid_bands_rad_s": ((0.49, 4.74), (6.87, 11.24), (19.39, 21.52),
                                             (21.96, 24.51))}}
CASES = [("motor", "thesis", 5.0), ("motor", "tuned", 10.0), ("motor", "tuned", 5.0),
         ("drive", "thesis", 5.0), ("drive", "tuned", 10.0), ("drive", "tuned", 5.0)]


def _true_outcome(run, setpoint_rad):
    """What the true rotor angle did, independent of the verdict code: the largest lag
    behind the commanded steps [full steps], the final error [full steps] and the
    settling time of the true angle (last exit from the 2 % band of its own final value,
    the median of the last 10 % of the record) [s]."""
    t = np.asarray(run.truth["t"])
    th = np.asarray(run.truth["motor_angle"])
    cmd = run.pulses.steps_at(t) * run.pulses.alpha
    a = run.step_angle_rad
    lag = float(np.max(np.abs(cmd - th)) / a)
    yss = float(np.median(th[-max(3, th.size // 10):]))
    out = np.flatnonzero(np.abs(th - yss) > 0.02 * abs(yss - th[0]))
    settle = float(t[out[-1] + 1]) if out.size and out[-1] + 1 < t.size else None
    return lag, float((setpoint_rad - th[-1]) / a), settle


@pytest.fixture(scope="module")
def resimulated(tmp_path_factory):
    from vibelab.drive import experiments as ex
    from vibelab.identify import analyse_file
    from vibelab.identify.ppf import chatter_dead_zone

    root = tmp_path_factory.mktemp("sr")
    rows = []
    for i, (system, which, kp) in enumerate(CASES):
        ppf = dict(THESIS_PPF[system] if which == "thesis" else TUNED_PPF[system])
        if which == "tuned":
            ppf["dead_zone"] = chatter_dead_zone(kp)["counts"]
        params = {"controller": "p", "kp": kp, "duration_s": 2.0, **ppf}
        # the command channels recorded: the verdict reads the commanded steps as the
        # firmware issued them (no rebuild from the parameters)
        run = ex.run_experiment("step_response", RIG, system, params,
                                ex.SimOptions(with_command=True), seed=100 + i)
        path = run.write(root / f"sr_{i}.tdms")
        res = analyse_file(path, rig=RIG).result
        last = run.pulses.steps_at(np.array([1.8, 2.0]))
        rows.append({"case": (system, which, kp), "truth": _true_outcome(run, 20.0),
                     "issued_steps": float(last[1] - last[0]),
                     "stall_time": run.stall_time, "result": res,
                     "dict": {"experiment": "step_response", "file": path.name,
                              "result": res}})
    return rows


def test_a_slipped_step_response_is_a_stall_and_a_held_one_stable_with_its_settling_time(
        resimulated):
    """A rotor that fell a pole pitch (4 full steps) behind its commanded steps is a
    stall; one that stayed within it and ended within a full step of the set-point is
    stable, with the settling time of its true angle; one that held but is still more
    than a step short when the record ends is not stable (it has not settled)."""
    seen = set()
    for row in resimulated:
        lag, final, settle = row["truth"]
        res = row["result"]
        if lag >= 4.0:  # slipped (the simulator's pole slip agrees)
            assert row["stall_time"] is not None, row["case"]
            assert res["stability"] == "stall" and res["stable"] is False, row["case"]
            seen.add("slipped")
        elif abs(final) <= 1.0:
            assert res["stability"] == "stable" and res["stable"] is True, row["case"]
            # 20 ms: the encoder's 1-count quantisation (2.6 mrad) over the approach's
            # ~0.3 rad/s near the 0.4 rad band edge moves the crossing ~10 ms, and the
            # DAQ samples every 1 ms
            assert res["settling_time_s"] == pytest.approx(settle, abs=0.02), row["case"]
            assert abs(res["steady_state_error_steps"] - final) <= 1.0, row["case"]
            seen.add("held")
        else:  # in step, still short: neither stable nor a settled position
            assert res["stable"] is not True, row["case"]
            assert res["steady_state_error_steps"] > 1.0, row["case"]
            # the firmware still issued steps toward the set-point over the last tenth
            # of the record (its pulse train): the record ended before the loop did
            assert row["issued_steps"] > 0, row["case"]
            assert res["stability"] == "not settled", row["case"]
            assert res["settling_time_s"] is None, row["case"]
            seen.add("short")
    # the thesis's procedure slips on both systems, the tuned PPF at kp 10 holds on both:
    # the cases cover every verdict (a test whose cases all agreed trivially could not fail)
    assert seen == {"slipped", "held", "short"}
    assert [r["case"] for r in resimulated if r["truth"][0] >= 4.0] == [
        ("motor", "thesis", 5.0), ("drive", "thesis", 5.0)]


def test_best_controller_is_a_run_that_held(resimulated):
    for system in ("motor", "drive"):
        rows = [r for r in resimulated if r["case"][0] == system]
        best = best_controller([r["dict"] for r in rows])
        assert best is not None, system
        chosen = next(r for r in rows if r["dict"]["file"] == best["file"])
        lag, final, _ = chosen["truth"]
        assert lag < 4.0 and abs(final) <= 1.0, (system, chosen["case"])
        # the slipped run is never a candidate, whatever its settling time
        slipped = [r["dict"] for r in rows if r["truth"][0] >= 4.0]
        assert best_controller(slipped) is None


def test_an_encoder_only_step_response_is_judged_with_the_bands_it_ran_with(tmp_path):
    """A bench records no command: identification rebuilds the closed loop's steps from
    the run's parameters, and the PPF's avoid bands (``ppf_avoid_bands_rad_s``) are part
    of them. Rebuilt without them, a run that held looks like a slip (every run of a
    campaign with bands was a 'stall'); the verdict must be the one the recorded command
    gives, and the true rotor held."""
    from vibelab.drive import experiments as ex
    from vibelab.identify import analyse_file

    params = {"controller": "p", "kp": 10.0, "duration_s": 2.0, "dead_zone": 70.0,
              **TUNED_PPF["motor"]}
    run = ex.run_experiment("step_response", RIG, "motor", params, seed=7)
    assert run.params["ppf_avoid_bands_rad_s"] == [3.01, 7.80]
    lag, final, settle = _true_outcome(run, 20.0)
    assert lag < 4.0 and abs(final) <= 1.0  # held: the truth
    path = run.write(tmp_path / "sr.tdms")  # the bands as the TDMS property's JSON text
    res = analyse_file(path, rig=RIG).result
    assert res["stability"] == "stable", res.get("stall_reason")
    assert res["settling_time_s"] == pytest.approx(settle, abs=0.02)
    # the runs.toml form (numbers) gives the same verdict
    same = analyse_file(path, rig=RIG, params={"ppf_avoid_bands_rad_s": [3.01, 7.80]})
    assert same.result["stability"] == "stable"
    with pytest.raises(ParameterError, match="ppf_avoid_bands_rad_s is not a list of"):
        analyse_file(path, rig=RIG, params={"ppf_avoid_bands_rad_s": [3.01, 7.80, 9.0]})
