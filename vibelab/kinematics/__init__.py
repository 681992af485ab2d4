"""Encoder counts -> angle -> velocity: a fixed-interval Kalman (RTS) smoother for encoders.

:func:`encoder_velocity` estimates the velocity (and acceleration) of a quantised
encoder angle with a constant-acceleration state model driven by white jerk, whose
measurement noise is the count resolution ``q^2 / 12`` and whose jerk intensity is
chosen by maximum likelihood from the record itself; the Rauch-Tung-Striebel
backward pass makes it zero-phase. Every estimate comes with a deterministic bound:
the estimator is linear in the measured angle and exact on quadratics, so its error
is at most ``q sum_j |A_ij|`` (quantisation, on the edge-interpolated angle) plus
``D sum_j |A_ij| |t_j - t_i|^d / d!`` (the Taylor remainder for a motion whose d-th
derivative is at most ``D``, the model exact on polynomials of degree ``d - 1``), with
``A`` the estimator's operator.

When to use which velocity method (:func:`velocity`): ``"encoder"``
for a quantised encoder angle whose counts per revolution are known (its noise model
is the quantisation); ``"central"`` with ``cutoff="auto"`` (the thesis's differentiate
and Butterworth) for angles that are not count-quantised (a resolver, a simulated
angle) or whose resolution is unknown; ``"savgol"`` for a polynomial fit of a chosen
window.

The package is split along its seams: :mod:`~vibelab.kinematics.encoder` (the
smoother), :mod:`~vibelab.kinematics.cutoff` (the cutoff selection),
:mod:`~vibelab.kinematics.bounds` (the quantisation bounds) and
:mod:`~vibelab.kinematics.derivative` (:func:`velocity`, :func:`differentiate`);
every name is imported from :mod:`vibelab.kinematics` as before. The figures are in
:mod:`vibelab.plot.velocity`.
"""

from __future__ import annotations

from .bounds import velocity_error_bound
from .cutoff import CutoffSelection, select_cutoff
from .derivative import differentiate, velocity
from .encoder import (  # noqa: F401
    VelocityEstimate,
    _adjoint_row,
    _edge_interpolated,
    _start_map,
    encoder_velocity,
    smoother_gains,
)

__all__ = [
    "select_cutoff", "CutoffSelection", "differentiate", "encoder_velocity", "smoother_gains",
    "VelocityEstimate", "velocity_error_bound", "velocity",
]
