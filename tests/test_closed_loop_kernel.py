"""The compiled closed loop (vibelab.drive.closed_loop): one numba call per move.

The reference is the chunked Python loop it replaces (one controller update, one
``PpfRunner.advance`` and one ``simulate`` per feedback period, kept behind
``_compiled=False`` / ``experiments._COMPILED_CLOSED_LOOP``): every array must be equal
bit for bit (tolerance 0: the loop calls the same compiled integrator and PPF step, the
same controller law and encoder reading, so any difference is a bug, not round-off).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import vibelab.drive.experiments as E
from vibelab.drive.closed_loop import run_closed_loop
from vibelab.drive.experiments import SimOptions, step_response
from vibelab.drive.firmware import ControllerConfig, ControllerState, controller_update
from vibelab.errors import ParameterError
from vibelab.identify import PpfConfig
from vibelab.twin.verify import (
    TWIN_FS_HZ,
    Motion,
    Twin,
    _closed_loop,
    _firmware,
    motion_suite,
)

REPO = Path(__file__).resolve().parent.parent
RIG = REPO / "data" / "rig.toml"

CONTROLLERS = {
    "p": ControllerConfig("p", kp=1.0),
    "p_fast": ControllerConfig("p", kp=5.0),
    "pd_73hz": ControllerConfig("pd", kp=1.0, kd=5.0, feedback_rate_hz=73.0),
    "pd_stiff": ControllerConfig("pd", kp=3.0, kd=10.0, feedback_rate_hz=73.0),
}
PPFS = {  # a slow PPF that holds, with and without a dead zone; a fast one that slips
    "slow": PpfConfig(omega_max_rad_s=15.0, alpha_rate=25, dead_zone=0.0),
    "slow_dead_zone": PpfConfig(omega_max_rad_s=15.0, alpha_rate=25, dead_zone=500.0),
    "fast": PpfConfig(omega_max_rad_s=150.0, alpha_rate=2, dead_zone=35.0),
}
CASES = [("p", "slow"), ("p", "slow_dead_zone"), ("pd_73hz", "slow"),
         ("p_fast", "fast"), ("pd_stiff", "fast"), ("pd_stiff", "slow_dead_zone")]


@pytest.fixture(scope="module", params=["motor", "drive"])
def twin(request):
    return Twin.of(RIG, request.param)


def _equal_trains(a, b) -> bool:
    return (all(np.array_equal(getattr(a, n), getattr(b, n))
                for n in ("times", "directions", "command_times", "command_velocity"))
            and a.t_end == b.t_end and a.alpha == b.alpha)


@pytest.mark.parametrize("ctrl, ppf", CASES)
def test_a_compiled_move_is_the_chunked_loops_bit_for_bit(twin, ctrl, ppf):
    cfg = _firmware(PPFS[ppf])
    move = next(m for m in motion_suite(PPFS[ppf], CONTROLLERS[ctrl], setpoint_rad=5.0)
                if m.closed_loop)
    got = _closed_loop(twin, cfg, move)
    want = _closed_loop(twin, cfg, move, _compiled=False)
    t, cmd, mot, pulses, sp, stall = got
    assert np.array_equal(t, want[0])
    assert np.array_equal(cmd, want[1]) and np.array_equal(mot, want[2])
    assert _equal_trains(pulses, want[3])
    assert np.array_equal(sp, want[4])
    assert stall == want[5]
    assert pulses.n_pulses > 0
    # and the compiled loop did run (it hands over to the reference only on bad input)
    sp = np.array(move.setpoints, dtype=np.float64)
    run = run_closed_loop(twin.params, move.controller, cfg, twin.pulse_angle_rad,
                          twin.timing, sp[:, 0], sp[:, 1], twin.counts_per_rev, move.t_end,
                          fs_out=TWIN_FS_HZ, chopper=twin.chopper)
    assert run is not None and np.array_equal(run.t, want[0])
    assert np.array_equal(run.column("motor_angle"), want[2])


def test_the_cases_cover_moves_that_slip_and_moves_that_hold():
    # the comparison above must see both verdicts on both systems, or it proves little
    for system in ("motor", "drive"):
        twin = Twin.of(RIG, system)
        stalls = []
        for ctrl, ppf in CASES:
            move = next(m for m in motion_suite(PPFS[ppf], CONTROLLERS[ctrl],
                                                setpoint_rad=5.0) if m.closed_loop)
            stalls.append(_closed_loop(twin, _firmware(PPFS[ppf]), move)[5])
        assert any(s is None for s in stalls) and any(s is not None for s in stalls)


@pytest.mark.parametrize("system, params", [
    ("motor", {"controller": "p", "kp": 5.0}),
    ("motor", {"controller": "p", "kp": 1.0, "setpoint_rad": 5.0, "dead_zone": 0.0}),
    ("drive", {"controller": "pd", "kp": 3.0, "kd": 10.0, "feedback_rate_hz": 73.0,
               "dead_zone": 0.0}),
    ("drive", {"controller": "p", "kp": 10.0, "omega_max_rad_s": 200.0, "alpha_rate": 2.0,
               "duration_s": 1.0}),
])
def test_a_compiled_step_response_is_the_chunked_one_bit_for_bit(monkeypatch, system, params):
    opts = SimOptions(include_truth=True, with_command=True)
    calls = []
    monkeypatch.setattr(E, "_step_chunked", lambda *a, _f=E._step_chunked: calls.append(1)
                        or _f(*a))
    got = step_response(None, system, opts, seed=3, **params)
    assert not calls  # the compiled loop ran, not the reference
    monkeypatch.setattr(E, "_COMPILED_CLOSED_LOOP", False)
    want = step_response(None, system, opts, seed=3, **params)
    assert calls
    assert got.recording.channels == want.recording.channels
    assert np.array_equal(got.recording.data, want.recording.data)  # incl. control_signal
    assert set(got.truth) == set(want.truth)
    assert all(np.array_equal(got.truth[k], want.truth[k]) for k in got.truth)
    assert _equal_trains(got.pulses, want.pulses)
    assert got.stall_time == want.stall_time
    assert np.array_equal(got.sample_times, want.sample_times)
    assert dict(got.params) == dict(want.params)


def test_the_controller_law_is_the_old_formula_with_python_rounding():
    # the reference: the controller's formula as it was, Python's round (ties to even)
    def old(kind, kp, kd, e, prev):
        u = kp * e
        if kind == "pd" and prev is not None:
            u += kd * (e - prev)
        return int(np.clip(round(u), -32767, 32767))

    rng = np.random.default_rng(5)
    cases = [("p", 0.5, 0.0, 3.0, None), ("p", 0.5, 0.0, 5.0, None),  # ties: 1.5, 2.5
             ("pd", 1.0, 0.5, -3.0, None), ("pd", 1.0, 0.5, -3.0, 4.0),
             ("p", 10.0, 0.0, 1e6, None), ("p", 10.0, 0.0, -1e6, None)]
    for _ in range(2000):
        kind = "pd" if rng.random() < 0.5 else "p"
        cases.append((kind, float(rng.uniform(0, 10)),
                      float(rng.uniform(0, 40)) if kind == "pd" else 0.0,
                      float(rng.integers(-5000, 5000)),
                      float(rng.integers(-5000, 5000)) if rng.random() < 0.8 else None))
    for kind, kp, kd, e, prev in cases:
        u, state = controller_update(ControllerConfig(kind, kp=kp, kd=kd),
                                     ControllerState(previous_error=prev), e, 0.0)
        assert u == old(kind, kp, kd, e, prev) and isinstance(u, int)
        assert state.previous_error == e


def test_a_non_finite_set_point_is_refused_as_by_the_chunked_loop():
    # the compiled loop stops on it and hands over to the reference, which says why
    twin = Twin.of(RIG, "motor")
    move = Motion("move_p", 0.2, setpoints=((0.0, math.nan),),
                  controller=ControllerConfig("p", kp=1.0))
    with pytest.raises(ParameterError, match="setpoint_counts must be finite"):
        _closed_loop(twin, _firmware(PPFS["slow"]), move)


def test_a_compiled_step_response_with_the_switching_chopper_is_the_chunked_ones(
        monkeypatch):
    # the PWM chopper carries more integer state (modes, period) between chunks than the
    # averaged one the cases above use; a short record keeps its small time step cheap
    opts = SimOptions(include_truth=True, with_command=True, chopper="switching")
    got = step_response(None, "motor", opts, seed=3, controller="p", kp=5.0, duration_s=0.15)
    monkeypatch.setattr(E, "_COMPILED_CLOSED_LOOP", False)
    want = step_response(None, "motor", opts, seed=3, controller="p", kp=5.0, duration_s=0.15)
    assert got.pulses.n_pulses > 0
    assert np.array_equal(got.recording.data, want.recording.data)
    assert all(np.array_equal(got.truth[k], want.truth[k]) for k in want.truth)
    assert _equal_trains(got.pulses, want.pulses)
