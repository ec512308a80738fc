"""Point integrators of the hypoplastic rate equations and their consistent tangent (Numba).

One increment takes the state (S, e), a generalized strain increment D (constant rate over
the increment, see `hypoplastic`) and the macro-spin increment dW = W12*dt, and returns the
state at the end of the increment:

1. sigma and mu are rotated by dW (Hughes-Winget), which makes the update exactly
   objective for rigid rotations (Eq. 2.37-2.38);
2. the void ratio follows Eq. 2.70 exactly, e(tau) = (1 + e0) exp(tau * d_kk) - 1;
3. the objective rates (Eq. 2.34-2.35) are integrated over tau in [0, 1] by
   * ``rk23``: embedded Bogacki-Shampine 3(2) with relative error control and step
     adaptation (the usual explicit scheme of hypoplastic UMATs), or
   * ``theta``: the thesis generalized theta method with fixed-point iteration and
     sub-stepping by halving (Eq. 2.72-2.74, Fig. 2.5); after a converged sub-step the
     next one may double again.

Consistent tangent: forward differences of the *whole discrete update* with its sub-step
schedule (and, for the theta method, its iteration counts) frozen at those of the
unperturbed update. The frozen schedule makes the perturbed map smooth, so the difference
quotient is the derivative of the algorithm actually used (Fellin & Ostermann 2002). At a
zero increment the update is not differentiable (the |D| term); there the tangent is the
linear part L of the rate (central differences of the rate cancel the |D| term exactly).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .hypoplastic import (NOT_FINITE, OK, SUBSTEP_FAILURE, admissibility, objective_rate,
                          rotate_state)
from .parameters import (I_EPS_TIME, I_EPS_TOL, I_FD_REL, I_MAX_SUB, I_NITER, I_POLAR,
                         I_SCHEME, I_THETA, I_TOL, P_D50)

NS = 7           # stress components in S
ND = 7           # components of the increment D
MAX_SCHEDULE = 4096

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


@numba.njit(cache=True)
def _rk23(Sr, e0, D, p, st, sched, replay, nrec, work):
    """Bogacki-Shampine 3(2) over tau in [0, 1]; result in work[0]. Returns (status, n)."""
    polar = st[I_POLAR] > 0.5
    tol = st[I_TOL]
    hmin = st[I_EPS_TIME]
    max_sub = min(int(st[I_MAX_SUB]), MAX_SCHEDULE)
    d50 = p[P_D50]
    ev = D[0] + D[1] + D[2]
    y, k1, k2, k3, k4, ytmp = work[0], work[1], work[2], work[3], work[4], work[5]
    for k in range(NS):
        y[k] = Sr[k]
    tau = 0.0
    h = 1.0
    n = 0
    objective_rate(y, e0, D, p, polar, k1)
    err = 0.0
    e3 = e0
    e4 = e0
    while tau < 1.0 - 1.0e-14:
        if replay:
            if n >= nrec:
                return SUBSTEP_FAILURE, n
            h = sched[n, 0]
        else:
            h = min(h, 1.0 - tau)
        # stage 2
        for k in range(NS):
            ytmp[k] = y[k] + 0.5 * h * k1[k]
        e2 = _void_ratio(e0, ev, tau + 0.5 * h)
        status = admissibility(ytmp, e2, p)
        if status == OK:
            objective_rate(ytmp, e2, D, p, polar, k2)
            for k in range(NS):
                ytmp[k] = y[k] + 0.75 * h * k2[k]
            e3 = _void_ratio(e0, ev, tau + 0.75 * h)
            status = admissibility(ytmp, e3, p)
        if status == OK:
            objective_rate(ytmp, e3, D, p, polar, k3)
            for k in range(NS):
                ytmp[k] = y[k] + h * (_RK_B1 * k1[k] + _RK_B2 * k2[k] + _RK_B3 * k3[k])
            e4 = _void_ratio(e0, ev, tau + h)
            status = admissibility(ytmp, e4, p)
        if status == OK:
            objective_rate(ytmp, e4, D, p, polar, k4)
            for k in range(NS):
                k2[k] = h * (_RK_E1 * k1[k] + _RK_E2 * k2[k] + _RK_E3 * k3[k] + _RK_E4 * k4[k])
            err = _scaled_norm(k2, d50) / max(_scaled_norm(ytmp, d50), 1.0e-300)
            if not math.isfinite(err):
                status = NOT_FINITE
        if replay:
            if status != OK:
                return status, n
            accept = True
        else:
            accept = status == OK and err <= tol
        if accept:
            for k in range(NS):
                y[k] = ytmp[k]
                k1[k] = k4[k]
            tau += h
            if not replay:
                if n >= max_sub:
                    return SUBSTEP_FAILURE, n
                sched[n, 0] = h
                fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * (tol / err) ** (1.0 / 3.0)))
                h = h * fac
            n += 1
        else:
            h = h * (0.25 if status != OK else max(0.1, 0.9 * (tol / err) ** (1.0 / 3.0)))
            if h < hmin:
                return (status if status != OK else SUBSTEP_FAILURE), n
    return OK, n


@numba.njit(cache=True)
def _theta(Sr, e0, D, p, st, sched, replay, nrec, work):
    """Thesis theta method (Eq. 2.72-2.74) with halving; result in work[0]."""
    polar = st[I_POLAR] > 0.5
    theta = st[I_THETA]
    eps_tol = st[I_EPS_TOL]
    niter = int(st[I_NITER])
    hmin = st[I_EPS_TIME]
    max_sub = min(int(st[I_MAX_SUB]), MAX_SCHEDULE)
    d50 = p[P_D50]
    ev = D[0] + D[1] + D[2]
    y, dS, dS_new, ytmp, Dh = work[0], work[1], work[2], work[3], work[4]
    for k in range(NS):
        y[k] = Sr[k]
    tau = 0.0
    h = 1.0
    n = 0
    while tau < 1.0 - 1.0e-14:
        if replay:
            if n >= nrec:
                return SUBSTEP_FAILURE, n
            h = sched[n, 0]
            iters = int(sched[n, 1])
        else:
            h = min(h, 1.0 - tau)
            iters = niter
        e_th = (1.0 - theta) * _void_ratio(e0, ev, tau) + theta * _void_ratio(e0, ev, tau + h)
        for k in range(ND):
            Dh[k] = h * D[k]
        status = admissibility(y, e_th, p)
        converged = False
        used = 0
        if status == OK:
            objective_rate(y, e_th, Dh, p, polar, dS)  # explicit predictor, j = 0
            for j in range(iters):
                for k in range(NS):
                    ytmp[k] = y[k] + theta * dS[k]
                status = admissibility(ytmp, e_th, p)
                if status != OK:
                    break
                objective_rate(ytmp, e_th, Dh, p, polar, dS_new)
                for k in range(NS):
                    ytmp[k] = dS_new[k] - dS[k]
                ref = _scaled_norm(dS, d50)
                r = _scaled_norm(ytmp, d50) / ref if ref > 0.0 else 0.0
                for k in range(NS):
                    dS[k] = dS_new[k]
                used = j + 1
                if not math.isfinite(r):
                    status = NOT_FINITE
                    break
                if r <= eps_tol:
                    converged = True
                    break
        if replay:
            if status != OK:
                return status, n
            converged = True
        if converged:
            for k in range(NS):
                ytmp[k] = y[k] + dS[k]
            status = admissibility(ytmp, _void_ratio(e0, ev, tau + h), p)
            if status != OK and replay:
                return status, n
        if converged and status == OK:
            for k in range(NS):
                y[k] = ytmp[k]
            tau += h
            if not replay:
                if n >= max_sub:
                    return SUBSTEP_FAILURE, n
                sched[n, 0] = h
                sched[n, 1] = used
                h = 2.0 * h
            n += 1
        else:
            h = 0.5 * h
            if h < hmin:
                return (status if status != OK else SUBSTEP_FAILURE), n
    return OK, n


@numba.njit(cache=True)
def _integrate(S, e0, D, dW, p, st, sched, replay, nrec, work):
    """One increment: rotate, integrate, returns (status, n_substeps); S_end in work[0]."""
    Sr = work[6]
    rotate_state(S, dW, Sr)
    if int(st[I_SCHEME]) == 0:
        return _rk23(Sr, e0, D, p, st, sched, replay, nrec, work)
    return _theta(Sr, e0, D, p, st, sched, replay, nrec, work)


@numba.njit(cache=True)
def update_point(S, e, D, dW, p, st, want_tangent, S_out, C_out, cw_out, sched, work):
    """Update one material point; returns (status, e_end, n_substeps).

    S (7,), D (7,), dW: see module docstring. On success S_out holds the end state and, if
    ``want_tangent``, C_out (7, 7) = dS_end/dD and cw_out (7,) = dS_end/d(dW).
    """
    status = admissibility(S, e, p)
    for k in range(ND):
        if not math.isfinite(D[k]):
            status = NOT_FINITE
    if not math.isfinite(dW):
        status = NOT_FINITE
    if status != OK:
        return status, e, 0
    ev = D[0] + D[1] + D[2]
    e_end = _void_ratio(e, ev, 1.0)
    d50 = p[P_D50]
    nrm = math.sqrt(D[0] ** 2 + D[1] ** 2 + D[2] ** 2 + D[3] ** 2 + D[4] ** 2
                    + (d50 * D[5]) ** 2 + (d50 * D[6]) ** 2)
    if nrm == 0.0:
        rotate_state(S, dW, S_out)
        n = 0
    else:
        status, n = _integrate(S, e, D, dW, p, st, sched, False, 0, work)
        if status != OK:
            return status, e_end, n
        for k in range(NS):
            S_out[k] = work[0][k]
    if not want_tangent:
        return OK, e_end, n

    polar = st[I_POLAR] > 0.5
    fd_rel = st[I_FD_REL]
    Dp = work[7]
    if nrm == 0.0:
        # linear part of the rate at the rotated state, exact by central differences
        Sr, rp, rm = work[6], work[1], work[2]
        rotate_state(S, dW, Sr)
        for j in range(ND):
            delta = fd_rel if j < 5 else fd_rel / d50
            for k in range(ND):
                Dp[k] = 0.0
            Dp[j] = delta
            objective_rate(Sr, e, Dp, p, polar, rp)
            Dp[j] = -delta
            objective_rate(Sr, e, Dp, p, polar, rm)
            for k in range(NS):
                C_out[k, j] = (rp[k] - rm[k]) / (2.0 * delta)
        base = work[3]
        delta = fd_rel
        rotate_state(S, dW + delta, base)
        for k in range(NS):
            cw_out[k] = (base[k] - S_out[k]) / delta
        return OK, e_end, n

    for j in range(ND + 1):
        for k in range(ND):
            Dp[k] = D[k]
        dWp = dW
        if j < 5:
            delta = fd_rel * nrm
            Dp[j] += delta
        elif j < ND:
            delta = fd_rel * nrm / d50
            Dp[j] += delta
        else:
            delta = fd_rel * max(nrm, abs(dW))
            dWp += delta
        st_p, _ = _integrate(S, e, Dp, dWp, p, st, sched, True, n, work)
        if st_p != OK:
            return st_p, e_end, n
        for k in range(NS):
            dv = (work[0][k] - S_out[k]) / delta
            if j < ND:
                C_out[k, j] = dv
            else:
                cw_out[k] = dv
    return OK, e_end, n


@numba.njit(cache=True)
def update_points(S, e, D, dW, p, st, want_tangent, S_out, e_out, C_out, cw_out, status,
                  nsub):
    """Vectorized `update_point` over n points (arrays with leading dimension n)."""
    sched = np.empty((MAX_SCHEDULE, 2))
    work = np.empty((8, NS))
    for i in range(S.shape[0]):
        st_i, e_i, n_i = update_point(S[i], e[i], D[i], dW[i], p, st, want_tangent,
                                      S_out[i], C_out[i], cw_out[i], sched, work)
        status[i] = st_i
        e_out[i] = e_i
        nsub[i] = n_i
