"""A closed-loop move compiled into one call (numba): controller, PPF and physics.

A closed loop (the PPF check's ``move_p``/``move_pd``, :func:`vibelab.drive.experiments.
step_response`) runs in chunks of the feedback period ``T``: at each update the controller
reads the encoder count of the true rotor angle, the PPF ramps and pulses over the chunk,
and the physics is integrated over the chunk from the previous chunk's final state. Done in
Python, each chunk pays a controller update, a :class:`~vibelab.drive.firmware.PpfRunner`
call, a :class:`~vibelab.drive.firmware.PulseTrain` and a :func:`vibelab.drive.simulate`
set-up (~0.2 ms) around ~0.06 ms of compiled integration. :func:`_closed_loop_core` is that
loop in one compiled call. It copies neither the physics nor the firmware: it calls the
compiled integrator (:data:`vibelab.drive._kernel.run`), the compiled PPF step
(:func:`vibelab.drive._ppf_kernel._ppf_advance_core`), and the compiled forms of the one
controller law (:func:`controller_law`, which
:func:`vibelab.drive.firmware.controller_update` calls) and the one encoder reading
(:func:`vibelab.drive.sensors._encoder_count_law`). Every float operation is the chunked
path's, in its order (chunk ends rounded to the output grid, a chunk's pulses cut at its
integration end, the non-finite check after each chunk), so the results are the chunked
path's bit for bit; ``tests/test_closed_loop_kernel.py`` compares them.

References
----------
J. Cloutier, MSc thesis, University of Guelph, 2014: section 4.2.3 (the P/PD position loop
through the PPF), eq. 3.13-3.14 (the PPF), Appendix A (the firmware's loop).
"""

from __future__ import annotations

import math

import numba
import numba.core.imputils
import numba.extending
import numpy as np
from numba import types

from . import _kernel as K
from ._ppf_kernel import _U_MAX, _grown, _ppf_advance_core, _ppf_buffers
from .sensors import _encoder_count_law

#: Status of :func:`_closed_loop_core`: done; a pulse interval the PPF refuses; the
#: integration diverged; a non-finite set-point or reading. Anything but OK: the caller
#: runs the Python reference, which raises the error the user should see.
OK, PPF_REFUSED, DIVERGED, NOT_FINITE = 0, 1, 2, 3


def controller_law(pd, kp, kd, e, previous_e, has_previous):
    """The P/PD control value of one update, rounded and saturated.

    Parameters
    ----------
    pd : bool
        A PD controller (else P).
    kp, kd : float
        Proportional and derivative gains. [1/count]
    e : float
        Error ``r - y_k`` at this update. [count]
    previous_e : float
        Error at the previous update (read only when ``has_previous``). [count]
    has_previous : bool
        Whether there was a previous update (the first has no derivative term).

    Returns
    -------
    float
        ``u_k`` rounded to the nearest integer (ties to even) and clipped to
        ``[-32767, 32767]``. [1]

    Notes
    -----
    ``u_k = K_p e_k`` (P) or ``u_k = K_p e_k + K_d (e_k - e_{k-1})`` (PD).

    References
    ----------
    Cloutier 2014, section 4.2.3.
    """
    u = kp * e
    if pd and has_previous:
        u += kd * (e - previous_e)
    r = np.rint(u)
    return min(max(r, -_U_MAX), _U_MAX)


def _grown_rows(a, n):
    """``a`` if it has row ``n``, else a copy with twice the rows."""
    if n < a.shape[0]:
        return a
    b = np.empty((2 * a.shape[0] + 64, a.shape[1]))
    b[:a.shape[0]] = a
    return b


@numba.extending.intrinsic
def _contiguous(typingctx, arr, read_only):
    """The array typed C-contiguous (read-only if ``read_only``, a literal): the same
    data, no copy; for a slice of whole rows of a C-contiguous array."""
    ro = bool(getattr(read_only, "literal_value", False))
    ty = arr.copy(layout="C", readonly=ro)

    def codegen(context, builder, signature, args):
        return numba.core.imputils.impl_ret_borrowed(context, builder, ty, args[0])

    return ty(arr, read_only), codegen


def _closed_loop_core(integrate, sp_t, sp_v, enc_scale, pd, kp, kd, period_fb, fs, t_end,
                      st, gw, dead_zone, alpha_rate, ramp_period, limits, alpha, q, t_o,
                      p, tab_a, tab_b, s, si, k_start, dt, m_dec, is_drive, chopper):
    """The chunked closed loop from ``t = k_start dt`` to ``t_end``, one compiled call.

    ``integrate`` is the integrator (:data:`vibelab.drive._kernel.run`), passed as a
    function pointer so that the loop calls the very machine code
    :func:`vibelab.drive.simulate` runs: linked into this function, its fast-math
    arithmetic is optimised anew and differs in the last bits (:func:`core`).
    ``sp_t``/``sp_v``: set-point times [s] and motor angles [rad]; ``enc_scale`` the
    encoder's counts per radian; ``st`` the PPF state (as :func:`_ppf_advance_core`);
    ``p``..``si`` the integrator's parameter vector, tables and state (updated in place).
    Returns ``(out, t_rows, n_rows, times, dirs, kt, kv, chunk_ta, chunk_u, n_chunks, t_train,
    stall, status)``: the integrator's output rows, the PPF's pulses and knots, each
    chunk's start [s] and control value, the last chunk's end (the train's ``t_end``),
    the first pole slip (NaN: none) and a status (:data:`OK` ...).
    """
    times, dirs, kt, kv = _ppf_buffers()
    n_p = 0
    n_k = 0
    n_rows_guess = int(t_end * fs) + int(t_end / period_fb) + 16
    out = np.empty((n_rows_guess, K.N_O))
    t_rows = np.empty(n_rows_guess)
    n_rows = 0
    n_max_chunks = int(t_end / period_fb) + 16
    chunk_ta = np.empty(n_max_chunks)
    chunk_u = np.empty(n_max_chunks)
    n_chunks = 0
    pulse_d = np.empty(256, dtype=np.int64)
    stall = math.nan
    t_train = -math.inf
    prev_e = 0.0
    has_prev = False
    k0 = k_start
    t_a = k0 * dt
    angle = s[K.S_TH]
    k = 0
    status = OK
    while t_a < t_end - 1e-12:
        k += 1
        t_b = min(np.rint(k * period_fb * fs) / fs, t_end)
        if t_b <= t_a + 1e-12:
            continue
        # the controller: the set-point holding at t_a and the encoder's count of the rotor
        i = np.searchsorted(sp_t, t_a + 1e-12, side="right") - 1
        target = sp_v[max(i, 0)] if i >= 0 else 0.0
        r = _encoder_count(target, enc_scale, 0.0)
        y = _encoder_count(angle, enc_scale, 0.0)
        if not (math.isfinite(r) and math.isfinite(y)):
            status = NOT_FINITE
            break
        e = r - y
        u = _controller_law(pd, kp, kd, e, prev_e, has_prev)
        prev_e = e
        has_prev = True
        if n_chunks >= chunk_ta.shape[0]:
            chunk_ta = _grown(chunk_ta, n_chunks)
            chunk_u = _grown(chunk_u, n_chunks)
        chunk_ta[n_chunks] = t_a
        chunk_u[n_chunks] = u
        n_chunks += 1
        # the PPF over [t_a, t_b)
        p0 = n_p
        times, dirs, kt, kv, n_p, n_k, ok = _ppf_advance_core(
            t_a, t_b, u, st, gw, dead_zone, alpha_rate, ramp_period, limits, alpha, q, t_o,
            times, dirs, kt, kv, n_p, n_k)
        if not ok:
            status = PPF_REFUSED
            break
        if t_b > t_train:
            t_train = t_b
        # the physics over the chunk (simulate's grid: whole output periods from k0)
        t0 = k0 * dt
        n_out = max(1, math.ceil((t_b - t0) * fs - 1e-9))
        n_steps = n_out * m_dec
        t_stop = (k0 + n_steps) * dt
        # the chunk's pulses the integration takes: [t0, t_stop)
        i0 = p0
        while i0 < n_p and times[i0] < t0:
            i0 += 1
        i1 = i0
        while i1 < n_p and times[i1] < t_stop:
            i1 += 1
        npc = i1 - i0
        if npc > pulse_d.shape[0]:
            pulse_d = np.empty(2 * npc, dtype=np.int64)
        for m in range(npc):
            pulse_d[m] = np.int64(dirs[i0 + m])
        while out.shape[0] < n_rows + n_out:
            out = _grown_rows(out, out.shape[0])
            t_rows = _grown(t_rows, t_rows.shape[0])
        for j in range(n_out):
            t_rows[n_rows + j] = (k0 + j * m_dec) * dt
        stall_before = s[K.S_STALL]
        integrate(p, tab_a, tab_b, s, si, _contiguous(times[i0:i1], True),
                  _contiguous(pulse_d[:npc], True), k0, n_steps, m_dec, dt,
                  _contiguous(out[n_rows:n_rows + n_out], False), is_drive, chopper)
        n_rows += n_out
        for c in range(K.N_S):
            if (c < K.S_TLAST or c >= K.S_AM) and not math.isfinite(s[c]):
                status = DIVERGED
        if status != OK:
            break
        if math.isnan(stall) and math.isnan(stall_before) and not math.isnan(s[K.S_STALL]):
            stall = s[K.S_STALL]
        angle = s[K.S_TH]
        k0 = k0 + n_steps
        t_a = t_stop
    return (out, t_rows, n_rows, times[:n_p].copy(), dirs[:n_p].copy(), kt[:n_k].copy(),
            kv[:n_k].copy(), chunk_ta[:n_chunks].copy(), chunk_u[:n_chunks].copy(), n_chunks,
            t_train, stall, status)


_controller_law = numba.njit(cache=True, inline="always")(controller_law)
_encoder_count = numba.njit(cache=True, inline="always")(_encoder_count_law)
_grown_rows = numba.njit(cache=True, inline="always")(_grown_rows)
_closed_loop_core_py = _closed_loop_core


def _array(dtype, ndim=1, read_only=False):
    return types.Array(dtype, ndim, "C", readonly=read_only)


#: The integrator's argument types as :func:`vibelab.drive.simulate` calls it (the pulses
#: read-only, as a :class:`~vibelab.drive.StepSchedule` holds them).
RUN_ARGS = (_array(types.float64), _array(types.float64), _array(types.float64),
            _array(types.float64), _array(types.int64), _array(types.float64, read_only=True),
            _array(types.int64, read_only=True), types.int64, types.int64, types.int64,
            types.float64, _array(types.float64, 2), types.boolean, types.int64)

_CORE: list = []


def core():
    """:func:`_closed_loop_core` compiled (once; numba's cache keeps it on disk) with the
    integrator as a first-class function of :data:`RUN_ARGS`: called through its address,
    not linked in and optimised again."""
    if not _CORE:
        K.run.compile(RUN_ARGS)
        ret = K.run.overloads[RUN_ARGS].signature.return_type
        f8, i8, b1 = types.float64, types.int64, types.boolean
        v = _array(f8)
        args = (types.FunctionType(ret(*RUN_ARGS)), v, v, f8, b1, f8, f8, f8, f8, f8,
                v, f8, f8, f8, f8, _array(f8, 2), f8, f8, f8,
                v, v, v, v, _array(i8), i8, f8, i8, b1, i8)
        _CORE.append(numba.njit(args, cache=True, nogil=True)(_closed_loop_core_py))
    return _CORE[0]


def cache_probe():
    """A dispatcher of :func:`_closed_loop_core` that compiles nothing: its numba cache
    (the one :func:`core` writes) is what :func:`vibelab.drive.kernel_cached` reads."""
    return numba.njit(cache=True)(_closed_loop_core_py)
