"""A library's warning is shown only when it means something for the user's numbers:
nptdms's RTD scaling makes numpy warn "'where' used without 'out', expect uninitialized
memory" on every channel with a temperature below 0 degC, whose values are right."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from nptdms import ChannelObject, GroupObject, TdmsWriter

from vibelab import io
from vibelab.cli import main

# Pt100 to IEC 60751: Callendar-Van Dusen coefficients, R0 = 100 ohm
A, B, C, R0 = 3.9083e-3, -5.775e-7, -4.183e-12, 100.0
EXCITATION = 1e-3  # [A]


def callendar_van_dusen(t_c):
    """R(T) [ohm] of a Pt100 (IEC 60751): the C term only below 0 degC."""
    t = np.asarray(t_c, dtype=float)
    return R0 * (1 + A * t + B * t**2 + np.where(t < 0, C * (t - 100) * t**3, 0.0))


def rtd_file(path, temps):
    """A DAQmx-style RTD channel: volts across the Pt100 at 1 mA, with NI_Scale RTD
    properties (nptdms applies the scaling when it reads)."""
    s = "NI_Scale[1]_RTD_"
    props = {"NI_Number_Of_Scales": 2, "NI_Scale[1]_Scale_Type": "RTD",
             f"{s}Current_Excitation": EXCITATION, f"{s}R0_Nominal_Resistance": R0,
             f"{s}A": A, f"{s}B": B, f"{s}C": C, f"{s}Lead_Wire_Resistance": 0.0,
             f"{s}Resistance_Configuration": 4, f"{s}Input_Source": 0xFFFFFFFF,
             "wf_increment": 0.1, "wf_start_offset": 0.0, "unit_string": "Deg C"}
    volts = EXCITATION * callendar_van_dusen(temps)
    with TdmsWriter(path) as w:
        w.write_segment([GroupObject("Temp"), ChannelObject("Temp", "RTD0", volts,
                                                            properties=props)])
    return path


def test_rtd_below_zero_reads_right_without_a_warning(tmp_path):
    temps = np.linspace(-40.0, 60.0, 101)
    path = rtd_file(tmp_path / "rtd.tdms", temps)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec = io.read(path)
    assert [str(w.message) for w in caught] == []
    assert rec.units == ("degC",)
    # nptdms inverts the quadratic above 0 degC and solves the quartic below: against
    # the forward equation the round trip is exact to float rounding (1e-9 degC)
    np.testing.assert_allclose(rec["RTD0"], temps, rtol=0, atol=1e-9)


def test_the_cli_shows_no_warning_for_it(tmp_path, capsys):
    path = rtd_file(tmp_path / "rtd.tdms", np.linspace(-20.0, 20.0, 50))
    assert main(["levels", str(path), "--channel", "RTD0", "--json"]) == 0
    err = capsys.readouterr().err
    assert "where" not in err and "warning" not in err


def test_other_library_warnings_still_show(tmp_path):
    # the filter is for that one message from nptdms.scaling: another warning raised
    # while reading (here a UserWarning from the same module name pattern's neighbour)
    # is not swallowed
    from vibelab.io import tdms as T

    with pytest.warns(UserWarning, match="something else"):
        with T._verified_library_warnings():
            warnings.warn("something else", UserWarning, stacklevel=1)
