"""A file that already holds a spectrum (LabVIEW FFT result: LVM with X in Hz)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from test_cli_signal import write_lvm

from vibelab.cli import main


def stored_fft(tmp_path, x_dimension="Frequency"):
    """|H| of two modes (40 Hz zeta 0.02, 150 Hz zeta 0.01) and a 60 Hz line, 0.05 Hz bins
    to 500 Hz, as LabVIEW writes an FFT: X0 = 0, Delta_X = the bin spacing."""
    df = 0.05
    f = np.arange(0, 500, df)
    mag = np.zeros_like(f)
    for fn, z, a in ((40.0, 0.02, 1.0), (150.0, 0.01, 0.5)):
        r = f / fn
        mag += a / np.abs(1 - r * r + 2j * z * r)
    mag[np.argmin(np.abs(f - 60.0))] += 30.0  # a one-bin line
    path = write_lvm(tmp_path / "fft.lvm", [mag], ["Acceleratio"], ["g"], df)
    if x_dimension != "Time":
        path.write_text(path.read_text(encoding="utf-8").replace(
            "X_Dimension\tTime", f"X_Dimension\t{x_dimension}"), encoding="utf-8")
    return path


def test_spectrum_of_a_stored_fft_reads_its_peaks(tmp_path, capsys):
    path = stored_fft(tmp_path)
    assert main(["spectrum", str(path), "--channel", "Acceleratio", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fs_hz"] is None and doc["resolution_hz"] == pytest.approx(0.05)
    found = {round(p["frequency_hz"]): p for p in doc["peaks"]}
    # half-power on |H|: frequency within 0.5 %, damping within 10 % (50 bins in 40 Hz's
    # half-power band); the 60 Hz line is one bin wide: no damping
    assert found[40]["damping_ratio"] == pytest.approx(0.02, rel=0.10)
    assert found[150]["damping_ratio"] == pytest.approx(0.01, rel=0.10)
    assert found[60]["damping_ratio"] is None


def test_modes_of_a_stored_fft(tmp_path, capsys):
    path = stored_fft(tmp_path)
    assert main(["modes", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert [round(m["frequency_hz"]) for m in doc["modes"]] == [40, 150]
    assert all(m["method"] == "stored spectrum" for m in doc["modes"])
    assert [round(t["frequency_hz"]) for t in doc["tones"]] == [60]
    assert "holds a spectrum" in captured.err


def test_x_unit_flag_overrides_the_header(tmp_path, capsys):
    path = stored_fft(tmp_path, x_dimension="Time")  # a header that says nothing
    assert main(["modes", str(path), "--x-unit", "Hz", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [round(m["frequency_hz"]) for m in doc["modes"]] == [40, 150]
    # --x-unit s: read as a time series at 1 / Delta_X = 20 Hz, as before
    assert main(["spectrum", str(path), "--channel", "Acceleratio", "--x-unit", "s",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fs_hz"] == pytest.approx(20.0) and not math.isnan(doc["resolution_hz"])


# ---------------------------------------------------------------- stored spectra in dB
G0 = 9.80665


def two_modes_rms_g(f):
    """|H| of the two modes of :func:`stored_fft`, read as an RMS spectrum in g."""
    mag = np.zeros_like(f)
    for fn, z, a in ((40.0, 0.02, 1.0), (150.0, 0.01, 0.5)):
        r = f / fn
        mag += a / np.abs(1 - r * r + 2j * z * r)
    return 1e-2 * mag


def db_fft(tmp_path, unit="g", name="FFT - (RMS)", x_dimension="Frequency"):
    """LabVIEW's "FFT - (RMS)" with its dB display on, as Write To Measurement File
    stores it: X_Dimension Frequency, X0 0, Delta_X the bin spacing, the values
    20 log10(|X| / 1 g) while the unit label stays the signal's ``g``."""
    df = 0.05
    f = np.arange(0, 500, df)
    mag = two_modes_rms_g(f)
    path = write_lvm(tmp_path / "fft_db.lvm", [20 * np.log10(mag)], [name], [unit], df)
    path.write_text(path.read_text(encoding="utf-8").replace(
        "X_Dimension\tTime", f"X_Dimension\t{x_dimension}"), encoding="utf-8")
    return path, f, mag


def test_a_db_spectrum_labelled_g_is_refused_naming_the_flag(tmp_path):
    from vibelab import io
    from vibelab.errors import FileFormatError

    path, _f, _mag = db_fft(tmp_path)
    # the values are -40..+10 dB: read as g they were multiplied by 9.80665
    with pytest.raises(FileFormatError, match=r"channel 'FFT - \(RMS\)' is a stored spectrum "
                                             r"in dB .*values down to -\d.*--db-ref 1g"):
        io.read(path)


def test_a_db_spectrum_with_a_stated_reference_is_converted(tmp_path):
    from vibelab import io

    path, f, mag = db_fft(tmp_path)
    rec = io.read(path, db_ref="1g")
    assert rec.units == ("m/s^2",) and rec.meta["x_dimension"] == "frequency"
    assert rec.meta["spectrum_db"]["FFT - (RMS)"]["reference"] == "1 g"
    assert rec.meta["spectrum_db"]["FFT - (RMS)"]["reference_si"] == G0
    # 6 printed decimals of dB: |d(10^(L/20))| / A = ln(10)/20 * 5e-7 = 5.8e-8
    np.testing.assert_allclose(rec["FFT - (RMS)"], G0 * mag, rtol=6e-8)
    assert rec.t0 == 0.0 and 1.0 / rec.fs == pytest.approx(0.05, rel=1e-12)


@pytest.mark.parametrize("unit, ref_si", [("dB re 1 g", G0), ("dBg", G0), ("dB(g)", G0),
                                          ("dB re 1e-3 g", 1e-3 * G0), ("dBV", 1.0)])
def test_a_unit_that_states_its_reference_needs_no_flag(tmp_path, unit, ref_si):
    from vibelab import io

    path, _f, mag = db_fft(tmp_path, unit=unit)
    rec = io.read(path)
    np.testing.assert_allclose(rec["FFT - (RMS)"], ref_si * mag, rtol=6e-8)
    assert rec.meta["spectrum_db"]["FFT - (RMS)"]["stated_by"] == f"the unit {unit!r}"


def test_a_bare_db_unit_or_name_needs_the_flag(tmp_path):
    from vibelab import io
    from vibelab.errors import FileFormatError

    path, _f, _mag = db_fft(tmp_path, unit="dB")
    with pytest.raises(FileFormatError, match=r"its unit says dB \('dB'\).*--db-ref 1g"):
        io.read(path)
    path, _f, mag = db_fft(tmp_path, unit="V", name="Spectrum dB")
    with pytest.raises(FileFormatError, match=r"its name says dB"):
        io.read(path)
    np.testing.assert_allclose(io.read(path, db_ref="1V")["Spectrum dB"], mag, rtol=6e-8)


def test_db_ref_that_cannot_be_used_is_refused(tmp_path):
    from vibelab import io
    from vibelab.errors import ParameterError

    path, _f, _mag = db_fft(tmp_path)
    with pytest.raises(ParameterError, match=r"db_ref='1 V' is in V, but channel"):
        io.read(path, db_ref="1V")
    with pytest.raises(ParameterError, match=r"db_ref='abc' is not a reference level"):
        io.read(path, db_ref="abc")
    with pytest.raises(ParameterError, match=r"reference must be a positive number"):
        io.read(path, db_ref="0 g")
    series = write_lvm(tmp_path / "series.lvm", [np.sin(np.arange(100.0))], ["a"], ["g"],
                       0.001)
    with pytest.raises(ParameterError, match=r"no channel read is a stored spectrum in dB"):
        io.read(series, db_ref="1g")


def test_a_linear_stored_spectrum_is_read_as_before_and_marked(tmp_path):
    from vibelab import io

    rec = io.read(stored_fft(tmp_path))
    assert rec.meta["x_dimension"] == "frequency" and "spectrum_db" not in rec.meta
    assert rec.units == ("m/s^2",)
    # a time series is not marked
    series = write_lvm(tmp_path / "series.lvm", [np.sin(np.arange(100.0))], ["a"], ["g"],
                       0.001)
    assert "x_dimension" not in io.read(series).meta


def test_spectrum_command_on_a_db_spectrum(tmp_path, capsys):
    path, _f, _mag = db_fft(tmp_path)
    assert main(["spectrum", str(path), "--channel", "FFT - (RMS)", "--json"]) == 2
    assert "--db-ref 1g" in capsys.readouterr().err
    assert main(["spectrum", str(path), "--channel", "FFT - (RMS)", "--db-ref", "1g",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    found = {round(p["frequency_hz"]): p for p in doc["peaks"]}
    assert doc["unit"] == "m/s^2" and {40, 150} <= set(found)
    # the 40 Hz peak of |H| is 1 / (2 zeta) = 25 (x 1e-2 g, + the 150 Hz mode's tail):
    # within 1 % of the linear value
    assert found[40]["amplitude"] == pytest.approx(G0 * two_modes_rms_g(np.array([40.0]))[0],
                                                   rel=0.01)


def test_info_on_a_stored_spectrum_reports_its_frequency_axis(tmp_path, capsys):
    path, _f, _mag = db_fft(tmp_path)
    assert main(["info", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rec = doc["recordings"][0]
    assert rec["fs_hz"] is None and rec["duration_s"] is None
    axis = rec["frequency_axis"]
    assert axis["start_hz"] == 0.0 and axis["step_hz"] == pytest.approx(0.05, rel=1e-12)
    assert axis["bins"] == 10000 and axis["span_hz"] == pytest.approx(499.95, rel=1e-12)
    assert any("--db-ref 1g" in n for n in doc["notes"])
    assert rec["channels"][0]["unit"] == "m/s^2"
    assert main(["info", str(path), "--db-ref", "1g"]) == 0
    text = capsys.readouterr().out
    assert "stored spectrum: 10000 bins from 0 Hz, step 0.05 Hz, span 499.95 Hz" in text
    assert "duration" not in text


def test_a_tdms_spectrum_waveform_in_db(tmp_path):
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    from vibelab import io

    df = 0.25
    f = np.arange(0, 400, df)
    mag = two_modes_rms_g(f)
    path = tmp_path / "spectrum.tdms"
    with TdmsWriter(path) as w:
        w.write_segment([GroupObject("FFT"), ChannelObject("FFT", "Accel", 20 * np.log10(mag),
                         properties={"wf_increment": df, "wf_start_offset": 0.0,
                                     "wf_xname": "Frequency", "wf_xunit_string": "Hz",
                                     "unit_string": "dB re 1 g"})])
    rec = io.read(path)
    assert rec.meta["x_dimension"] == "frequency"
    # float64 dB values: the conversion is exact to rounding (10^x: a few ulps)
    np.testing.assert_allclose(rec["Accel"], G0 * mag, rtol=1e-12)
    summary = io.describe(path)
    assert summary.recordings[0].frequency_axis["bins"] == f.size
