"""``vibelab.identify.next_runs``: the runs to record next, from the system summaries.

Each rule is checked on a summary built by hand, against the numbers worked out in the
comments; the TOML form is read back by the project's own runs.toml reader, and every
proposed run passes the simulator's parameter checks (so it can be recorded or simulated
as written).
"""

from __future__ import annotations

import math

import pytest

from vibelab.drive import experiments as E
from vibelab.errors import ParameterError
from vibelab.identify.next_runs import NEXT_RUNS_HEADER, next_runs, next_runs_toml
from vibelab.io.manifests import parse_runs

DRIVE = {
    "avoid_bands_rad_s": [[6.87, 11.27]],
    "displacement_bands": {"unreliable_rad_s": [25.0, 30.0]},
    "max_jump_curve": [
        {"initial_velocity_rad_s": 0.0, "max_survived_jump_rad_s": 25.0,
         "min_stalled_jump_rad_s": 26.0},
        {"initial_velocity_rad_s": 12.0, "max_survived_jump_rad_s": 15.0,
         "min_stalled_jump_rad_s": None},
        {"initial_velocity_rad_s": 32.0, "max_survived_jump_rad_s": None,
         "min_stalled_jump_rad_s": 4.0},
    ],
    "ppf": {"omega_max_rad_s": 26.0, "alpha_rate": 25.0, "dead_zone": 1245.0, "k_ppf": 1.0},
    "stall_velocities_rad_s": [27.72, 27.74],
    "stall_velocity_rad_s": 27.72,
    "rotor": {"natural_frequency_hz": 111.9},
}


def by(runs, experiment):
    return [r for r in runs if r["experiment"] == experiment]


def test_a_finer_sweep_around_each_band():
    runs = next_runs({"drive": DRIVE})
    (sweep,) = by(runs, "vibration_sweep")
    # (11.27 - 6.87) / 8 plateaus = 0.55 rad/s; two plateaus beyond each edge
    assert sweep["params"] == {"start_velocity_rad_s": 5.77, "end_velocity_rad_s": 12.37,
                               "velocity_step_rad_s": 0.55, "dwell_s": 0.5}
    assert "[6.87, 11.27]" in sweep["why"]
    # a sweep was run (bands known): no resonance guess from the single step
    assert all("single-step ring" not in r["why"] for r in runs)


def test_moves_inside_the_unreliable_displacement_band():
    runs = next_runs({"drive": DRIVE})
    v = [r["params"]["velocity_rad_s"] for r in by(runs, "displacement_validation")]
    assert v == [25.83, 26.67, 27.5, 28.33, 29.17]  # 25 + 5 k / 6, k = 1..5


def test_without_a_sweep_moves_around_the_full_step_resonance():
    # step rate = ring frequency: omega = 2 pi f_n / N = 2 pi 242.3 / 200 = 7.612 rad/s
    runs = next_runs({"motor": {"avoid_bands_rad_s": None,
                                "rotor": {"natural_frequency_hz": 242.3}}})
    v = [r["params"]["velocity_rad_s"] for r in by(runs, "displacement_validation")]
    omega = 2 * math.pi * 242.3 / 200
    assert v == pytest.approx([0.8 * omega, 0.9 * omega, omega, 1.1 * omega, 1.2 * omega],
                              abs=0.005)  # rounded to 0.01 rad/s
    # a 400-step motor has its resonance at half the velocity
    v400 = [r["params"]["velocity_rad_s"]
            for r in by(next_runs({"motor": {"rotor": {"natural_frequency_hz": 242.3}}},
                                  steps_per_rev=400), "displacement_validation")]
    assert v400[2] == pytest.approx(omega / 2, abs=0.005)


def test_jumps_around_the_max_jump_boundary():
    runs = by(next_runs({"drive": DRIVE}), "max_acceleration")
    got = [(r["params"]["initial_velocity_rad_s"], r["params"]["target_velocity_rad_s"])
           for r in runs]
    assert got == [(0.0, 25.0), (0.0, 25.5), (0.0, 26.0),  # both bounds and between
                   (12.0, 28.0), (12.0, 29.0), (12.0, 31.75),  # no stall: above 15
                   (32.0, 34.0), (32.0, 35.0)]  # nothing survived: below 4
    assert "no jump stalled" in runs[3]["why"] and "every jump tried stalled" in runs[6]["why"]


def test_a_ppf_grid_around_the_proposed_configuration():
    runs = by(next_runs({"drive": DRIVE}), "ppf_tuning")
    grid = [(r["params"]["omega_max_rad_s"], r["params"]["alpha_rate"]) for r in runs]
    assert grid == [(26.0, 25.0), (24.7, 25.0), (27.3, 25.0), (26.0, 17.5), (26.0, 35.0)]
    assert all(r["params"]["dead_zone"] == 1245.0 for r in runs)


def test_another_ramp_while_fewer_than_three_measured_the_stall():
    (ramp,) = by(next_runs({"drive": DRIVE}), "max_velocity")
    assert ramp["params"] == {"start_velocity_rad_s": 26.334, "end_velocity_rad_s": 31.878,
                              "ramp_rate_rad_s2": 1.0,
                              "approach_rate_rad_s2":
                                  E.MAX_VELOCITY_APPROACH["drive"]["approach_rate_rad_s2"]}
    three = {**DRIVE, "stall_velocities_rad_s": [27.7, 27.8, 27.9]}
    assert by(next_runs({"drive": three}), "max_velocity") == []


def test_the_toml_reads_back_with_a_why_before_each_run():
    runs = next_runs({"drive": DRIVE, "motor": {"rotor": {"natural_frequency_hz": 242.3}}},
                     suffix=".csv")
    text = next_runs_toml(runs)
    assert text.startswith(NEXT_RUNS_HEADER)
    camp = parse_runs(text)
    assert [(r.file, r.experiment, r.system, dict(r.params)) for r in camp] == \
        [(r["file"], r["experiment"], r["system"], r["params"]) for r in runs]
    lines = text.splitlines()
    starts = [i for i, line in enumerate(lines) if line == "[[runs]]"]
    assert len(starts) == len(runs)
    assert all(lines[i - 1].startswith("# why: ") for i in starts)
    assert len({r["file"] for r in runs}) == len(runs)
    assert all(r["file"].startswith("next_") and r["file"].endswith(".csv") for r in runs)
    # every proposal is a run the simulator (and so a bench) can do as written
    for r in runs:
        p = E._check_params(r["experiment"], r["params"])
        E._check_size(r["experiment"], p, 1000.0, 2 * math.pi / 200, 1, E.SimOptions())
    # nothing to propose: a comment, no [[runs]]
    assert "[[runs]]" not in next_runs_toml([])


def test_missing_or_odd_summary_keys_are_skipped():
    assert next_runs({"motor": {}}) == []
    odd = {"avoid_bands_rad_s": [[3.0, 2.0], "x", [1.0]], "max_jump_curve": [None, {}],
           "ppf": {"omega_max_rad_s": float("nan"), "alpha_rate": 25.0},
           "displacement_bands": {"unreliable_rad_s": None}, "stall_velocity_rad_s": None}
    assert next_runs({"drive": odd}) == []


def test_bad_arguments():
    with pytest.raises(ParameterError, match="system must be 'motor' or 'drive'"):
        next_runs({"rotor": {}})
    with pytest.raises(ParameterError, match="steps_per_rev must be a whole number >= 1"):
        next_runs({}, steps_per_rev=0)
    with pytest.raises(ParameterError, match=r"suffix must be '\.tdms' or '\.csv'"):
        next_runs({}, suffix=".txt")
