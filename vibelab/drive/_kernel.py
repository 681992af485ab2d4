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
  EMF held: they are integrated **exactly** (exponential integrator), so the
  electrical time constant ``L/R`` and the averaged chopper's fast loop ``tau_c`` set
  no stability limit, and copper loss, magnetic energy and ``int v i dt`` are exact
  within the step;
* the mechanics use **semi-implicit (symplectic) Euler**: velocities first, then
  positions with the new velocities. It is stable for the undamped oscillators while
  ``w dt < 2``, has no amplitude drift on them (unlike explicit Euler, which pumps
  energy in, or RK2, which damps), keeps their frequency to ``(w dt)^2 / 24``, and
  costs one force evaluation per step (RK4 costs four);
* step pulses are applied **exactly at their times** by splitting the step there;
  PWM switching (``switching`` chopper) is resolved on the step grid, so its
  comparator fires at most one step late.

The axial (nut / carriage) and torsional (coupling / screw) dynamics are kept as
dynamics, not treated quasi-statically: at the thesis rig's stiffnesses their modes
sit at about 0.6-1 kHz, which the default 20 us step resolves with ``w dt < 0.13``.
"""

from __future__ import annotations

import math

import numba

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
N_P = 51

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
N_S = 22

# ---- int state indices
I_IDX = 0
I_MODEA = 1
I_MODEB = 2
I_PERIOD = 3
N_I = 4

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
N_O = 19


def run_py(p, tab_a, tab_b, s, si, pulse_t, pulse_d, k0, n_steps, m_dec, dt, out,
           is_drive, chopper):
    """Integrate ``n_steps`` steps of ``dt`` from step ``k0`` (time ``k0 dt``).

    ``s`` (float) and ``si`` (int) hold the state and are updated in place; row ``j`` of
    ``out`` receives the instantaneous state at step ``k0 + j m_dec`` (before it is
    taken). ``pulse_t``/``pulse_d`` are the STEP pulses (times [s], directions +/-1)
    in ``[k0 dt, (k0 + n_steps) dt)``, sorted.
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
    bm = p[P_BM]
    tcm = p[P_TCM]
    tdet = p[P_TDET]
    tload = p[P_TLOAD]
    eps = p[P_EPS]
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
    knut = p[P_KNUT]
    kbear = p[P_KB]
    fixfix = p[P_FIXFIX] > 0.5
    lscrew = p[P_LSCREW]
    xmin = p[P_XMIN]
    zt = p[P_ZT]
    za = p[P_ZA]
    cbb = p[P_CBB]
    tcb = p[P_TCB]
    eta = p[P_ETA]
    gam = p[P_GAMMA]
    mc = p[P_MC]
    clb = p[P_CLB]
    fcl = p[P_FCL]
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

    tau_e = L / R
    a_full = math.exp(-dt / tau_e)
    oma_full = -math.expm1(-dt / tau_e)
    g_full = math.exp(-dt / tau_c)
    nut_loss = 1.0 / eta - 1.0
    eps_v = gam * eps
    j_red = jm * js / (jm + js) if is_drive else 0.0
    m_red = mc * (js / (gam * gam)) / (mc + js / (gam * gam)) if is_drive else 0.0
    h_min = 1e-12 * dt
    ntab = tab_a.shape[0]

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
    acc_out = s[S_ACC]
    idx = si[I_IDX]
    period = si[I_PERIOD]
    cur = [s[S_IA], s[S_IB]]
    volt = [s[S_VA], s[S_VB]]
    toff_start = [s[S_TOFFA], s[S_TOFFB]]
    mode = [si[I_MODEA], si[I_MODEB]]
    emf = [0.0, 0.0]
    ibar = [0.0, 0.0]
    base = [0.0, 0.0]
    kk = idx % ntab
    base[0] = i_set * enabled * tab_a[kk]
    base[1] = i_set * enabled * tab_b[kk]

    ip = 0
    npulse = pulse_t.shape[0]
    t_in = 0.0
    fb = 0.0

    for n in range(n_steps):
        k = k0 + n
        t = k * dt
        t_step_end = (k + 1) * dt
        if n % m_dec == 0:
            # -------------------------------------------- instantaneous sample
            row = n // m_dec
            x = nr * (th + th_off)
            s1 = math.sin(x)
            c1 = math.cos(x)
            s2 = 2.0 * s1 * c1
            c2 = c1 * c1 - s1 * s1
            tq = km * (-cur[0] * s1 + cur[1] * c1) - tdet * 2.0 * s2 * c2
            out[row, O_TH] = th
            out[row, O_OM] = om
            out[row, O_CMD] = idx * ustep_ang
            out[row, O_IA] = cur[0]
            out[row, O_IB] = cur[1]
            out[row, O_VA] = volt[0]
            out[row, O_VB] = volt[1]
            out[row, O_TQ] = tq
            out[row, O_ACC] = acc_out
            out[row, O_EEL] = e_el
            out[row, O_ECU] = e_cu
            out[row, O_EFR] = e_fr
            out[row, O_IDX] = idx
            ekin = 0.5 * jm * om * om
            esto = 0.5 * L * (cur[0] * cur[0] + cur[1] * cur[1])
            # detent potential -T_d cos(4x) / (4 N_r), cos(4x) = 1 - 2 sin(2x)^2
            esto += -tdet * (1.0 - 2.0 * s2 * s2) / (4.0 * nr)
            if is_drive:
                out[row, O_THS] = ths
                out[row, O_OMS] = oms
                out[row, O_XC] = xc
                out[row, O_VC] = vc
                ekin += 0.5 * js * oms * oms + 0.5 * mc * vc * vc
                xe = min(max(xc, xmin), lscrew - xmin)
                ksc = 1.0 / (1.0 / kc + xe / gjp)
                if fixfix:
                    ksa = ea_ax * lscrew / (xe * (lscrew - xe))
                else:
                    ksa = ea_ax / xe
                kax = 1.0 / (1.0 / ksa + 1.0 / knut + 1.0 / kbear)
                tw = th - ths
                dl = gam * ths - (xc - x0)
                esto += 0.5 * ksc * tw * tw + 0.5 * kax * dl * dl
            out[row, O_EKIN] = ekin
            out[row, O_ESTO] = esto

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
                whole = (t == k * dt) and (not is_pulse)
                if whole:
                    a = a_full
                    oma = oma_full
                    g = g_full
                else:
                    a = math.exp(-h / tau_e)
                    oma = -math.expm1(-h / tau_e)
                    g = math.exp(-h / tau_c)
                # ---------------------------------------- set-points
                red = ss_frac if (t - t_last) > ss_delay else 1.0
                # ---------------------------------------- electrical angle, back EMF
                x = nr * (th + th_off)
                s1 = math.sin(x)
                c1 = math.cos(x)
                emf[0] = -km * om * s1
                emf[1] = km * om * c1
                if chopper == CH_SWITCHING:
                    if fixed_off:
                        t_in = 0.0
                    else:
                        per = int(math.floor(t / t_pwm))
                        if per != period:
                            period = per
                            mode[0] = 0
                            mode[1] = 0
                        t_in = t - per * t_pwm
                # ---------------------------------------- phase circuits (exact)
                for ph in range(2):
                    iref = base[ph] * red
                    i0 = cur[ph]
                    e = emf[ph]
                    if chopper == CH_IDEAL:
                        v = R * iref + e
                        volt[ph] = v
                        cur[ph] = iref
                        ibar[ph] = iref
                        e_el += v * iref * h
                        e_cu += R * iref * iref * h
                        continue
                    clamp_zero = False
                    open_circuit = False
                    if chopper == CH_AVERAGED:
                        i_tgt = iref + (i0 - iref) * g
                        v = e + R * (i_tgt - i0 * a) / oma
                        if v > vsup:
                            v = vsup
                        elif v < -vsup:
                            v = -vsup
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
                                    open_circuit = True
                                    v = e
                                else:
                                    v = -vsup if i0 > 0.0 else vsup
                                    clamp_zero = True
                            else:
                                v = 0.0
                    volt[ph] = v
                    if open_circuit:
                        ibar[ph] = 0.0
                        continue
                    i_inf = (v - e) / R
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
                    ibar[ph] = q1 / h
                    e_el += v * q1
                    e_cu += R * q2
                # ---------------------------------------- torques
                s2 = 2.0 * s1 * c1
                c2 = c1 * c1 - s1 * s1
                te = km * (-ibar[0] * s1 + ibar[1] * c1)
                td = -tdet * 2.0 * s2 * c2
                tf = bm * om + tcm * om / math.sqrt(om * om + eps * eps)
                if is_drive:
                    xe = min(max(xc, xmin), lscrew - xmin)
                    ksc = 1.0 / (1.0 / kc + xe / gjp)
                    if fixfix:
                        ksa = ea_ax * lscrew / (xe * (lscrew - xe))
                    else:
                        ksa = ea_ax / xe
                    kax = 1.0 / (1.0 / ksa + 1.0 / knut + 1.0 / kbear)
                    csc = 2.0 * zt * math.sqrt(ksc * j_red)
                    cax = 2.0 * za * math.sqrt(kax * m_red)
                    tw = th - ths
                    dtw = om - oms
                    tk = ksc * tw + csc * dtw
                    dl = gam * ths - (xc - x0)
                    ddl = gam * oms - vc
                    fax = kax * dl + cax * ddl
                    sgs = oms / math.sqrt(oms * oms + eps * eps)
                    tnut = nut_loss * abs(gam * fax) * sgs
                    tb = cbb * oms + tcb * sgs
                    fl = clb * vc + fcl * vc / math.sqrt(vc * vc + eps_v * eps_v)
                    am = (te + td - tf - tload - tk) / jm
                    als = (tk - gam * fax - tnut - tb) / js
                    ac = (fax - fl) / mc
                    om1 = om + h * am
                    oms1 = oms + h * als
                    vc1 = vc + h * ac
                    omb = 0.5 * (om + om1)
                    osb = 0.5 * (oms + oms1)
                    vcb = 0.5 * (vc + vc1)
                    e_fr += h * ((tf + tload) * omb + csc * dtw * (omb - osb)
                                 + cax * ddl * (gam * osb - vcb) + (tnut + tb) * osb + fl * vcb)
                    # lateral whirl of the screw (one-way coupled)
                    fw = ecc * (oms * oms * math.cos(ths) + als * math.sin(ths))
                    qa = fw - 2.0 * zl * wl * qd - wl * wl * q
                    qd += h * qa
                    q += h * qd
                    fb = supfrac * mq * wl * wl * q - react * (te + td)
                    om = om1
                    oms = oms1
                    vc = vc1
                    th += h * om
                    ths += h * oms
                    xc += h * vc
                else:
                    am = (te + td - tf - tload) / jm
                    om1 = om + h * am
                    omb = 0.5 * (om + om1)
                    e_fr += h * (tf + tload) * omb
                    om = om1
                    th += h * om
                    fb = -react * (te + td)
                # ---------------------------------------- bearing block (accelerometer)
                acc_out = fb / mb - 2.0 * zb * wb * ybd - wb * wb * yb
                ybd += h * acc_out
                yb += h * ybd
            t = t_next
            if is_pulse:
                idx += pulse_d[ip]
                t_last = pulse_t[ip]
                ip += 1
                kk = idx % ntab
                base[0] = i_set * enabled * tab_a[kk]
                base[1] = i_set * enabled * tab_b[kk]
                continue
            break
        # ---------------------------------------------------- loss of synchronism
        if stall != stall:  # NaN: not stalled yet
            if abs(idx * ustep_ang - th) > 2.0 * step_ang:
                stall = t_step_end

    # ------------------------------------------------------------ write back
    s[S_TH] = th
    s[S_OM] = om
    s[S_IA] = cur[0]
    s[S_IB] = cur[1]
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
    s[S_VA] = volt[0]
    s[S_VB] = volt[1]
    s[S_ACC] = acc_out
    s[S_TOFFA] = toff_start[0]
    s[S_TOFFB] = toff_start[1]
    si[I_IDX] = idx
    si[I_MODEA] = mode[0]
    si[I_MODEB] = mode[1]
    si[I_PERIOD] = period
    return ip


#: The compiled integrator (same source as :func:`run_py`), cached on disk.
run = numba.njit(cache=True, fastmath=False)(run_py)
