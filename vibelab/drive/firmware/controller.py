"""The firmware's feedback controller (FBC): P or PD on the encoder counts.

:func:`controller_update` runs at its own, slower rate than the PPF it drives; the
closed loop that couples it to the simulated motor is :mod:`vibelab.drive.closed_loop`
(its compiled form calls :func:`~vibelab.drive._closed_loop_kernel.controller_law`, the
law this module's :func:`controller_update` calls too).

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: section 4.2.3 (the P and PD
controllers and their gains).
"""

from __future__ import annotations

from dataclasses import dataclass

from ...errors import ParameterError
from .._closed_loop_kernel import controller_law
from .ffc import _finite, _positive

__all__ = ["ControllerConfig", "ControllerState", "controller_update", "DEFAULT_CONTROLLER"]


@dataclass(frozen=True)
class ControllerConfig:
    """Feedback controller on the encoder position (thesis section 4.2.3).

    Parameters
    ----------
    kind : {"p", "pd"}
        Proportional or proportional-derivative.
    kp : float
        Proportional gain, control units per encoder count (thesis: 0.8 to 10). [1/count]
    kd : float
        Derivative gain on the change of the error over one feedback period
        (thesis: 0.1 to 40). [1/count]
    feedback_rate_hz : float
        How often the controller reads the encoder and updates the PPF. [Hz]
    """

    kind: str = "p"
    kp: float = 1.0
    kd: float = 0.0
    feedback_rate_hz: float = 50.0

    def __post_init__(self):
        if self.kind not in ("p", "pd"):
            raise ParameterError(f"controller kind must be 'p' or 'pd', got {self.kind!r}")
        _positive("kp", self.kp, allow_zero=True)
        _positive("kd", self.kd, allow_zero=True)
        _positive("feedback_rate_hz", self.feedback_rate_hz)
        if self.kind == "p" and self.kd != 0:
            raise ParameterError(
                f"a P controller has no derivative gain, got kd={self.kd}",
                hint="use kind='pd' or kd=0",
            )


#: The controller a PPF is checked and its dead zone sized with when no step response
#: chose one: a P loop, ``K_p = 5`` on the error in encoder counts (inside the thesis's
#: 0.8 to 10), at 50 Hz feedback (thesis section 4.2.3).
DEFAULT_CONTROLLER = ControllerConfig(kind="p", kp=5.0, feedback_rate_hz=50.0)


@dataclass(frozen=True)
class ControllerState:
    """What the controller remembers between updates."""

    previous_error: float | None = None  #: error at the previous update [count]


def controller_update(config: ControllerConfig, state: ControllerState, setpoint_counts: float,
                      measured_counts: float) -> tuple[int, ControllerState]:
    """One update of the P or PD controller.

    Parameters
    ----------
    config : ControllerConfig
        Gains and kind.
    state : ControllerState
        The previous error.
    setpoint_counts, measured_counts : float
        Position set-point and encoder reading. [count]

    Returns
    -------
    u : int
        Control signal sent to the PPF, rounded and saturated to ``[-32767, 32767]``. [1]
    state : ControllerState
        For the next update.

    Notes
    -----
    ``e_k = r - y_k``; P: ``u_k = K_p e_k``; PD: ``u_k = K_p e_k + K_d (e_k - e_{k-1})``
    (the first update has no derivative term). The thesis does not give the units of
    its gains; taking the error in encoder counts makes its range of ``K_p`` (0.8 to
    10) drive the PPF from a fraction of full scale to saturation for its set-points.
    """
    e = _finite("setpoint_counts", setpoint_counts) - _finite("measured_counts",
                                                               measured_counts)
    # the one law, also compiled into the closed loop (vibelab.drive._closed_loop_kernel)
    prev = state.previous_error
    u = controller_law(config.kind == "pd", config.kp, config.kd, e,
                       0.0 if prev is None else prev, prev is not None)
    return int(u), ControllerState(previous_error=e)
