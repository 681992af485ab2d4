"""drive.firmware is a package of three seams; every name the module had stays importable."""

import importlib

import vibelab.drive.firmware as fw

#: What the single module exposed (its __all__ and the private names other drive
#: modules, the benchmarks and the tests import from it).
OLD_PUBLIC = ["U_MAX", "RAMP_PERIOD_S", "FirmwareTiming", "PulseTrain", "PpfRunner",
              "FfcProgram", "PpfConfig", "PpfState", "ControllerConfig", "ControllerState",
              "pulse_angle", "realise_intervals", "achieved_velocity",
              "ffc_constant_velocity", "ffc_steps", "ffc_ramp", "ffc_jump",
              "ramp_pulse_times", "concatenate_trains", "ppf_velocity",
              "ppf_pulse_frequency", "ppf_ramp_update", "ppf_pulses", "mippf_signal",
              "run_ppf", "controller_update"]
#: Added since the split.
NEW_PUBLIC = ["DEFAULT_CONTROLLER"]
OLD_PRIVATE = ["_finite", "_positive", "_whole", "_set_point", "_MAX_PULSE_INTERVAL_S",
               "_run_ppf_python", "_ppf_constants", "_compilable"]
SEAMS = {"ffc": {"FirmwareTiming", "PulseTrain", "FfcProgram", "pulse_angle",
                 "realise_intervals", "achieved_velocity", "ffc_constant_velocity",
                 "ffc_steps", "ffc_ramp", "ffc_jump", "ramp_pulse_times",
                 "concatenate_trains"},
         "ppf": {"U_MAX", "RAMP_PERIOD_S", "PpfConfig", "PpfState", "PpfRunner",
                 "ppf_velocity", "ppf_pulse_frequency", "ppf_ramp_update", "ppf_pulses",
                 "mippf_signal", "run_ppf"},
         "controller": {"ControllerConfig", "ControllerState", "controller_update",
                        "DEFAULT_CONTROLLER"}}


def test_the_package_keeps_every_name_of_the_module():
    assert sorted(fw.__all__) == sorted(OLD_PUBLIC + NEW_PUBLIC)
    for name in OLD_PUBLIC + OLD_PRIVATE:
        assert hasattr(fw, name), name


def test_each_name_lives_in_its_seam_once():
    seen = set()
    for sub, names in SEAMS.items():
        mod = importlib.import_module(f"vibelab.drive.firmware.{sub}")
        assert set(mod.__all__) == names, sub
        for n in names:
            assert getattr(fw, n) is getattr(mod, n), n  # re-exported, not copied
        assert not seen & names
        seen |= names
    assert seen == set(OLD_PUBLIC + NEW_PUBLIC)
    # the PPF's runner is the PPF's: the compiled loop's constants come from one place
    assert fw._ppf_constants is importlib.import_module("vibelab.drive.firmware.ppf")._ppf_constants
