"""The thesis's published identification results, as data, with where each comes from.

J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014. Values are transcribed as
printed; where the print is inconsistent the note says so. The tests fit them with
:mod:`vibelab.identify` and put the fits and the chosen values next to the thesis's.
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["TABLE_5_1", "TABLE_5_2", "TABLE_5_3", "STALL_VELOCITY", "CHOSEN_JUMP",
           "EQ_5_1", "FIG_5_4_BANDS", "PPF_PARAMETERS", "CONTROLLERS"]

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
