"""The thesis's measurements as calibration targets (``vibelab.thesis_data.CALIBRATION_TARGETS``):
every entry well-formed, and each the same number as the thesis tables the module already holds."""

import json
import math

import pytest

from vibelab.thesis_data import (
    CALIBRATION_TARGETS,
    FIG_5_4_BANDS,
    PPF_PARAMETERS,
    STALL_VELOCITY,
    TABLE_5_1,
    TABLE_5_2,
    TABLE_5_3,
    TARGET_KEYS,
)

UNITS = ("_rad_s", "_rad_s2")


def _select(name, system=None):
    return {t["at"]: t for t in CALIBRATION_TARGETS
            if t["name"] == name and (system is None or t["system"] == system)}


def test_every_target_is_a_plain_well_formed_dict():
    assert isinstance(CALIBRATION_TARGETS, tuple) and CALIBRATION_TARGETS
    seen = set()
    for t in CALIBRATION_TARGETS:
        assert type(t) is dict and tuple(t) == TARGET_KEYS
        assert t["name"].endswith(UNITS), t  # SI, the unit in the name
        assert t["system"] in ("motor", "drive")
        assert isinstance(t["value"], float) and math.isfinite(t["value"])
        assert isinstance(t["sigma"], float) and t["sigma"] > 0 and math.isfinite(t["sigma"])
        assert t["at"] is None or (isinstance(t["at"], float) and math.isfinite(t["at"]))
        assert t["source"].startswith("Cloutier 2014, ")
        key = (t["name"], t["system"], t["at"])
        assert key not in seen, f"duplicate target {key}"
        seen.add(key)
    # plain data: what a calibration writes into its TOML/JSON as it is
    assert json.loads(json.dumps(CALIBRATION_TARGETS)) == list(CALIBRATION_TARGETS)


def test_sigma_is_the_print_resolution():
    """Each value lies on the grid its sigma says it was printed to (2 sigma a step),
    except the bare powers of ten of Table 5-1, known to their order (sigma = value)."""
    for t in CALIBRATION_TARGETS:
        if t["sigma"] == t["value"]:
            assert t["name"] == "velocity_shortfall_rad_s" and t["value"] < 0.01
            continue
        step = 2.0 * t["sigma"]
        assert step <= 100.0  # no target is printed coarser than to the hundred
        n = (t["value"] + (t["at"] if t["name"] == "max_jump_rad_s" else 0.0)) / step
        # 1e-6: float rounding of values such as 62.85 / 0.01
        assert abs(n - round(n)) < 1e-6, t
    # the examples the comment gives
    assert _select("stall_velocity_rad_s", "motor")[None]["sigma"] == 0.05  # 56.7
    assert _select("stall_velocity_rad_s", "drive")[None]["sigma"] == 0.005  # 62.85
    motor = _select("max_jump_rad_s", "motor")
    assert motor[6.0]["sigma"] == 0.25  # 32.5: the 0.5 rad/s grid of the trials
    assert motor[20.0]["sigma"] == 0.05  # 50.0: printed to the tenth
    assert _select("velocity_shortfall_rad_s")[40.0]["sigma"] == 0.005  # 0.83


def test_stall_velocities_are_section_5_2_1():
    for system in ("motor", "drive"):
        (t,) = _select("stall_velocity_rad_s", system).values()
        assert t["at"] is None
        assert t["value"] == STALL_VELOCITY[system]["stall_rad_s"]
    assert {t["value"] for t in _select("stall_velocity_rad_s").values()} <= {56.7, 62.85}


@pytest.mark.parametrize("system, table", [("motor", TABLE_5_2), ("drive", TABLE_5_3)])
def test_max_jumps_are_tables_5_2_and_5_3(system, table):
    got = _select("max_jump_rad_s", system)
    ignored = table.get("ignored_initial_velocity_rad_s")
    want = {v: d for v, d in zip(table["initial_velocity_rad_s"], table["difference_rad_s"],
                                 strict=True) if v != ignored}
    assert sorted(got) == sorted(want)
    for v0, d in want.items():
        # the difference column, to the print's last digit (0.1) and within the sigma
        assert got[v0]["value"] == pytest.approx(d, abs=1e-9)
        assert got[v0]["value"] == pytest.approx(
            table["maximum_velocity_rad_s"][table["initial_velocity_rad_s"].index(v0)] - v0,
            abs=1e-9)
    if system == "motor":  # section 5.2.2: the row at 4 rad/s "will be ignored"
        assert 4.0 not in got and ignored == 4.0


def test_velocity_shortfall_is_table_5_1():
    got = _select("velocity_shortfall_rad_s", "motor")
    want = {v: d for v, d in zip(TABLE_5_1["setpoint_rad_s"], TABLE_5_1["difference_rad_s"],
                                 strict=True) if v > 0}  # at rest nothing moves
    assert sorted(got) == sorted(want)
    for v, d in want.items():
        assert got[v]["value"] == pytest.approx(d, rel=1e-12)
    assert not _select("velocity_shortfall_rad_s", "drive")


def test_displacement_bands_are_fig_5_4():
    (lo,) = _select("displacement_perfect_below_rad_s", "motor").values()
    (hi,) = _select("displacement_fails_above_rad_s", "motor").values()
    assert lo["value"] == FIG_5_4_BANDS["perfect_below_rad_s"] == 22.8
    assert hi["value"] == FIG_5_4_BANDS["fails_above_rad_s"] == 28.6
    assert lo["value"] < hi["value"]


def test_ppf_rows_are_tables_5_4_and_5_5():
    for system in ("motor", "drive"):
        p = PPF_PARAMETERS[system]
        (v,) = _select("ppf_velocity_rad_s", system).values()
        (a,) = _select("ppf_acceleration_rad_s2", system).values()
        assert (v["at"], v["value"]) == (p["omega_max_rad_s"], p["measured_velocity_rad_s"])
        assert (a["at"], a["value"]) == (p["alpha_rate"], p["measured_acceleration_rad_s2"])


def test_no_ring_frequency_target():
    """The thesis's 35 Hz and 138 Hz are its models' predictions (section 6.1), not bench
    measurements: nothing to calibrate to (a target in Hz would be one)."""
    assert not [t for t in CALIBRATION_TARGETS if "hz" in t["name"].lower()]
