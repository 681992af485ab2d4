"""``vibelab velocity`` / ``vibelab spectrum`` on LabVIEW-style files built here with known content.

The files are written from the format descriptions: an LVM ("Write To Measurement File",
NI's .lvm specification: file header, segment header with Delta_X, heading row, data, Comment
column) and a TDMS with waveform properties (``wf_increment``, ``wf_start_offset``,
``unit_string``) through npTDMS, read back through :func:`vibelab.io.read`.
"""

import json
import math

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

from vibelab import io
from vibelab.cli import build_parser, main
from vibelab.errors import ParameterError
from vibelab.spectral import amplitude_spectrum, find_peaks

G0 = 9.80665
FS = 2000.0
TONES = ((60.0, 0.5), (213.7, 0.2), (487.25, 0.1))  # (Hz, g peak)


def write_lvm(path, columns, names, units, dt):
    """A LabVIEW measurement file, tab separated, one X column, values with 6 decimals."""
    sep = "\t"
    head = ["LabVIEW Measurement", f"Writer_Version{sep}2", f"Reader_Version{sep}2",
            f"Separator{sep}Tab", f"Decimal_Separator{sep}.", f"Multi_Headings{sep}No",
            f"X_Columns{sep}One", f"Time_Pref{sep}Relative", f"Operator{sep}bench",
            f"Date{sep}2014/03/12", f"Time{sep}10:15:00.5", f"***End_of_Header***{sep}", ""]
    n = len(columns[0])
    seg = [f"Channels{sep}{len(columns)}",
           sep.join(["Samples"] + [str(n)] * len(columns)),
           sep.join(["Date"] + ["2014/03/12"] * len(columns)),
           sep.join(["Y_Unit_Label"] + list(units)),
           sep.join(["X_Dimension"] + ["Time"] * len(columns)),
           sep.join(["X0"] + ["0.0000000000000000E+0"] * len(columns)),
           sep.join(["Delta_X"] + [f"{dt:.6E}"] * len(columns)),
           f"***End_of_Header***{sep}"]
    heading = sep.join(["X_Value"] + list(names) + ["Comment"])
    rows = [sep.join([f"{r * dt:.6f}"] + [f"{c[r]:.6f}" for c in columns])
            for r in range(n)]
    path.write_text("\r\n".join(head + seg + [heading] + rows) + "\r\n", encoding="utf-8")
    return path


def accel_volts(n, seed=0):
    t = np.arange(n) / FS
    rng = np.random.default_rng(seed)
    g = sum(a * np.sin(2 * np.pi * f * t + 0.4) for f, a in TONES)
    g = g + 0.002 * rng.standard_normal(n)
    return g * 0.00977  # Dytran 3225F1: 9.77 mV/g


def encoder_counts(n, fs=FS):
    """Smooth run 5 + 3 sin(pi t) rad/s as X4 counts of a 600 PPR encoder."""
    t = np.arange(n) / fs
    theta = 5.0 * t + (3.0 / np.pi) * (1.0 - np.cos(np.pi * t))
    return np.floor(theta / (2 * np.pi / 2400)), 5.0 + 3.0 * np.sin(np.pi * t)


RIG = """
[rig]
name = "test bench"

[channels.motor_angle]
source = "Motor Encoder"
kind = "encoder"
counts_per_rev = 2400

[channels.accel_bearing_y]
source = "Dev1/ai0"
kind = "accelerometer"
sensitivity_v_per_g = 0.00977
"""


@pytest.fixture
def rig(tmp_path):
    p = tmp_path / "rig.toml"
    p.write_text(RIG)
    return p


@pytest.fixture
def lvm_run(tmp_path):
    n = 8000
    counts, _ = encoder_counts(n)
    return write_lvm(tmp_path / "run.lvm", [accel_volts(n), counts], ["Dev1/ai0",
                     "Motor Encoder"], ["Volts", "Counts"], 1.0 / FS)


@pytest.fixture
def tdms_run(tmp_path):
    n = 8000
    counts, _ = encoder_counts(n)
    path = tmp_path / "run.tdms"
    props = {"wf_increment": 1.0 / FS, "wf_start_offset": 0.0, "wf_samples": n}
    with TdmsWriter(str(path)) as w:
        w.write_segment([
            RootObject({"name": "run"}), GroupObject("Data"),
            ChannelObject("Data", "Dev1/ai0", accel_volts(n), {**props, "unit_string": "V"}),
            ChannelObject("Data", "Motor Encoder", counts, {**props, "unit_string": "counts"}),
        ])
    return path


# ----------------------------------------------------------------- real-data check
@pytest.mark.parametrize("which", ["lvm_run", "tdms_run"])
def test_labview_style_file_gives_back_its_tones(which, request, rig):
    path = request.getfixturevalue(which)
    rec = io.read(path, rig=rig)
    assert rec.fs == FS and rec.unit("accel_bearing_y") == "m/s^2"
    spec = amplitude_spectrum(rec["accel_bearing_y"], rec.fs, unit="m/s^2")
    peaks = find_peaks(spec, n_peaks=3)
    got = sorted((p.frequency_hz, p.amplitude) for p in peaks)
    for (f, a_g), (fp, ap) in zip(TONES, got, strict=True):
        # Hann + Grandke: frequency to 1e-3 bin; amplitude 0.5 % (the LVM's 6 printed
        # decimals of volts quantise the 9.77 mV/g signal to 1e-4 g)
        assert fp == pytest.approx(f, abs=1e-3 * spec.resolution)
        assert ap == pytest.approx(a_g * G0, rel=0.005)


# ----------------------------------------------------------------- spectrum command
def test_spectrum_json_keys_and_peaks_strongest_first(lvm_run, rig, capsys):
    code = main(["spectrum", str(lvm_run), "--channel", "accel_bearing_y", "--rig", str(rig),
                 "--peaks", "3", "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc) == ["channel", "unit", "fs_hz", "resolution_hz", "scaling", "peaks",
                         "kind"]
    assert doc["channel"] == "accel_bearing_y" and doc["unit"] == "m/s^2"
    assert doc["fs_hz"] == FS and doc["resolution_hz"] == FS / 8000 and doc["scaling"] == "peak"
    assert [list(p) for p in doc["peaks"]] == [["frequency_hz", "amplitude", "damping_ratio"]] * 3
    assert [round(p["frequency_hz"], 2) for p in doc["peaks"]] == [60.0, 213.7, 487.25]
    assert doc["peaks"][0]["amplitude"] == pytest.approx(0.5 * G0, rel=0.005)
    assert all(p["damping_ratio"] is None for p in doc["peaks"])  # tones: not resolved


def test_spectrum_band_psd_text_and_plot(lvm_run, rig, capsys, tmp_path):
    png = tmp_path / "s.png"
    code = main(["spectrum", str(lvm_run), "--channel", "accel_bearing_y", "--rig", str(rig),
                 "--fmin", "100", "--fmax", "400", "--kind", "psd", "--plot", str(png)])
    out = capsys.readouterr().out
    assert code == 0 and png.stat().st_size > 0
    # resolution 3.9 Hz: the parabolic estimate is within a tenth of a bin
    assert "psd spectrum (density)" in out and " 213.6" in out and "60.0" not in out
    code = main(["spectrum", str(lvm_run), "--channel", "accel_bearing_y", "--rig", str(rig),
                 "--min-separation", "200", "--json"])
    # 213.7 Hz lies within 200 Hz of the stronger 60 Hz tone
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and [round(p["frequency_hz"]) for p in doc["peaks"]] == [60, 487]
    code = main(["spectrum", str(lvm_run), "--channel", "accel_bearing_y", "--rig", str(rig),
                 "--fmin", "700", "--fmax", "900"])
    assert code == 0 and "no peaks" in capsys.readouterr().out


def test_spectrum_errors_exit_2_with_one_line(lvm_run, rig, capsys):
    code = main(["spectrum", str(lvm_run), "--channel", "screw_angle", "--rig", str(rig)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("vibelab: error:") and err.count("\n") == 1
    code = main(["spectrum", str(lvm_run), "--channel", "accel_bearing_y", "--rig", str(rig),
                 "--peaks", "-1"])
    assert code == 2 and "--peaks must be" in capsys.readouterr().err
    assert main(["spectrum", str(lvm_run)]) == 2  # --channel is required


@pytest.mark.parametrize("fmin, fmax", [("300", "100"), ("100", "100")])
def test_spectrum_band_the_wrong_way_round_names_the_flags(lvm_run, rig, capsys, fmin, fmax):
    code = main(["spectrum", str(lvm_run), "--channel", "accel_bearing_y", "--rig", str(rig),
                 "--fmin", fmin, "--fmax", fmax])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"vibelab: error: --fmin {fmin} Hz must be below --fmax {fmax} Hz")
    assert "--fmin < --fmax" in err  # the hint, in flag names too
    # the command itself raises the ParameterError the CLI prints
    args = build_parser().parse_args(["spectrum", str(lvm_run), "--channel", "accel_bearing_y",
                                      "--fmin", "300", "--fmax", "100"])
    with pytest.raises(ParameterError, match="--fmin 300 Hz must be below --fmax 100 Hz"):
        args.func(args)


# ----------------------------------------------------------------- velocity command
@pytest.mark.parametrize("method", ["central", "savgol", "encoder"])
def test_velocity_json_and_written_recording(tdms_run, rig, capsys, tmp_path, method):
    out = tmp_path / (f"vel_{method}" + (".tdms" if method == "encoder" else ".csv"))
    code = main(["velocity", str(tdms_run), "--channel", "motor_angle", "--rig", str(rig),
                 "--method", method, "--cutoff", "20", "--out", str(out), "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc) == ["channel", "fs_hz", "cutoff_hz", "method", "velocity_error_bound_rad_s",
                         "input_channel", "settled_velocity_error_bound_rad_s", "edge_samples",
                         "out", "unit"]
    assert doc["out"] == str(out) and doc["input_channel"] == "motor_angle"
    assert doc["channel"] == "motor_velocity" and doc["method"] == method
    assert doc["fs_hz"] == FS and doc["cutoff_hz"] == 20.0
    # the rig's counts_per_rev gives the bound, over every sample written (the ends'
    # start-up included, where it is largest); inside it is far lower (text output)
    assert 0 < doc["velocity_error_bound_rad_s"] < 10.0
    rec = io.read(out)
    assert rec.channels == ("motor_angle", "motor_velocity")
    assert rec.units == ("rad", "rad/s")
    _, v = encoder_counts(rec.n_samples)
    err = rec["motor_velocity"][400:-400] - v[400:-400]
    # quantised 2400-count encoder on a smooth profile: RMS < 0.05 rad/s and < the bound
    assert math.sqrt(np.mean(err**2)) < min(0.05, doc["velocity_error_bound_rad_s"])
    # --cutoff auto: Winter's residual crossing, about 1.3 Hz for this 4 s run (above the
    # 0.5 Hz motion); the record is then all filter start-up (5.8 fs / fc samples, too
    # long to bound sample by sample): the bound is null, not a guess
    assert main(["velocity", str(tdms_run), "--channel", "motor_angle", "--rig", str(rig),
                 "--method", method, "--json"]) == 0
    auto = json.loads(capsys.readouterr().out)
    if method == "encoder":
        # the Kalman/RTS smoother sets its own bandwidth (maximum likelihood): no low-pass
        # after it, and its bound (operator rows, ends included) is always computed
        assert auto["cutoff_hz"] is None and auto["velocity_error_bound_rad_s"] > 0
        return
    assert 1.0 < auto["cutoff_hz"] < 5.0 and auto["velocity_error_bound_rad_s"] is None


def test_velocity_cutoff_none_and_number_text_output(lvm_run, rig, capsys):
    assert main(["velocity", str(lvm_run), "--channel", "motor_angle", "--rig", str(rig),
                 "--cutoff", "none", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # no filter: the central difference's q fs / 2 inside, but the one-sided end
    # differences (x1 - x0) fs can err by q fs, and the bound covers every sample written
    assert doc["cutoff_hz"] is None
    assert doc["velocity_error_bound_rad_s"] == pytest.approx(2 * math.pi / 2400 * FS)
    assert main(["velocity", str(lvm_run), "--channel", "motor_angle", "--rig", str(rig),
                 "--cutoff", "25"]) == 0
    text = capsys.readouterr().out
    assert "motor_velocity" in text and "cutoff 25 Hz" in text and "rad/s" in text
    # the ends (one-sided difference, filter start-up) have their own, larger bound
    assert "more than" in text and "samples from the ends" in text
    assert main(["velocity", str(lvm_run), "--channel", "motor_angle", "--rig", str(rig),
                 "--cutoff", "3"]) == 0
    # a 3 Hz start-up at 2 kHz is too long to bound sample by sample: said, not hidden
    assert "none within" in capsys.readouterr().out


def test_velocity_without_resolution_has_no_bound(tmp_path, capsys):
    n = 4000
    t = np.arange(n) / 1000.0
    path = write_lvm(tmp_path / "a.lvm", [0.3 * t**2], ["shaft_angle"], ["rad"], 1e-3)
    assert main(["velocity", str(path), "--channel", "shaft_angle", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["channel"] == "shaft_velocity" and doc["velocity_error_bound_rad_s"] is None
    assert main(["velocity", str(path), "--channel", "shaft_angle", "--method", "encoder"]) == 2
    assert "needs counts_per_rev" in capsys.readouterr().err


def test_velocity_errors(lvm_run, rig, capsys):
    code = main(["velocity", str(lvm_run), "--channel", "accel_bearing_y", "--rig", str(rig)])
    assert code == 2 and "needs an angle (rad, or counts" in capsys.readouterr().err
    code = main(["velocity", str(lvm_run), "--channel", "motor_angle", "--rig", str(rig),
                 "--cutoff", "fast"])
    assert code == 2 and "--cutoff must be" in capsys.readouterr().err
    code = main(["velocity", str(lvm_run), "--channel", "motor_angle", "--rig", str(rig),
                 "--cutoff", "5000"])
    assert code == 2 and "Nyquist" in capsys.readouterr().err


def test_spectrum_plot_is_written_atomically(lvm_run, rig, capsys, tmp_path, monkeypatch):
    # a figure that fails half-way must leave the old file as it was, and no temporary
    # file behind (vibelab.io.output); a missing folder is one error line, exit 2
    from matplotlib.figure import Figure

    png = tmp_path / "s.png"
    png.write_bytes(b"old figure")

    def broken(self, fname, **kw):
        (open(fname, "wb") if isinstance(fname, (str, bytes)) or hasattr(fname, "__fspath__")
         else fname).write(b"half a PNG")
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    argv = ["spectrum", str(lvm_run), "--channel", "accel_bearing_y", "--rig", str(rig),
            "--plot", str(png)]
    with pytest.raises(RuntimeError, match="disk full"):
        main(argv)
    assert png.read_bytes() == b"old figure"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["rig.toml", "run.lvm", "s.png"])
    monkeypatch.undo()
    assert main(argv[:-1] + [str(tmp_path / "no_such_dir" / "s.png")]) == 2
    err = capsys.readouterr().err
    assert "folder to write into does not exist" in err and err.count("\n") == 1
