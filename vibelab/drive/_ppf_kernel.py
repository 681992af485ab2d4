"""The firmware's PPF loop compiled (numba): :func:`vibelab.drive.firmware.run_ppf` and
:meth:`vibelab.drive.firmware.PpfRunner.advance` call :func:`_ppf_run_core`.

Its own module (like the simulator's :mod:`vibelab.drive._kernel`) so that
:func:`vibelab.drive.kernel_cached` can ask numba's cache for it without importing the
firmware model.

References
----------
J. Cloutier, MSc thesis, University of Guelph, 2014: eq. 3.13-3.14, Figs. 3-23 and 3-24
(the PPF's velocity map, dead zone and ramp), Appendix A (its loop).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..experiments import CONTROL_FULL_SCALE

#: The control signal's full scale as the compiled loop uses it (a float). [1]
_U_MAX = float(CONTROL_FULL_SCALE)


# The PPF's ramp updates and step loop (PpfRunner.advance, ppf_ramp_update, ppf_pulses,
# ppf_velocity, realise_intervals) as one compiled loop over scalars, the same operations
# in the same order with no fast-math flags: the numbers are the Python functions' bit
# for bit (tests/test_drive_batch.py compares them on random configurations). The state
# is ``[u, target, increment, t_last (NaN: none yet), next_tick]``.
def _grown(a, n):
    """``a`` if it has room for index ``n``, else a copy twice as long."""
    if n < a.shape[0]:
        return a
    b = np.empty(2 * a.shape[0] + 64)
    b[:a.shape[0]] = a
    return b


def _ppf_advance_core(t_a, t_b, u_in, st, gw, dead_zone, alpha_rate, period, limits, alpha,
                      q, t_o, times, dirs, kt, kv, n_p, n_k):
    """One :meth:`PpfRunner.advance` on ``[t_a, t_b)``: appends to the buffers from
    ``n_p`` (pulses) and ``n_k`` (knots); returns ``(times, dirs, kt, kv, n_p, n_k, ok)``
    (``ok`` False: a pulse interval was not finite, which the Python path refuses)."""
    u_max = _U_MAX
    t = t_a
    while t < t_b:
        if st[4] <= t + 1e-12:
            # ppf_ramp_update (eq. 3.14, avoid bands)
            ui = min(max(u_in, -u_max), u_max)
            u0 = st[0]
            target = st[1]
            inc = st[2]
            if ui != target:
                target = ui
                inc = (ui - u0) / alpha_rate
            if inc == 0.0:
                st[1] = target
                st[2] = 0.0
            else:
                u = u0 + inc
                done = (inc > 0 and u >= target) or (inc < 0 and u <= target)
                if done:
                    u = target
                nl = limits.shape[0]
                for _ in range(nl):
                    j = -1
                    for m in range(nl):
                        if limits[m, 0] < u < limits[m, 1]:
                            j = m
                            break
                    if j < 0:
                        break
                    a = limits[j, 0]
                    b = limits[j, 1]
                    if inc > 0:
                        u = b if target >= b else a
                    else:
                        u = a if target <= a else b
                    done = done or u == target
                st[0] = u
                st[1] = target
                st[2] = 0.0 if done else inc
            st[4] += period
            while st[4] <= t + 1e-12:
                st[4] += period
        # ppf_velocity (eq. 3.13, dead zone)
        uc = min(max(st[0], -u_max), u_max)
        v = gw * uc / u_max
        if not abs(uc) > dead_zone:
            v = 0.0
        kt = _grown(kt, n_k)
        kv = _grown(kv, n_k)
        kt[n_k] = t
        kv[n_k] = v
        n_k += 1
        t_next = st[4] if st[4] < t_b else t_b
        # ppf_pulses with realise_intervals
        if v != 0.0 and t_next > t:
            p = alpha / abs(v)
            if not (p < math.inf):
                return times, dirs, kt, kv, n_p, n_k, False
            if q > 0:
                p = q * np.rint(p / q)
            p = p + t_o
            first = t
            if st[3] == st[3]:
                nxt = st[3] + p
                if nxt > t:
                    first = nxt
            if first < t_next:
                n = int(math.ceil((t_next - first) / p - 1e-12))
                d = 1.0 if v >= 0 else -1.0
                for k in range(max(n, 0)):
                    tk = first + p * k
                    if not tk < t_next:
                        break
                    times = _grown(times, n_p)
                    dirs = _grown(dirs, n_p)
                    times[n_p] = tk
                    dirs[n_p] = d
                    n_p += 1
                    st[3] = tk
        t = t_next
    return times, dirs, kt, kv, n_p, n_k, True


def _ppf_buffers():
    """Empty pulse and knot buffers for :func:`_ppf_advance_core`, which grows them
    (:func:`_grown`): ``(times, dirs, kt, kv)``, 256 pulses and 64 knots."""
    return np.empty(256), np.empty(256), np.empty(64), np.empty(64)


def _ppf_run_core(edges, u_ins, st, gw, dead_zone, alpha_rate, period, limits, alpha, q, t_o):
    """:func:`run_ppf`'s segments, each advanced with its input: the four arrays and
    ``ok`` (as :func:`_ppf_advance_core`)."""
    times, dirs, kt, kv = _ppf_buffers()
    n_p = 0
    n_k = 0
    for i in range(edges.shape[0] - 1):
        times, dirs, kt, kv, n_p, n_k, ok = _ppf_advance_core(
            edges[i], edges[i + 1], u_ins[i], st, gw, dead_zone, alpha_rate, period, limits,
            alpha, q, t_o, times, dirs, kt, kv, n_p, n_k)
        if not ok:
            return times[:0], dirs[:0], kt[:0], kv[:0], False
    return times[:n_p].copy(), dirs[:n_p].copy(), kt[:n_k].copy(), kv[:n_k].copy(), True


_grown = numba.njit(cache=True, inline="always")(_grown)
_ppf_buffers = numba.njit(cache=True, inline="always")(_ppf_buffers)
_ppf_advance_core = numba.njit(cache=True)(_ppf_advance_core)
_ppf_run_core = numba.njit(cache=True, nogil=True)(_ppf_run_core)
