"""``vibelab modes --channel``: any vibration channel, tones with reasons, nothing from noise."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from test_cli_signal import write_lvm

from vibelab.cli import main
from vibelab.modal import estimate as es
from vibelab.recording import Recording

FS = 2000.0


def ring_in_g(n=8000, seed=0):
    """A 35 Hz / zeta 0.02 ring-down (g) with a constant 120 Hz line and a little noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    wn = 2 * math.pi * 35.0
    x = 0.5 * np.exp(-0.02 * wn * t) * np.sin(wn * t) + 0.01 * np.sin(2 * math.pi * 120 * t)
    return x + 1e-4 * rng.standard_normal(n)


@pytest.fixture()
def lvm_g(tmp_path):
    """A rig-less LVM with one column 'Acceleratio' in g (LabVIEW's truncated name)."""
    return write_lvm(tmp_path / "ring.lvm", [ring_in_g()], ["Acceleratio"], ["g"], 1 / FS)


def test_rigless_lvm_channel_in_g_gives_its_mode_and_tone(lvm_g, capsys):
    assert main(["modes", str(lvm_g), "--channel", "Acceleratio", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    (mode,) = doc["modes"]
    # a free decay: the time-domain fit (frequency 0.5 %, damping 10 %, the issue's)
    assert mode["frequency_hz"] == pytest.approx(35.0, rel=0.005)
    assert mode["damping_ratio"] == pytest.approx(0.02, rel=0.10)
    assert mode["channel"] == "Acceleratio" and mode["method"] == "free decay"
    (tone,) = doc["tones"]
    assert list(tone) == ["frequency_hz", "amplitude", "channel", "reason", "kind",
                          "unit"]
    assert tone["frequency_hz"] == pytest.approx(120.0, rel=1e-3)
    # the line's 0.01 g, read into SI (m/s^2); the fit's band gain is removed
    assert tone["amplitude"] == pytest.approx(0.01 * 9.80665, rel=0.02)
    assert tone["reason"] == "constant amplitude"
    # without --channel: the only channel in g is taken
    assert main(["modes", str(lvm_g)]) == 0
    out = capsys.readouterr().out
    assert "1 mode(s), 1 tone(s) set apart" in out
    assert "[Acceleratio, free decay]" in out and "constant amplitude" in out


def test_channel_in_volts_is_accepted_and_repeatable(tmp_path, capsys):
    v = ring_in_g() * 0.00977  # an accelerometer's 9.77 mV/g, unconverted
    path = write_lvm(tmp_path / "v.lvm", [v, 2 * v], ["Accel V", "Accel 2"], ["V", "V"],
                     1 / FS)
    assert main(["modes", str(path), "--channel", "Accel V", "--channel", "Accel 2",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # one 35 Hz mode over both channels: the strongest (Accel 2) is kept
    assert [round(m["frequency_hz"]) for m in doc["modes"]] == [35]
    assert doc["modes"][0]["channel"] == "Accel 2"
    assert {t["channel"] for t in doc["tones"]} == {"Accel V", "Accel 2"}


def test_channel_in_another_unit_is_refused(tmp_path, capsys):
    path = write_lvm(tmp_path / "a.lvm", [np.linspace(0, 10, 4000)], ["Angle"], ["rad"],
                     1 / FS)
    assert main(["modes", str(path), "--channel", "Angle"]) == 2
    err = capsys.readouterr().err
    assert "channel 'Angle' is in 'rad'; modes are searched in a vibration channel" in err
    assert err.count("\n") == 1


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_machine_off_noise_floor_gives_no_mode(seed):
    # sensor noise with a 1/f rise below 1 Hz (the 'mode' at 1.25 Hz, zeta 0.556)
    rng = np.random.default_rng(seed)
    n = int(120 * FS)
    white = 1e-3 * rng.standard_normal(n)
    drift = np.cumsum(rng.standard_normal(n)) * 2e-5
    drift -= np.convolve(drift, np.ones(4001) / 4001, mode="same")  # ~0.5 Hz high-pass
    rec = Recording((white + drift)[:, None], FS, ["accel_base_z"], ["m/s^2"])
    res = es.analyse_run(rec)
    assert res.modes == ()
    # what was refused says why (low, broad or not above the floor)
    assert all(isinstance(why, str) and why for _, _, why in res.refused)


def test_merge_modes_keeps_the_strongest_of_each_cluster():
    from vibelab.modal.estimate import Mode, merge_modes

    modes = [Mode(100.0, 0.01, 1.0, channel="a"), Mode(101.5, 0.01, 3.0, channel="b"),
             Mode(250.0, 0.02, 0.5, channel="a"), Mode(103.0, 0.01, 2.0, channel="a")]
    kept = merge_modes(modes)
    # 100 and 103 Hz are within 2 % of the strongest (101.5 Hz, b); 250 Hz stands alone
    assert [(m.frequency_hz, m.channel) for m in kept] == [(101.5, "b"), (250.0, "a")]
    # a tighter tolerance (0.5 %) keeps the three near 100 Hz apart
    assert len(merge_modes(modes, tolerance=0.005)) == 4


def test_vibration_channels_refuses_a_channel_that_is_not_vibration():
    from vibelab import Recording
    from vibelab.errors import ChannelError
    from vibelab.modal.estimate import vibration_channels

    rec = Recording(np.zeros((4, 3)), fs=1e3, channels=("accel_nut_z", "enc", "mic"),
                    units=("m/s^2", "rad", "V"))
    assert vibration_channels(rec) == ["accel_nut_z"]
    assert vibration_channels(rec, "mic") == ["mic"]  # volts: a sensor's raw output
    with pytest.raises(ChannelError, match="'enc' is in 'rad'"):
        vibration_channels(rec, ["enc"])
    with pytest.raises(ChannelError, match="no channel"):
        vibration_channels(rec, "nope")
    with pytest.raises(ChannelError, match="no accelerometer channel"):
        vibration_channels(rec.select(["enc"]))
