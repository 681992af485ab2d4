"""The option objects of the peak and resonance searches: frozen, checked, and the same
numbers as the keyword arguments they replace.

``PINNED`` holds what the keyword-argument versions of ``find_peaks``,
``peaks_from_arrays``, ``estimate_modes``, ``modes_from_spectrum``, ``runup_resonances``
and ``sweep_resonances`` returned for the cases below (run on the code before the option
objects; the arrays of a run-up are pinned by their length and exact sums). On the
machine they were recorded on the new code returns them to the bit; the tests allow a
relative 1e-9, room only for a different BLAS or libm under the least-squares fits,
far below any change of logic (a bin, a threshold, a merged point moves them by 1e-4
or more).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from modal_scenarios import multimode_response, runup, stepped_sweep

from vibelab import spectral as sp
from vibelab.errors import ParameterError
from vibelab.modal import estimate as es

PC, RC, RB = sp.PeakCriteria, es.ResonanceCriteria, es.RunupBlocks
REL = 1e-9  # see the module docstring

PINNED = {'find_peaks_amp': [[[50.29999538035441, 0.9998595192221854, None, 76.8165480340444, ''],
                     [123.70000544481451, 0.2999698531266133, None, 66.35932051083384, ''],
                     [130.20000000000002, 0.09986358745424677, None, 56.80591163606037, '']],
                    [[400.00015612649946,
                      0.04998768418894215,
                      None,
                      50.794974096859306,
                      '400 Hz']]],
 'find_peaks_psd': [[[50.2939380053897, 0.700382372924509, None, 64.40800151559627, ''],
                     [123.70607764751375, 0.06305604717670617, None, 53.95045995805056, ''],
                     [130.2059250143467, 0.006993910753813727, None, 44.40505395497603, '']],
                    [[399.999825630917,
                      0.0016613475243590226,
                      None,
                      39.280128067429644,
                      '400 Hz']]],
 'peaks_from_arrays': [[[248.53152896450385, 1.305148263312134, None, 17.569517754640508, ''],
                        [119.98782606511143,
                         1.231453958316431,
                         0.007281401029013704,
                         31.511845454722337,
                         ''],
                        [36.84035237429177, 1.128110503576586, None, 28.622683797601045, '']],
                       []],
 'estimate_modes': [[22.749999999999996, 0.13449532920722684, 0.005096885373969115],
                    [83.54168708694473, 0.03053356004747732, 0.004190875604509569],
                    [115.24999999999999, 0.033083892922455095, 0.06816348363659933],
                    [120.19739217635835, 0.010922622438146654, 0.9999504505750859],
                    [250.67469180913622, 0.016285090349350755, 1.008799570395148]],
 'modes_from_spectrum': [[119.98782606511143, 0.007281401087985083, 1.5164788514532062]],
 'runup_speed_blocks': {'n': 501,
                        'speed': 51868.305070000984,
                        'level': 931.3010612850339,
                        'baseline': 545.4591968024871,
                        'res': [[49.5662463257651, 9.880073794517937, 1.0, 'order 1'],
                                [53.13798719128678, 10.075959618625419, 1.0, 'order 1'],
                                [58.633036111602635, 7.530905995138738, 2.0, 'order 2'],
                                [67.72912764595485, 10.581851713517182, 2.0, 'order 2'],
                                [78.44844374329993, 6.076542416746534, 2.0, 'order 2'],
                                [145.27374997568447, 16.995893879077045, 2.0, 'level'],
                                [225.74097982258542, 19.487621865428913, 1.0, 'level']],
                        'bands': [[48.95191843187925, 50.34267584972548],
                                  [51.96294313434233, 52.8574242785353],
                                  [58.24721194431349, 59.12512409933182],
                                  [67.40652204770153, 68.15090773610024],
                                  [78.86450088334954, 79.74699981229122],
                                  [132.724925342937, 156.0651823946865],
                                  [204.74291644177356, 240.8898357332077]],
                        'edges': []},
 'runup_order_blocks': {'n': 165,
                        'speed': 28930.139787442055,
                        'level': 614.3318548004858,
                        'baseline': 299.7946210397396,
                        'res': [[145.11791749629273, 18.38950263638838, 2.0, 'level'],
                                [225.65883280489132, 19.33513624899619, 1.0, 'level']],
                        'bands': [[128.52534384092917, 149.9131035043166],
                                  [202.44442235955876, 236.90125889159816]],
                        'edges': []},
 'sweep': {'n': 21,
           'speed': 4620.004612406635,
           'level': 114.0484285595242,
           'baseline': 62.80662642605336,
           'res': [[220.3195312768789, 11.734584527712528, 1.0, 'level']],
           'bands': [[180.0010417459312, 181.64678763157977],
                     [201.0954279392865, 230.39938190707565]],
           'edges': [[180.0010417459312, 6.063732117970468]]}}


def _same(got, want):
    """Nested lists equal, floats within REL."""
    if isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), (got, want)
        for g, w in zip(got, want, strict=True):
            _same(g, w)
    elif isinstance(want, float):
        assert got == pytest.approx(want, rel=REL, abs=1e-300)
    else:
        assert got == want


def _peaks(found):
    return [[p.frequency_hz, p.amplitude, p.damping_ratio, p.snr_db, p.label] for p in found]


def _lines():
    rng = np.random.default_rng(7)
    fs = 1000.0
    t = np.arange(20000) / fs
    return fs, (1.0 * np.sin(2 * np.pi * 50.3 * t) + 0.3 * np.sin(2 * np.pi * 123.7 * t)
                + 0.1 * np.sin(2 * np.pi * 130.2 * t) + 0.05 * np.sin(2 * np.pi * 400.0 * t)
                + 0.01 * rng.standard_normal(t.size))


def _runup_digest(r):
    return {"n": r.speed_rad_s.size, "speed": math.fsum(r.speed_rad_s),
            "level": math.fsum(r.level), "baseline": math.fsum(r.baseline),
            "res": [[q.velocity_rad_s, q.excess_db, q.order, q.source] for q in r.resonances],
            "bands": r.avoid_bands_rad_s.tolist(),
            "edges": [[q.velocity_rad_s, q.excess_db] for q in r.edge_maxima]}


def _same_runup(r, key):
    want = PINNED[key]
    got = _runup_digest(r)
    assert got["n"] == want["n"]
    for k in ("speed", "level", "baseline", "res", "bands", "edges"):
        _same(got[k], want[k])


# --------------------------------------------------------------------------- pinned
def test_find_peaks_with_criteria_equals_the_keyword_version():
    fs, x = _lines()
    amp = sp.find_peaks(sp.amplitude_spectrum(x, fs),
                        PC(fmin=20.0, fmax=450.0, exclude=[400.0], min_separation_hz=2.0),
                        n_peaks=3)
    _same([_peaks(amp.peaks), _peaks(amp.excluded)], PINNED["find_peaks_amp"])
    psd = sp.find_peaks(sp.welch_psd(x, fs, resolution_hz=0.5),
                        PC(min_snr_db=12.0, min_prominence_db=8.0, damping_method="crossing",
                           exclude_tolerance_hz=1.0, exclude=[400.0], false_alarm=0.001))
    _same([_peaks(psd.peaks), _peaks(psd.excluded)], PINNED["find_peaks_psd"])
    # the criteria used are recorded, with the estimator find_peaks picked
    assert amp.parameters["criteria"].interpolation == "hann"
    assert psd.parameters["criteria"].interpolation == "parabolic"


def test_peaks_from_arrays_and_modes_with_criteria_equal_the_keyword_version():
    _, y = multimode_response(0, duration=30.0)
    fs = 1000.0
    ypsd = sp.welch_psd(y, fs, resolution_hz=0.25)
    found = sp.peaks_from_arrays(
        ypsd.frequencies, np.sqrt(ypsd.values),
        PC(fmin=5.0, fmax=450.0, min_bandwidth_bins=3.0, floor_bins=200,
           interpolation="parabolic", damping_method="fit", min_separation_hz=1.0),
        power=False, resolution_hz=ypsd.resolution, averages=ypsd.parameters["averages"],
        kernel_var_bins2=1 / 3)
    _same([_peaks(found[0]), _peaks(found[1])], PINNED["peaks_from_arrays"])
    est = es.estimate_modes(y, fs, PC(fmin=5.0, fmax=450.0, min_snr_db=8.0,
                                      min_prominence_db=5.0), resolution_hz=0.25)
    _same([[m.frequency_hz, m.damping_ratio, m.amplitude] for m in est.modes],
          PINNED["estimate_modes"])
    stored = es.modes_from_spectrum(ypsd, PC(fmin=5.0, fmax=450.0), channel="a")
    _same([[m.frequency_hz, m.damping_ratio, m.amplitude] for m in stored.modes],
          PINNED["modes_from_spectrum"])


def test_runup_and_sweep_with_criteria_equal_the_keyword_version():
    _, acc, angle, _ = runup(0, duration=20.0)
    r = es.runup_resonances(
        acc, angle, 2000.0,
        RC(threshold_db=5.0, orders=(1, 2), baseline_percentile=30.0, order_peaks=True,
           order_snr_db=8.0, merge_gap=0.03, merge_tolerance=0.004),
        blocks=RB(rel_resolution=0.006, min_counts=15.0, max_block_s=0.8, smooth_hz=2.5,
                  overlap=0.7))
    _same_runup(r, "runup_speed_blocks")
    assert r.parameters["criteria"].order_peaks is True
    r = es.runup_resonances(acc, angle, 2000.0, RC(baseline_fraction=0.4),
                            blocks=RB(method="order blocks", revs_per_block=4, overlap=0.5,
                                      min_speed=30.0))
    _same_runup(r, "runup_order_blocks")
    assert r.parameters["order_peaks"] is False  # None: off for a ramp
    acc, angle, cmd = stepped_sweep(2)
    r = es.sweep_resonances(acc, angle, cmd, 2000.0,
                            RC(orders=(1,), threshold_db=5.0, baseline_fraction=0.6,
                               order_snr_db=9.0), min_dwell_s=0.3, settle_fraction=0.25)
    _same_runup(r, "sweep")
    assert r.parameters["order_peaks"] is True  # None: on for plateaus


# --------------------------------------------------------------------------- objects
@pytest.mark.parametrize("obj, field", [(PC(), "fmin"), (RC(), "threshold_db"),
                                        (RB(), "method")])
def test_criteria_are_frozen_and_replace_checks_again(obj, field):
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(obj, field, None)
    assert dataclasses.replace(obj) == obj


def test_replace_and_normalised_fields():
    c = PC(fmin=5, exclude=[300, 100.0])
    assert c.fmin == 5.0 and isinstance(c.fmin, float)
    assert c.exclude == (100.0, 300.0)  # sorted, hashable
    assert hash(c) == hash(PC(fmin=5.0, exclude=(100.0, 300.0)))
    d = dataclasses.replace(c, fmax=400.0)
    assert (d.fmin, d.fmax, c.fmax) == (5.0, 400.0, None)
    with pytest.raises(ParameterError, match="must be below fmax"):
        dataclasses.replace(d, fmin=500.0)  # replace runs the checks again
    lines = es.excitation_lines(10.0)
    assert PC(exclude=lines).exclude is lines
    r = RC(orders=[1, 2, 200])
    assert r.orders == (1.0, 2.0, 200.0)
    assert dataclasses.replace(r, threshold_db=12.0).orders == r.orders
    assert RB(revs_per_block=8.0).revs_per_block == 8
    # numpy scalars are numbers too
    assert RC(baseline_fraction=np.float32(0.5)).baseline_fraction == 0.5
    assert RB(overlap=np.float64(0.5)).overlap == 0.5


@pytest.mark.parametrize("kwargs, match", [
    ({"fmin": -1.0}, "fmin must be >= 0"),
    ({"fmax": 0.0}, "fmax must be > 0"),
    ({"fmin": "low"}, "fmin must be a number"),
    ({"fmin": 100.0, "fmax": 50.0}, "fmin=100 Hz must be below fmax=50 Hz"),
    ({"min_snr_db": -3.0}, "min_snr_db must be >= 0"),
    ({"min_prominence_db": math.nan}, "min_prominence_db must be >= 0"),
    ({"min_bandwidth_bins": -1.0}, "min_bandwidth_bins must be >= 0"),
    ({"floor_bins": 2}, "floor_bins must be >= 3"),
    ({"floor_bins": 10.5}, "floor_bins must be an integer"),
    ({"false_alarm": 0.0}, "false_alarm must be a probability in"),
    ({"false_alarm": True}, "false_alarm must be a probability in"),
    ({"exclude": ["a"]}, "exclude must be ExcitationLines or a sequence"),
    ({"exclude": [50.0, math.inf]}, "exclude must hold finite frequencies"),
    ({"exclude": [[1.0, 2.0]]}, "exclude must hold finite frequencies"),
    ({"exclude_tolerance_hz": -0.1}, "exclude_tolerance_hz must be >= 0"),
    ({"interpolation": "cubic"}, "interpolation must be 'parabolic', 'hann' or 'boxcar'"),
    ({"damping_method": "circle"}, "damping_method must be 'fit' or 'crossing'"),
    ({"leakage_margin_db": -6.0}, "leakage_margin_db must be >= 0"),
    ({"min_separation_hz": -1.0}, "min_separation_hz must be >= 0"),
])
def test_peak_criteria_refuse_bad_fields(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        PC(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    ({"threshold_db": 0.0}, "threshold_db must be > 0"),
    ({"threshold_db": math.inf}, "threshold_db must be > 0"),
    ({"threshold_db": "6"}, "threshold_db must be a number"),
    ({"orders": ()}, "orders must be one or more positive numbers"),
    ({"orders": (1, -2)}, "orders must be one or more positive numbers"),
    ({"orders": ("x",)}, "orders must be one or more positive numbers"),
    ({"baseline_fraction": 0.0}, "baseline_fraction must be in"),
    ({"baseline_fraction": True}, "baseline_fraction must be in"),
    ({"baseline_percentile": -1.0}, r"baseline_percentile must be within \[0, 100\]"),
    ({"baseline_level": 0.0}, "baseline_level must be > 0"),
    ({"tolerance": math.nan}, "tolerance must be >= 0"),
    ({"merge_tolerance": -0.1}, "merge_tolerance must be >= 0"),
    ({"merge_gap": math.nan}, "merge_gap must be >= 0"),
    ({"order_peaks": "yes"}, "order_peaks must be True, False or None"),
    ({"order_snr_db": -1.0}, "order_snr_db must be >= 0"),
])
def test_resonance_criteria_refuse_bad_fields(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        RC(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    ({"method": "fft"}, "method must be 'speed blocks' or 'order blocks'"),
    ({"revs_per_block": 0}, "revs_per_block must be >= 1"),
    ({"revs_per_block": 2.5}, "revs_per_block must be an integer"),
    ({"overlap": -0.1}, "overlap must be in"),
    ({"overlap": "0.5"}, "overlap must be in"),
    ({"min_speed": -0.5}, "min_speed must be >= 0"),
    ({"rel_resolution": 0.0}, "rel_resolution must be > 0"),
    ({"min_counts": -1.0}, "min_counts must be > 0"),
    ({"max_block_s": math.inf}, "max_block_s must be > 0"),
    ({"smooth_hz": 0}, "smooth_hz must be > 0"),
])
def test_runup_blocks_refuse_bad_fields(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        RB(**kwargs)


def test_functions_refuse_what_is_not_their_option_object():
    fs, x = _lines()
    spec = sp.amplitude_spectrum(x[:2000], fs)
    with pytest.raises(ParameterError, match="criteria must be a PeakCriteria"):
        sp.find_peaks(spec, {"fmin": 5.0})
    with pytest.raises(ParameterError, match="criteria must be a PeakCriteria"):
        sp.peaks_from_arrays(spec.frequencies, spec.values, RC(), power=False)
    with pytest.raises(ParameterError, match="n_peaks must be >= 1"):
        sp.find_peaks(spec, n_peaks=0)
    with pytest.raises(ParameterError, match="criteria must be a vibelab.spectral.PeakCriteria"):
        es.estimate_modes(x, fs, RC())
    with pytest.raises(ParameterError, match="max_damping must be in"):
        es.modes_from_spectrum(spec, max_damping=1.0)
    with pytest.raises(ParameterError, match="criteria must be a ResonanceCriteria"):
        es.runup_resonances(x, x, fs, PC())
    with pytest.raises(ParameterError, match="criteria must be a ResonanceCriteria"):
        es.sweep_resonances(x, x, x, fs, {"threshold_db": 6.0})
    with pytest.raises(ParameterError, match="blocks must be a RunupBlocks"):
        es.runup_resonances(x, x, fs, blocks=RC())


# --------------------------------------------------------------------------- review fixes
def _three_plateau_whirl(fs=1000.0, dwell=2.0, noise=0.3, seed=0):
    """Plateaus 10, 11, ... 30 rad/s; a 1x line 5x stronger on 19, 20 and 21 rad/s. The
    overall level rises 3.5 dB there (under the 6 dB threshold): only the order search
    finds the resonance."""
    rng = np.random.default_rng(seed)
    levels = np.arange(10.0, 31.0, 1.0)
    omega = np.repeat(levels, int(dwell * fs))
    theta = np.cumsum(omega) / fs
    amp = np.where(np.abs(omega - 20.0) <= 1.0, 0.5, 0.1)
    return amp * np.cos(theta) + noise * rng.standard_normal(omega.size), theta, omega


@pytest.mark.parametrize("flag, want", [(np.False_, False), (np.True_, True), (False, False),
                                        (True, True), (None, None)])
def test_order_peaks_numpy_bools_are_normalised(flag, want):
    got = RC(order_peaks=flag).order_peaks
    assert got is want  # a Python bool (or None), so `is` tests mean what they say


@pytest.mark.parametrize("flag", [0, 1, 0.0, np.int64(0), "False", np.array([True])])
def test_order_peaks_refuses_what_only_compares_equal_to_a_bool(flag):
    with pytest.raises(ParameterError, match="order_peaks must be True, False or None"):
        RC(order_peaks=flag)


def test_sweep_with_numpy_false_skips_the_order_search_as_false_does():
    run = _three_plateau_whirl()
    on = es.sweep_resonances(*run, 1000.0, RC(orders=(1,), order_peaks=True))
    assert [q.source for q in on.resonances] == ["order 1"]  # the search has something
    off = es.sweep_resonances(*run, 1000.0, RC(orders=(1,), order_peaks=False))
    assert off.resonances == () and off.parameters["order_peaks"] is False
    np_off = es.sweep_resonances(*run, 1000.0, RC(orders=(1,), order_peaks=np.False_))
    assert _runup_digest(np_off) == _runup_digest(off)  # the same computation: exact
    assert np_off.parameters["order_peaks"] is False
    np_on = es.sweep_resonances(*run, 1000.0, RC(orders=(1,), order_peaks=np.True_))
    assert _runup_digest(np_on) == _runup_digest(on)


def test_runup_with_numpy_bools_is_the_python_bool_run():
    _, acc, angle, _ = runup(0, duration=10.0)
    for flag in (np.False_, np.True_):
        got = es.runup_resonances(acc, angle, 2000.0, RC(order_peaks=flag))
        want = es.runup_resonances(acc, angle, 2000.0, RC(order_peaks=bool(flag)))
        assert _runup_digest(got) == _runup_digest(want)  # same computation: exact
        assert got.parameters["order_peaks"] is bool(flag)


def test_inputs_the_keywords_took_mean_what_they_meant():
    # fmax=inf was no upper bound (searchsorted past the last bin): it is None now
    assert PC(fmax=math.inf).fmax is None
    assert PC(fmin=5.0, fmax=np.float64(np.inf)) == PC(fmin=5.0)
    # floor_bins=0 was the whole band (`int(floor_bins or n)`): it is None now
    assert PC(floor_bins=0).floor_bins is None and PC(floor_bins=0.0) == PC()
    fs, x = _lines()
    spec = sp.amplitude_spectrum(x, fs)
    want = sp.find_peaks(spec, PC(fmin=20.0))
    got = sp.find_peaks(spec, PC(fmin=20.0, fmax=math.inf, floor_bins=0))
    assert _peaks(got.peaks) == _peaks(want.peaks)  # the same computation: exact
    # tolerance 0 classified only exact matches; it still does
    assert RC(tolerance=0).tolerance == 0.0
    # min_speed 0 kept every speed block, as None; order blocks need a floor
    assert RB(min_speed=0).min_speed == 0.0
    _, acc, angle, _ = runup(0, duration=10.0)
    r0 = es.runup_resonances(acc, angle, 2000.0, blocks=RB(min_speed=0.0))
    rn = es.runup_resonances(acc, angle, 2000.0)
    assert _runup_digest(r0) == _runup_digest(rn)  # the same blocks: exact


def test_analyse_run_takes_tolerance_zero():
    from modal_scenarios import stepped_sweep_recording

    rec = stepped_sweep_recording(0)
    res = es.analyse_run(rec, criteria=es.ResonanceCriteria(tolerance=0))
    assert res.parameters["tolerance"] == 0
    assert res.runup is not None and res.runup.parameters["tolerance"] == 0.0


@pytest.mark.parametrize("kwargs, match", [
    ({"exclude": "50"}, "exclude must be ExcitationLines or a sequence"),
    ({"exclude": b"50"}, "exclude must be ExcitationLines or a sequence"),
    ({"exclude": 50.0}, "exclude must be ExcitationLines or a sequence"),  # old: TypeError
    ({"min_snr_db": -1.0}, "below 0 dB the threshold lies under the noise floor"),
    ({"min_prominence_db": -1.0}, "below 0 dB the threshold lies under the noise floor"),
    ({"fmax": -math.inf}, "fmax must be > 0"),
    ({"fmax": math.nan}, "fmax must be > 0"),
    ({"floor_bins": 1}, "floor_bins must be >= 3.*or None \\(or 0\\) for one level"),
    ({"min_bandwidth_bins": -1.0}, "min_bandwidth_bins must be >= 0.*number of resolutions"),
    ({"leakage_margin_db": -1.0}, "leakage_margin_db must be >= 0.*sidelobe envelope"),
    ({"exclude_tolerance_hz": -1.0}, "exclude_tolerance_hz must be >= 0.*two resolutions"),
])
def test_peak_criteria_refusals_say_what_to_do(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        PC(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    ({"rel_resolution": 0.0}, "rel_resolution must be > 0.*fraction of the speed"),
    ({"min_counts": 0.0}, "min_counts must be > 0.*encoder counts per block"),
    ({"max_block_s": -1.0}, "max_block_s must be > 0.*block length in s"),
    ({"smooth_hz": math.nan}, "smooth_hz must be > 0.*bandwidth of the speed profile"),
    ({"min_speed": -1.0}, "min_speed must be >= 0.*None for every block"),
    ({"method": "order blocks", "min_speed": 0.0},
     "min_speed must be > 0.*None for 5 % of the top speed"),
    ({"tolerance": -0.1}, "tolerance must be >= 0"),
])
def test_runup_blocks_and_tolerance_refusals_say_what_to_do(kwargs, match):
    cls = RC if "tolerance" in kwargs else RB
    with pytest.raises(ParameterError, match=match):
        cls(**kwargs)


#: ``estimate_modes(y, 1000.0, fmin=5.0, resolution_hz=0.25)`` of the keyword version, on
#: the 20 s, 30 % output-noise response of _fmin_case: (frequency, damping, amplitude)
#: of each mode (run on the code before the option objects). Its 10 dB / 6 dB defaults
#: keep two modes; the false-alarm thresholds (5.3 dB SNR, 6 dB prominence at 8.6
#: averages) would keep five modes more, so the test tells the two apart.
OLD_FMIN5 = [[120.15162595919793, 0.009920696675083763, 1.2096697193634864],
             [250.30013123689974, 0.015034319144236134, 1.0003329538521495]]


def _fmin_case():
    from modal_scenarios import MODES

    _, y = multimode_response(0, duration=20.0, noise=0.3, modes=(*MODES, (180.0, 0.01, 0.03)))
    return y


def test_estimate_modes_with_a_bare_band_equals_the_old_band_keywords():
    y = _fmin_case()
    est = es.estimate_modes(y, 1000.0, PC(fmin=5.0), resolution_hz=0.25)
    _same([[m.frequency_hz, m.damping_ratio, m.amplitude] for m in est.modes], OLD_FMIN5)
    c = est.parameters["criteria"]
    assert (c.fmin, c.min_snr_db, c.min_prominence_db) == (5.0, 10.0, 6.0)
    # thresholds the caller gives are kept
    mine = es.estimate_modes(y, 1000.0, PC(fmin=5.0, min_snr_db=12.0), resolution_hz=0.25)
    assert mine.parameters["criteria"].min_snr_db == 12.0
    assert mine.parameters["criteria"].min_prominence_db == 6.0
