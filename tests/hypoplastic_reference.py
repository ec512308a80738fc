"""Independent reference of the hypoplastic rate equations for the tests.

Written in 3x3 tensor form with NumPy (no code shared with the Numba kernel) and
integrated with SciPy ``solve_ivp`` (DOP853) at tight tolerance. Mixed control: at each
right-hand-side evaluation the free strain-rate components are found by a root solve so
that the controlled stress rates vanish.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

I3 = np.eye(3)


def _hi(par, consistent):
    s = math.sin(math.radians(par.phi_c))
    k = 3.0 - s if consistent else 3.0 + s
    fdi = ((par.e_i0 - par.e_d0) / (par.e_c0 - par.e_d0)) ** par.alpha
    return 8 * s**2 / k**2 + 1 - 2 * math.sqrt(2) * s / k * fdi


def rates(sig, mu, e, eps, kap, W, par, polar=True):
    """(d sigma/dt, d mu/dt, de/dt) for sigma 3x3, mu 3-vector mu_3j, rates eps 3x3,
    kap 3-vector kappa_3j (1/m), spin W 3x3 (skew)."""
    tr = np.trace(sig)
    sh = sig / tr
    shd = sh - I3 / 3
    ssd = 0.5 * (shd + shd.T)
    c = np.sum(ssd * ssd)
    t3 = np.trace(ssd @ ssd @ ssd)
    sphi = math.sin(math.radians(par.phi_c))
    if c > 1e-30:
        cos3 = -math.sqrt(6) * t3 / c**1.5
        num = 8 / 3 - 3 * c + math.sqrt(1.5) * c**1.5 * cos3
        den = 1 + math.sqrt(1.5) * c**0.5 * cos3
    else:
        num, den = 8 / 3, 1.0
    a = sphi / (3 - sphi) * (math.sqrt(num / den) - math.sqrt(c))
    g = math.exp(-((-tr / par.h_s) ** par.n))
    ei, ec, ed = par.e_i0 * g, par.e_c0 * g, par.e_d0 * g
    hi = _hi(par, par.hi == "consistent")
    fs = (ei / e) ** par.beta * par.h_s * (1 + ei) / (par.n * hi * np.sum(sh * sh) * ei) \
        * (-tr / par.h_s) ** (1 - par.n)
    fd = ((e - ed) / (ec - ed)) ** par.alpha
    if polar:
        ks = par.d50 * kap
        mh = mu / (par.d50 * tr)
        D = eps
    else:
        ks = np.zeros(3)
        mh = np.zeros(3)
        D = 0.5 * (eps + eps.T)
    norm = math.sqrt(np.sum(D * D) + np.sum(ks * ks))
    inner = np.sum(sh * D) + np.sum(mh * ks)
    sig_j = fs * (a * a * D + inner * sh + fd * a * (sh + shd) * norm)
    mu_j = par.d50 * fs * (par.a_m**2 * ks + inner * mh + 2 * fd * par.a_m * mh * norm)
    if not polar:
        mu_j = np.zeros(3)
    dsig = sig_j + W @ sig - sig @ W
    dmu = mu_j - mu @ W   # mu_3j: row vector times W (W_3k = 0 in plane strain)
    de = (1 + e) * np.trace(D if polar else eps)
    return dsig, dmu, de


def _unpack(y):
    return y[:9].reshape(3, 3), y[9:12], y[12]


def integrate_path(sig0, e0, rate_fn, t_end, par, polar, rtol=1e-11, atol=1e-6, t_eval=None):
    """Integrate y' = f(y) where rate_fn(sig, mu, e) -> (eps, kap, W) gives the rates."""

    def f(t, y):
        sig, mu, e = _unpack(y)
        eps, kap, W = rate_fn(sig, mu, e)
        dsig, dmu, de = rates(sig, mu, e, eps, kap, W, par, polar)
        return np.concatenate([dsig.ravel(), dmu, [de]])

    y0 = np.concatenate([np.asarray(sig0, float).ravel(), np.zeros(3), [e0]])
    sol = solve_ivp(f, (0.0, t_end), y0, method="DOP853", rtol=rtol, atol=atol,
                    t_eval=t_eval)
    assert sol.success, sol.message
    return sol


def mixed_rate(free, build, rows, par, polar):
    """Rate function for mixed control: ``build(x) -> (eps, kap, W)`` with free rates x,
    ``rows`` a list of (i, j) stress components whose rate must vanish."""
    x = [np.zeros(free)]

    def rate_fn(sig, mu, e):
        def cond(xv):
            eps, kap, W = build(xv)
            dsig, _, _ = rates(sig, mu, e, eps, kap, W, par, polar)
            return [dsig[i, j] for (i, j) in rows]

        x[0] = fsolve(cond, x[0], xtol=1e-13)
        return build(x[0])

    return rate_fn


def to_kernel_layout(y):
    """[s11, s22, s33, s12, s21, m31, m32], e from a solution vector (or columns)."""
    y = np.asarray(y)
    S = np.stack([y[0], y[4], y[8], y[1], y[3], y[9], y[10]])
    return S, y[12]
