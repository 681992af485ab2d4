"""The thesis's published identification results, as data, with where each comes from.

J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014. Values are transcribed as
printed; where the print is inconsistent the note says so. The tests fit them with
:mod:`vibelab.identify` and put the fits and the chosen values next to the thesis's.
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["TABLE_5_1", "TABLE_5_2", "TABLE_5_3", "STALL_VELOCITY", "CHOSEN_JUMP",
           "EQ_5_1", "FIG_5_4_BANDS", "PPF_PARAMETERS", "CONTROLLERS",
           "CALIBRATION_TARGETS", "TARGET_KEYS"]

#: Table 5-1 (p. 63): FFC set-point, measured velocity and their difference. [rad/s]
#: The measured column is rounded to three figures; the difference column was computed
#: from more (for 2 and 5 rad/s it prints "10^-4" and "10^-3" where the rounded columns
#: differ by 0.01), so the difference column is the data.
TABLE_5_1 = MappingProxyType({
    "setpoint_rad_s": (0.0, 2.0, 5.0, 10.0, 20.0, 30.0, 40.0),
    "measured_rad_s": (0.0, 1.99, 4.99, 9.97, 19.8, 29.5, 39.2),
    "difference_rad_s": (0.0, 1e-4, 1e-3, 0.03, 0.25, 0.53, 0.83),
    "r_squared": 0.999,
    "source": "Cloutier 2014, Table 5-1 and eq. 5.1, section 5.1.3",
})

#: Eq. 5.1 as its print is best read: difference = -1e-5 v^3 + 0.001 v^2 - 0.006 v
#: (printed "(-103 w3 + 0.001 w2 - 0.006 w) - w"; the exponent of the first coefficient
#: is lost). Read so, it gives 0.72 rad/s at 40 rad/s, not the table's 0.83.
EQ_5_1 = MappingProxyType({"coefficients_v1_v2_v3": (-0.006, 0.001, -1e-5),
                           "source": "Cloutier 2014, eq. 5.1 (p. 63), as read"})

#: Table 5-2 (p. 70): the motor alone (PMSM): initial velocity, largest target reached
#: in one step, and the difference (the max jump, rad/s per step). [rad/s]
TABLE_5_2 = MappingProxyType({
    "initial_velocity_rad_s": (0.0, 4.0, 6.0, 8.0, 8.5, 9.0, 10.0, 12.0, 16.0, 20.0, 24.0),
    "maximum_velocity_rad_s": (30.0, 42.0, 32.5, 32.0, 33.0, 35.0, 38.0, 42.6, 48.2, 50.0,
                               51.5),
    "difference_rad_s": (30.0, 38.0, 26.5, 24.0, 24.5, 26.0, 28.0, 30.6, 32.2, 30.0, 27.5),
    "ignored_initial_velocity_rad_s": 4.0,  # "will be ignored" (section 5.2.2)
    "source": "Cloutier 2014, Table 5-2 and Fig. 5-12, section 5.2.2",
})

#: Table 5-3 (p. 70): the feed drive (FDS, motor + ball screw), as Table 5-2. [rad/s]
TABLE_5_3 = MappingProxyType({
    "initial_velocity_rad_s": (0.0, 4.0, 8.0, 12.0, 16.0, 20.0, 24.0, 28.0, 32.0),
    "maximum_velocity_rad_s": (40.5, 41.5, 42.5, 44.5, 45.5, 48.4, 51.0, 53.1, 55.0),
    "difference_rad_s": (40.5, 37.5, 34.5, 32.5, 29.5, 28.4, 27.0, 25.1, 23.0),
    "source": "Cloutier 2014, Table 5-3 and Fig. 5-13, section 5.2.2",
})

#: Stall (maximum) velocities and the practical maxima with the 5 % margin. [rad/s]
STALL_VELOCITY = MappingProxyType({
    "motor": {"stall_rad_s": 56.7, "practical_rad_s": 53.9},
    "drive": {"stall_rad_s": 62.85, "practical_rad_s": None},  # "5 %" below, not printed
    "source": "Cloutier 2014, section 5.2.1",
})

#: Accelerations the thesis chose. [rad/s per step] The motor's 27.5 is "the minimum"
#: of its parabola over 0-24 rad/s (the value at 24 rad/s), although its own Table 5-2
#: has 24 at 8 rad/s; the drive's 25 is "based on the minimum observed", although Table
#: 5-3's minimum is 23.0 at 32 rad/s.
CHOSEN_JUMP = MappingProxyType({"motor": 27.5, "drive": 25.0,
                                "source": "Cloutier 2014, section 5.2.2"})

#: Fig. 5-4 (p. 64): the FFC's displacement outcome against velocity, perfect below 22.8,
#: unreliable from 22.8 to 28.6, fails above 28.6 rad/s (the band edges as quoted by the
#: thesis's section 5.1.2 discussion of the figure). [rad/s]
FIG_5_4_BANDS = MappingProxyType({"perfect_below_rad_s": 22.8, "fails_above_rad_s": 28.6,
                                  "source": "Cloutier 2014, Fig. 5-4, section 5.1.2"})

#: Tables 5-4 (p. 72, motor alone) and 5-5 (p. 73, feed drive): the PPF parameters used
#: in feedback, each with the velocity or acceleration measured with it. The thesis
#: names the acceleration parameter "Acceleration Rate" (5-4) and "Maximum Acceleration"
#: (5-5); both are the ramp divisor alpha_rate of eq. 3.14. [1, rad/s, rad/s^2]
PPF_PARAMETERS = MappingProxyType({
    "motor": {"alpha_rate": 25.0, "measured_acceleration_rad_s2": 400.0,
              "omega_max_rad_s": 80.0, "measured_velocity_rad_s": 58.0},
    "drive": {"alpha_rate": 35.0, "measured_acceleration_rad_s2": 300.0,
              "omega_max_rad_s": 60.0, "measured_velocity_rad_s": 64.0},
    "source": "Cloutier 2014, Tables 5-4 and 5-5, section 5.3.1",
})

#: Tables 5-6 to 5-9 (pp. 75-78): the feedback controllers, one row per gain setting:
#: (kp, kd, peak time [s], settling time [s], overshoot [%], stability as printed).
#: "NA" is None; Table 5-7, 5-8 and 5-9 print no peak time (None), the P tables no kd (0).
CONTROLLERS = MappingProxyType({
    "motor": {
        "p": ((0.8, 0.0, None, 1.876, None, "stable"), (1.0, 0.0, None, 1.500, None, "stable"),
              (2.5, 0.0, 1.379, 1.206, None, "stable"), (3.0, 0.0, 1.278, 1.175, None, "stable"),
              (4.0, 0.0, 1.157, 1.171, None, "stable"), (5.0, 0.0, 1.130, 1.122, None, "stable"),
              (7.0, 0.0, 1.103, 1.095, None, "stable"),
              (10.0, 0.0, 1.080, 1.059, None, "unstable")),
        "pd": ((4.0, 0.1, None, 1.171, None, "stable"), (4.0, 1.0, None, 1.190, None, "stable"),
               (4.0, 2.0, None, 1.190, None, "stable"), (4.0, 5.0, None, 1.204, None, "stable"),
               (4.0, 10.0, None, 1.280, None, "stable"), (4.0, 30.0, None, None, None, "stable"),
               (4.0, 40.0, None, None, None, "unstable"),
               (6.0, 0.1, None, 1.112, None, "stable"), (6.0, 1.0, None, 1.112, None, "stable"),
               (6.0, 5.0, None, 1.181, None, "stable"), (6.0, 10.0, None, 1.259, None, "stable"),
               (10.0, 0.1, None, 1.086, None, "stable"),
               (10.0, 1.0, None, 1.091, None, "stable"),
               (10.0, 5.0, None, 1.108, None, "stable"),
               (10.0, 10.0, None, 1.110, None, "stable"),
               (25.0, 5.0, None, None, None, "unstable"),
               (50.0, 5.0, None, None, None, "unstable")),
        "chosen": {"controller": "p", "kp": 7.0, "settling_time_s": 1.095},
    },
    "drive": {
        "p": ((1.0, 0.0, None, 1.606, None, "stable"), (2.5, 0.0, None, 0.881, None, "stable"),
              (3.0, 0.0, None, 0.758, None, "stable"), (4.0, 0.0, None, 0.593, None, "stable"),
              (5.0, 0.0, None, 0.519, None, "stable"),
              (7.0, 0.0, None, 1.344, 12.0, "marginally stable"),
              (10.0, 0.0, None, 1.429, 22.0, "marginally stable")),
        "pd": ((3.0, 1.0, None, 1.307, None, "stable"), (3.0, 2.0, None, 1.324, None, "stable"),
               (3.0, 4.0, None, 1.463, None, "stable"), (3.0, 10.0, None, 1.487, None, "stable"),
               (3.0, 20.0, None, 1.097, None, "stable"), (7.0, 1.0, None, 1.115, None, "stable"),
               (7.0, 3.0, None, 1.122, None, "stable"), (7.0, 6.0, None, 1.122, None, "stable"),
               (10.0, 1.0, None, 1.183, 21.0, "stable"),
               (10.0, 5.0, None, 1.085, None, "stable")),
        "chosen": {"controller": "p", "kp": 5.0, "settling_time_s": 0.519},
    },
    "columns": ("kp", "kd", "peak_time_s", "settling_time_s", "overshoot_percent",
                "stability"),
    "source": "Cloutier 2014, Tables 5-6 (motor P), 5-7 (drive P), 5-8 (motor PD) and 5-9 "
              "(drive PD), sections 5.3.2-5.3.3",
})


# --------------------------------------------------------------------------- calibration
#: The keys of one calibration target (:data:`CALIBRATION_TARGETS`), in order.
TARGET_KEYS = ("name", "system", "value", "sigma", "at", "source")


def _sigma(printed: str, *, half_grid: bool = False) -> float:
    """The standard uncertainty a printed value carries from its print alone. [its unit]

    Half a unit of the last printed place (the rounding bound: the value before
    rounding lay within it). ``half_grid``: the max-jump tables step their trial targets
    by 0.5 rad/s (30, 32.5, 33, 40.5, 41.5 ...), so a whole or half value there is known
    to the 0.5 grid (sigma 0.25), and only a print with another tenths digit, or an
    explicit ".0" (50.0, 51.0), to 0.1 (sigma 0.05). A bare power of ten ("10^-4",
    Table 5-1) gives the order only: sigma is the value itself.
    """
    if "^" in printed:
        return float(_value(printed))
    whole, _, frac = printed.partition(".")
    if half_grid and frac in ("", "5"):
        return 0.25
    return 0.5 * 10.0 ** -len(frac)


def _value(printed: str) -> float:
    """The number a print stands for ("10^-4" is 1e-4)."""
    if "^" in printed:
        base, _, exponent = printed.partition("^")
        return float(base) ** float(exponent)
    return float(printed)


def _target(name: str, system: str, printed: str, source: str, at: float | None = None,
            **kw) -> dict:
    return {"name": name, "system": system, "value": _value(printed),
            "sigma": _sigma(printed, **kw), "at": at, "source": source}


#: The maximum velocities of Tables 5-2 and 5-3 as printed (the tables above hold their
#: values): a max jump is that maximum less the initial velocity, which was set, so its
#: uncertainty is the maximum's.
_MAXIMA_PRINTED = {
    "motor": ("30", "42", "32.5", "32", "33", "35", "38", "42.6", "48.2", "50.0", "51.5"),
    "drive": ("40.5", "41.5", "42.5", "44.5", "45.5", "48.4", "51.0", "53.1", "55.0"),
}
#: Table 5-1's difference column as printed (its "10^-4" and "10^-3" are powers of ten).
_SHORTFALL_PRINTED = ("0", "10^-4", "10^-3", "0.03", "0.25", "0.53", "0.83")

#: What the thesis measured on its bench, as targets for calibrating the simulated twin:
#: a tuple of plain dicts with the keys :data:`TARGET_KEYS`, SI, the unit in the name.
#:
#: ``value`` is as printed; ``sigma`` is the uncertainty of the print alone
#: (:func:`_sigma`: half a unit of the last printed place; the max-jump tables' whole and
#: half values on their 0.5 rad/s grid; a bare power of ten known to its order), a lower
#: bound on the measurement's own uncertainty, which the thesis does not state. ``at``
#: is where the target was measured, None when nowhere in particular:
#:
#: ===================================== ====== ========================================
#: name                                  system at
#: ===================================== ====== ========================================
#: ``stall_velocity_rad_s``              both   None (slow ramp to the slip; 5.2.1)
#: ``max_jump_rad_s``                    both   initial velocity [rad/s] (Tables 5-2/3)
#: ``velocity_shortfall_rad_s``          motor  FFC set-point [rad/s] (Table 5-1)
#: ``displacement_perfect_below_rad_s``  motor  None (Fig. 5-4)
#: ``displacement_fails_above_rad_s``    motor  None (Fig. 5-4)
#: ``ppf_velocity_rad_s``                both   the PPF's omega_max [rad/s] (5-4/5-5)
#: ``ppf_acceleration_rad_s2``           both   the PPF's alpha_rate [1] (5-4/5-5)
#: ===================================== ====== ========================================
#:
#: Left out, and why: Table 5-2's row at 4 rad/s (section 5.2.2: "will be ignored");
#: Table 5-1's set-point 0 (nothing moves); the ring frequencies 35 Hz (motor) and
#: 138 Hz (screw system), which section 6.1 says "the models adapted from the literature
#: identified" (predictions, not measurements; no single-step ring was measured on the
#: bench); the 13 rad/s resonance and the 74 rad/s critical velocity (section 6.1, no
#: measurement printed with them, and 74 rad/s is eq. 3.4's value, not a whirl speed).
#: The PPF rows come from a firmware the thesis says had "timing issues" (section 5.3.1),
#: and the drive's 64 rad/s under the PPF exceeds its own 62.85 rad/s stall: a fit that
#: cannot meet both should say so rather than be forced. The 400 and 300 rad/s^2 are
#: read to the hundred (their zeros are not significant): sigma 50.
CALIBRATION_TARGETS = (
    _target("stall_velocity_rad_s", "motor", "56.7", "Cloutier 2014, section 5.2.1"),
    _target("stall_velocity_rad_s", "drive", "62.85", "Cloutier 2014, section 5.2.1"),
    *({**_target("max_jump_rad_s", system, printed,
                 f"Cloutier 2014, {table}, section 5.2.2", at=v0, half_grid=True),
       "value": round(_value(printed) - v0, 9)}
      for system, table, ref in (("motor", "Table 5-2", TABLE_5_2),
                                 ("drive", "Table 5-3", TABLE_5_3))
      for v0, printed in zip(ref["initial_velocity_rad_s"], _MAXIMA_PRINTED[system],
                             strict=True)
      if v0 != ref.get("ignored_initial_velocity_rad_s")),
    *(_target("velocity_shortfall_rad_s", "motor", printed,
              "Cloutier 2014, Table 5-1, section 5.1.3", at=v)
      for v, printed in zip(TABLE_5_1["setpoint_rad_s"], _SHORTFALL_PRINTED, strict=True)
      if v > 0),
    _target("displacement_perfect_below_rad_s", "motor", "22.8",
            "Cloutier 2014, Fig. 5-4, section 5.1.2"),
    _target("displacement_fails_above_rad_s", "motor", "28.6",
            "Cloutier 2014, Fig. 5-4, section 5.1.2"),
    _target("ppf_velocity_rad_s", "motor", "58", "Cloutier 2014, Table 5-4, section 5.3.1",
            at=80.0),
    _target("ppf_velocity_rad_s", "drive", "64", "Cloutier 2014, Table 5-5, section 5.3.1",
            at=60.0),
    {**_target("ppf_acceleration_rad_s2", "motor", "400",
               "Cloutier 2014, Table 5-4, section 5.3.1", at=25.0), "sigma": 50.0},
    {**_target("ppf_acceleration_rad_s2", "drive", "300",
               "Cloutier 2014, Table 5-5, section 5.3.1", at=35.0), "sigma": 50.0},
)
