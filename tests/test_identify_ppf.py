"""PpfConfig, ppf_<system>.toml / .h: write -> load round trips and validation."""

import pytest

from vibelab.drive.firmware import PpfConfig as FirmwarePpf
from vibelab.errors import ConfigError, ParameterError
from vibelab.identify import PpfConfig, load_ppf, write_ppf


def _cfg(**kw):
    base = dict(omega_max_rad_s=55.1, alpha_rate=25.0, dead_zone=500.0, k_ppf=1.0,
                ramp_period_s=0.01, system="motor", practical_max_velocity_rad_s=55.1,
                acceleration_rad_s_per_step=24.0, acceleration_rad_s2=440.8,
                avoid_bands_rad_s=((12.0, 14.5),))
    base.update(kw)
    return PpfConfig(**base)


def test_toml_round_trip_is_exact(tmp_path):
    cfg = _cfg()
    write_ppf(cfg, tmp_path / "ppf_motor.toml", tmp_path / "ppf_motor.h",
              provenance={"rig": "thesis", "runs": ["a.tdms", "b.tdms"]})
    back = load_ppf(tmp_path / "ppf_motor.toml")
    assert back == cfg  # floats are written with repr: exact
    assert isinstance(back, FirmwarePpf)  # the simulator runs it as it is
    # the bands too: the firmware honours them (a ramp level never dwells in one)
    assert back.firmware() == FirmwarePpf(55.1, 25.0, 500.0, 1.0, 0.01, ((12.0, 14.5),))
    assert back.provenance["runs"] == ["a.tdms", "b.tdms"]
    assert "vibelab_version" in back.provenance and "created_utc" in back.provenance
    text = (tmp_path / "ppf_motor.toml").read_text()
    assert text.index("[ppf]") < text.index("[provenance]")
    for key in ("system = \"motor\"", "omega_max_rad_s = 55.1", "k_ppf = 1.0",
                "alpha_rate = 25.0", "ramp_period_s = 0.01", "dead_zone = 500",
                "full_scale = 32767", "avoid_bands_rad_s = [[12.0, 14.5]]"):
        assert key in text
    h = (tmp_path / "ppf_motor.h").read_text()
    assert "#define PPF_DEAD_ZONE            500" in h
    assert "#define PPF_ALPHA_RATE           25" in h
    assert "PPF_AVOID_BANDS_RAD_S[1][2] = {{12.0f, 14.5f}}" in h
    assert h.count("#ifndef VIBELAB_PPF_MOTOR_H") == 1


def test_header_compiles_when_a_c_compiler_is_there(tmp_path):
    import shutil
    import subprocess

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    write_ppf(_cfg(), tmp_path / "p.toml", tmp_path / "ppf_motor.h")
    (tmp_path / "m.c").write_text('#include "ppf_motor.h"\nint main(void){return '
                                  '(int)(PPF_OMEGA_MAX_RAD_S + PPF_AVOID_BANDS_RAD_S[0][1]) '
                                  '- 69;}\n')
    subprocess.run([cc, "-Wall", "-Werror", "-o", str(tmp_path / "m"), str(tmp_path / "m.c")],
                   check=True, cwd=tmp_path)
    assert subprocess.run([str(tmp_path / "m")]).returncode == 0  # 55.1 + 14.5 -> 69


@pytest.mark.parametrize("text, match", [
    ("[ppf\n", "not valid TOML"),
    ("[other]\nx = 1\n", "no \\[ppf\\] table"),
    ("[ppf]\nsystem = \"motor\"\n", "no omega_max_rad_s"),
    ("[ppf]\nsystem = \"lathe\"\nomega_max_rad_s = 50.0\n", "system must be"),
    ("[ppf]\nsystem = \"motor\"\nomega_max_rad_s = \"fast\"\n", "omega_max_rad_s must be a number"),
    ("[ppf]\nsystem = \"motor\"\nomega_max_rad_s = -5.0\n", "omega_max_rad_s"),
    ("[ppf]\nsystem = \"motor\"\nomega_max_rad_s = 50.0\nalpha_rate = 0.5\n", "alpha_rate"),
    ("[ppf]\nsystem = \"motor\"\nomega_max_rad_s = 50.0\nspeed = 3\n", "unknown key"),
    ("[ppf]\nsystem = \"motor\"\nomega_max_rad_s = 50.0\navoid_bands_rad_s = [1, 2]\n",
     "list of \\[low, high\\]"),
    ("[ppf]\nsystem = \"motor\"\nomega_max_rad_s = 50.0\navoid_bands_rad_s = [[3.0, 1.0]]\n",
     "avoid band"),
    ("[ppf]\nsystem = \"motor\"\nomega_max_rad_s = 50.0\nfull_scale = 1000\n", "full_scale"),
    ("[ppf]\nsystem = \"motor\"\nomega_max_rad_s = 50.0\ndead_zone = 40000\n", "dead_zone"),
    ("[ppf]\nsystem = \"motor\"\nomega_max_rad_s = 50.0\n[provenance]\n", None),
])
def test_load_ppf_names_the_key(tmp_path, text, match):
    p = tmp_path / "ppf.toml"
    p.write_text(text)
    if match is None:
        assert load_ppf(p).omega_max_rad_s == 50.0
        return
    with pytest.raises(ConfigError, match=match):
        load_ppf(p)


def test_load_ppf_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_ppf(tmp_path / "nope.toml")


def test_config_validation():
    with pytest.raises(ParameterError, match="system"):
        _cfg(system="x")
    with pytest.raises(ParameterError, match="acceleration_rad_s2"):
        _cfg(acceleration_rad_s2=-1.0)
    with pytest.raises(ParameterError, match="must be a vibelab.identify.PpfConfig"):
        write_ppf({"omega_max_rad_s": 50.0}, "x.toml")
    with pytest.raises(ParameterError, match="no system"):  # the file is named for it
        write_ppf(FirmwarePpf(), "x.toml")
    assert _cfg().k_ppf == 1.0
    assert _cfg().ramp_acceleration_rad_s2() == pytest.approx(2 * 55.1 / 0.25)


def test_write_ppf_refuses_a_protected_input(tmp_path):
    from vibelab.io.output import protecting

    target = tmp_path / "run.tdms"
    target.write_text("data")
    with protecting([target]), pytest.raises(ParameterError):
        write_ppf(_cfg(), target)
    assert target.read_text() == "data"
