"""The fixed-step integrator of the drive: one plain-Python function, compiled by numba.

:func:`run_py` is the whole model (stepper + driver + ball screw + lateral whirl +
structure) as a straightforward loop over scalar locals using only ``math``; the same
source compiled with ``numba.njit(cache=True)`` is :data:`run`. The benchmark runs
both, so "the pure-Python loop of the same model" is literally the same code.

Why numba, and why this scheme (see ``docs/simulator.md`` for the convergence study):

* the model is a stiff-ish ODE with discontinuous inputs (step pulses, PWM) at
  irregular times; a fixed-step loop with event splitting is simple and fast when
  compiled, and numba compiles plain Python loops without a build step (the
  alternatives were C extensions, or vectorising across runs, which does not help a
  single long run);
* the phase circuits are linear in the current for a step with the voltage and back
  EMF held: they are solved in closed form (exponential integrator), so the
  electrical time constant ``L/R`` and the averaged chopper's fast loop ``tau_c`` set
  no stability limit, and copper loss, magnetic energy and ``int v i dt`` are exact
  for that frozen EMF (the EMF at the step's midpoint makes the electromechanical
  coupling second order in ``dt``, not exact);
* the mechanics use **velocity Verlet** (kick-drift-kick, second order): half a
  velocity kick with the accelerations at the start of the step, the positions drift
  with the half-step velocity, the phase circuits are integrated over the step with the
  back EMF at the half-step velocity and the mean of the start and end electrical
  angles, then the forces at the end of the step (velocity-dependent terms at the
  Euler-predicted velocity) give the second half kick and are reused at the next step
  (first-same-as-last, so one force evaluation and one ``sin``/``cos`` pair per step).
  It is stable for the undamped oscillators while ``w dt < 2``, keeps their energy
  without drift and their frequency to ``(w dt)^2 / 24``; mechanical losses are
  accumulated with the trapezoidal rule on the mean velocity, so the energy balance
  closes to second order in ``dt``;
* step pulses are applied **exactly at their times** by splitting the step there;
  PWM switching (``switching`` chopper) is resolved on the step grid, so its
  comparator fires at most one step late.

The axial (nut / carriage) and torsional (coupling / screw) dynamics are kept as
dynamics, not treated quasi-statically: at the thesis rig's stiffnesses their modes
sit at about 0.6-0.7 kHz, which the default 50 us step resolves with ``w dt < 0.25``.
The axial chain and the screw's axial mass are :func:`vibelab.mechanics.screw.axial_chain`,
the formula the predictions in :mod:`vibelab.modal.predict` use. Loss of synchronism is a
pole slip: the rotor 4 full steps (``SLIP_STEPS``, one electrical cycle) from the command.
"""

from __future__ import annotations

import math
import types

import numba
import numpy as np

from ..mechanics.screw import axial_chain
from ..mechanics.stepper import STEPS_PER_ELECTRICAL_CYCLE

# ---- parameter vector indices
P_R = 0
P_L = 1
P_KM = 2
P_NR = 3
P_THOFF = 4
P_ISET = 5
P_V = 6
P_JM = 7
P_BM = 8
P_TCM = 9
P_TDET = 10
P_TLOAD = 11
P_EPS = 12
P_SSFRAC = 13
P_SSDELAY = 14
P_ENABLED = 15
P_TAUC = 16
P_TPWM = 17
P_FF = 18
P_TOFF = 19
P_FIXEDOFF = 20
P_STEPANG = 21
P_USTEPANG = 22
# drive
P_JS = 23
P_KC = 24
P_GJP = 25
P_EA = 26
P_KNUT = 27
P_KB = 28
P_FIXFIX = 29
P_LSCREW = 30
P_XMIN = 31
P_ZT = 32
P_ZA = 33
P_CBB = 34
P_TCB = 35
P_ETA = 36
P_GAMMA = 37
P_MC = 38
P_CLB = 39
P_FCL = 40
P_X0 = 41
P_WL = 42
P_ZL = 43
P_ECC = 44
P_MQ = 45
P_SUPFRAC = 46
P_WB = 47
P_ZB = 48
P_MB = 49
P_REACT = 50
P_INVMW = 51
P_GDEC = 52
P_MPL = 53
P_IOFF = 54
P_IMB = 55
P_TD1 = 56
N_P = 57

# ---- float state indices
S_TH = 0
S_OM = 1
S_IA = 2
S_IB = 3
S_THS = 4
S_OMS = 5
S_XC = 6
S_VC = 7
S_Q = 8
S_QD = 9
S_YB = 10
S_YBD = 11
S_EEL = 12
S_ECU = 13
S_EFR = 14
S_TLAST = 15
S_STALL = 16
S_VA = 17
S_VB = 18
S_ACC = 19
S_TOFFA = 20
S_TOFFB = 21
S_AM = 22   # FSAL: accelerations and dissipative forces at the current state
S_AS = 23
S_AC = 24
S_QA = 25
S_YA = 26
S_TQ = 27
S_DM = 28
S_DC = 29
S_DA = 30
S_DS = 31
S_DL = 32
S_FSAL = 33  # 1.0 when S_AM..S_DL are valid
N_S = 34

# ---- int state indices
I_IDX = 0
I_MODEA = 1
I_MODEB = 2
I_PERIOD = 3

#: Loss of synchronism (pole slip): the rotor this many full steps (one electrical
#: cycle, ``2 pi / N_r``) from the commanded angle.
SLIP_STEPS = float(STEPS_PER_ELECTRICAL_CYCLE)

# ---- chopper codes
CH_AVERAGED = 0
CH_SWITCHING = 1
CH_IDEAL = 2
CH_NONE = 3

# ---- output columns
O_TH = 0
O_OM = 1
O_CMD = 2
O_IA = 3
O_IB = 4
O_VA = 5
O_VB = 6
O_TQ = 7
O_THS = 8
O_OMS = 9
O_XC = 10
O_VC = 11
O_ACC = 12
O_EEL = 13
O_ECU = 14
O_EFR = 15
O_EKIN = 16
O_ESTO = 17
O_IDX = 18
O_Q = 19
N_O = 20


def _forces_py(fc, is_drive, s1, c1, th, om, ths, oms, xc, vc, ia, ib, ksc, kax, csc, cax,
               inv_jm, c_ss, c_sc, c_cc, nut_loss, eps2, ev2):
    """Accelerations and dissipative forces of the mechanics at one state.

    ``s1, c1`` are ``sin, cos`` of the electrical angle ``N_r (theta + offset)``.
    Returns ``(a_motor, a_screw, a_carriage, T_motor, D_motor, D_coupling, D_axial,
    D_screw, D_linear)``: accelerations [rad/s^2, m/s^2], the electromagnetic + detent
    torque [N m] and the dissipative forces whose power is ``D_motor w_m +
    D_coupling (w_m - w_s) + D_axial (gamma w_s - v) + D_screw w_s + D_linear v``.
    ``inv_jm`` is ``1/J_m``, ``c_ss, c_sc, c_cc`` the inverse of the screw-carriage mass
    matrix (``1/J_s, 0, 1/M_C`` without the screw's axial mass), ``nut_loss`` is
    ``1/eta - 1``, ``eps2, ev2`` the squared smoothing widths (rotary, linear). ``fc``
    holds the constant parameters
    ``(K_m, 2 T_d, B_m, T_cm, T_load, gamma, x_0, C_BB, T_cb, C_LB, F_cl, T_d1)``, read once
    per run (:func:`_force_constants_py`) instead of from the parameter array per call.
    """
    s2 = 2.0 * s1 * c1
    c2 = c1 * c1 - s1 * s1
    tq = fc[0] * (-ia * s1 + ib * c1) - fc[1] * s2 * c2 - fc[11] * s1
    dm = fc[2] * om + fc[3] * om / math.sqrt(om * om + eps2) + fc[4]
    if is_drive:
        gam = fc[5]
        tw = th - ths
        dtw = om - oms
        dc = csc * dtw
        tk = ksc * tw + dc
        dl = gam * ths - (xc - fc[6])
        ddl = gam * oms - vc
        da = cax * ddl
        fax = kax * dl + da
        sgs = oms / math.sqrt(oms * oms + eps2)
        ds = nut_loss * abs(gam * fax) * sgs + fc[7] * oms + fc[8] * sgs
        dlin = fc[9] * vc + fc[10] * vc / math.sqrt(vc * vc + ev2)
        am = (tq - dm - tk) * inv_jm
        # the screw's axial mass m_e couples screw and carriage (mass matrix of
        # mechanics.screw.drive_chain_matrices); c_* is its inverse's screw-carriage block
        qs = tk - gam * fax - ds
        qc = fax - dlin
        als = c_ss * qs + c_sc * qc
        ac = c_sc * qs + c_cc * qc
        return am, als, ac, tq, dm, dc, da, ds, dlin
    am = (tq - dm) * inv_jm
    return am, 0.0, 0.0, tq, dm, 0.0, 0.0, 0.0, 0.0


def _rotation_small_py(d):
    """``(cos d, sin d)`` by Taylor series to ``d^8`` / ``d^7`` for ``|d| < 0.02`` (error
    below ``0.02^9 / 9! = 1.4e-21``): the screw's turn per step."""
    d2 = d * d
    c = 1.0 - d2 * (1.0 / 2.0 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 / 40320.0)))
    s = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 / 5040.0)))
    return c, s


def _screw_carriage_py(js, mc, me, gam):
    """Inverse of the screw-carriage mass matrix ``[[J_s + m_e g^2, -m_e g],
    [-m_e g, M_C + m_e]]`` as ``(c_ss, c_sc, c_cc)``, and the reduced mass of the axial
    deflection ``gamma theta_s - u`` (for the axial damping) [kg]."""
    det = js * mc + js * me + me * gam * gam * mc
    jg = js / (gam * gam)
    return (mc + me) / det, me * gam / det, (js + me * gam * gam) / det, \
        me + mc * jg / (mc + jg)


def _force_constants_py(p):
    """The constant parameters :func:`_forces_py` uses, as one tuple."""
    return (p[P_KM], 2.0 * p[P_TDET], p[P_BM], p[P_TCM], p[P_TLOAD], p[P_GAMMA], p[P_X0],
            p[P_CBB], p[P_TCB], p[P_CLB], p[P_FCL], p[P_TD1])


def _rotation_py(d):
    """``(cos d, sin d)`` by Taylor series to ``d^12`` / ``d^11`` (for ``|d| < 0.25``:
    error below ``0.25^13 / 13! = 2.4e-18``), cheaper than ``math.sin`` + ``math.cos``."""
    d2 = d * d
    c = 1.0 - d2 * (1.0 / 2.0 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 * (
        1.0 / 40320.0 - d2 * (1.0 / 3628800.0 - d2 / 479001600.0)))))
    s = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0 - d2 * (
        1.0 / 362880.0 - d2 / 39916800.0)))))
    return c, s


def _averaged_phase_py(i0, iref, e, h, R, tau_e, tau_c, lt, inv_r, inv_slope, vsup, a_h,
                       oma_h, g_h):
    """Exact step of one phase under the averaged chopper, back EMF ``e`` held.

    The continuous law ``L di/dt = clip(e + R i + L (i_ref - i) / tau_c, -V, V) - R i - e``
    is piecewise linear: unsaturated, ``i`` relaxes to ``i_ref`` with ``tau_c``; saturated,
    to ``(+/-V - e) / R`` with ``L/R``. Each piece is solved in closed form and the switch
    time between them exactly (at most two switches in a step). ``a_h, oma_h, g_h`` are
    ``exp(-h R/L)``, ``1 - exp(-h R/L)`` and ``exp(-h/tau_c)`` for the whole step;
    ``tau_e = L/R``, ``lt = L/tau_c``, ``inv_r = 1/R``, ``inv_slope = 1/(R - L/tau_c)``.

    Returns ``(i_end, int i dt, int i^2 dt, int v i dt, v_start)`` [A, A s, A^2 s, J, V].
    """
    left = h
    i = i0
    q1 = 0.0
    q2 = 0.0
    w = 0.0
    demand = e + R * i0 + lt * (iref - i0)
    sat = abs(demand) > vsup
    vb = vsup if demand > 0.0 else -vsup
    v_start = vb if sat else demand
    # the regime is carried across a switch (not re-tested: at the switch the demand is
    # exactly on the bound, and rounding must not undo the switch)
    for _piece in range(3):
        switch = False
        if not sat:
            # unsaturated: i = iref + d exp(-t/tau_c); demand -> e + R iref monotonically
            d = i - iref
            v_inf = e + R * iref
            tau = left
            if abs(v_inf) > vsup and inv_slope != 0.0 and d != 0.0:
                vb_next = vsup if v_inf > 0.0 else -vsup
                ratio = (vb_next - e - R * iref) * inv_slope / d
                # the switch falls in this piece iff exp(-left/tau_c) < ratio < 1
                if ratio < 1.0 and ratio > (g_h if left == h else math.exp(-left / tau_c)):
                    tau = min(-tau_c * math.log(ratio), left)
                    switch = True
                    vb = vb_next
            if tau == h:
                g = g_h
            else:
                g = math.exp(-tau / tau_c)
            om_g = 1.0 - g
            p1 = iref * tau + d * tau_c * om_g
            p2 = (iref * iref * tau + 2.0 * iref * d * tau_c * om_g
                  + d * d * 0.5 * tau_c * om_g * (1.0 + g))
            q1 += p1
            q2 += p2
            # v i = (e + R i + L (iref - i) / tau_c) i
            w += e * p1 + R * p2 + lt * (iref * p1 - p2)
            i = iref + d * g
        else:
            i_inf = (vb - e) * inv_r
            d = i - i_inf
            tau = left
            if inv_slope != 0.0 and d != 0.0:
                i_star = (vb - e - lt * iref) * inv_slope
                ratio = (i_star - i_inf) / d
                if ratio < 1.0 and ratio > (a_h if left == h else math.exp(-left / tau_e)):
                    tau = min(-tau_e * math.log(ratio), left)
                    switch = True
            if tau == h:
                a = a_h
                oma = oma_h
            else:
                oma = -math.expm1(-tau / tau_e)
                a = 1.0 - oma
            p1 = i_inf * tau + d * tau_e * oma
            p2 = (i_inf * i_inf * tau + 2.0 * i_inf * d * tau_e * oma
                  + d * d * 0.5 * tau_e * oma * (1.0 + a))
            q1 += p1
            q2 += p2
            w += vb * p1
            i = i_inf + d * a
        left -= tau
        if not switch or left <= 0.0:
            break
        sat = not sat
    return i, q1, q2, w, v_start


def run_py(p, tab_a, tab_b, s, si, pulse_t, pulse_d, k0, n_steps, m_dec, dt, out,
           is_drive, chopper):
    """Integrate ``n_steps`` steps of ``dt`` from step ``k0`` (time ``k0 dt``).

    ``s`` (float) and ``si`` (int) hold the state and are updated in place; row ``j`` of
    ``out`` receives the instantaneous state at step ``k0 + j m_dec`` (before it is
    taken). ``pulse_t``/``pulse_d`` are the STEP pulses (times [s], directions +/-1)
    in ``[k0 dt, (k0 + n_steps) dt)``, sorted. ``k0`` must be a multiple of ``m_dec``.
    Returns the number of pulses applied.
    """
    # ------------------------------------------------------------ parameters
    R = p[P_R]
    L = p[P_L]
    km = p[P_KM]
    nr = p[P_NR]
    th_off = p[P_THOFF]
    i_set = p[P_ISET]
    vsup = p[P_V]
    jm = p[P_JM]
    tdet = p[P_TDET]
    ss_frac = p[P_SSFRAC]
    ss_delay = p[P_SSDELAY]
    enabled = p[P_ENABLED]
    tau_c = p[P_TAUC]
    t_pwm = p[P_TPWM]
    ff = p[P_FF]
    t_off = p[P_TOFF]
    fixed_off = p[P_FIXEDOFF] > 0.5
    step_ang = p[P_STEPANG]
    ustep_ang = p[P_USTEPANG]
    js = p[P_JS]
    kc = p[P_KC]
    gjp = p[P_GJP]
    ea_ax = p[P_EA]
    fixfix = p[P_FIXFIX] > 0.5
    lscrew = p[P_LSCREW]
    xmin = p[P_XMIN]
    zt = p[P_ZT]
    za = p[P_ZA]
    gam = p[P_GAMMA]
    mc = p[P_MC]
    x0 = p[P_X0]
    wl = p[P_WL]
    zl = p[P_ZL]
    ecc = p[P_ECC]
    mq = p[P_MQ]
    supfrac = p[P_SUPFRAC]
    wb = p[P_WB]
    zb = p[P_ZB]
    mb = p[P_MB]
    react = p[P_REACT]
    # no decay droop when the bridge is off (disabled: no chopping)
    gdec_on = p[P_GDEC] * enabled
    # driver non-idealities: phase A offset, gain mismatch between the phases
    ioff = p[P_IOFF]
    ga = 1.0 + 0.5 * p[P_IMB]
    gb = 1.0 - 0.5 * p[P_IMB]
    td1 = p[P_TD1]
    # whirl reaction at the support over the frame's effective mass (0: grounded frame)
    kw_acc = supfrac * mq * wl * wl * p[P_INVMW] if is_drive else 0.0

    tau_e = L / R
    a_full = math.exp(-dt / tau_e)
    oma_full = -math.expm1(-dt / tau_e)
    g_full = math.exp(-dt / tau_c)
    j_red = jm * js / (jm + js) if is_drive else 0.0
    mpl = p[P_MPL]
    h_min = 1e-12 * dt
    ntab = tab_a.shape[0]
    inv_r = 1.0 / R
    inv_mb = 1.0 / mb
    wb2 = wb * wb
    wl2 = wl * wl
    zbwb2 = 2.0 * zb * wb
    zlwl2 = 2.0 * zl * wl
    knut = p[P_KNUT]
    kbear = p[P_KB]
    inv_jm = 1.0 / jm
    nut_loss = 1.0 / p[P_ETA] - 1.0
    eps2 = p[P_EPS] * p[P_EPS]
    ev2 = (gam * p[P_EPS]) ** 2
    lt = L / tau_c
    # the averaged loop's demand slope R - L/tau_c (0 only if tau_c = L/R exactly)
    slope = R - lt
    inv_slope = 1.0 / slope if slope != 0.0 else 0.0
    whirl = is_drive and ecc > 0.0
    fc = _force_constants(p)

    # ------------------------------------------------------------ state
    th = s[S_TH]
    om = s[S_OM]
    ths = s[S_THS]
    oms = s[S_OMS]
    xc = s[S_XC]
    vc = s[S_VC]
    q = s[S_Q]
    qd = s[S_QD]
    yb = s[S_YB]
    ybd = s[S_YBD]
    e_el = s[S_EEL]
    e_cu = s[S_ECU]
    e_fr = s[S_EFR]
    t_last = s[S_TLAST]
    stall = s[S_STALL]
    idx = si[I_IDX]
    period = si[I_PERIOD]
    cur = np.empty(2)
    cur[0] = s[S_IA]
    cur[1] = s[S_IB]
    volt = np.empty(2)
    volt[0] = s[S_VA]
    volt[1] = s[S_VB]
    toff_start = np.empty(2)
    toff_start[0] = s[S_TOFFA]
    toff_start[1] = s[S_TOFFB]
    mode = np.empty(2, dtype=np.int64)
    mode[0] = si[I_MODEA]
    mode[1] = si[I_MODEB]
    emf = np.zeros(2)
    base = np.zeros(2)
    kk = idx % ntab
    ba = enabled * (i_set * ga * tab_a[kk] + ioff)
    bb = enabled * i_set * gb * tab_b[kk]
    ia = cur[0]
    ib = cur[1]
    va = volt[0]
    vb = volt[1]

    # position-dependent stiffness (refreshed at every output sample)
    xe = min(max(xc, xmin), lscrew - xmin)
    ksc = 1.0 / (1.0 / kc + xe / gjp)
    kax, me = _axial_chain(xe, lscrew, fixfix, ea_ax, knut, kbear, mpl)
    c_ss, c_sc, c_cc, m_red = _screw_carriage(js, mc, me, gam)
    csc = 2.0 * zt * math.sqrt(ksc * j_red)
    cax = 2.0 * za * math.sqrt(kax * m_red)
    x = nr * (th + th_off)
    s1 = math.sin(x)
    c1 = math.cos(x)
    sn_s = math.sin(ths)
    cs_s = math.cos(ths)
    if s[S_FSAL] > 0.5:
        am = s[S_AM]
        als = s[S_AS]
        ac = s[S_AC]
        qa = s[S_QA]
        ya = s[S_YA]
        tq = s[S_TQ]
        dm = s[S_DM]
        dc = s[S_DC]
        da = s[S_DA]
        ds = s[S_DS]
        dlin = s[S_DL]
    else:
        am, als, ac, tq, dm, dc, da, ds, dlin = _forces(
            fc, is_drive, s1, c1, th, om, ths, oms, xc, vc, ia, ib, ksc, kax, csc, cax,
            inv_jm, c_ss, c_sc, c_cc, nut_loss, eps2, ev2)
        qa = 0.0
        if whirl:
            qa = ecc * (oms * oms * cs_s + als * sn_s) - zlwl2 * qd - wl2 * q
        ya = (supfrac * mq * wl2 * q - react * tq) * inv_mb - zbwb2 * ybd - wb2 * yb

    ip = 0
    npulse = pulse_t.shape[0]
    t_in = 0.0
    cnt = 0

    for n in range(n_steps):
        k = k0 + n
        t = k * dt
        t_step_end = (k + 1) * dt
        if cnt == 0:
            # -------------------------------------------- instantaneous sample
            row = n // m_dec
            x = nr * (th + th_off)
            s1 = math.sin(x)
            c1 = math.cos(x)
            if is_drive:
                xe = min(max(xc, xmin), lscrew - xmin)
                ksc = 1.0 / (1.0 / kc + xe / gjp)
                kax, me = _axial_chain(xe, lscrew, fixfix, ea_ax, knut, kbear, mpl)
                c_ss, c_sc, c_cc, m_red = _screw_carriage(js, mc, me, gam)
                csc = 2.0 * zt * math.sqrt(ksc * j_red)
                cax = 2.0 * za * math.sqrt(kax * m_red)
                sn_s = math.sin(ths)
                cs_s = math.cos(ths)
            out[row, O_TH] = th
            out[row, O_OM] = om
            out[row, O_CMD] = idx * ustep_ang
            out[row, O_IA] = ia
            out[row, O_IB] = ib
            out[row, O_VA] = va
            out[row, O_VB] = vb
            out[row, O_TQ] = tq
            out[row, O_ACC] = ya + kw_acc * q
            out[row, O_EEL] = e_el
            out[row, O_ECU] = e_cu
            out[row, O_EFR] = e_fr
            out[row, O_IDX] = idx
            ekin = 0.5 * jm * om * om
            esto = 0.5 * L * (ia * ia + ib * ib)
            # detent potential -T_d cos(4x) / (4 N_r), cos(4x) = 1 - 2 sin(2x)^2
            s2 = 2.0 * s1 * c1
            esto += -tdet * (1.0 - 2.0 * s2 * s2) / (4.0 * nr)
            # once-per-tooth cogging potential -T_d1 cos(x) / N_r
            esto += -td1 * c1 / nr
            if is_drive:
                out[row, O_THS] = ths
                out[row, O_OMS] = oms
                out[row, O_XC] = xc
                out[row, O_VC] = vc
                out[row, O_Q] = q
                ekin += 0.5 * js * oms * oms + 0.5 * mc * vc * vc
                ddl = gam * oms - vc
                ekin += 0.5 * me * ddl * ddl
                tw = th - ths
                dl = gam * ths - (xc - x0)
                esto += 0.5 * ksc * tw * tw + 0.5 * kax * dl * dl
            out[row, O_EKIN] = ekin
            out[row, O_ESTO] = esto
        cnt += 1
        if cnt == m_dec:
            cnt = 0

        # exp(-h/tau) of what remains of this step (updated at each pulse split)
        a_rem = a_full
        g_rem = g_full
        while True:
            # ------------------------------------------------ next event in this step
            is_pulse = False
            t_next = t_step_end
            if ip < npulse:
                tp = pulse_t[ip]
                if tp < t_step_end:
                    is_pulse = True
                    t_next = tp if tp > t else t
            h = t_next - t
            if h > h_min:
                if not is_pulse:
                    if t == k * dt:
                        a = a_full
                        oma = oma_full
                        g = g_full
                    else:
                        # the rest of a split step: exp(-h/tau) = exp(-dt/tau) / exp(-h1/tau)
                        a = a_rem
                        oma = 1.0 - a_rem
                        g = g_rem
                else:
                    # one transcendental per time constant: exp(x) = 1 + expm1(x)
                    oma = -math.expm1(-h / tau_e)
                    a = 1.0 - oma
                    g = math.exp(-h / tau_c)
                    a_rem /= a
                    g_rem /= g
                hh = 0.5 * h
                # ---------------------------------------- half kick, drift
                omh = om + hh * am
                th1 = th + h * omh
                dx = nr * h * omh
                if abs(dx) < 0.25:
                    # rotate (sin, cos) of the electrical angle by dx: Taylor to dx^12,
                    # error < dx^13/13! < 3e-18; exact sin/cos again at every output sample
                    cd, sd = _rotation(dx)
                    s1n = s1 * cd + c1 * sd
                    c1n = c1 * cd - s1 * sd
                else:
                    x = nr * (th1 + th_off)
                    s1n = math.sin(x)
                    c1n = math.cos(x)
                if is_drive:
                    omsh = oms + hh * als
                    vch = vc + hh * ac
                    dth = h * omsh
                    ths1 = ths + dth
                    xc1 = xc + h * vch
                    if whirl:
                        # rotate (sin, cos) of the screw angle; exact trig on big steps
                        if abs(dth) < 0.02:
                            cd, sd = _rotation_small(dth)
                            sn_new = sn_s * cd + cs_s * sd
                            cs_s = cs_s * cd - sn_s * sd
                            sn_s = sn_new
                        elif abs(dth) < 0.25:
                            cd, sd = _rotation(dth)
                            sn_new = sn_s * cd + cs_s * sd
                            cs_s = cs_s * cd - sn_s * sd
                            sn_s = sn_new
                        else:
                            sn_s = math.sin(ths1)
                            cs_s = math.cos(ths1)
                # ---------------------------------------- set-points, back EMF (midpoint)
                red = ss_frac if (t - t_last) > ss_delay else 1.0
                ea = -km * omh * 0.5 * (s1 + s1n)
                eb = km * omh * 0.5 * (c1 + c1n)
                if chopper == CH_SWITCHING and not fixed_off:
                    per = int(math.floor(t / t_pwm))
                    if per != period:
                        period = per
                        mode[0] = 0
                        mode[1] = 0
                    t_in = t - per * t_pwm
                # ---------------------------------------- phase circuits (exact)
                if chopper == CH_AVERAGED:
                    # the regulated mean current droops by e * g_dec: the back EMF acts
                    # on the winding during the chopper's decay (electrical damping)
                    ia, q1, q2a, w, va = _averaged_phase(
                        ia, ba * red - gdec_on * ea, ea, h, R, tau_e, tau_c, lt, inv_r,
                        inv_slope, vsup, a, oma, g)
                    ib, q1, q2b, w2, vb = _averaged_phase(
                        ib, bb * red - gdec_on * eb, eb, h, R, tau_e, tau_c, lt, inv_r,
                        inv_slope, vsup, a, oma, g)
                    e_el += w + w2
                    e_cu += R * (q2a + q2b)
                else:
                    cur[0] = ia
                    cur[1] = ib
                    emf[0] = ea
                    emf[1] = eb
                    base[0] = ba
                    base[1] = bb
                for ph in range(2 if chopper != CH_AVERAGED else 0):
                    iref = base[ph] * red
                    i0 = cur[ph]
                    e = emf[ph]
                    if chopper == CH_IDEAL:
                        v = R * iref + e
                        volt[ph] = v
                        cur[ph] = iref
                        e_el += v * iref * h
                        e_cu += R * iref * iref * h
                        continue
                    clamp_zero = False
                    if enabled < 0.5:
                        # disabled: the bridge is off (high impedance), it never shorts
                        # the winding. A current left decays through the body diodes
                        # against the supply (fast decay) and stops at zero; with no
                        # current the terminals float at the back EMF, unless it exceeds
                        # the supply, where the diodes conduct (regeneration).
                        if i0 > 0.0:
                            v = -vsup
                        elif i0 < 0.0:
                            v = vsup
                        elif abs(e) > vsup:
                            v = vsup if e > 0.0 else -vsup
                        else:
                            volt[ph] = e
                            continue
                        clamp_zero = True
                    elif chopper == CH_NONE:
                        v = R * iref
                    else:
                        dirn = 0.0
                        if iref > 0.0:
                            dirn = 1.0
                        elif iref < 0.0:
                            dirn = -1.0
                        if fixed_off and mode[ph] == 1 and (t - toff_start[ph]) >= t_off:
                            mode[ph] = 0
                        if mode[ph] == 0:
                            if dirn == 0.0 or dirn * i0 >= abs(iref):
                                mode[ph] = 1
                                toff_start[ph] = t
                        if mode[ph] == 0:
                            v = vsup * dirn
                        else:
                            if fixed_off:
                                fast = (t - toff_start[ph]) < ff * t_off
                            else:
                                fast = t_in >= (1.0 - ff) * t_pwm
                            if fast:
                                if i0 == 0.0:
                                    # bridge off, no current: the terminals float at e
                                    volt[ph] = e
                                    continue
                                v = -vsup if i0 > 0.0 else vsup
                                clamp_zero = True
                            else:
                                v = 0.0
                    volt[ph] = v
                    i_inf = (v - e) * inv_r
                    d0 = i0 - i_inf
                    if clamp_zero and (i_inf * i0 < 0.0) and (d0 * a + i_inf) * i0 < 0.0:
                        # fast decay through the diodes stops at zero current
                        a0 = -i_inf / d0
                        t0 = -tau_e * math.log(a0)
                        one = 1.0 - a0
                        q1 = i_inf * t0 + d0 * tau_e * one
                        q2 = (i_inf * i_inf * t0 + 2.0 * i_inf * d0 * tau_e * one
                              + d0 * d0 * 0.5 * tau_e * (1.0 - a0 * a0))
                        i1 = 0.0
                    else:
                        q1 = i_inf * h + d0 * tau_e * oma
                        q2 = (i_inf * i_inf * h + 2.0 * i_inf * d0 * tau_e * oma
                              + d0 * d0 * 0.5 * tau_e * oma * (1.0 + a))
                        i1 = i_inf + d0 * a
                    cur[ph] = i1
                    e_el += v * q1
                    e_cu += R * q2
                if chopper != CH_AVERAGED:
                    ia = cur[0]
                    ib = cur[1]
                    va = volt[0]
                    vb = volt[1]
                # ---------------------------------------- forces at the end, kick
                if is_drive:
                    am1, als1, ac1, tq1, dm1, dc1, da1, ds1, dl1 = _forces(
                        fc, True, s1n, c1n, th1, omh + hh * am, ths1, omsh + hh * als, xc1,
                        vch + hh * ac, ia, ib, ksc, kax, csc, cax, inv_jm, c_ss,
                        c_sc, c_cc, nut_loss, eps2, ev2)
                    om1 = omh + hh * am1
                    oms1 = omsh + hh * als1
                    vc1 = vch + hh * ac1
                    omb = 0.5 * (om + om1)
                    osb = 0.5 * (oms + oms1)
                    vcb = 0.5 * (vc + vc1)
                    e_fr += hh * ((dm + dm1) * omb + (dc + dc1) * (omb - osb)
                                  + (da + da1) * (gam * osb - vcb) + (ds + ds1) * osb
                                  + (dlin + dl1) * vcb)
                    if whirl:
                        # lateral whirl (one-way coupled), velocity Verlet
                        qdh = qd + hh * qa
                        q += h * qdh
                        qa = (ecc * (oms1 * oms1 * cs_s + als1 * sn_s)
                              - zlwl2 * (qdh + hh * qa) - wl2 * q)
                        qd = qdh + hh * qa
                    oms = oms1
                    vc = vc1
                    ths = ths1
                    xc = xc1
                    als = als1
                    ac = ac1
                    dc = dc1
                    da = da1
                    ds = ds1
                    dlin = dl1
                else:
                    am1, als1, ac1, tq1, dm1, dc1, da1, ds1, dl1 = _forces(
                        fc, False, s1n, c1n, th1, omh + hh * am, 0.0, 0.0, 0.0, 0.0,
                        ia, ib, 0.0, 0.0, 0.0, 0.0, inv_jm, 0.0, 0.0, 0.0, nut_loss,
                        eps2, ev2)
                    om1 = omh + hh * am1
                    e_fr += hh * (dm + dm1) * 0.5 * (om + om1)
                om = om1
                th = th1
                am = am1
                dm = dm1
                tq = tq1
                s1 = s1n
                c1 = c1n
                # ---------------------------------------- bearing block (accelerometer)
                ybh = ybd + hh * ya
                yb += h * ybh
                ya = ((supfrac * mq * wl2 * q - react * tq) * inv_mb
                      - zbwb2 * (ybh + hh * ya) - wb2 * yb)
                ybd = ybh + hh * ya
            t = t_next
            if is_pulse:
                idx += pulse_d[ip]
                t_last = pulse_t[ip]
                ip += 1
                kk = idx % ntab
                ba = enabled * (i_set * ga * tab_a[kk] + ioff)
                bb = enabled * i_set * gb * tab_b[kk]
                continue
            break
        # ---------------------------------------------------- loss of synchronism
        # a pole slip: the rotor a whole electrical cycle (4 full steps, one tooth
        # pitch) from the commanded position. In step the lag stays below it: at most
        # 1 step between the command and the applied excitation just after a pulse, plus
        # under 2 steps (180 deg electrical) behind the excitation, where the torque
        # still pulls forward; a rotor that falls 4 steps behind has passed the unstable
        # equilibrium and gone to the next cycle (or keeps falling: a speed deficit
        # accumulates lag and crosses it).
        if stall != stall:  # NaN: not stalled yet
            if abs(idx * ustep_ang - th) >= SLIP_STEPS * step_ang:
                stall = t_step_end

    # ------------------------------------------------------------ write back
    s[S_TH] = th
    s[S_OM] = om
    s[S_IA] = ia
    s[S_IB] = ib
    s[S_THS] = ths
    s[S_OMS] = oms
    s[S_XC] = xc
    s[S_VC] = vc
    s[S_Q] = q
    s[S_QD] = qd
    s[S_YB] = yb
    s[S_YBD] = ybd
    s[S_EEL] = e_el
    s[S_ECU] = e_cu
    s[S_EFR] = e_fr
    s[S_TLAST] = t_last
    s[S_STALL] = stall
    s[S_VA] = va
    s[S_VB] = vb
    s[S_ACC] = ya + kw_acc * q
    s[S_TOFFA] = toff_start[0]
    s[S_TOFFB] = toff_start[1]
    s[S_AM] = am
    s[S_AS] = als
    s[S_AC] = ac
    s[S_QA] = qa
    s[S_YA] = ya
    s[S_TQ] = tq
    s[S_DM] = dm
    s[S_DC] = dc
    s[S_DA] = da
    s[S_DS] = ds
    s[S_DL] = dlin
    s[S_FSAL] = 1.0
    si[I_IDX] = idx
    si[I_MODEA] = mode[0]
    si[I_MODEB] = mode[1]
    si[I_PERIOD] = period
    return ip


#: Compiler options: no Python division-by-zero checks (``error_model="numpy"``) and the
#: fast-math flags that only reorder or contract arithmetic (no ``nnan``/``ninf``: the
#: kernel tests NaN). Results are deterministic on a machine; they differ from the
#: pure-Python loop in the last bits only.
_JIT = dict(cache=True, error_model="numpy",
            fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})

#: The compiled force evaluation and integrator (same source as the ``_py`` ones).
_forces = numba.njit(inline="always", **_JIT)(_forces_py)
_rotation = numba.njit(inline="always", **_JIT)(_rotation_py)
_force_constants = numba.njit(inline="always", **_JIT)(_force_constants_py)
_screw_carriage = numba.njit(inline="always", **_JIT)(_screw_carriage_py)
#: the shared axial-chain formula, compiled into the kernel. numba's on-disk cache checks
#: this file's timestamp, not mechanics/screw.py's: after editing that formula, delete
#: vibelab/drive/__pycache__/_kernel*.nb[ci] (or touch this file) so ``run`` recompiles.
_axial_chain = numba.njit(inline="always", **_JIT)(axial_chain)
_rotation_small = numba.njit(inline="always", **_JIT)(_rotation_small_py)
_averaged_phase = numba.njit(inline="always", **_JIT)(_averaged_phase_py)
#: ``nogil``: the batch (:func:`vibelab.drive.simulate_batch`) runs it on several threads.
run = numba.njit(nogil=True, **_JIT)(run_py)

#: The same integrator as plain CPython (the benchmark's baseline): ``run_py``'s code
#: with the pure-Python force function bound in its globals.
run_python = types.FunctionType(run_py.__code__, {**globals(), "_forces": _forces_py,
                                                     "_averaged_phase": _averaged_phase_py,
                                                     "_rotation": _rotation_py,
                                                     "_force_constants": _force_constants_py,
                                                     "_screw_carriage": _screw_carriage_py,
                                                     "_axial_chain": axial_chain,
                                                     "_rotation_small": _rotation_small_py},
                                "run_python")

