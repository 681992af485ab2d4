"""One PpfConfig for the firmware and identification, and one name for K_PPF (k_ppf).

The checks are against closed forms (eq. 3.13's full-scale velocity, the chatter
criterion's loop gain, eq. 3.14's per-update jump, the dead zone's counts) and against
the file each configuration was read from (a round trip reproduces its text).
"""

import dataclasses
import math
import warnings

import pytest

import vibelab.drive.firmware as fw
import vibelab.drive.firmware.ppf as fw_ppf
import vibelab.identify as identify
import vibelab.identify.ppf as id_ppf
from vibelab.drive.firmware import U_MAX, PpfConfig, ppf_velocity
from vibelab.errors import ParameterError
from vibelab.identify.system import choose_alpha_rate, dead_zone


def test_identify_s_ppf_config_is_the_firmware_s_class():
    assert identify.PpfConfig is PpfConfig is fw_ppf.PpfConfig is id_ppf.PpfConfig
    assert not PpfConfig.__subclasses__()  # no second class derived from it
    # what identification adds is carried by the one class ...
    cfg = identify.PpfConfig(omega_max_rad_s=30.0, system="drive",
                             practical_max_velocity_rad_s=30.0, provenance={"rig": "r"})
    assert isinstance(cfg, fw.PpfConfig) and cfg.system == "drive"
    # ... and the firmware's view drops it: two proposals the firmware runs alike are equal
    other = dataclasses.replace(cfg, system="motor", practical_max_velocity_rad_s=None,
                                provenance={})
    assert cfg != other and cfg.firmware() == other.firmware() == PpfConfig(30.0)
    assert hash(cfg.firmware()) == hash(PpfConfig(30.0))
    assert cfg.firmware().provenance == {} and cfg.firmware().system is None


def test_k_ppf_is_eq_3_13_s_gain():
    # eq. 3.13 with the full scale explicit: K_PPF omega_max at u = 32767
    cfg = PpfConfig(omega_max_rad_s=60.0, k_ppf=0.725)
    assert float(ppf_velocity(U_MAX, cfg)) == pytest.approx(0.725 * 60.0, rel=1e-15)
    # positional order kept: (omega_max, alpha_rate, dead_zone, K_PPF, ramp period, bands)
    assert PpfConfig(60.0, 25.0, 500.0, 0.725) == cfg
    # the ramp's full-scale reversal, 2 K omega_max / (alpha_rate T_ramp)
    assert cfg.ramp_acceleration_rad_s2() == pytest.approx(2 * 0.725 * 60.0 / (25 * 0.01))
    with pytest.raises(ParameterError, match="k_ppf"):
        PpfConfig(k_ppf=0.0)


def test_the_old_name_gain_still_works_with_a_deprecation_warning():
    with pytest.warns(DeprecationWarning, match=r"'gain' is deprecated .* vibelab 0\.2.*k_ppf"):
        cfg = PpfConfig(omega_max_rad_s=60.0, gain=0.5)
    assert cfg == PpfConfig(omega_max_rad_s=60.0, k_ppf=0.5)
    with pytest.warns(DeprecationWarning, match=r"attribute 'gain' .* 0\.2"):
        assert cfg.gain == 0.5
    with pytest.warns(DeprecationWarning), pytest.raises(ParameterError,
                                                        match="both k_ppf and gain"):
        PpfConfig(k_ppf=0.5, gain=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the new name warns about nothing
        assert PpfConfig(k_ppf=0.5).k_ppf == 0.5


def test_chatter_dead_zone_takes_k_ppf():
    # the loop gain g = K_p K_PPF omega_max N_enc / (f_fb 2 pi 32767)
    d = id_ppf.chatter_dead_zone(10.0, omega_max_rad_s=50.0, k_ppf=0.5)
    assert d["loop_gain"] == pytest.approx(10 * 0.5 * 50 * 2400 / (50 * 2 * math.pi * 32767))
    with pytest.warns(DeprecationWarning, match=r"chatter_dead_zone\(gain=\.\.\.\).*0\.2"):
        old = id_ppf.chatter_dead_zone(10.0, omega_max_rad_s=50.0, gain=0.5)
    assert old == d
    with pytest.warns(DeprecationWarning), pytest.raises(ParameterError, match="both"):
        id_ppf.chatter_dead_zone(10.0, k_ppf=0.5, gain=0.5)


def test_choose_alpha_rate_and_dead_zone_take_k_ppf():
    # eq. 3.14: a full-scale reversal 2 K omega_max over alpha_rate updates, each at most
    # the safe jump: alpha_rate = ceil(2 K omega_max / jump) = ceil(2 0.5 50 / 2) = 25
    a, _ = choose_alpha_rate(50.0, safe_jump_rad_s=2.0, k_ppf=0.5)
    assert a == 25.0 and choose_alpha_rate(50.0, safe_jump_rad_s=2.0)[0] == 50.0
    with pytest.warns(DeprecationWarning, match=r"choose_alpha_rate\(gain=\.\.\.\)"):
        assert choose_alpha_rate(50.0, safe_jump_rad_s=2.0, gain=0.5)[0] == 25.0
    # the dead zone's counts: ceil(32767 v_dz / (K omega_max)) with v_dz = 2 rad/s
    got = dead_zone([1.0, 2.0, 3.0], ["slip", "perfect", "perfect"], 40.0, k_ppf=0.8)
    assert got["counts"] == math.ceil(32767 * 2.0 / (0.8 * 40.0))
    with pytest.warns(DeprecationWarning, match=r"dead_zone\(gain=\.\.\.\)"):
        assert dead_zone([2.0], ["perfect"], 40.0, gain=0.8)["counts"] == got["counts"]


def test_a_file_needs_a_system_and_the_twin_check_a_system(tmp_path):
    from vibelab.twin import verify_ppf

    with pytest.raises(ParameterError, match="no system"):
        id_ppf.ppf_toml(PpfConfig())
    with pytest.raises(ParameterError, match="no system"):
        id_ppf.ppf_header(PpfConfig())
    with pytest.raises(ParameterError, match="names no system"):
        verify_ppf(PpfConfig(omega_max_rad_s=30.0), None)


def test_the_file_read_back_writes_the_same_text(tmp_path):
    # ppf_<system>.toml is a contract: reading a file and writing it again gives its text
    # (its [provenance] included), and the header carries K_PPF as PPF_K_PPF
    cfg = PpfConfig(omega_max_rad_s=33.85, alpha_rate=12.0, dead_zone=35.0, k_ppf=0.9,
                    system="motor", practical_max_velocity_rad_s=33.85,
                    acceleration_rad_s2=564.2, avoid_bands_rad_s=((3.1, 4.2),))
    identify.write_ppf(cfg, tmp_path / "ppf_motor.toml", tmp_path / "ppf_motor.h")
    text = (tmp_path / "ppf_motor.toml").read_text()
    back = identify.load_ppf(tmp_path / "ppf_motor.toml")
    assert back == cfg and back.k_ppf == 0.9
    assert id_ppf.ppf_toml(back) == text
    assert "k_ppf = 0.9\n" in text and "gain" not in text
    assert "#define PPF_K_PPF                0.9f" in (tmp_path / "ppf_motor.h").read_text()
    # the experiments' parameter keeps its name: simulate --ppf sets ppf_gain
    assert id_ppf.simulation_params(back, "step_response")["ppf_gain"] == 0.9


def test_simulate_ppf_refuses_a_ramp_period_the_simulated_firmware_lacks():
    # the simulated firmware's ramp runs at the MIPPF's 10 ms (thesis Appendix A)
    cfg = PpfConfig(omega_max_rad_s=30.0, ramp_period_s=0.02, system="motor")
    with pytest.raises(ParameterError, match=r"ramp runs every 0\.01 s"):
        id_ppf.simulation_params(cfg, "ppf_tuning")
    assert id_ppf.simulation_params(dataclasses.replace(cfg, ramp_period_s=0.01),
                                    "ppf_tuning")["control_signal"] == U_MAX
