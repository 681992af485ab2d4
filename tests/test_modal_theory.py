"""Tests of vibelab.modal.predict (over vibelab.mechanics) against closed forms, catalogue
examples and a FE model."""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pytest
from fe_beam import beam_frequencies, rod_frequencies

from vibelab.errors import ConfigError, ParameterError
from vibelab.io.manifests import THESIS_RIG_TOML, parse_rig, thesis_rig
from vibelab.modal import predict as th

matplotlib.use("Agg")

RPM = 2 * math.pi / 60


# --------------------------------------------------------------------------- lateral
# Thomson, Theory of Vibration, Appendix D (6 significant figures).
PUBLISHED_BETA_L = {
    "fixed-free": (1.87510, 4.69409, 7.85476),
    "supported-supported": (math.pi, 2 * math.pi, 3 * math.pi),
    "fixed-supported": (3.92660, 7.06858, 10.21018),
    "fixed-fixed": (4.73004, 7.85320, 10.99561),
}


@pytest.mark.parametrize("mounting", th.MOUNTINGS)
def test_beam_eigenvalues_match_published_table(mounting):
    # the table has 6 significant figures: 1e-5 absolute is its rounding
    np.testing.assert_allclose(th.beam_eigenvalues(mounting, 3), PUBLISHED_BETA_L[mounting],
                               atol=1e-5)


@pytest.mark.parametrize(
    "mounting, equation, asymptote",
    [
        ("fixed-free", lambda x: np.cos(x) * np.cosh(x) + 1, lambda n: (n - 0.5) * np.pi),
        ("fixed-supported", lambda x: np.tan(x) - np.tanh(x), lambda n: (n + 0.25) * np.pi),
        ("fixed-fixed", lambda x: np.cos(x) * np.cosh(x) - 1, lambda n: (n + 0.5) * np.pi),
    ],
)
def test_beam_eigenvalues_solve_their_equation_and_approach_asymptote(mounting, equation,
                                                                      asymptote):
    roots = th.beam_eigenvalues(mounting, 8)
    # relative residual: the unscaled equations grow like cosh(x)
    assert np.all(np.abs(equation(roots)) / np.cosh(roots) < 1e-12)
    assert np.all(np.diff(roots) > 0)
    # high modes tend to the asymptote exponentially (error ~ 2 exp(-x)): < 1e-6 by mode 8
    assert abs(roots[-1] - asymptote(8)) < 1e-6


@pytest.mark.parametrize("mounting", th.MOUNTINGS)
@pytest.mark.parametrize("diameter, length", [(0.0175, 1.22), (0.0125, 0.79)])
def test_lateral_frequencies_match_finite_elements(mounting, diameter, length):
    fe = beam_frequencies(diameter, length, mounting, 206e9, 7850.0, n_modes=3,
                          n_elements=40)
    closed = th.lateral_frequencies(diameter, length, mounting, 206e9, 7850.0, n_modes=3)
    # cubic elements converge as h^4: 40 elements are within 1e-5 on modes 1-3, so
    # 0.1 % (tighter than the 1 %) can only fail if the closed form is wrong
    np.testing.assert_allclose(closed, fe, rtol=1e-3)
    # and the FE on its own against the published roots (Thomson App. D, 6 figures),
    # so the reference is checked without modal.predict: measured 2e-6..4e-6 at 40 elements
    published = (np.array(PUBLISHED_BETA_L[mounting]) ** 2 / (2 * math.pi * length**2)
                 * math.sqrt(206e9 * (math.pi * diameter**4 / 64)
                             / (7850.0 * math.pi * diameter**2 / 4)))
    np.testing.assert_allclose(fe, published, rtol=3e-5)


def test_lateral_frequencies_scaling_laws():
    base = th.lateral_frequencies(0.02, 1.0, "fixed-supported")
    # f ~ d / L^2 and ~ sqrt(E / rho)
    np.testing.assert_allclose(th.lateral_frequencies(0.04, 1.0, "fixed-supported"), 2 * base)
    np.testing.assert_allclose(th.lateral_frequencies(0.02, 2.0, "fixed-supported"), base / 4)
    np.testing.assert_allclose(
        th.lateral_frequencies(0.02, 1.0, "fixed-supported", 4 * 206e9), 2 * base)


def test_domain_facts_pinned_pinned_numbers():
    # Thomson App. D [checked numerically]: 23.65, 94.61, 212.9 Hz for d = 17.5 mm, L = 1.22 m
    f = th.lateral_frequencies(0.0175, 1.22, "supported-supported")
    np.testing.assert_allclose(f, [23.65, 94.61, 212.9], rtol=5e-4)  # 4-digit quotes


def test_critical_speeds_are_two_pi_f():
    f = th.lateral_frequencies(0.0175, 1.22, "fixed-fixed", n_modes=2)
    np.testing.assert_allclose(th.critical_speeds(0.0175, 1.22, "fixed-fixed", n_modes=2),
                               2 * np.pi * f)


# --------------------------------------------------------------------------- catalogue
def test_misumi_example_a_permissible_speed_3024_rpm():
    # MISUMI: F15, lead 5, fixed-support, l = 790 mm, d = 12.5 mm -> Nc = 3024 min^-1
    n = th.catalogue_permissible_speed(0.0125, 0.790, "fixed-supported") / RPM
    assert n == pytest.approx(3024.36, abs=0.01)
    # the exact beam with MISUMI's rho = 7.8e-6 kg/mm^3 and the 0.8 applied once agrees
    # within THK's rounding of lambda (15.1 vs 15.12: 0.2 %)
    exact = th.permissible_speed(0.0125, 0.790, "fixed-supported", 0.8, 206e9, 7800.0)
    assert exact / RPM == pytest.approx(3024, rel=3e-3)
    # ... and the 0.8 is not applied twice: without the factor it is 3789 rpm
    theoretical = th.permissible_speed(0.0125, 0.790, "fixed-supported", 1.0, 206e9, 7800.0)
    assert theoretical / RPM == pytest.approx(3789, rel=3e-3)


@pytest.mark.parametrize("mounting, tol", [
    # THK rounds lambda_2: 3.44 -> 3.4 (1.2 %), 9.66 -> 9.7, 15.09 -> 15.1, 21.89 -> 21.9
    ("fixed-free", 0.013), ("supported-supported", 0.005),
    ("fixed-supported", 0.002), ("fixed-fixed", 0.002),
])
def test_catalogue_speed_equals_exact_theory_times_0_8(mounting, tol):
    cat = th.catalogue_permissible_speed(0.0175, 1.22, mounting)
    exact = th.permissible_speed(0.0175, 1.22, mounting)
    assert cat == pytest.approx(exact, rel=tol)


def test_misumi_example_b_buckling_3630_n():
    # MISUMI: F15, fixed-support (m = 10), l1 = 820 mm, d = 12.5 mm -> P = 3630 N
    assert th.catalogue_buckling_load(0.0125, 0.820, "fixed-supported") == pytest.approx(
        3630.9, abs=0.1)
    # exact Euler with SF 0.5: eta_1 = 2.0457, THK rounds it to 2 -> 2.3 % above catalogue
    exact = th.buckling_load(0.0125, 0.820, "fixed-supported")
    assert exact / 3630.9 == pytest.approx(2.0457 / 2 * 4.99 / 5.0, rel=2e-3)


@pytest.mark.parametrize("mounting", ["fixed-free", "fixed-fixed"])
def test_buckling_matches_thk_factors(mounting):
    # THK eta_2 = eta_1 * pi^2 E (pi/64) 0.5 1e-4 = 4.99 eta_1 (THK catalogue), rounded
    cat = th.catalogue_buckling_load(0.0175, 1.22, mounting)
    exact = th.buckling_load(0.0175, 1.22, mounting)
    expected_ratio = th.THK_ETA2[mounting] / (4.99 * th.EULER_END_FACTOR[mounting])
    assert cat / exact == pytest.approx(expected_ratio, rel=2e-3)


def test_domain_facts_buckling_and_yield_numbers():
    # THK buckling, SF 0.5: fixed-free 819 N, fixed-fixed 12603 N (catalogue eta_2), P2 = 35525 N
    assert th.catalogue_buckling_load(0.0175, 1.22, "fixed-free") == pytest.approx(819, abs=1)
    assert th.catalogue_buckling_load(0.0175, 1.22, "fixed-fixed") == pytest.approx(12603,
                                                                                   abs=1)
    # THK's 116 d1^2 is 147 MPa * pi / 4 rounded (115.45): 0.5 %
    assert th.yield_axial_load(0.0175) == pytest.approx(116 * 17.5**2, rel=6e-3)
    p = th.permissible_axial_load(0.0175, 1.22, "fixed-free")
    assert p == th.buckling_load(0.0175, 1.22, "fixed-free")
    assert th.permissible_axial_load(0.0175, 0.05, "fixed-fixed") == th.yield_axial_load(0.0175)


def test_dn_limit():
    # THK precision screws: N2 = 70000 / D; assumed D = 20.75 mm -> 3373 rpm
    assert th.dn_limit_speed(0.02075) / RPM == pytest.approx(3373.5, abs=0.1)
    assert th.dn_limit_speed(0.02, 76200) / RPM == pytest.approx(3810)
    # the DN value is the one catalogue quantity not in SI: the hint must say its unit
    with pytest.raises(ParameterError, match=r"dn_value must be > 0.*mm x rpm"):
        th.dn_limit_speed(0.02, -70000)


def test_thk_span_rule():
    # fixed-fixed: the larger of the two nut-to-support distances (the smaller speed)
    assert th.thk_span(1.2, "fixed-fixed", 0.3) == pytest.approx(0.9)
    assert th.thk_span(1.2, "fixed-fixed", 0.9, use="buckling") == pytest.approx(0.9)
    # nut position unknown: the bearing span, the conservative choice
    assert th.thk_span(1.2, "fixed-fixed") == 1.2
    # one thrust end: buckling from the thrust support to the nut, speed over the span
    assert th.thk_span(1.2, "fixed-supported", 0.5, use="buckling") == pytest.approx(0.5)
    assert th.thk_span(1.2, "fixed-supported", 0.5) == 1.2
    assert th.thk_span(1.2, "supported-supported", 0.5, use="buckling") == 1.2
    # a shorter span can only raise the speed: the rule is never below the full span's
    f_full = th.permissible_speed(0.0175, 1.2, "fixed-fixed")
    f_rule = th.permissible_speed(0.0175, th.thk_span(1.2, "fixed-fixed", 0.4), "fixed-fixed")
    assert f_rule > f_full
    with pytest.raises(ParameterError, match="use must be 'speed' or 'buckling'"):
        th.thk_span(1.2, "fixed-fixed", 0.3, use="whirl")


# --------------------------------------------------------------------------- axial
EA = 206e9 * math.pi * 0.0175**2 / 4


def test_series_stiffness_is_thesis_eq_3_1():
    kc, ks = 3e7, 5e7
    assert th.series_stiffness(kc, ks) == pytest.approx(kc * ks / (kc + ks))
    assert th.series_stiffness(kc, math.inf) == pytest.approx(kc)
    np.testing.assert_allclose(th.series_stiffness([1.0, 2.0], 2.0), [2 / 3, 1.0])


@pytest.mark.parametrize("mounting", ["fixed-free", "fixed-supported", "supported-supported"])
def test_axial_stiffness_one_thrust_end_limits(mounting):
    x = np.array([0.0, 0.61, 1.22])
    k = th.screw_axial_stiffness(x, 1.22, mounting, 0.0175)
    assert np.isinf(k[0])  # nut on the thrust bearing
    assert k[2] == pytest.approx(EA / 1.22)
    assert k[2] / 1e6 == pytest.approx(40.6, abs=0.05)  # THK A E / L: 40.6 N/um
    assert k[1] == pytest.approx(2 * k[2])
    # with nut and bearing in series, the nut on the bearing leaves those two
    kb, kn = 2e8, 3e8
    kt = th.axial_stiffness(x, 1.22, mounting, 0.0175, nut_stiffness_n_per_m=kn,
                            bearing_stiffness_n_per_m=kb)
    assert kt[0] == pytest.approx(kb * kn / (kb + kn))
    assert kt[2] == pytest.approx(1 / (1.22 / EA + 1 / kb + 1 / kn))


def test_axial_stiffness_fixed_fixed_minimum_at_mid_span():
    x = np.linspace(0.01, 1.21, 121)
    k = th.screw_axial_stiffness(x, 1.22, "fixed-fixed", 0.0175)
    assert x[np.argmin(k)] == pytest.approx(0.61)
    assert k.min() == pytest.approx(4 * EA / 1.22)
    assert k.min() / 1e6 == pytest.approx(162.5, abs=0.1)  # THK, nut at the centre
    np.testing.assert_allclose(k, k[::-1])  # symmetric
    # parallel branches with bearings: at mid-span each branch is (L/2/EA + 1/kb)^-1
    kb = 1e8
    kt = th.axial_stiffness(0.61, 1.22, "fixed-fixed", 0.0175, bearing_stiffness_n_per_m=kb)
    assert kt == pytest.approx(2 / (0.61 / EA + 1 / kb))
    assert np.isinf(th.screw_axial_stiffness(0.0, 1.22, "fixed-fixed", 0.0175))


@pytest.mark.parametrize("mounting, fixed_ends, x_frac", [
    (m, ends, xf)
    for m, ends in [("fixed-free", ("left",)), ("fixed-supported", ("left",)),
                    ("fixed-fixed", ("left", "right"))]
    for xf in (0.25, 0.5, 1.0)
    if not (m == "fixed-fixed" and xf == 1.0)  # nut on the far thrust bearing
])
def test_axial_frequency_rayleigh_matches_fe_rod(mounting, fixed_ends, x_frac):
    # light screw (d = 8 mm, 0.48 kg) under a 5 kg carriage: Rayleigh's share is within
    # 0.3 % of the continuous rod (its error grows with the screw/carriage mass ratio)
    d, length, mc = 0.008, 1.22, 5.0
    x = x_frac * length
    area = math.pi * d**2 / 4
    fe = rod_frequencies(length, 206e9 * area, 7850 * area, {x: mc}, fixed_ends)[0]
    rayleigh = th.axial_frequencies(x, length, mounting, d, mc)
    assert rayleigh == pytest.approx(fe, rel=3e-3)


def test_axial_frequency_thesis_rig_within_rayleigh_accuracy():
    # the thesis screw (3 kg) is heavier than its carriage (1.5 kg): Rayleigh overestimates
    # by < 3 % against the FE rod (documented accuracy of eq. 2.1 + mass share)
    area = math.pi * 0.0175**2 / 4
    fe = rod_frequencies(1.22, 206e9 * area, 7850 * area, {1.22: 1.5}, ("left",))[0]
    f = th.axial_frequencies(1.22, 1.22, "fixed-supported", 0.0175, 1.5)
    assert 0 < f / fe - 1 < 0.03
    assert th.axial_frequency(4e7, 2.0) == pytest.approx(math.sqrt(2e7) / (2 * math.pi))


# --------------------------------------------------------------------------- torsional
def test_chain_two_inertias_free_free_closed_form():
    j1, j2, k = 4.8e-5, 1.5e-4, 600.0
    f = th.chain_frequencies([j1, j2], [k])
    assert f[0] == pytest.approx(0.0, abs=1e-3)
    assert f[1] == pytest.approx(math.sqrt(k * (j1 + j2) / (j1 * j2)) / (2 * math.pi))


def test_chain_merges_rigid_links_and_ground_spring():
    f = th.chain_frequencies([1e-4, 2e-4, 0.0], [math.inf, math.inf], 100.0)
    assert f.size == 1
    assert f[0] == pytest.approx(math.sqrt(100.0 / 3e-4) / (2 * math.pi))


def test_chain_against_hand_solved_two_dof_with_ground():
    # [[k0+k, -k], [-k, k]] v = w^2 diag(j1, j2) v: characteristic polynomial
    j1, j2, k0, k = 1.0, 2.0, 3.0, 5.0
    a, b, c = j1 * j2, -((k0 + k) * j2 + k * j1), k0 * k
    w2 = np.sort(np.roots([a, b, c]))
    np.testing.assert_allclose(th.chain_frequencies([j1, j2], [k], k0),
                               np.sqrt(w2) / (2 * np.pi))


def test_torsional_rigid_shaft_limit_is_motor_natural_frequency():
    # G -> huge, rigid axial path: one mode, sqrt(k_m / J_total) exactly
    jr, km, mc, lead, d, length = 4.8e-5, 134.9, 1.5, 0.02, 0.02, 1.22
    # G = 1e16 Pa: shaft 3e8 N m/rad against k_m = 135, the first mode is within
    # k_m / K ~ 1e-6 of the rigid limit (G = inf is not allowed, and far larger G
    # only makes the eigenproblem ill-conditioned)
    f = th.torsional_frequencies([0.3, 1.22], length, d, lead, jr, km, mc,
                                 shear_modulus_pa=1e16)
    j_total = jr + th.screw_inertia(d, length) + th.reflected_inertia(mc, lead)
    expected = th.motor_natural_frequency(50, km / 50, j_total)
    np.testing.assert_allclose(f[:, 0], expected, rtol=1e-5)
    # Jones: 480 g cm^2 rotor + 1504 g cm^2 screw -> 131 Hz
    assert th.motor_natural_frequency(50, 2.6975, 4.8e-5 + 1.504e-4) == pytest.approx(131, abs=1)


C_TORSION = math.sqrt(79.3e9 / 7850.0)  # torsional wave speed sqrt(G / rho) [m/s]


@pytest.mark.parametrize("x_frac", [0.0, 0.5, 1.0])
def test_torsional_clamped_free_shaft_matches_continuous_closed_form(x_frac):
    # Rotor held (k_m huge, rotor and carriage negligible, rigid axial path): the screw is
    # a shaft clamped at the motor end and free at the far end (a radial support does
    # not restrain twist), f_1 = c / (4 L), f_2 = 3 c / (4 L) (Rao ch. 8), wherever the
    # massless nut sits. 16 lumped elements per side converge from below as h^2:
    # (pi/2 / 16)^2 / 24 = 4e-4 on f_1, so 0.2 % (f_1) and 1 % (f_2) can only fail if the
    # model drops the shaft's distributed inertia or the part beyond the nut.
    length = 1.22
    f = th.torsional_frequencies(x_frac * length, length, 0.0175, 0.02, 1e-12, 1e12, 1e-9)
    assert f[0, 0] == pytest.approx(C_TORSION / (4 * length), rel=2e-3)
    assert f[0, 1] == pytest.approx(3 * C_TORSION / (4 * length), rel=1e-2)


def test_torsional_free_free_shaft_and_convergence():
    # free rotor (k_m = 0), negligible rotor and carriage: a free-free shaft, rigid-body
    # mode 0 and f_1 = c / (2 L)
    f = th.torsional_frequencies(0.4, 1.22, 0.0175, 0.02, 1e-12, 0.0, 1e-9)
    assert f[0, 0] == pytest.approx(0.0, abs=1e-2)
    assert f[0, 1] == pytest.approx(C_TORSION / (2 * 1.22), rel=2e-3)
    # thesis-like drive line: the rotor mode and the first elastic one with 16 elements
    # per side within 0.2 % of 128 (h^2 convergence; the next mode is within 0.5 %)
    args = ([0.3, 1.22], 1.22, 0.0175, 0.02, 4.8e-5, 107.8, 1.5)
    coarse = th.torsional_frequencies(*args, inertia_diameter_m=0.02)
    fine = th.torsional_frequencies(*args, inertia_diameter_m=0.02, n_elements=128)
    np.testing.assert_allclose(coarse[:, :2], fine[:, :2], rtol=2e-3)


def test_torsional_axial_coupling_lowers_modes_and_nut_at_motor_end():
    x = np.linspace(0.1, 1.22, 6)
    kax = th.axial_stiffness(x, 1.22, "fixed-supported", 0.0175)
    kw = dict(coupling_stiffness_nm_per_rad=5000.0, coupling_inertia_kg_m2=1e-5)
    f = th.torsional_frequencies(x, 1.22, 0.0175, 0.02, 4.8e-5, 134.9, 1.5,
                                 axial_stiffness_n_per_m=kax, n_modes=4, **kw)
    assert f.shape == (6, 4)
    # the carriage's axial compliance adds freedom: no mode rises (Rayleigh)
    stiff = th.torsional_frequencies(x, 1.22, 0.0175, 0.02, 4.8e-5, 134.9, 1.5, n_modes=4,
                                     **kw)
    assert np.all(f <= stiff * (1 + 1e-9))
    # a softer coupling lowers every mode
    soft = th.torsional_frequencies(x, 1.22, 0.0175, 0.02, 4.8e-5, 134.9, 1.5,
                                    axial_stiffness_n_per_m=kax, n_modes=4,
                                    coupling_stiffness_nm_per_rad=500.0,
                                    coupling_inertia_kg_m2=1e-5)
    assert np.all(soft <= f * (1 + 1e-9))
    # nut at the motor end: the whole shaft beyond it still twists
    at0 = th.torsional_frequencies([0.0], 1.22, 0.0175, 0.02, 4.8e-5, 134.9, 1.5)
    assert at0.shape == (1, 3) and np.all(np.isfinite(at0))
    with pytest.raises(ParameterError, match="more than the model's 2 degrees of freedom"):
        th.torsional_frequencies([0.0], 1.22, 0.0175, 0.02, 4.8e-5, 134.9, 1.5,
                                 n_elements=1)


def test_peak_static_torque_and_resonant_velocities():
    assert th.peak_static_torque(2.6975) == 2.6975
    assert th.peak_static_torque(2.6975, 16) == pytest.approx(2.6975 / math.sqrt(2))
    assert th.peak_static_torque(2.6975, 1, 0.5) == pytest.approx(2.6975 / 2)
    # Jones: bare 480 g cm^2 rotor, k = 50 x 2.6975 -> 267 Hz
    fn = th.motor_natural_frequency(50, 2.6975, 4.8e-5)
    assert fn == pytest.approx(266.8, abs=0.1)
    np.testing.assert_allclose(th.resonant_step_rates(fn, 3), [fn, fn / 2, fn / 3])
    v = th.motor_resonant_velocities(fn, 200, 2)
    # 200 full steps per revolution: omega = 2 pi f / 200
    np.testing.assert_allclose(v, 2 * np.pi * np.array([fn, fn / 2]) / 200)
    assert th.motor_stiffness(50, 2.6975) == pytest.approx(134.875)


# --------------------------------------------------------------------------- rig level
def test_drive_modes_of_thesis_rig():
    rig = thesis_rig()
    r = th.drive_modes(rig)
    doc = r.to_dict()
    assert list(doc) == ["lateral", "permissible_speed_rad_s", "dn_limit_speed_rad_s",
                         "buckling_load_n", "axial", "torsional",
                         "motor_natural_frequency_hz"]
    assert list(doc["lateral"][0]) == ["mode", "frequency_hz", "critical_speed_rad_s",
                                       "critical_speed_rpm"]
    assert list(doc["axial"][0]) == ["nut_position_m", "frequency_hz"]
    # fixed-supported, d1 = 17.5 mm, L = 1.22 m: 37.0 Hz, 2219 rpm (Euler-Bernoulli)
    assert doc["lateral"][0]["frequency_hz"] == pytest.approx(36.95, abs=0.01)
    assert doc["lateral"][0]["critical_speed_rpm"] == pytest.approx(2217, abs=3)
    assert doc["permissible_speed_rad_s"] == pytest.approx(
        0.8 * doc["lateral"][0]["critical_speed_rad_s"])  # DN is not the limit here
    # rotor + coupling (5 g cm^2, assumed) + screw (Ø20, 1504 g cm^2) + 1.5 kg carriage:
    # 125.0 Hz without detent; the assumed 5 % detent takes 4 T_d / T_H = 20 % of the
    # stiffness at full-step rest: 125.0 * sqrt(0.8) = 111.8 Hz.
    j = 4.8e-5 + 5e-6 + th.screw_inertia(0.020, 1.22) + th.reflected_inertia(1.5, 0.020)
    expected = math.sqrt(50 * (2.6975 - 4 * 0.135) / j) / (2 * math.pi)
    assert doc["motor_natural_frequency_hz"] == pytest.approx(expected, rel=1e-9)
    assert 111 < doc["motor_natural_frequency_hz"] < 113
    frame = r.to_frame()
    assert len(frame) == 10 and "axial_frequency_hz" in frame
    ax = r.plot()
    assert ax.get_xlabel() == "nut position [m]"


@pytest.mark.parametrize("mounting", th.MOUNTINGS)
def test_drive_modes_default_positions_give_finite_predictions(mounting):
    # the default nut positions must not sit on a thrust support (axial K = inf, the
    # JSON would say null): fixed-fixed has one at each end
    rig = parse_rig(THESIS_RIG_TOML.replace('mounting = "fixed-supported"',
                                            f'mounting = "{mounting}"'))
    doc = th.drive_modes(rig).to_dict()
    assert all(a["frequency_hz"] is not None for a in doc["axial"])
    assert all(t["frequency_hz"] is not None for t in doc["torsional"])


def test_rig_microstepping_lowers_rotor_frequency_by_fourth_root_two():
    full = thesis_rig()
    micro = parse_rig(THESIS_RIG_TOML.replace("microsteps = 1", "microsteps = 16"))
    ratio = th.rig_motor_natural_frequency(full) / th.rig_motor_natural_frequency(micro)
    # Full step: N (T_H - 4 T_d) (the detent at its unstable point); microstep: N T_H / sqrt 2
    # (the detent averages out over the microstep positions). Without detent: 2**0.25.
    assert ratio == pytest.approx(math.sqrt((2.6975 - 4 * 0.135) / (2.6975 / math.sqrt(2))))
    no_detent = parse_rig(THESIS_RIG_TOML.replace("detent_torque_nm = 0.135", ""))
    micro_nd = parse_rig(THESIS_RIG_TOML.replace("microsteps = 1", "microsteps = 16")
                         .replace("detent_torque_nm = 0.135", ""))
    ratio_nd = th.rig_motor_natural_frequency(no_detent) / th.rig_motor_natural_frequency(micro_nd)
    assert ratio_nd == pytest.approx(2**0.25)
    # Jones: bare 480 g cm^2 rotor, k = 134.9 N m/rad -> 267 Hz
    assert th.rig_motor_natural_frequency(no_detent, with_load=False) == pytest.approx(266.8, abs=0.1)
    assert th.rig_motor_natural_frequency(full, with_load=False) == pytest.approx(238.6, abs=0.1)


def test_motor_stiffness_detent_and_its_errors():
    assert th.motor_stiffness(50, 2.6975, 0.135) == pytest.approx(50 * (2.6975 - 0.54))
    assert th.motor_stiffness(50, 2.6975, 0.135, two_phase_on=False) == pytest.approx(50 * 3.2375)
    with pytest.raises(ParameterError, match="detent_torque_nm must be >= 0"):
        th.motor_stiffness(50, 2.6975, -0.1)
    with pytest.raises(ParameterError, match="too strong for the peak torque"):
        th.motor_stiffness(50, 1.0, 0.3)


def test_rig_without_motor_inertia_gives_nan_motor_results():
    rig = parse_rig(THESIS_RIG_TOML.replace("rotor_inertia_kg_m2 = 4.8e-5", ""))
    doc = th.drive_modes(rig).to_dict()
    assert doc["motor_natural_frequency_hz"] is None
    assert doc["torsional"][0]["frequency_hz"] is None
    with pytest.raises(ConfigError, match="rotor_inertia_kg_m2 is not given"):
        th.rig_motor_natural_frequency(rig)


def test_rig_errors():
    no_screw = parse_rig(THESIS_RIG_TOML.split("[screw]")[0])
    with pytest.raises(ConfigError, match="no \\[screw\\] section"):
        th.drive_modes(no_screw)
    no_motor = parse_rig("[screw]\nlead_m = 0.02\ndiameter_m = 0.02\nlength_m = 1.0\n"
                         'mounting = "fixed-fixed"\n')
    with pytest.raises(ConfigError, match="no \\[motor\\] section"):
        th.rig_drive_inertia(no_motor)
    with pytest.raises(ConfigError, match="no \\[motor\\] section"):
        th.rig_peak_static_torque(no_motor)
    assert th.drive_modes(no_motor).to_dict()["motor_natural_frequency_hz"] is None


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize("call, match", [
    (lambda: th.lateral_frequencies(0.02, 1.0, "pinned-pinned"), "not a known mounting"),
    (lambda: th.lateral_frequencies(-0.02, 1.0, "fixed-free"), "diameter_m must be positive"),
    (lambda: th.lateral_frequencies(0.02, np.nan, "fixed-free"), "length_m must be positive"),
    (lambda: th.beam_eigenvalues("fixed-free", 0), "n_modes must be a whole number"),
    (lambda: th.beam_eigenvalues("fixed-free", 1.5), "n_modes must be a whole number"),
    (lambda: th.permissible_speed(0.02, 1.0, "fixed-free", 1.2), "safety_factor must be in"),
    (lambda: th.buckling_load(0.02, 1.0, "fixed-free", 0.0), "safety_factor must be in"),
    (lambda: th.series_stiffness(), "at least one stiffness"),
    (lambda: th.series_stiffness(1.0, -2.0), "stiffnesses must be positive"),
    (lambda: th.screw_axial_stiffness(1.5, 1.22, "fixed-free", 0.02), "must lie in"),
    (lambda: th.axial_frequency(-1.0, 1.0), "stiffness_n_per_m must be positive"),
    (lambda: th.chain_frequencies([1.0, 1.0], []), "2 inertias need 1 stiffnesses"),
    (lambda: th.chain_frequencies([1.0, -1.0], [1.0]), "inertias must be >= 0"),
    (lambda: th.chain_frequencies([1.0, 1.0], [0.0]), "stiffnesses must be positive"),
    (lambda: th.chain_frequencies([1.0, 1.0], [1.0], -1.0), "ground_stiffness must be"),
    (lambda: th.chain_frequencies([1.0, 0.0], [1.0]), "zero after merging"),
    (lambda: th.torsional_frequencies(0.5, 1.0, 0.02, 0.02, 1e-4, -1.0, 1.0),
     "motor_stiffness_nm_per_rad must be"),
    (lambda: th.torsional_frequencies(0.5, 1.0, 0.02, 0.02, 1e-4, 1.0, 1.0,
                                      coupling_stiffness_nm_per_rad=0.0),
     "coupling_stiffness_nm_per_rad must be positive"),
    (lambda: th.torsional_frequencies(0.5, 1.0, 0.02, 0.02, 1e-4, 1.0, 1.0,
                                      coupling_inertia_kg_m2=-1.0),
     "coupling_inertia_kg_m2 must be"),
    (lambda: th.torsional_frequencies(0.5, 1.0, 0.02, 0.02, 1e-4, 1.0, 1.0,
                                      axial_stiffness_n_per_m=-1.0),
     "axial_stiffness_n_per_m must be positive"),
    (lambda: th.peak_static_torque(2.7, 0), "microsteps must be a whole number"),
    (lambda: th.step_rate_velocity(-1.0, 200), "step_rate_hz must be"),
    # the message names the argument that is wrong, not a neighbour's
    (lambda: th.resonant_step_rates(100.0, 0), "n_subharmonics must be a whole number"),
    (lambda: th.torsional_frequencies(0.5, 1.0, 0.02, 0.02, 1e-4, 1.0, 1.0, n_elements=0),
     "n_elements must be a whole number"),
])
def test_invalid_parameters_raise(call, match):
    with pytest.raises(ParameterError, match=match):
        call()


# --------------------------------------------------------------------------- properties
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_pos = st.floats(1e-3, 1e3, allow_nan=False, allow_infinity=False)


@settings(max_examples=50, deadline=None)
@given(st.lists(_pos, min_size=1, max_size=5))
def test_series_stiffness_is_below_its_softest_part(ks):
    k = float(th.series_stiffness(*ks))
    assert k <= min(ks) * (1 + 1e-12)
    assert k >= min(ks) / len(ks) * (1 - 1e-12)


@settings(max_examples=50, deadline=None)
@given(st.lists(_pos, min_size=2, max_size=4), st.lists(_pos, min_size=3, max_size=3),
       st.floats(0.0, 1e3), st.integers(0, 3), st.floats(1.01, 10.0))
def test_chain_adding_inertia_lowers_every_frequency(j, k, kg, which, factor):
    # Rayleigh: more inertia, same stiffness -> no natural frequency rises
    k = k[: len(j) - 1]
    heavier = list(j)
    heavier[which % len(j)] *= factor
    f0 = th.chain_frequencies(j, k, kg)
    f1 = th.chain_frequencies(heavier, k, kg)
    # the free chain's rigid-body mode is sqrt of a round-off eigenvalue (~1e-8 Hz)
    assert np.all(f1 <= f0 * (1 + 1e-9) + 1e-6)


# --------------------------------------------------------------------------- the note
def test_module_note_quotes_the_numbers_the_code_gives():
    # the module note's comparison with the thesis must quote what drive_modes
    # computes for the thesis rig; a model change that moves a number must move the note
    doc = " ".join(th.__doc__.split())
    r = th.drive_modes(thesis_rig())
    v = r.motor_resonant_velocities_rad_s
    quoted = [
        f"first bending mode of {r.lateral_frequencies_hz[0]:.1f} Hz",
        f"whirl speed of {r.critical_speeds_rad_s[0]:.0f} rad/s",
        f"permissible {r.permissible_speed_rad_s:.0f} rad/s",
        f"rotor natural frequency of {r.motor_natural_frequency_hz:.0f} Hz",
        f"full-step rate at {v[0]:.2f} rad/s (sub-harmonics {v[1]:.2f}, {v[2]:.2f} rad/s)",
        f"{(138 / r.motor_natural_frequency_hz - 1) * 100:.0f} % above the rotor mode",
        f"second bending mode of a fixed-supported Ø20 shaft "
        f"({th.lateral_frequencies(0.02, 1.22, 'fixed-supported')[1]:.1f} Hz)",
        f"({th.critical_speeds(0.0175, 1.22, 'supported-supported')[0]:.1f} rad/s)",
    ]
    for phrase in quoted:
        assert phrase in doc, phrase
    # eq. 3.4 as printed, n pi sqrt(E I / (m L)), for the Ø20 shaft
    d = 0.02
    eq34 = math.pi * math.sqrt(206e9 * math.pi * d**4 / 64 / (7850 * math.pi * d**2 / 4 * 1.22))
    assert f"evaluates to {eq34:.1f}" in doc
    # 35 Hz from the thesis's appendix constants: km = 2.4/4.5 N m/A, Jm = 1.5e-3 kg m^2
    k1 = 50 * 2.4 / 4.5
    f = [math.sqrt(k1 * i / 1.5e-3) / (2 * math.pi) for i in (3.0, 2.72, 3.0 * math.sqrt(2))]
    assert f"{f[0]:.1f} Hz with one phase at 3 A ({f[1]:.1f} Hz at 2.72 A, {f[2]:.1f} Hz" in doc
    j35 = 50 * (2.6975 - 4 * 0.135) / (2 * math.pi * 35) ** 2
    assert f"35 Hz needs {j35:.1e} kg m^2".replace("e-03", "e-3") in doc


def test_every_public_function_is_exported_and_cites_its_source():
    # the equation and its source in each docstring; the rig_ wrappers only
    # call a function that does, and say which
    import inspect

    public = [n for n, o in vars(th).items() if inspect.isfunction(o)
              and not n.startswith("_") and o.__module__ == th.__name__]
    assert sorted(set(public) - set(th.__all__)) == []
    missing = [n for n in public if not n.startswith("rig_")
               and "References" not in (getattr(th, n).__doc__ or "")]
    assert missing == []
    for n in public:
        if n.startswith("rig_"):
            assert ":func:`" in getattr(th, n).__doc__, n


def test_kinematic_coupling_is_lead_over_two_pi_and_reflects_the_carriage():
    # thesis eq. 3.5: a 20 mm lead moves the carriage 20 mm per screw turn
    from vibelab.mechanics.screw import kinematic_coupling, reflected_inertia

    gamma = kinematic_coupling(0.020)
    assert gamma * 2.0 * math.pi == pytest.approx(0.020, rel=1e-15)  # one rounding
    # M gamma^2 (energy: 1/2 M v^2 = 1/2 (M gamma^2) w^2 with v = gamma w)
    assert reflected_inertia(1.5, 0.020) == pytest.approx(1.5 * gamma**2, rel=1e-15)
    rig = thesis_rig()
    assert rig.screw.gamma_m_per_rad == kinematic_coupling(rig.screw.lead_m)
    with pytest.raises(ParameterError, match="lead_m"):
        kinematic_coupling(-0.01)
