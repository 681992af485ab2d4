"""A closed-loop move in one compiled call: the Python side of
``vibelab.drive._closed_loop_kernel`` (the arguments it reads, the results it gives).

Used by the PPF check's closed-loop moves (:mod:`vibelab.twin.verify`) and by
:func:`vibelab.drive.experiments.step_response`; each keeps its chunked Python loop as
the reference the compiled one equals bit for bit, and runs it when this returns None
(an input the compiled loop does not take, which the reference then refuses).

References
----------
J. Cloutier, MSc thesis, University of Guelph, 2014: section 4.2.3 (the P/PD position
loop through the PPF).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _kernel as K
from ._closed_loop_kernel import OK, core
from .firmware import ControllerConfig, FirmwareTiming, PpfConfig, PulseTrain, _ppf_constants
from .rig import _CHOPPER_CODES, OUTPUTS, DriveParams, DriveState, _kernel_arrays


@dataclass(frozen=True, eq=False)
class ClosedLoopRun:
    """What a compiled closed loop gives: the chunked loop's results, joined.

    Attributes
    ----------
    t : ndarray
        Sample times of the integrator's rows, chunk after chunk. [s]
    rows : ndarray
        The integrator's output rows (``vibelab.drive._kernel.O_*`` columns), one per
        sample.
    pulses : PulseTrain
        The PPF's pulses and velocity knots of every chunk, joined
        (:func:`~vibelab.drive.firmware.concatenate_trains` of the chunks' trains).
    update_times : ndarray
        When the controller updated (each chunk's start). [s]
    control : ndarray
        The control value sent to the PPF at each update. [1]
    stall_time : float or None
        The first pole slip. [s]
    final : ndarray
        The integrator's float state at the end (``vibelab.drive._kernel.S_*``).
    """

    t: np.ndarray
    rows: np.ndarray
    pulses: PulseTrain
    update_times: np.ndarray
    control: np.ndarray
    stall_time: float | None
    final: np.ndarray

    def column(self, name: str) -> np.ndarray:
        """One output of every row.

        Parameters
        ----------
        name : str
            An array of a :class:`~vibelab.drive.Trajectory`, e.g. ``"motor_angle"``.

        Returns
        -------
        ndarray
            Its value at each of :attr:`t`, in its unit (rad, rad/s, A, V ...): the
            numbers the chunks' trajectories hold, joined.
        """
        return np.ascontiguousarray(self.rows[:, OUTPUTS[name]])


def run_closed_loop(params: DriveParams, controller: ControllerConfig, ppf: PpfConfig,
                    alpha: float, timing: FirmwareTiming, setpoint_times, setpoint_angles,
                    counts_per_rev: float, t_end: float, *, fs_out: float,
                    chopper: str = "averaged") -> ClosedLoopRun | None:
    """Run a P/PD position loop through the PPF on the simulated drive, compiled.

    Parameters
    ----------
    params : DriveParams
        The drive.
    controller : ControllerConfig
        The feedback controller (its rate sets the chunks).
    ppf : PpfConfig
        The firmware's PPF.
    alpha : float
        Motor angle of one pulse. [rad]
    timing : FirmwareTiming
        The firmware's pulse timing.
    setpoint_times, setpoint_angles : array_like
        From each time the set-point holds that motor angle (0 before the first). [s],
        [rad]
    counts_per_rev : float
        The motor encoder's counts per revolution (the controller's reading). [1]
    t_end : float
        End of the move. [s]
    fs_out : float
        The integrator's output rate; the chunk ends are on its grid. [Hz]
    chopper : str
        The driver model (:func:`vibelab.drive.simulate`).

    Returns
    -------
    ClosedLoopRun or None
        The run, bit for bit the chunked loop's (one :func:`vibelab.drive.simulate`
        per feedback period from the previous chunk's final state); None when the
        compiled loop stopped on an input it does not take (a pulse interval the PPF
        refuses, a non-finite set-point or reading, a diverged integration): the caller
        runs its Python loop, which raises the error.

    Notes
    -----
    At ``t_k`` (``k T`` rounded to the output grid, ``T = 1 / feedback_rate_hz``) the
    controller reads ``floor(theta N / (2 pi) + 1e-9)`` of the true rotor angle and
    sends ``u_k`` (:func:`~vibelab.drive.firmware.controller_update`) to the PPF, which
    ramps and pulses over ``[t_k, t_{k+1})`` (:meth:`~vibelab.drive.firmware.PpfRunner.
    advance`) while the physics is integrated over the chunk.
    """
    state = DriveState.at_rest(params, t=0.0, chopper=chopper, fs_out=fs_out)
    tab_a, tab_b, p = _kernel_arrays(params)
    s = np.array(state.values, dtype=np.float64)
    si = np.array([state.microstep_index, *state.modes], dtype=np.int64)
    dt = state.dt
    m_dec = round(1.0 / (fs_out * dt))
    sp_t = np.ascontiguousarray(setpoint_times, dtype=np.float64)
    sp_v = np.ascontiguousarray(setpoint_angles, dtype=np.float64)
    st = np.array([0.0, 0.0, 0.0, math.nan, 0.0], dtype=np.float64)
    (rows, t_rows, n_rows, times, dirs, kt, kv, chunk_ta, chunk_u, _, t_train, stall,
     status) = core()(
        K.run, sp_t, sp_v, float(counts_per_rev) / (2.0 * math.pi), controller.kind == "pd",
        float(controller.kp), float(controller.kd), 1.0 / controller.feedback_rate_hz,
        float(fs_out), float(t_end), st, *_ppf_constants(ppf, alpha, timing),
        p, tab_a, tab_b, s, si, state.step_index, dt, m_dec, params.system == "drive",
        _CHOPPER_CODES[chopper])
    if status != OK or n_rows == 0:
        return None
    train = PulseTrain(times, dirs, kt, kv, alpha, float(t_train))
    return ClosedLoopRun(t=t_rows[:n_rows], rows=rows[:n_rows], pulses=train,
                         update_times=chunk_ta, control=chunk_u,
                         stall_time=None if math.isnan(stall) else float(stall), final=s)


__all__ = ["ClosedLoopRun", "run_closed_loop"]
