"""Run-ups from the lowest speed the encoder resolves: 1x, 2x and full-step-rate resonances.

The run-ups are synthesised: a constant-acceleration ramp, forces at order ``k`` of the
shaft angle (unbalance ``~ w^2`` for 1x/2x, a constant torque ripple at the 200x
full-step rate) through single-DOF modes (exact discretisation, acceleration output),
broadband noise rising with speed, the angle quantised to 2400 counts/rev. A resonance
of order ``k`` at ``f_n`` is met at ``2 pi f_n / k``.

A ramp delays the response maximum past the resonance by about the mode's build-up time
``1 / (zeta w_n)`` times the sweep rate ``k alpha / 2 pi`` of the exciting order, a
fraction ``k alpha / (2 pi zeta w_n f_n)`` of it (not corrected by the analysis). The
cases keep that lag under 1 % (measured shifts run about 1 % above it), so the issue's 3 % tests the analysis, not the physics.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from modal_scenarios import sdof_acceleration

from vibelab import io as vio
from vibelab.cli import main
from vibelab.modal import estimate as es
from vibelab.recording import Recording


def ramp_run(resonances, *, w0=0.0, w1=120.0, duration=60.0, fs=5000.0, noise=0.02,
             counts=2400, seed=0):
    """(acceleration, quantised angle) of a ramp w0 -> w1 [rad/s] over duration [s]."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(fs * duration)) / fs
    alpha = (w1 - w0) / duration
    theta = w0 * t + 0.5 * alpha * t**2
    omega = w0 + alpha * t
    acc = np.zeros_like(t)
    for f_n, zeta, order, gain in resonances:
        amp = gain * omega**2 if order <= 2 else np.full(t.size, gain)
        acc += sdof_acceleration(amp * np.cos(order * theta), fs, f_n, zeta, method="foh")
    acc += noise * (1 + omega / 100) * rng.standard_normal(t.size)
    q = 2 * np.pi / counts
    return acc, np.floor(theta / q) * q


def lag(f_n, zeta, order, alpha):
    """Relative sweep lag of the response maximum (see the module docstring). [1]"""
    return order * alpha / (2 * math.pi) / (zeta * 2 * math.pi * f_n * f_n)


CASES = {
    # the issue's: 0 -> 120 rad/s in 60 s, 1x at 74 rad/s, a 165 Hz mode at 5.18 rad/s via 200x
    # (1x damping 0.03: at 0.02 the sweep lag alone is 1.8 %)
    "issue": dict(resonances=[(74.0 / (2 * math.pi), 0.03, 1, 4e-4), (165.0, 0.03, 200, 0.05)]),
    # 2x at 90 rad/s and 200x of a 250 Hz mode at 7.85 rad/s
    "2x-and-step": dict(resonances=[(2 * 90.0 / (2 * math.pi), 0.02, 2, 4e-4),
                                    (250.0, 0.03, 200, 0.05)]),
    # a slow run 0 -> 40 rad/s in 120 s at 2 kHz: 200x of an 80 Hz mode at 2.51 rad/s,
    # 1x at 30 rad/s
    "slow-low": dict(resonances=[(30.0 / (2 * math.pi), 0.05, 1, 4e-3), (80.0, 0.04, 200, 0.05)],
                     w1=40.0, duration=120.0, fs=2000.0),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_runup_resonances_from_the_lowest_resolvable_speed(name):
    kw = dict(CASES[name])
    res = kw.pop("resonances")
    acc, angle = ramp_run(res, **kw)
    alpha = kw.get("w1", 120.0) / kw.get("duration", 60.0)
    r = es.runup_resonances(acc, angle, kw.get("fs", 5000.0),
                            es.ResonanceCriteria(orders=(1, 2, 200)))
    truth = sorted((2 * math.pi * f / k, k) for f, _, k, _ in res)
    assert all(lag(f, z, k, alpha) < 0.013 for f, z, k, _ in res)
    # the curve starts at the lowest speed the encoder resolves: 20 counts in 1 s
    assert r.parameters["lowest_speed_rad_s"] == pytest.approx(20 * 2 * math.pi / 2400)
    assert r.speed_rad_s[0] < 0.2 * truth[0][0]
    assert len(r.resonances) == len(truth), r.resonances
    for (v, k), found in zip(truth, r.resonances, strict=True):
        assert found.velocity_rad_s == pytest.approx(v, rel=0.03)  # the 3 %
        assert found.order == k  # the order strongest there names the excitation
        assert any(lo < v < hi for lo, hi in r.avoid_bands_rad_s)
        # a point spans 0.5 % of its speed (rel_resolution), at least q / 1 s
        assert 0 < found.speed_resolution_rad_s <= 0.01 * v
    assert r.edge_maxima == ()


def cropped_run():
    """The issue's run-up with the record starting at 5.35 rad/s (t = 2.675 s)."""
    res = [(165.0, 0.03, 200, 0.05), (74.0 / (2 * math.pi), 0.03, 1, 4e-4)]
    acc, angle = ramp_run(res)
    start = int(5.35 / 2.0 * 5000.0)
    return acc[start:], angle[start:]


def test_a_maximum_on_the_first_point_is_an_edge_not_a_resonance():
    # the run starts at 5.35 rad/s, 3 % above the 200x resonance at 5.18 rad/s (its
    # half-power band is +/- 3 %): the first points are high only because they are its tail
    acc, angle = cropped_run()
    r = es.runup_resonances(acc, angle, 5000.0, es.ResonanceCriteria(orders=(1, 2, 200)))
    assert [x.velocity_rad_s for x in r.resonances] == pytest.approx([74.0], rel=0.03)
    assert len(r.edge_maxima) == 1 and r.edge_maxima[0].velocity_rad_s < 5.5
    # the band it makes is still one to avoid
    assert r.avoid_bands_rad_s[0, 0] == r.speed_rad_s[0]


def test_modes_command_reports_speed_resolution_and_edges(tmp_path, capsys):
    acc, angle = cropped_run()
    rec = Recording(np.column_stack([acc, angle]), 5000.0, ["accel_bearing_y", "motor_angle"],
                    ["m/s^2", "rad"], meta={"source": "ramp"})
    path = tmp_path / "ramp.tdms"
    vio.write(rec, path)
    assert main(["modes", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["resonant_velocities_rad_s"] == pytest.approx([74.0], rel=0.03)
    (r,) = doc["resonances"]
    assert list(r) == ["velocity_rad_s", "speed_resolution_rad_s", "excess_db", "order",
                       "frequency_hz", "kind", "source"]
    assert r["order"] == 1.0 and 0 < r["speed_resolution_rad_s"] < 0.74
    assert len(doc["edge_maxima"]) == 1
    assert main(["modes", str(path)]) == 0
    out = capsys.readouterr().out
    assert "level maximum at the edge of the run" in out and "not a resonance" in out
    assert "resonant velocities [rad/s]: 7" in out and "(resolution " in out
    assert "the lowest speed the encoder resolves" in out


def test_speed_block_errors():
    from vibelab.errors import ParameterError

    acc, angle = ramp_run([(165.0, 0.03, 200, 0.05)], duration=5.0, fs=2000.0)
    with pytest.raises(ParameterError, match="angle has 100 samples and x"):
        es.runup_resonances(acc, angle[:100], 2000.0)
    with pytest.raises(ParameterError, match="the shaft does not turn"):
        es.runup_resonances(acc, np.zeros_like(acc), 2000.0)
