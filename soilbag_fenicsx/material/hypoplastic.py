"""Rate equations of the micro-polar hypoplastic model (Numba; no FE knowledge).

Plane strain with the out-of-plane normal strain kept for element tests:

* stress state ``S = [s11, s22, s33, s12, s21, m31, m32]`` (Pa; couple stresses in N/m,
  i.e. Pa*m), void ratio ``e``;
* strain increment ``D = [d11, d22, d33, d12, d21, k31, k32]`` with the Cosserat strain
  increments d_ij (dimensionless) and curvature increments k_3j (1/m), Eq. 2.13, 2.20.

Sign convention of the thesis: tension positive, so admissible states have tr(sigma) < 0.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .parameters import (P_AM, P_ALPHA, P_BETA, P_D50, P_EC0, P_ED0, P_EI0, P_HI, P_HS, P_N,
                         P_PCUT, P_PRMIN, P_SINPHI)

#: Compilation of the functions that loop over or run per material point: cached, and
#: without Numba's reference counting of arrays (NRT). They allocate nothing (Numba
#: refuses to compile an allocation without it); with it, every view they take of a work
#: array or of a point's row costs two calls with an atomic operation each, which was more
#: than half of the time of an update (BENCHMARKS.md, "Kernel throughput").
point_kernel = numba.njit(cache=True, _nrt=False)

#: Status codes of a point update (0 = success).
OK = 0
E_BELOW_ED = 1      # e < e_d at the current pressure
E_ABOVE_EI = 2      # e > e_i at the current pressure
TENSION = 3         # tr(sigma) >= 0
NOT_FINITE = 4      # NaN or inf in the state or the increment
SUBSTEP_FAILURE = 5  # integrator could not meet its tolerance above the smallest sub-step
SUBSTEP_CAP = 6      # integrator needed more than max_substeps sub-steps

STATUS_MESSAGES = {
    OK: "ok",
    E_BELOW_ED: "void ratio below e_d (denser than the densest state at this pressure)",
    E_ABOVE_EI: "void ratio above e_i (looser than the loosest state at this pressure)",
    TENSION: "tr(sigma) >= 0 (tension or zero stress: the law is singular there)",
    NOT_FINITE: "non-finite value in state or increment",
    SUBSTEP_FAILURE: "point integrator failed: sub-step below the smallest allowed",
    SUBSTEP_CAP: "point integrator failed: more sub-steps than max_substeps",
}

#: Relative slack on e_i and e_d that absorbs round-off of a state lying on a bound.
BOUND_SLACK = 1.0e-9

#: With the tension cut-off on, a state denser than e_d(p) (Eq. 2.41) is evaluated with
#: f_d = 0 (Eq. 2.40). Such states are made by the cut-off: near the apex sigma = -p_cut 1
#: the void ratio changes with little or no stress (Eq. 2.70), while e_d(p) rises towards
#: e_d0 as p drops. At a mean pressure up to DENSE_CUTOFF_FACTOR p_cut this is the
#: expected neighbourhood of the apex (flag BELOW_ED_NEAR_APEX). Beyond it the state is
#: still evaluated with f_d = 0, because a dense point recompressed from the apex stays
#: below e_d(p) up to large pressures (measured at one point: e = 0.50 up to 8 kPa, 0.45
#: up to 1 MPa) and a failure there could not be cured by cutting the step; but it is
#: flagged BELOW_ED_FAR so that a run counts and reports it instead of hiding it.
DENSE_CUTOFF_FACTOR = 10.0

#: Flags of a point update (`integrators.update_point`): the law was evaluated below e_d
#: near the apex, or farther from it (the larger flag wins within one update).
BELOW_ED_NEAR_APEX = 1
BELOW_ED_FAR = 2

#: Internal codes of `_void_ratio_status` for the two cases (accepted, flagged).
_BELOW_ED_NEAR = -1
_BELOW_ED_BEYOND = -2

#: Row of the rate work array ``w`` of `objective_rate`: w[W_BELOW_ED, 0] holds the
#: largest below-e_d flag of the rates evaluated since it was last cleared.
W_BELOW_ED = 15


@numba.njit(cache=True, inline="always")
def _void_ratio_status(e, g, tr, p):
    """E_BELOW_ED / E_ABOVE_EI / OK for e against e_d0 g and e_i0 g (Eq. 2.41), tr (Pa).

    With the tension cut-off on (p_cut > 0) a state denser than e_d is admissible with f_d
    of Eq. 2.40 taken as 0 (e clipped at e_d): _BELOW_ED_NEAR at a mean pressure
    -tr/3 <= DENSE_CUTOFF_FACTOR p_cut, else _BELOW_ED_BEYOND. With p_cut = 0 it is
    E_BELOW_ED."""
    if e < p[P_ED0] * g * (1.0 - BOUND_SLACK):
        if not p[P_PCUT] > 0.0:
            return E_BELOW_ED
        if -tr <= 3.0 * DENSE_CUTOFF_FACTOR * p[P_PCUT]:
            return _BELOW_ED_NEAR
        return _BELOW_ED_BEYOND
    if e > p[P_EI0] * g * (1.0 + BOUND_SLACK):
        return E_ABOVE_EI
    return OK


@numba.njit(cache=True, inline="always")
def _finite_status(S, e):
    for k in range(7):
        if not math.isfinite(S[k]):
            return NOT_FINITE
    return OK if math.isfinite(e) else NOT_FINITE


@numba.njit(cache=True, inline="always")
def _stress_status(S, e):
    """(status, tr sigma): NOT_FINITE, TENSION (tr sigma >= 0) or OK."""
    status = _finite_status(S, e)
    tr = S[0] + S[1] + S[2]
    if status == OK and tr >= 0.0:
        status = TENSION
    return status, tr


@numba.njit(cache=True)
def admissibility(S, e, p):
    """Status of the state (S, e): OK, TENSION, E_BELOW_ED, E_ABOVE_EI or NOT_FINITE.

    Admissible: tr(sigma) < 0 and e_d <= e <= e_i with Eq. 2.41 at the current pressure;
    with the tension cut-off also e < e_d near the apex (see DENSE_CUTOFF_FACTOR).
    """
    status, tr = _stress_status(S, e)
    if status != OK:
        return status
    status = _void_ratio_status(e, math.exp(-((-tr / p[P_HS]) ** p[P_N])), tr, p)
    return OK if status < 0 else status


_DIAG = np.array([1.0, 1.0, 1.0, 0.0, 0.0])
#: Columns of the rate Jacobian: d/dS (0..6), d/de (7), d/dD (8..14).
JAC_E = 7
JAC_D = 8
JAC_COLS = 15


@point_kernel
def objective_rate(S, e, D, p, polar, out, jac, want_jac, w):
    """Objective rates of Eq. 2.34 (stress) and 2.35 (couple stress), version C.

    Writes the Jaumann increments [ds11, ds22, ds33, ds12, ds21, dm31, dm32] caused by
    the increment D into ``out`` (units of S) and returns the `admissibility` status of
    (S, e); nothing is written unless it is OK. With ``polar`` False the non-polar law
    Eq. 2.44 is used: symmetric strain increment, no curvature, no couple stress.

    If ``want_jac``, ``jac`` (7, 15) receives the exact partial derivatives of ``out``
    with respect to S (columns 0-6), e (7) and D (8-14), for D != 0 (the rate is not
    differentiable in D at D = 0). ``w`` is a (16, 8) work array; at a state below e_d
    evaluated with f_d = 0 w[W_BELOW_ED, 0] is raised to its flag (see DENSE_CUTOFF_FACTOR).
    """
    d50 = p[P_D50]
    am = p[P_AM]
    nn = p[P_N]
    alpha = p[P_ALPHA]
    beta = p[P_BETA]
    status, tr = _stress_status(S, e)
    if status != OK:
        return status
    pr = -tr / p[P_HS]
    prn = pr ** nn
    g = math.exp(-prn)
    status = _void_ratio_status(e, g, tr, p)
    if status < 0:
        flag = BELOW_ED_NEAR_APEX if status == _BELOW_ED_NEAR else BELOW_ED_FAR
        w[W_BELOW_ED, 0] = max(w[W_BELOW_ED, 0], flag)
    elif status != OK:
        return status
    ei, ec, ed = p[P_EI0] * g, p[P_EC0] * g, p[P_ED0] * g

    h = w[0, :5]
    d = w[1, :5]
    for k in range(5):
        h[k] = S[k] / tr
        d[k] = D[k]
    if polar:
        ks1, ks2 = d50 * D[5], d50 * D[6]
        mh1, mh2 = S[5] / (d50 * tr), S[6] / (d50 * tr)
    else:
        d[3] = d[4] = 0.5 * (D[3] + D[4])
        ks1 = ks2 = 0.0
        mh1 = mh2 = 0.0
    third = 1.0 / 3.0
    sd11, sd22, sd33 = h[0] - third, h[1] - third, h[2] - third
    sd12 = 0.5 * (h[3] + h[4])

    # a-hat of Eq. 2.42; sqrt(3/2) sqrt(6) = 3 turns the Lode terms into t3 and t3 / c
    c = sd11 * sd11 + sd22 * sd22 + sd33 * sd33 + 2.0 * sd12 * sd12
    t3 = sd11 ** 3 + sd22 ** 3 + sd33 ** 3 + 3.0 * sd12 * sd12 * (sd11 + sd22)
    regular = c > 1.0e-30
    q = 3.0 * t3 / c if regular else 0.0
    num = 8.0 / 3.0 - 3.0 * c - 3.0 * t3
    den = 1.0 - q
    root = math.sqrt(num / den)
    sqc = math.sqrt(c)
    ka = p[P_SINPHI] / (3.0 - p[P_SINPHI])
    a = ka * (root - sqc)

    # stiffness factor f_s (Eq. 2.39) and density factor f_d (Eq. 2.40) with Eq. 2.41
    hh = 0.0
    for k in range(5):
        hh += h[k] * h[k]
    floored = pr < p[P_PRMIN]        # optional stiffness floor (p_min), off by default
    barotropy = p[P_PRMIN] ** (1.0 - nn) if floored else pr / prn
    fs = (ei / e) ** beta * p[P_HS] * (1.0 + ei) / (nn * p[P_HI] * hh * ei) * barotropy
    fd = (max(e - ed, 0.0) / (ec - ed)) ** alpha    # 0 below e_d (near the apex only)

    norm2 = ks1 * ks1 + ks2 * ks2
    inner = mh1 * ks1 + mh2 * ks2
    for k in range(5):
        norm2 += d[k] * d[k]
        inner += h[k] * d[k]
    norm = math.sqrt(norm2)
    a2 = a * a
    fda = fd * a * norm
    for k in range(5):
        out[k] = fs * (a2 * d[k] + inner * h[k] + fda * (2.0 * h[k] - third * _DIAG[k]))
    if polar:
        fdm = 2.0 * fd * am * norm
        out[5] = d50 * fs * (am * am * ks1 + inner * mh1 + fdm * mh1)
        out[6] = d50 * fs * (am * am * ks2 + inner * mh2 + fdm * mh2)
    else:
        out[5] = 0.0
        out[6] = 0.0
    if not want_jac:
        return OK

    # ---- exact partial derivatives over X = [S (7), e] ----
    # With h_k = S_k / tr the derivatives of every factor are closed forms in h:
    # d h_k / d X_m = (delta_km - h_k) / tr for m < 3, delta_km / tr for m = 3, 4, and 0
    # for the couple stresses and e; d mh_j / d X_m = -mh_j / tr (m < 3), 1 / (d50 tr)
    # (m = 5 + j). So the stress rows are
    #   jac[k, m] = G_k gfs_m + u_k ga_m + v_k gin_m + w_k gfd_m + s (d h_k / d X_m)
    # with G_k the bracket of out[k] = fs G_k, gfs, ga, gin, gfd the gradients of f_s, a,
    # inner and f_d, u_k = fs (2 a d_k + fd |D| B_k), v_k = fs h_k, w_k = fs a |D| B_k,
    # s = fs (inner + 2 fd a |D|) and B_k = 2 h_k - delta_k / 3 (k < 3).
    gfs = w[9]
    gfd = w[10]
    ga = w[11]
    gin = w[12]
    low = w[13]      # 1 for the normal stresses (m < 3), through tr
    for m in range(8):
        low[m] = 1.0 if m < 3 else 0.0
    rtr = 1.0 / tr
    # a-hat through c and t3 of the symmetric deviator: d a / d h_k (k < 5)
    if regular:
        droot_dc = 0.5 / root * (-3.0 * den - num * 3.0 * t3 / (c * c)) / (den * den)
        droot_dt3 = 0.5 / root * (-3.0 * den + num * 3.0 / c) / (den * den)
        da_dc = ka * (droot_dc - 0.5 / sqc)
        da_dt3 = ka * droot_dt3
    else:
        da_dc = 0.0
        da_dt3 = 0.0
    A = w[14, :5]
    A[0] = da_dc * 2.0 * sd11 + da_dt3 * 3.0 * (sd11 * sd11 + sd12 * sd12)
    A[1] = da_dc * 2.0 * sd22 + da_dt3 * 3.0 * (sd22 * sd22 + sd12 * sd12)
    A[2] = da_dc * 2.0 * sd33 + da_dt3 * 3.0 * sd33 * sd33
    A[3] = A[4] = 0.5 * (da_dc * 4.0 * sd12 + da_dt3 * 6.0 * sd12 * (sd11 + sd22))
    Ah = 0.0
    for k in range(5):
        Ah += A[k] * h[k]
    # f_s and f_d through pr = -tr/h_s (d pr / d s_kk = -1/h_s), hh and e
    dlnei = -nn * prn / pr                          # d ln e_i / d pr
    dlnfs_dpr = (beta - 1.0) * dlnei + dlnei * ei / (1.0 + ei) + (0.0 if floored else
                                                                  (1.0 - nn) / pr)
    dlnfd_dpr = alpha * nn * prn / pr * e / (e - ed)
    rhh = 1.0 / hh
    for m in range(8):
        gfs[m] = 0.0
        gfd[m] = 0.0
        ga[m] = 0.0
        gin[m] = 0.0
    for m in range(3):
        # d hh / d X_m = 2 (h_m - hh) / tr
        gfs[m] = fs * (-dlnfs_dpr / p[P_HS] - 2.0 * (h[m] - hh) * rtr * rhh)
        gfd[m] = -fd * dlnfd_dpr / p[P_HS]
        ga[m] = (A[m] - Ah) * rtr
        gin[m] = (d[m] - inner) * rtr
    for m in range(3, 5):
        gfs[m] = -fs * 2.0 * h[m] * rtr * rhh
        ga[m] = A[m] * rtr
        gin[m] = d[m] * rtr
    if polar:
        gin[5] = ks1 / (d50 * tr)
        gin[6] = ks2 / (d50 * tr)
    gfs[7] = -beta * fs / e
    gfd[7] = alpha * fd / (e - ed)
    s = fs * (inner + 2.0 * fda)
    for k in range(5):
        B = 2.0 * h[k] - third * _DIAG[k]
        G = a2 * d[k] + inner * h[k] + fda * B
        u = fs * (2.0 * a * d[k] + fd * norm * B)
        v = fs * h[k]
        wk = fs * a * norm * B
        sh = s * h[k] * rtr
        for m in range(8):
            jac[k, m] = G * gfs[m] + u * ga[m] + v * gin[m] + wk * gfd[m] - sh * low[m]
        jac[k, k] += s * rtr
    mh = (mh1, mh2)
    ks = (ks1, ks2)
    for j in range(2):
        if not polar:
            for m in range(8):
                jac[5 + j, m] = 0.0
            continue
        # rows of the couple stresses: d50 (M_j gfs + fs (mh_j gin + inner gm_j
        # + 2 am |D| (mh_j gfd + fd gm_j))) with gm_j = d mh_j / d X
        M = am * am * ks[j] + inner * mh[j] + 2.0 * fd * am * norm * mh[j]
        cm = d50 * M
        ci = d50 * fs * mh[j]
        cd = d50 * fs * 2.0 * am * norm * mh[j]
        sg = d50 * fs * (inner + 2.0 * am * norm * fd)
        for m in range(8):
            jac[5 + j, m] = (cm * gfs[m] + ci * gin[m] + cd * gfd[m]
                             - sg * mh[j] * rtr * low[m])
        jac[5 + j, 5 + j] += sg / (d50 * tr)
    # d/dD: the rate is linear in D except for the norm, so every block is a rank-two
    # form P_r Q_c + R_r T_c plus the diagonal of the linear part
    for k in range(5):
        base = fd * a * (2.0 * h[k] - third * _DIAG[k]) / norm
        for m in range(5):
            jac[k, JAC_D + m] = fs * (h[k] * h[m] + base * d[m])
        jac[k, JAC_D + k] += fs * a2
        for j in range(2):
            jac[k, JAC_D + 5 + j] = fs * d50 * (h[k] * mh[j] + base * ks[j])
    for j in range(2):
        base = 2.0 * fd * am * mh[j] / norm
        for m in range(5):
            jac[5 + j, JAC_D + m] = d50 * fs * (mh[j] * h[m] + base * d[m])
        for l in range(2):
            jac[5 + j, JAC_D + 5 + l] = d50 * fs * d50 * (mh[j] * mh[l] + base * ks[l])
        jac[5 + j, JAC_D + 5 + j] += d50 * fs * d50 * am * am
    if not polar:
        # the increment enters through its symmetric shear part and not at all through k
        for k in range(7):
            sym = 0.5 * (jac[k, JAC_D + 3] + jac[k, JAC_D + 4])
            jac[k, JAC_D + 3] = sym
            jac[k, JAC_D + 4] = sym
            jac[k, JAC_D + 5] = 0.0
            jac[k, JAC_D + 6] = 0.0
    return OK


@numba.njit(cache=True, inline="always")
def rotate_state(S, dW, out):
    """Rotate sigma (non-symmetric in-plane block) and the couple-stress vector mu_3j by
    the macro-spin increment dW = W12 * dt (rad), exactly objective (Hughes-Winget, i.e.
    the Cayley rotation Q = (I - W/2)^-1 (I + W/2)); Eq. 2.37-2.38 integrated over a step.

    sigma' = Q sigma Q^T, mu' = Q mu, sigma33 unchanged.
    """
    h = 0.5 * dW
    den = 1.0 + h * h
    c = (1.0 - h * h) / den
    s = 2.0 * h / den
    # Q = [[c, s], [-s, c]]
    s11, s22, s12, s21 = S[0], S[1], S[3], S[4]
    # A = Q sigma
    a11 = c * s11 + s * s21
    a12 = c * s12 + s * s22
    a21 = -s * s11 + c * s21
    a22 = -s * s12 + c * s22
    # sigma' = A Q^T, Q^T = [[c, -s], [s, c]]
    out[0] = a11 * c + a12 * s
    out[3] = -a11 * s + a12 * c
    out[4] = a21 * c + a22 * s
    out[1] = -a21 * s + a22 * c
    out[2] = S[2]
    m1, m2 = S[5], S[6]
    out[5] = c * m1 + s * m2
    out[6] = -s * m1 + c * m2


@point_kernel
def rotate_states(S, dW, out):
    """`rotate_state` over n points: S (n, 7), dW (n,), out (n, 7)."""
    for i in range(S.shape[0]):
        rotate_state(S[i], dW[i], out[i])


def density_factor(e, trace_sigma, params):
    """f_d of Eq. 2.40 at void ratio e and tr(sigma) (Pa); ``params`` a HypoplasticParameters."""
    _, ec, ed = params.limit_void_ratios(trace_sigma)
    return ((np.asarray(e) - ed) / (ec - ed)) ** params.alpha
