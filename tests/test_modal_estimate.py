"""Tests of vibelab.modal.estimate on synthetic scenarios with known modes and resonances."""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pytest
from modal_scenarios import MODES, RUNUP_RESONANCES, multimode_response, runup, runup_recording

from vibelab.errors import ChannelError, ParameterError
from vibelab.io.manifests import THESIS_RIG_TOML, parse_rig, thesis_rig
from vibelab.io.output import save_figure
from vibelab.modal import estimate as es
from vibelab.modal import predict as th
from vibelab.recording import Recording

matplotlib.use("Agg")

FS = 1000.0


def _match(est, f_true):
    """The estimated mode nearest to f_true."""
    return min(est.modes, key=lambda m: abs(m.frequency_hz - f_true))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_psd_modes_recovered(seed):
    _, y = multimode_response(seed)
    est = es.estimate_modes(y, FS)
    assert len(est) == len(MODES)
    for f, zeta, _ in MODES:
        m = _match(est, f)
        # required: frequency within 0.5 %, damping within 15 %. A 120 s record with the
        # default n/8 segments (0.12 Hz, ~15 averages) gives ~0.2 % and ~10 % scatter.
        assert m.frequency_hz == pytest.approx(f, rel=5e-3)
        assert m.damping_ratio == pytest.approx(zeta, rel=0.15)


def test_frf_modes_recovered_with_output_noise():
    force, y = multimode_response(3, noise=0.05)
    est = es.estimate_modes(y, FS, excitation=force, channel="accel", unit="m")
    assert est.parameters["source"] == "frf"
    assert est.spectrum.kind == "frf"
    for f, zeta, gain in MODES:
        m = _match(est, f)
        assert m.frequency_hz == pytest.approx(f, rel=5e-3)
        assert m.damping_ratio == pytest.approx(zeta, rel=0.15)
        # FRF peak of a mode with static gain g is about g / (2 zeta) (neighbours add a
        # few %); 20 % covers them and the H1 noise bias
        assert m.amplitude == pytest.approx(gain / (2 * zeta), rel=0.2)


def test_fit_beats_plain_half_power():
    # the plain half-power points of a noisy Welch PSD bias zeta low; the fit does not
    errs_fit, errs_hp = [], []
    for seed in range(3):
        _, y = multimode_response(seed)
        fit = es.estimate_modes(y, FS)
        hp = es.estimate_modes(y, FS, fit=False)
        for f, zeta, _ in MODES:
            errs_fit.append(abs(_match(fit, f).damping_ratio / zeta - 1))
            z = _match(hp, f).damping_ratio
            errs_hp.append(1.0 if z is None else abs(z / zeta - 1))
    assert np.mean(errs_fit) < np.mean(errs_hp)


def test_modal_estimate_frame_and_plot():
    _, y = multimode_response(0, duration=60.0)
    est = es.estimate_modes(y, FS, n_modes=2, channel="accel_bearing_y", unit="m/s^2")
    assert len(est) == 2
    df = est.to_frame()
    assert list(df.columns) == ["frequency_hz", "damping_ratio", "amplitude", "kind",
                                "channel", "frequency_std_hz", "damping_std",
                                "damping_ratio_logdec", "method", "note"]
    np.testing.assert_allclose(df["frequency_hz"], est.frequencies_hz)
    assert est.plot().get_xlabel() == "frequency [Hz]"
    assert np.all(np.isfinite(est.damping_ratios))


# --------------------------------------------------------------------------- run-up
@pytest.fixture(scope="module")
def runup_result():
    _, acc, angle, _ = runup(0)
    return es.runup_resonances(acc, angle, 2000.0, es.ResonanceCriteria(orders=(1, 2)))


def test_runup_resonant_velocities_and_bands(runup_result):
    r = runup_result
    truth = sorted(2 * math.pi * f / k for f, _, k, _ in RUNUP_RESONANCES)
    assert len(r.resonances) == len(truth)
    for v_true, res, band in zip(truth, r.resonances, r.avoid_bands_rad_s, strict=True):
        # required: within 3 %. The run-up (4.7 rad/s^2) delays the response peak past
        # the resonance by ~1 %, block averaging adds < 0.5 %.
        assert res.velocity_rad_s == pytest.approx(v_true, rel=0.03)
        assert band[0] < v_true < band[1]
        assert band[0] <= res.velocity_rad_s <= band[1]
        assert res.excess_db > r.threshold_db
    # the dominant tracked order tells the excitation: 2x for the 45 Hz mode, 1x for 35 Hz
    assert [res.order for res in r.resonances] == [2.0, 1.0]
    assert r.resonances[1].frequency_hz == pytest.approx(35.0, rel=0.03)


def test_runup_level_outside_bands_is_below_threshold(runup_result):
    r = runup_result
    inside = np.zeros(r.speed_rad_s.size, bool)
    for lo, hi in r.avoid_bands_rad_s:
        inside |= (r.speed_rad_s >= lo) & (r.speed_rad_s <= hi)
    assert np.all(r.excess_db[~inside] <= r.threshold_db)
    assert np.all(np.diff(r.speed_rad_s) >= 0)
    df = r.to_frame()
    assert {"speed_rad_s", "level", "baseline", "excess_db", "order_1", "order_2"} <= set(df)
    assert r.plot().get_xlabel() == "shaft speed [rad/s]"


def test_higher_threshold_gives_narrower_bands(runup_result):
    _, acc, angle, _ = runup(0)
    strict = es.runup_resonances(acc, angle, 2000.0,
                                 es.ResonanceCriteria(orders=(1, 2), threshold_db=12.0))
    assert len(strict.resonances) <= len(runup_result.resonances)
    wide = runup_result.avoid_bands_rad_s
    for lo, hi in strict.avoid_bands_rad_s:
        assert any(a <= lo and hi <= b for a, b in wide)


def test_runup_classified_against_thesis_rig():
    rig = thesis_rig()
    pred = th.drive_modes(rig)
    f_lat = pred.lateral_frequencies_hz[0]  # 36.95 Hz, 232 rad/s whirl speed
    _, acc, angle, _ = runup(1, resonances=((f_lat, 0.01, 1, 2e-5), (45.0, 0.015, 2, 2e-5)))
    r = es.runup_resonances(acc, angle, 2000.0, predicted=pred)
    kinds = {round(x.velocity_rad_s): x.kind for x in r.resonances}
    assert sorted(kinds.values()) == ["lateral_critical_speed", "structural"]
    lat = next(x for x in r.resonances if x.kind == "lateral_critical_speed")
    assert lat.velocity_rad_s == pytest.approx(pred.critical_speeds_rad_s[0], rel=0.03)


def test_classify_frequency_cases():
    pred = th.drive_modes(thesis_rig())
    # 3 % below the rotor mode (113 Hz with the detent); 5 % above would land within
    # 1 % of the screw's second bending mode (119.7 Hz), and the closest match wins.
    assert es.classify_frequency(pred.motor_natural_frequency_hz * 0.97, pred) == \
        "motor_resonance"
    assert es.classify_frequency(pred.lateral_frequencies_hz[1], pred) == "lateral"
    assert es.classify_frequency(float(np.median(pred.axial_frequencies_hz)), pred) in (
        "axial", "torsional")  # the two ranges overlap on this rig
    assert es.classify_frequency(3.0, pred) == "structural"
    assert es.classify_frequency(100.0, None) == "unclassified"
    v = pred.motor_resonant_velocities_rad_s[0]
    assert es.classify_velocity(v, None, pred) == "motor_resonance"
    assert es.classify_velocity(1000.0, None, None) == "unclassified"
    assert es.classify_velocity(3.0, 2.0, pred) == "structural"


# --------------------------------------------------------------------------- recordings
def test_analyse_run_with_encoder():
    rec = runup_recording(0)
    res = es.analyse_run(rec, thesis_rig(), es.ResonanceCriteria(threshold_db=6.0))
    doc = res.to_dict()
    assert list(doc) == ["modes", "resonant_velocities_rad_s", "avoid_bands_rad_s", "tones",
                         "refused", "resonances", "edge_maxima"]
    assert res.note is None
    truth = sorted(2 * math.pi * f / k for f, _, k, _ in RUNUP_RESONANCES)
    np.testing.assert_allclose(doc["resonant_velocities_rad_s"], truth, rtol=0.03)
    for (lo, hi), v in zip(doc["avoid_bands_rad_s"], truth, strict=True):
        assert lo < v < hi
    assert all({"frequency_hz", "damping_ratio", "kind", "channel"} <= set(m)
               for m in doc["modes"])
    assert [r["velocity_rad_s"] for r in doc["resonances"]] == doc["resonant_velocities_rad_s"]
    # a point of the continuous run-up spans 0.5 % of its speed (the default rel_resolution)
    for r in doc["resonances"]:
        assert 0 < r["speed_resolution_rad_s"] <= 0.01 * r["velocity_rad_s"]
    assert all(m["kind"] in es.KINDS for m in doc["modes"])


@pytest.mark.parametrize("bad", [0.0, -5.0, float("nan"), "6"])
def test_analyse_run_refuses_a_bad_threshold(bad):
    # Even without an encoder (where the run-up step, which would check it, never runs).
    rec = runup_recording(0, with_encoder=False, duration=2.0)
    with pytest.raises(ParameterError, match="threshold_db must be (> 0|a number)"):
        es.analyse_run(rec, es.ResonanceCriteria(threshold_db=bad))


def test_analyse_run_without_encoder_says_why():
    rec = runup_recording(0, with_encoder=False, duration=20.0)
    res = es.analyse_run(rec)
    doc = res.to_dict()
    assert doc["resonant_velocities_rad_s"] == [] and doc["avoid_bands_rad_s"] == []
    assert "no encoder channel" in res.note
    assert res.runup is None


def test_analyse_run_modes_from_frf_and_plot(tmp_path):
    force, y = multimode_response(0, duration=60.0)
    rec = Recording(np.column_stack([y, force]), FS, ["accel_carriage_x", "motor_torque"],
                    ["m/s^2", "N m"])
    res = es.analyse_run(rec, input_channel="motor_torque")
    assert len(res.modes) == 3
    for (f, _, _), m in zip(MODES, res.modes, strict=True):
        assert m.frequency_hz == pytest.approx(f, rel=5e-3)
        assert m.kind == "unclassified"
    out = tmp_path / "modes.png"
    save_figure(res.figure(), out)  # the figure is the caller's to save
    assert out.stat().st_size > 1000 and not list(tmp_path.glob("*.tmp-*"))
    assert len(res.to_frame()) == 3


def test_short_run_notes_why_no_velocities():
    # 0.01 -> 0.02 rad/s for 1 s: 3 encoder counts, under the 20 a speed needs
    t, acc, angle, _ = runup(0, duration=1.0, w0=0.01, w1=0.02)
    rec = Recording(np.column_stack([acc, angle]), 2000.0, ["accel_bearing_y", "motor_angle"],
                    ["m/s^2", "rad"])
    res = es.analyse_run(rec)
    assert res.runup is None and "no run-up analysis on motor_angle" in res.note


def test_modes_vs_position_overlay():
    rig = thesis_rig()
    x = np.array([0.3, 0.6, 0.9])
    pred = th.drive_modes(rig, nut_positions_m=x)
    # "measured" modes: the predicted axial frequencies, 2 % off
    measured = [[es.Mode(f * 1.02, 0.02, 1.0)] for f in pred.axial_frequencies_hz]
    mv = es.modes_vs_position(x, measured, pred)
    df = mv.to_frame()
    assert len(df) == 3
    assert set(df["kind"]) <= {"axial", "torsional"}
    ax = mv.plot()
    assert ax.get_xlabel() == "nut position [m]"
    assert len(es.modes_vs_position(x, measured).to_frame()) == 3


# --------------------------------------------------------------------------- errors
def test_errors():
    _, acc, angle, _ = runup(0, duration=10.0)
    with pytest.raises(ParameterError, match="threshold_db must be > 0"):
        es.ResonanceCriteria(threshold_db=0.0)
    with pytest.raises(ParameterError, match="baseline_fraction must be in"):
        es.ResonanceCriteria(baseline_fraction=2.0)
    with pytest.raises(ParameterError, match="baseline_percentile must be within"):
        es.ResonanceCriteria(baseline_percentile=120.0)
    with pytest.raises(ParameterError, match="baseline_level must be > 0"):
        es.ResonanceCriteria(baseline_level=-1.0)
    with pytest.raises(ParameterError, match="at least 5 are needed"):
        es.runup_resonances(acc[:1200], angle[:1200], 2000.0,
                            blocks=es.RunupBlocks(revs_per_block=1, overlap=0.0, method="order blocks"))
    with pytest.raises(ParameterError, match="method must be 'speed blocks' or"):
        es.RunupBlocks(method="fft")
    with pytest.raises(ParameterError, match="rel_resolution must be > 0"):
        es.RunupBlocks(rel_resolution=0.0)
    with pytest.raises(ParameterError, match="overlap must be in"):
        es.RunupBlocks(overlap=1.0)
    with pytest.raises(ParameterError, match="no block reaches the lowest resolvable speed"):
        es.runup_resonances(acc, np.floor(np.arange(acc.size) * 1e-5 / 2.6e-3) * 2.6e-3,
                            2000.0)
    rec = Recording(np.column_stack([acc, angle]), 2000.0, ["accel_bearing_y", "screw_angle"],
                    ["m/s^2", "rad"])
    with pytest.raises(ChannelError, match="no channel \\['accel_x'\\]"):
        es.analyse_run(rec, accel_channels="accel_x")
    with pytest.raises(ChannelError, match="no accelerometer channel"):
        es.analyse_run(rec.select("screw_angle"))
    with pytest.raises(ChannelError, match="no input channel 'force'"):
        es.analyse_run(rec, input_channel="force")
    with pytest.raises(ChannelError, match="no channel 'motor_angle'"):
        es.analyse_run(rec, angle_channel="motor_angle")
    with pytest.raises(ParameterError, match="2 positions for 1 estimates"):
        es.modes_vs_position([0.1, 0.2], [[]])


def test_rig_without_screw_classifies_nothing():
    rig = parse_rig(THESIS_RIG_TOML.split("[screw]")[0])
    rec = runup_recording(0, duration=20.0, w1=120.0)
    res = es.analyse_run(rec, rig)
    assert res.predicted is None
    assert all(m.kind == "unclassified" for m in res.modes)


def test_stepped_sweep_plateaus_become_points():
    from modal_scenarios import stepped_sweep

    acc, angle, _ = stepped_sweep(0)
    r = es.runup_resonances(acc, angle, 2000.0, es.ResonanceCriteria(orders=(1,)))
    # 21 plateaus (180..260 every 4 rad/s), each one point; the blocks that straddle a
    # ramp (about 2 per ramp) add points in between
    levels = np.arange(180.0, 262.0, 4.0)
    assert all(np.min(np.abs(r.speed_rad_s / v - 1)) < 1e-3 for v in levels)
    assert r.speed_rad_s.size < 4 * levels.size
    assert len(r.resonances) == 1
    v_true = 2 * math.pi * 35.0
    # plateaus 4 rad/s apart (1.8 %) around a mode 2 zeta = 4 % wide: the parabola
    # through the three plateaus round the maximum is well within the 3 %
    assert r.resonances[0].velocity_rad_s == pytest.approx(v_true, rel=0.03)
    lo, hi = r.avoid_bands_rad_s[0]
    assert lo < v_true < hi


def test_fixed_baseline_level():
    _, acc, angle, _ = runup(0)
    r = es.runup_resonances(acc, angle, 2000.0, es.ResonanceCriteria(baseline_level=1e9))
    assert r.resonances == () and r.avoid_bands_rad_s.shape == (0, 2)
    np.testing.assert_allclose(r.baseline, 1e9)
    # a low fixed baseline puts the whole run above it: one band over every speed
    low = es.runup_resonances(acc, angle, 2000.0, es.ResonanceCriteria(baseline_level=1e-6))
    assert low.avoid_bands_rad_s.shape == (1, 2)
    assert low.avoid_bands_rad_s[0, 0] == low.speed_rad_s[0]


def test_order_peaks_find_a_whirl_the_level_misses():
    # a weak 1x resonance under strong broadband noise: the overall level stays within
    # the threshold, the 1x order stands 16 dB over its baseline
    _, acc, angle, _ = runup(0, resonances=((35.0, 0.01, 1, 1e-6),), noise=1.0)
    plain = es.runup_resonances(acc, angle, 2000.0, es.ResonanceCriteria(orders=(1, 2)))
    assert plain.resonances == ()
    r = es.runup_resonances(acc, angle, 2000.0, es.ResonanceCriteria(orders=(1, 2), order_peaks=True))
    v_true = 2 * math.pi * 35.0
    hit = [x for x in r.resonances if abs(x.velocity_rad_s / v_true - 1) < 0.03]
    assert len(hit) == 1 and hit[0].source == "order 1" and hit[0].order == 1.0
    assert any(lo < v_true < hi for lo, hi in r.avoid_bands_rad_s)


def test_plateaus_of_a_command():
    fs = 100.0
    cmd = np.concatenate([np.zeros(50), np.full(100, 2.0), np.linspace(2, 4, 10),
                          np.full(15, 4.0), np.full(100, 6.0)])
    segs = es.plateaus(cmd, fs, min_dwell_s=0.2, settle_fraction=0.2)
    # the zero hold and the 0.15 s hold at 4 rad/s are left out; 20 % settling dropped;
    # the ramp's first sample still equals 2.0, so the first hold is 101 samples
    assert [(s.start, s.stop) for s in segs] == [(70, 151), (195, 275)]
    with pytest.raises(ParameterError, match="settle_fraction must be in"):
        es.plateaus(cmd, fs, settle_fraction=1.0)
    with pytest.raises(ParameterError, match="1-D array of at least 2"):
        es.plateaus([1.0], fs)


def test_sweep_resonances_on_stepped_sweep():
    from modal_scenarios import SWEEP_LEVELS, stepped_sweep

    acc, angle, cmd = stepped_sweep(2)
    r = es.sweep_resonances(acc, angle, cmd, 2000.0, es.ResonanceCriteria(orders=(1,)))
    assert r.parameters["method"] == "plateaus"
    assert r.speed_rad_s.size == SWEEP_LEVELS.size  # one point per plateau, ramps left out
    np.testing.assert_allclose(r.speed_rad_s, SWEEP_LEVELS, rtol=2e-3)
    v_true = 2 * math.pi * 35.0
    hits = [x for x in r.resonances if abs(x.velocity_rad_s / v_true - 1) < 0.03]
    assert len(hits) == 1
    assert any(lo < v_true < hi for lo, hi in r.avoid_bands_rad_s)
    # 1x dominates at the whirl, and its amplitude there is the largest of the sweep
    assert hits[0].order == 1.0
    with pytest.raises(ParameterError, match="only 0 plateaus"):
        es.sweep_resonances(acc, angle, np.linspace(0, 1, acc.size), 2000.0)
    with pytest.raises(ParameterError, match="same length"):
        es.sweep_resonances(acc, angle[:-1], cmd, 2000.0)
    with pytest.raises(ParameterError, match="threshold_db must be > 0"):
        es.sweep_resonances(acc, angle, cmd, 2000.0, es.ResonanceCriteria(threshold_db=-1))


def test_analyse_run_uses_plateaus_when_the_command_steps():
    from modal_scenarios import stepped_sweep_recording

    res = es.analyse_run(stepped_sweep_recording(0))
    assert res.runup.parameters["method"] == "plateaus"
    v = res.to_dict()["resonant_velocities_rad_s"]
    assert any(abs(x / (2 * math.pi * 35.0) - 1) < 0.03 for x in v)


def test_tones_are_not_modes():
    # a pure sine on top of the modes (an excitation line) is set apart as a tone
    _, y = multimode_response(0)
    t = np.arange(y.size) / FS
    est = es.estimate_modes(y + 0.5 * np.sin(2 * np.pi * 180.0 * t), FS)
    assert len(est) == len(MODES)
    assert all(abs(m.frequency_hz - 180.0) > 1 for m in est.modes)
    assert [round(m.frequency_hz, 1) for m in est.tones] == [180.0]
    assert est.tones[0].kind == "tone" and est.tones[0].damping_ratio is None


def test_simulated_vibration_sweep_resonance_at_structure_mode():
    # End to end on the simulator: its bearing block is a 300 Hz mode that
    # the full-step rate meets at omega = 2 pi f_s / steps_per_rev (9.42 rad/s). The
    # screw's whirl cannot be the check on this rig: on the thesis bench it is at
    # 232 rad/s, beyond the stepper (the whirl round trip, on a slender screw whose
    # critical speed the stepper reaches, is tests/test_modal_simulated.py).
    experiments = pytest.importorskip("vibelab.drive.experiments")
    from vibelab.drive.rig import DriveParams

    rig = parse_rig(THESIS_RIG_TOML.replace("microsteps = 1", "microsteps = 16"))
    f_s = DriveParams.from_rig(rig, "drive").structure_frequency_hz
    v_true = 2 * math.pi * f_s / rig.motor.steps_per_rev
    # with the set-point channel: the estimator takes the plateaus from it
    run = experiments.vibration_sweep(rig, "drive", experiments.SimOptions(with_command=True),
                                      seed=0, start_velocity_rad_s=6.0,
                                      end_velocity_rad_s=14.0, velocity_step_rad_s=0.5,
                                      dwell_s=0.5)
    res = es.analyse_run(rig.apply(run.recording), rig)
    assert res.runup.parameters["method"] == "plateaus"
    hits = [r for r in res.runup.resonances if abs(r.velocity_rad_s / v_true - 1) < 0.03]
    assert len(hits) == 1 and hits[0].kind == "structural"
    assert any(lo < v_true < hi for lo, hi in res.runup.avoid_bands_rad_s)



def _plateau_sweep(amp_of_level, fs=1000.0, dwell=2.0, noise=0.3, seed=0):
    """Plateaus 10, 11, ... 30 rad/s (exact speeds), 1x of amplitude amp_of_level(v)."""
    rng = np.random.default_rng(seed)
    levels = np.arange(10.0, 31.0, 1.0)
    omega = np.repeat(levels, int(dwell * fs))
    theta = np.cumsum(omega) / fs
    amp = np.repeat([amp_of_level(v) for v in levels], int(dwell * fs))
    acc = amp * np.cos(theta) + noise * rng.standard_normal(omega.size)
    return acc, theta, omega


def test_lone_order_point_with_quiet_neighbours_is_not_a_resonance():
    # A 1x line 5x stronger on one plateau only (20 rad/s; the overall level rises by
    # 3.6 dB, under the 6 dB threshold): its order stands 14 dB above its baseline and
    # far above the noise, but both neighbouring plateaus (5 % away) sit at the
    # baseline, so a resonance there would have to be narrower than the plateau
    # spacing (and would be missed between plateaus anyway): scatter, rejected. The
    # same line over three neighbouring plateaus is a resonance.
    lone = _plateau_sweep(lambda v: 0.5 if v == 20.0 else 0.1)
    r = es.sweep_resonances(*lone, 1000.0, es.ResonanceCriteria(orders=(1,), order_peaks=True))
    assert r.resonances == ()
    three = _plateau_sweep(lambda v: 0.5 if abs(v - 20.0) <= 1.0 else 0.1)
    r3 = es.sweep_resonances(*three, 1000.0, es.ResonanceCriteria(orders=(1,), order_peaks=True))
    assert len(r3.resonances) == 1
    assert r3.resonances[0].velocity_rad_s == pytest.approx(20.0, abs=1.0)
