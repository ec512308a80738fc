"""Point integrators of the hypoplastic rate equations and their consistent tangent (Numba).

One increment takes the state (S, e), a generalized strain increment D (constant rate over
the increment, see `hypoplastic`) and the macro-spin increment dW = W12*dt, and returns the
state at the end of the increment:

1. sigma and mu are rotated by dW (Hughes-Winget), half before and half after the
   integration of the rates: exactly objective for rigid rotations and second order in
   the spin (Eq. 2.37-2.38; a single rotation before the integration is first order);
2. the void ratio follows Eq. 2.70 exactly, e(tau) = (1 + e0) exp(tau * d_kk) - 1;
3. the objective rates (Eq. 2.34-2.35) are integrated over tau in [0, 1] by
   * ``rk23``: embedded Bogacki-Shampine 3(2) with relative error control and dyadic
     step adaptation (sub-steps halve or double only), or
   * ``theta``: the thesis generalized theta method with fixed-point iteration and
     sub-stepping by halving (Eq. 2.72-2.74, Fig. 2.5); after a converged sub-step the
     next one may double again.

Consistent tangent: forward-mode differentiation of the discrete update itself. The
exact partial derivatives of the rate (`hypoplastic.objective_rate`) are chained through
every stage (rk23) or fixed-point iteration (theta) that produced the accepted result,
with the sub-step sizes and iteration counts held at their values (they are piecewise
constant in the input), so the tangent is the derivative of the algorithm actually used.
Eight directions are carried: the seven components of D and the spin dW. At a zero
increment the update is not differentiable (the |D| term); there the tangent is the
linear part L of the rate (central differences of the rate cancel the |D| term exactly).

Tension cut-off (``HypoplasticParameters.p_cut`` > 0, rk23 only): when a sub-step would end
below the mean pressure p_cut, or a stage reaches tension at the smallest sub-step, the
state is put at the apex sigma = -p_cut 1, mu = 0 and the tangent rows are zeroed (the
apex does not depend on the increment). If the rate at the apex still opens the point
(tr of the stress rate >= 0), it stays there for the rest of the increment; otherwise the
integration continues from the apex. A stress-free point looser than e_i (Eq. 2.41 at
p_cut) has no grain contact: it stays at the apex until compaction brings e back to e_i,
and the law resumes from there (the tangent ignores the dependence of that re-contact
time on the increment). A state denser than e_d(p) is evaluated with f_d = 0; the update
flags the points where that happened, near the apex (mean pressure up to
`hypoplastic.DENSE_CUTOFF_FACTOR` p_cut) or beyond it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .hypoplastic import (BOUND_SLACK, E_ABOVE_EI, JAC_COLS, JAC_D, JAC_E, NOT_FINITE, OK,
                          SUBSTEP_CAP, SUBSTEP_FAILURE, TENSION, W_BELOW_ED, admissibility,
                          objective_rate, point_kernel, rotate_state)
from .parameters import (I_ATOL, I_EPS_TIME, I_EPS_TOL, I_MAX_SUB, I_NITER, I_POLAR,
                         I_SCHEME, I_THETA, I_TOL, P_D50, P_EI0, P_HS, P_N, P_PCUT)

NS = 7           # stress components in S
ND = 7           # components of the increment D
NDIR = 8         # tangent directions: D (7) and dW
SPIN_FD = 1.0e-6  # central-difference step of the (smooth) rotation in dW, rad
#: a point's sub-step schedule (`_rk23`): [m, D_ref (7), h_1, ..., h_m], the increment D
#: it was adapted to and its m sub-step sizes; schedules of more than
#: SCHEDULE_LEN - SCHEDULE_H0 sub-steps are not kept (the point stays adaptive)
SCHEDULE_LEN = 40
SCHEDULE_H0 = 8
#: a schedule is followed only for an increment within SCHEDULE_REACH of its D_ref
#: (relative, in the norm of the error control, curvatures times d50): near the
#: converged increment, where Newton's iterates move little, the update is then smooth;
#: far from it (large Newton corrections) the point adapts afresh, so that a schedule
#: made fine by a wild iterate does not stay (the sub-steps would only ratchet up)
SCHEDULE_REACH = 0.05
#: a sub-step of a followed schedule is accepted up to SCHEDULE_SLACK times the tolerance;
#: beyond it the point re-adapts
SCHEDULE_SLACK = 2.0
SCHEDULE_MISS = -1   # `_rk23` in follow mode: the schedule does not meet the tolerance

_RK_A2, _RK_A3 = 0.5, 0.75
_RK_B1, _RK_B2, _RK_B3 = 2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0
_RK_E1, _RK_E2, _RK_E3, _RK_E4 = -5.0 / 72.0, 1.0 / 12.0, 1.0 / 9.0, -1.0 / 8.0


@numba.njit(cache=True, inline="always")
def _scaled_norm(v, d50):
    """Euclidean norm with the couple stresses divided by d50 (all in Pa)."""
    acc = 0.0
    for k in range(5):
        acc += v[k] * v[k]
    acc += (v[5] * v[5] + v[6] * v[6]) / (d50 * d50)
    return math.sqrt(acc)


@numba.njit(cache=True, inline="always")
def _void_ratio(e0, ev, tau):
    """Eq. 2.70 at the fraction tau of the increment with volumetric increment ev."""
    return (1.0 + e0) * math.exp(tau * ev) - 1.0


@point_kernel
def _chain(J, Y, de_dD, hD, out, rows, spin_only):
    """out = J_S Y + J_e de + J_D dD for the 8 directions (dD = hD * [I | 0]).

    ``de_dD`` is d e(tau)/d D_j, the same for j = 0, 1, 2 and zero otherwise. Only the
    first ``rows`` rows and columns of J_S and Y enter (5 for the non-polar law, whose
    couple-stress rows and columns of J are zero); the other rows of out are zero. With
    ``spin_only`` the D columns of Y are zero (the start of an increment) and only its
    dW column is multiplied.
    """
    for k in range(rows):
        for m in range(NDIR):
            out[k, m] = 0.0
        if spin_only:
            acc = 0.0
            for l in range(rows):
                acc += J[k, l] * Y[l, ND]
            out[k, ND] = acc
        else:
            for l in range(rows):
                jl = J[k, l]
                for m in range(NDIR):
                    out[k, m] += jl * Y[l, m]
        for m in range(3):
            out[k, m] += J[k, JAC_E] * de_dD
        for m in range(ND):
            out[k, m] += hD * J[k, JAC_D + m]
    for k in range(rows, NS):
        for m in range(NDIR):
            out[k, m] = 0.0


@numba.njit(cache=True, inline="always")
def _dyadic_factor(err, tol):
    """Step-size factor 2^k nearest below the usual 0.9 (tol/err)^(1/3), k in [-6, 2].

    Dyadic sizes keep the sub-step schedule piecewise constant in the input (k is an
    integer-valued function of the error), so the frozen-schedule tangent is exact; a
    continuous factor would make the schedule depend smoothly on the increment and the
    tangent would miss that dependence. f > 0.9 (tol/err)^(1/3) is tested as
    f^3 err > 0.729 tol (no power function; f^3 is exact).
    """
    if err <= 0.0:
        return 4.0
    bound = 0.729 * tol
    f = 4.0
    while f * f * f * err > bound and f > 1.0 / 64.0:
        f *= 0.5
    return f


@numba.njit(cache=True, inline="always")
def _set_apex(y, pcut, Y, tangent):
    """Put the state at the tension cut-off apex sigma = -p_cut 1, mu = 0; zero dy/d(D, dW)."""
    for k in range(NS):
        y[k] = -pcut if k < 3 else 0.0
    if tangent:
        for k in range(NS):
            for m in range(NDIR):
                Y[k, m] = 0.0


@numba.njit(cache=True, inline="always")
def _stress_free(y, pcut):
    """True with the cut-off on and the mean pressure at or below p_cut (the apex)."""
    return pcut > 0.0 and -(y[0] + y[1] + y[2]) <= 3.0 * pcut * (1.0 + BOUND_SLACK)


@numba.njit(cache=True, inline="always")
def _apex_e_i(pcut, p):
    """e_i of Eq. 2.41 at the apex pressure p_cut."""
    return p[P_EI0] * math.exp(-((3.0 * pcut / p[P_HS]) ** p[P_N]))


@numba.njit(cache=True, inline="always")
def _opening(rate):
    """True if the stress rate does not increase the mean pressure (tr >= 0)."""
    return rate[0] + rate[1] + rate[2] >= 0.0


@point_kernel
def _rk23(y, e0, D, p, st, tangent, Y, ws, wj, wt, sched, follow):
    """Bogacki-Shampine 3(2) over tau in [0, 1] from y (overwritten with the end state).

    With ``tangent``, Y (7, 8) holds dy/d(D, dW) on entry and on exit. Returns
    (status, accepted sub-steps). With the tension cut-off p_cut > 0 a point reaching
    the apex is handled as described in the module docstring.

    The last stage of an accepted sub-step is the first stage of the next (FSAL). With the
    tangent, that stage is evaluated with its rate Jacobian whenever a sub-step would
    follow it, so the next sub-step does not evaluate the rate there again; where the
    increment ends there it needs none (and a rejected sub-step wastes it).

    ``sched`` (SCHEDULE_LEN,) is the sub-step schedule (see SCHEDULE_LEN). Adaptive
    (``follow`` False): the accepted sizes are written there (m = 0 if there were more
    than fit, or the apex was reached). ``follow``: the m sizes given are
    taken as they are, each accepted up to SCHEDULE_SLACK tol; the first one that is not
    (or the apex) returns SCHEDULE_MISS, and the caller starts again adaptively.
    """
    polar = st[I_POLAR] > 0.5
    pcut = p[P_PCUT]
    tol = st[I_TOL]
    atol = st[I_ATOL]
    hmin = st[I_EPS_TIME]
    max_sub = int(st[I_MAX_SUB])
    d50 = p[P_D50]
    ev = D[0] + D[1] + D[2]
    k1, k2, k3, k4, ytmp, kerr = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5]
    J1, J2, J3, J4 = wj[0], wj[1], wj[2], wj[3]
    dk1, dk2, dk3, dyt = wt[0], wt[1], wt[2], wt[3]
    rw = wt[4]
    rows = NS if polar else 5
    # the D columns of Y are zero at the start of an increment (and at the apex)
    fresh = True
    if tangent:
        for k in range(NS):
            for m in range(ND):
                if Y[k, m] != 0.0:
                    fresh = False
    stale = False       # J1 is not the Jacobian at (y, e1) yet
    e1 = e0             # void ratio of the first stage of the next sub-step
    tau = 0.0
    h = 1.0
    n = 0
    err = 0.0
    e2 = e3 = e0
    g = 1.0 + e0
    gt = 1.0            # exp(tau ev); Eq. 2.70 at the stages with one exp per attempt
    apex = _stress_free(y, pcut)
    if follow:
        if apex:
            return SCHEDULE_MISS, n
        h = sched[SCHEDULE_H0]
        accept_tol = SCHEDULE_SLACK * tol
    else:
        sched[0] = 0.0
        accept_tol = tol
    recorded = not apex
    if not apex:
        status = objective_rate(y, e0, D, p, polar, k1, J1, tangent, rw)
        if status != OK:
            return status, n
    while tau < 1.0 - 1.0e-14:
        if apex:
            if follow:
                return SCHEDULE_MISS, n
            recorded = False
            _set_apex(y, pcut, Y, tangent)
            e_tau = g * gt - 1.0
            ei_apex = _apex_e_i(pcut, p)
            if e_tau > ei_apex:
                # looser than e_i: the grains are out of contact until e = e_i
                if ev >= 0.0 or g * math.exp(ev) - 1.0 > ei_apex:
                    return OK, n
                gt = (1.0 + ei_apex) / g
                tau = math.log(gt) / ev
                e_tau = ei_apex
            status = objective_rate(y, e_tau, D, p, polar, k1, J1, tangent, rw)
            if status != OK:
                return status, n
            if _opening(k1):
                return OK, n       # pulled apart: stays at the apex to the end
            apex = False
            fresh = True
            stale = False
            h = max(h, 1.0 / 64.0)
        # Unreachable since the last stage of a sub-step is evaluated with its Jacobian
        # whenever another sub-step follows (``stale`` is set only on the last sub-step of
        # the increment). Kept on purpose: without this branch the same source compiled
        # to a stress-only update 1.13-1.29x slower (same bits; the tangent path within
        # noise) in six side-by-side runs of benchmarks/kernel_against_revision.py; the
        # cause, probably code layout, is not understood.
        if stale:
            objective_rate(y, e1, D, p, polar, k1, J1, True, rw)
            stale = False
        h = min(h, 1.0 - tau)
        more = tangent and tau + h < 1.0 - 1.0e-14    # a sub-step follows this one
        q = math.exp(0.25 * h * ev)        # stage fractions 1/2, 3/4, 1 = 2, 3, 4 quarters
        q2 = q * q
        q3 = q2 * q
        q4 = q2 * q2
        for k in range(NS):
            ytmp[k] = y[k] + _RK_A2 * h * k1[k]
        e2 = g * gt * q2 - 1.0
        status = objective_rate(ytmp, e2, D, p, polar, k2, J2, tangent, rw)
        if status == OK:
            for k in range(NS):
                ytmp[k] = y[k] + _RK_A3 * h * k2[k]
            e3 = g * gt * q3 - 1.0
            status = objective_rate(ytmp, e3, D, p, polar, k3, J3, tangent, rw)
        if status == OK:
            for k in range(NS):
                ytmp[k] = y[k] + h * (_RK_B1 * k1[k] + _RK_B2 * k2[k] + _RK_B3 * k3[k])
            e1 = g * gt * q4 - 1.0
            status = objective_rate(ytmp, e1, D, p, polar, k4, J4, more, rw)
        if status == OK:
            for k in range(NS):
                kerr[k] = h * (_RK_E1 * k1[k] + _RK_E2 * k2[k] + _RK_E3 * k3[k]
                               + _RK_E4 * k4[k])
            err = _scaled_norm(kerr, d50) / max(_scaled_norm(ytmp, d50), atol, 1.0e-300)
            if not math.isfinite(err):
                status = NOT_FINITE
        if follow and not (status == OK and err <= accept_tol):
            return SCHEDULE_MISS, n
        if status == OK and err <= accept_tol:
            if tangent:
                _chain(J1, Y, g * gt * tau, 1.0, dk1, rows, fresh)
                for k in range(rows):
                    for m in range(NDIR):
                        dyt[k, m] = Y[k, m] + _RK_A2 * h * dk1[k, m]
                _chain(J2, dyt, g * gt * q2 * (tau + _RK_A2 * h), 1.0, dk2, rows, False)
                for k in range(rows):
                    for m in range(NDIR):
                        dyt[k, m] = Y[k, m] + _RK_A3 * h * dk2[k, m]
                _chain(J3, dyt, g * gt * q3 * (tau + _RK_A3 * h), 1.0, dk3, rows, False)
                for k in range(rows):
                    for m in range(NDIR):
                        Y[k, m] += h * (_RK_B1 * dk1[k, m] + _RK_B2 * dk2[k, m]
                                        + _RK_B3 * dk3[k, m])
                fresh = False
                if more:
                    J1, J4 = J4, J1     # the Jacobian at the next sub-step's first stage
                else:
                    stale = True
            for k in range(NS):
                y[k] = ytmp[k]
                k1[k] = k4[k]
            if not follow and SCHEDULE_H0 + n < SCHEDULE_LEN:
                sched[SCHEDULE_H0 + n] = h
            tau += h
            gt *= q4
            n += 1
            if n > max_sub:
                return SUBSTEP_CAP, n
            apex = pcut > 0.0 and -(y[0] + y[1] + y[2]) < 3.0 * pcut
            if follow:
                if n == int(sched[0]):
                    break
                h = sched[SCHEDULE_H0 + n]
                if apex:
                    return SCHEDULE_MISS, n
                continue
            h *= _dyadic_factor(err, tol)
        else:
            h *= 0.25 if status != OK else _dyadic_factor(err, tol)
            if h < hmin:
                if pcut > 0.0 and status == TENSION:
                    apex = True    # the apex is reached within the smallest sub-step
                else:
                    return (status if status != OK else SUBSTEP_FAILURE), n
    if apex:
        _set_apex(y, pcut, Y, tangent)     # the last sub-step ended below p_cut
        recorded = False
    if not follow:
        sched[0] = float(n) if recorded and SCHEDULE_H0 + n <= SCHEDULE_LEN else 0.0
    return OK, n


@point_kernel
def _theta(y, e0, D, p, st, tangent, Y, ws, wj, wt):
    """Thesis theta method (Eq. 2.72-2.74) with halving; same contract as `_rk23`."""
    polar = st[I_POLAR] > 0.5
    theta = st[I_THETA]
    eps_tol = st[I_EPS_TOL]
    niter = int(st[I_NITER])
    hmin = st[I_EPS_TIME]
    max_sub = int(st[I_MAX_SUB])
    d50 = p[P_D50]
    ev = D[0] + D[1] + D[2]
    dS, dS_new, ytmp, Dh = ws[0], ws[1], ws[2], ws[3]
    J = wj[0]
    ddS, dyt = wt[0], wt[1]
    rw = wt[4]
    tau = 0.0
    h = 1.0
    n = 0
    while tau < 1.0 - 1.0e-14:
        h = min(h, 1.0 - tau)
        e_a, e_b = _void_ratio(e0, ev, tau), _void_ratio(e0, ev, tau + h)
        e_th = (1.0 - theta) * e_a + theta * e_b
        de_th = (1.0 + e0) * ((1.0 - theta) * math.exp(tau * ev) * tau
                              + theta * math.exp((tau + h) * ev) * (tau + h))
        for k in range(ND):
            Dh[k] = h * D[k]
        # explicit predictor (j = 0), then fixed-point iterations of Eq. 2.72
        status = objective_rate(y, e_th, Dh, p, polar, dS, J, tangent, rw)
        if status == OK and tangent:
            _chain(J, Y, de_th, h, ddS, NS, False)
        converged = False
        if status == OK:
            for _ in range(niter):
                for k in range(NS):
                    ytmp[k] = y[k] + theta * dS[k]
                status = objective_rate(ytmp, e_th, Dh, p, polar, dS_new, J, tangent, rw)
                if status != OK:
                    break
                for k in range(NS):
                    ytmp[k] = dS_new[k] - dS[k]
                ref = _scaled_norm(dS, d50)
                r = _scaled_norm(ytmp, d50) / ref if ref > 0.0 else 0.0
                if tangent:
                    for k in range(NS):
                        for m in range(NDIR):
                            dyt[k, m] = Y[k, m] + theta * ddS[k, m]
                    _chain(J, dyt, de_th, h, ddS, NS, False)
                for k in range(NS):
                    dS[k] = dS_new[k]
                if not math.isfinite(r):
                    status = NOT_FINITE
                    break
                if r <= eps_tol:
                    converged = True
                    break
        if converged:
            for k in range(NS):
                ytmp[k] = y[k] + dS[k]
            status = admissibility(ytmp, e_b, p)
        if converged and status == OK:
            for k in range(NS):
                y[k] = ytmp[k]
            if tangent:
                for k in range(NS):
                    for m in range(NDIR):
                        Y[k, m] += ddS[k, m]
            tau += h
            n += 1
            if n > max_sub:
                return SUBSTEP_CAP, n
            h = 2.0 * h
        else:
            h = 0.5 * h
            if h < hmin:
                return (status if status != OK else SUBSTEP_FAILURE), n
    return OK, n


@point_kernel
def _linear_part(Sr, e, p, polar, C, ws, wj, wt):
    """Tangent at a zero increment: L of the rate at the state Sr into the columns 0-6 of
    C (7, >= 7) (central differences of the rate are exact for its linear part)."""
    rp, rm, Dp = ws[1], ws[2], ws[3]
    d50 = p[P_D50]
    for j in range(ND):
        delta = 1.0e-6 if j < 5 else 1.0e-6 / d50
        for k in range(ND):
            Dp[k] = 0.0
        Dp[j] = delta
        objective_rate(Sr, e, Dp, p, polar, rp, wj[0], False, wt[4])
        Dp[j] = -delta
        objective_rate(Sr, e, Dp, p, polar, rm, wj[0], False, wt[4])
        for k in range(NS):
            C[k, j] = (rp[k] - rm[k]) / (2.0 * delta)


@numba.njit(cache=True, inline="always")
def _half_spin_derivative(S, dW, out, rp, rm):
    """d/d(dW) of the half rotation Q(dW/2) S (central differences; smooth)."""
    rotate_state(S, 0.5 * (dW + SPIN_FD), rp)
    rotate_state(S, 0.5 * (dW - SPIN_FD), rm)
    for k in range(NS):
        out[k] = (rp[k] - rm[k]) / (2.0 * SPIN_FD)


@numba.njit(cache=True, inline="always")
def _within_reach(D, sched, d50):
    """True if the increment D lies within SCHEDULE_REACH of the D_ref of ``sched``."""
    acc = ref = 0.0
    for k in range(ND):
        w = d50 if k >= 5 else 1.0
        dk = (D[k] - sched[1 + k]) * w
        rk = sched[1 + k] * w
        acc += dk * dk
        ref += rk * rk
    return acc <= SCHEDULE_REACH * SCHEDULE_REACH * ref


@numba.njit(cache=True, inline="always")
def _start(S, dW, want_tangent, Sb, Y, col, rp, rm):
    """Sb = S after the first half spin; Y = its derivative (zero in D, the half-spin
    derivative in dW)."""
    rotate_state(S, 0.5 * dW, Sb)
    if want_tangent:
        for k in range(NS):
            for m in range(NDIR):
                Y[k, m] = 0.0
        _half_spin_derivative(S, dW, col, rp, rm)
        for k in range(NS):
            Y[k, ND] = col[k]


@point_kernel
def update_point(S, e, D, dW, p, st, want_tangent, S_out, C_out, cw_out, ws, wj, wt,
                 sched, follow, index):
    """Update one material point; returns (status, e_end, n_substeps, below_e_d).

    S (7,), D (7,), dW: see module docstring. On success S_out holds the end state and, if
    ``want_tangent``, C_out (k, k) = dS_end/dD and cw_out (k,) = dS_end/d(dW) of the k
    components ``index`` of S and D (int64: all seven, or those of plane strain).
    The spin is applied symmetrically, half before and half after the integration of the
    rates (second order in the spin increment, exactly objective).
    ``below_e_d`` is 0, or the largest flag (`hypoplastic.BELOW_ED_NEAR_APEX`,
    `hypoplastic.BELOW_ED_FAR`) of a rate evaluated at a state denser than e_d(p) with
    f_d = 0 (tension cut-off on).
    ws (10, 7), wj (4, 7, 15), wt (6, 16, 8) are work arrays. ``sched`` is the point's
    rk23 sub-step schedule (`_rk23`): with ``follow``, a schedule in it (m > 0) and D
    within SCHEDULE_REACH of its D_ref it is followed; else (or if it misses the
    tolerance) the point is integrated adaptively and its schedule and D written there.
    """
    rw = wt[4]               # the rate work array of every objective_rate call below
    rw[W_BELOW_ED, 0] = 0.0
    zero = True
    status = OK
    for k in range(ND):
        if not math.isfinite(D[k]):
            status = NOT_FINITE
        if D[k] != 0.0:
            zero = False
    if not math.isfinite(dW):
        status = NOT_FINITE
    rk23 = int(st[I_SCHEME]) == 0
    loose = False            # stress-free and looser than e_i (tension cut-off only)
    if (zero or not rk23) and status == OK:
        # rk23 checks its first state (S, e) itself; theta starts at e_theta, not e
        status = admissibility(S, e, p)
        if status == E_ABOVE_EI and _stress_free(S, p[P_PCUT]):
            status = OK
            loose = True
    if status != OK:
        return status, e, 0, 0
    e_end = _void_ratio(e, D[0] + D[1] + D[2], 1.0)
    Sb = ws[8]               # state after the integration, before the second half spin
    Y = wt[5, :NS]          # dy/d(D, dW), carried through the scheme
    rp, rm, col = ws[6], ws[7], ws[9]
    _start(S, dW, want_tangent, Sb, Y, col, rp, rm)
    n = 0
    if zero or not rk23:
        sched[0] = 0.0
    if zero:
        if want_tangent:
            if loose:
                for k in range(NS):
                    for m in range(ND):
                        Y[k, m] = 0.0
            else:
                _linear_part(Sb, e, p, st[I_POLAR] > 0.5, Y, ws, wj, wt)
    else:
        if rk23:
            status = SCHEDULE_MISS
            if follow and sched[0] > 0.0 and _within_reach(D, sched, p[P_D50]):
                status, n = _rk23(Sb, e, D, p, st, want_tangent, Y, ws, wj, wt, sched, True)
                if status == SCHEDULE_MISS:
                    _start(S, dW, want_tangent, Sb, Y, col, rp, rm)
                    rw[W_BELOW_ED, 0] = 0.0
            if status == SCHEDULE_MISS:
                status, n = _rk23(Sb, e, D, p, st, want_tangent, Y, ws, wj, wt, sched,
                                  False)
                for k in range(ND):
                    sched[1 + k] = D[k]
        else:
            status, n = _theta(Sb, e, D, p, st, want_tangent, Y, ws, wj, wt)
        if status != OK:
            return status, e_end, n, int(rw[W_BELOW_ED, 0])
    rotate_state(Sb, 0.5 * dW, S_out)
    below_e_d = int(rw[W_BELOW_ED, 0])
    if not want_tangent:
        return OK, e_end, n, below_e_d
    # second half spin: a linear map of every tangent column, plus its own dW term
    ni = index.shape[0]
    for b in range(ni + 1):
        m = index[b] if b < ni else ND
        for k in range(NS):
            rp[k] = Y[k, m]
        rotate_state(rp, 0.5 * dW, rm)
        for a in range(ni):
            if b < ni:
                C_out[a, b] = rm[index[a]]
            else:
                cw_out[a] = rm[index[a]]
    _half_spin_derivative(Sb, dW, col, rp, rm)
    for a in range(ni):
        cw_out[a] += col[index[a]]
    return OK, e_end, n, below_e_d


@point_kernel
def _update_range(S, e, D, dW, p, st, want_tangent, S_out, e_out, C_out, cw_out, status,
                  nsub, below_e_d, sched, follow, index, ws, wj, wt):
    """The loop of `update_points` over its points, with the work arrays given."""
    for i in range(S.shape[0]):
        st_i, e_i, n_i, b_i = update_point(S[i], e[i], D[i], dW[i], p, st, want_tangent,
                                           S_out[i], C_out[i], cw_out[i], ws, wj, wt,
                                           sched[i], follow, index)
        status[i] = st_i
        e_out[i] = e_i
        nsub[i] = n_i
        below_e_d[i] = b_i


@numba.njit(cache=True)
def update_points(S, e, D, dW, p, st, want_tangent, S_out, e_out, C_out, cw_out, status,
                  nsub, below_e_d, sched, follow, index):
    """Vectorized `update_point` over n points (arrays with leading dimension n);
    ``below_e_d`` (n,) int8 receives the flag of the same name of `update_point`;
    ``sched`` (n, SCHEDULE_LEN) float32 the sub-step schedules (followed where given if
    ``follow``, written where integrated adaptively); C_out (n, k, k) and cw_out (n, k)
    the tangent of the k components ``index`` (see `update_point`)."""
    ws = np.empty((10, NS))
    wj = np.zeros((4, NS, JAC_COLS))
    wt = np.zeros((6, 16, NDIR))
    _update_range(S, e, D, dW, p, st, want_tangent, S_out, e_out, C_out, cw_out, status,
                  nsub, below_e_d, sched, follow, index, ws, wj, wt)
