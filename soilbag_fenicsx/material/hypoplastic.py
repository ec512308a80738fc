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
                         P_SINPHI)

#: Status codes of a point update (0 = success).
OK = 0
E_BELOW_ED = 1      # e < e_d at the current pressure
E_ABOVE_EI = 2      # e > e_i at the current pressure
TENSION = 3         # tr(sigma) >= 0
NOT_FINITE = 4      # NaN or inf in the state or the increment
SUBSTEP_FAILURE = 5  # integrator could not meet its tolerance above the smallest sub-step

STATUS_MESSAGES = {
    OK: "ok",
    E_BELOW_ED: "void ratio below e_d (denser than the densest state at this pressure)",
    E_ABOVE_EI: "void ratio above e_i (looser than the loosest state at this pressure)",
    TENSION: "tr(sigma) >= 0 (tension or zero stress: the law is singular there)",
    NOT_FINITE: "non-finite value in state or increment",
    SUBSTEP_FAILURE: "point integrator failed: sub-step below the smallest allowed",
}

#: Relative slack on e_i and e_d that absorbs round-off of a state lying on a bound.
BOUND_SLACK = 1.0e-9

@numba.njit(cache=True, inline="always")
def admissibility(S, e, p):
    """Status of the state (S, e): OK, TENSION, E_BELOW_ED, E_ABOVE_EI or NOT_FINITE.

    Admissible: tr(sigma) < 0 and e_d <= e <= e_i with Eq. 2.41 at the current pressure.
    """
    for k in range(7):
        if not math.isfinite(S[k]):
            return NOT_FINITE
    if not math.isfinite(e):
        return NOT_FINITE
    tr = S[0] + S[1] + S[2]
    if tr >= 0.0:
        return TENSION
    g = math.exp(-((-tr / p[P_HS]) ** p[P_N]))
    if e < p[P_ED0] * g * (1.0 - BOUND_SLACK):
        return E_BELOW_ED
    if e > p[P_EI0] * g * (1.0 + BOUND_SLACK):
        return E_ABOVE_EI
    return OK


@numba.njit(cache=True, inline="always")
def a_hat(sd11, sd22, sd33, sd12, sin_phic):
    """Factor a-hat of Eq. 2.42 (Matsuoka-Nakai) from the symmetric deviator of sigma-hat.

    ``sd12`` is the symmetric part (sigma-hat_12 + sigma-hat_21) / 2. The Lode-angle term
    enters as c^(1/2) cos(3 theta) = -sqrt(6) tr(sd^3) / c, which tends to 0 at c -> 0.
    """
    c = sd11 * sd11 + sd22 * sd22 + sd33 * sd33 + 2.0 * sd12 * sd12
    t3 = (sd11 * sd11 * sd11 + sd22 * sd22 * sd22 + sd33 * sd33 * sd33
          + 3.0 * sd12 * sd12 * (sd11 + sd22))
    # sqrt(3/2) * sqrt(6) = 3
    q = 3.0 * t3 / c if c > 1.0e-30 else 0.0
    num = 8.0 / 3.0 - 3.0 * c - 3.0 * t3
    den = 1.0 - q
    return sin_phic / (3.0 - sin_phic) * (math.sqrt(num / den) - math.sqrt(c))


@numba.njit(cache=True)
def objective_rate(S, e, D, p, polar, out):
    """Objective rates of Eq. 2.34 (stress) and 2.35 (couple stress), version C.

    Writes the Jaumann increments [ds11, ds22, ds33, ds12, ds21, dm31, dm32] caused by
    the increment D into ``out`` (units of S). With ``polar`` False the non-polar law
    Eq. 2.44 is used: symmetric strain increment, no curvature, no couple stress.
    The state must be admissible (see `admissibility`); this function does not check.
    """
    d50 = p[P_D50]
    am = p[P_AM]
    s11, s22, s33, s12, s21 = S[0], S[1], S[2], S[3], S[4]
    tr = s11 + s22 + s33
    h11, h22, h33, h12, h21 = s11 / tr, s22 / tr, s33 / tr, s12 / tr, s21 / tr
    d11, d22, d33 = D[0], D[1], D[2]
    if polar:
        d12, d21 = D[3], D[4]
        ks1, ks2 = d50 * D[5], d50 * D[6]
        mh1, mh2 = S[5] / (d50 * tr), S[6] / (d50 * tr)
    else:
        d12 = 0.5 * (D[3] + D[4])
        d21 = d12
        ks1 = ks2 = 0.0
        mh1 = mh2 = 0.0
    third = 1.0 / 3.0
    sd12 = 0.5 * (h12 + h21)
    a = a_hat(h11 - third, h22 - third, h33 - third, sd12, p[P_SINPHI])

    # stiffness factor f_s (Eq. 2.39) and density factor f_d (Eq. 2.40) with Eq. 2.41
    pr = -tr / p[P_HS]
    g = math.exp(-(pr ** p[P_N]))
    ei, ec, ed = p[P_EI0] * g, p[P_EC0] * g, p[P_ED0] * g
    hh = h11 * h11 + h22 * h22 + h33 * h33 + h12 * h12 + h21 * h21
    fs = ((ei / e) ** p[P_BETA] * p[P_HS] * (1.0 + ei) / (p[P_N] * p[P_HI] * hh * ei)
          * pr ** (1.0 - p[P_N]))
    fd = ((e - ed) / (ec - ed)) ** p[P_ALPHA]

    norm = math.sqrt(d11 * d11 + d22 * d22 + d33 * d33 + d12 * d12 + d21 * d21
                     + ks1 * ks1 + ks2 * ks2)
    inner = h11 * d11 + h22 * d22 + h33 * d33 + h12 * d12 + h21 * d21 + mh1 * ks1 + mh2 * ks2
    a2 = a * a
    fda = fd * a * norm
    out[0] = fs * (a2 * d11 + inner * h11 + fda * (2.0 * h11 - third))
    out[1] = fs * (a2 * d22 + inner * h22 + fda * (2.0 * h22 - third))
    out[2] = fs * (a2 * d33 + inner * h33 + fda * (2.0 * h33 - third))
    out[3] = fs * (a2 * d12 + inner * h12 + fda * 2.0 * h12)
    out[4] = fs * (a2 * d21 + inner * h21 + fda * 2.0 * h21)
    if polar:
        fdm = 2.0 * fd * am * norm
        out[5] = d50 * fs * (am * am * ks1 + inner * mh1 + fdm * mh1)
        out[6] = d50 * fs * (am * am * ks2 + inner * mh2 + fdm * mh2)
    else:
        out[5] = 0.0
        out[6] = 0.0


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


def density_factor(e, trace_sigma, params):
    """f_d of Eq. 2.40 at void ratio e and tr(sigma) (Pa); ``params`` a HypoplasticParameters."""
    _, ec, ed = params.limit_void_ratios(trace_sigma)
    return ((np.asarray(e) - ed) / (ec - ed)) ** params.alpha
