"""Kernel-level checks: parameters, tangent, objectivity, admissibility, polar path."""

import dataclasses

import numpy as np
import pytest

from hypoplastic_reference import integrate_path, to_kernel_layout
from tangent_blocks import KERNEL_BLOCKS, KERNEL_SPIN_BLOCKS, assert_blocks_close
from soilbag_fenicsx.material import (QUARTZ_SAND, HypoplasticParameters, IntegratorSettings,
                                      update, update_plane_strain)
from soilbag_fenicsx.material.integrators import SCHEDULE_H0
from soilbag_fenicsx.material.hypoplastic import (BELOW_ED_FAR, BELOW_ED_NEAR_APEX,
                                                  DENSE_CUTOFF_FACTOR, E_ABOVE_EI, E_BELOW_ED,
                                                  NOT_FINITE, OK, TENSION)

P0 = 100e3
S_ISO = np.array([-P0, -P0, -P0, 0, 0, 0, 0.0])
S_SHEARED = np.array([-150e3, -90e3, -110e3, 25e3, 18e3, 3.0, -2.0])   # m in N/m
D_POLAR = np.array([-1.0e-4, 0.6e-4, 0.0, 0.4e-4, -0.2e-4, 0.05, -0.08])  # k in 1/m
#: The non-polar law has no couple stress and ignores the curvature: these blocks of its
#: tangent are exactly zero, in the kernel and in the differences of the update alike.
NON_POLAR_ZERO = {"dsigma/dkappa (Pa m)": 0.0, "dmu/deps (N/m)": 0.0, "dmu/dkappa (N)": 0.0}
NON_POLAR_SPIN_ZERO = {"dmu/dW (N/m)": 0.0}


@pytest.mark.parametrize("name,value", [
    ("phi_c", 0.0), ("phi_c", 95.0), ("h_s", -1.0), ("n", 1.2), ("e_d0", -0.1),
    ("e_c0", 0.4), ("e_i0", 0.7), ("alpha", 0.6), ("beta", 0.9), ("d50", 0.0),
    ("a_m", -1.0), ("hi", "other"), ("h_s", float("nan")), ("p_cut", -1.0),
])
def test_bad_parameters_name_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(QUARTZ_SAND, **{name: value})


@pytest.mark.parametrize("name,value", [
    ("scheme", "euler"), ("tol", 0.0), ("theta", 1.5), ("eps_tol", 2.0), ("niter", 0),
    ("eps_time", 0.0), ("max_substeps", 0),
])
def test_bad_settings_name_the_setting(name, value):
    with pytest.raises(ValueError, match=name):
        IntegratorSettings(**{name: value})


def test_quartz_sand_defaults_are_the_thesis_values():
    p = QUARTZ_SAND
    assert (p.e_i0, p.e_d0, p.e_c0, p.phi_c, p.a_m) == (1.20, 0.51, 0.82, 30.0, 1.0)
    assert (p.h_s, p.alpha, p.beta, p.n, p.d50) == (190e6, 0.11, 1.05, 0.4, 0.5e-3)


def _central_difference_tangent(S, e, D, dW, settings, h=1e-9, params=QUARTZ_SAND):
    """dS/dD and dS/dW by central differences of the update with ``settings``."""
    C = np.zeros((7, 7))
    scale = np.where(np.arange(7) < 5, 1.0, 1.0 / params.d50)

    def end(Dx, dWx):
        return update(S, e, Dx, dWx, params=params, settings=settings, tangent=False).S[0]

    for j in range(7):
        dp, dm = D.copy(), D.copy()
        dp[j] += h * scale[j]
        dm[j] -= h * scale[j]
        C[:, j] = (end(dp, dW) - end(dm, dW)) / (2 * h * scale[j])
    return C, (end(D, dW + h) - end(D, dW - h)) / (2 * h)


@pytest.mark.parametrize("scheme", ["rk23", "theta"])
@pytest.mark.parametrize("polar", [True, False])
def test_consistent_tangent_matches_finite_differences(scheme, polar):
    """Every block of dS/dD and dS/d(dW) against central differences of the same update.

    The reference uses the settings of the update itself: the consistent tangent is the
    derivative of the discrete algorithm, not of the exact solution (against an update
    with tol = 1e-12 the rk23 blocks dsigma/dkappa and dmu/deps differ by 2e-4 and 9e-4
    of their size: the integration error at the default tol = 1e-4). Measured block
    errors <= 6e-9 for dS/dD and <= 7e-7 for dS/d(dW) (the kernel differences the
    rotation with a step of 1e-6 rad)."""
    settings = IntegratorSettings(scheme=scheme, polar=polar)
    S = S_SHEARED if polar else np.r_[S_SHEARED[:3], 21.5e3, 21.5e3, 0, 0]
    D, dW = D_POLAR, 2e-5
    res = update(S, 0.62, D, dW, settings=settings)
    assert res.ok and res.substeps[0] == 1
    C_fd, cw_fd = _central_difference_tangent(S, 0.62, D, dW, settings)
    assert_blocks_close(res.C[0], C_fd, KERNEL_BLOCKS, 1e-7,
                        zero=None if polar else NON_POLAR_ZERO)
    assert_blocks_close(res.C_spin[0], cw_fd, KERNEL_SPIN_BLOCKS, 1e-5,
                        zero=None if polar else NON_POLAR_SPIN_ZERO)


def test_plane_strain_tangent_is_the_weak_form_block():
    res7 = update(S_SHEARED, 0.62, D_POLAR * np.r_[1, 1, 0, 1, 1, 1, 1], 0.0)
    dE = D_POLAR[[0, 1, 3, 4, 5, 6]]
    res6 = update_plane_strain(S_SHEARED, 0.62, dE, 0.0)
    idx = [0, 1, 3, 4, 5, 6]
    np.testing.assert_allclose(res6.C[0], res7.C[0][np.ix_(idx, idx)], rtol=1e-12)
    np.testing.assert_allclose(res6.S, res7.S, rtol=1e-14)


def test_tangent_at_zero_increment_is_finite_linear_part():
    res = update(S_SHEARED, 0.62, np.zeros(7), 0.0)
    assert res.ok and np.all(np.isfinite(res.C))
    np.testing.assert_array_equal(res.S[0], S_SHEARED)
    # the linear part is the mean of the one-sided derivatives +/- of the update; the
    # mean keeps an O(h) error of the |D| D terms (measured <= 6e-7 of each block at h = 1e-9)
    M = np.zeros((7, 7))
    for j in range(7):
        d = np.zeros(7)
        d[j] = h = 1e-9 if j < 5 else 1e-9 / QUARTZ_SAND.d50
        plus = (update(S_SHEARED, 0.62, d, tangent=False).S[0] - S_SHEARED) / h
        minus = (S_SHEARED - update(S_SHEARED, 0.62, -d, tangent=False).S[0]) / h
        M[:, j] = 0.5 * (plus + minus)
    assert_blocks_close(res.C[0], M, KERNEL_BLOCKS, 5e-6)


def test_rigid_rotation_keeps_invariants():
    """A pure macro-spin increment rotates sigma and mu without changing invariants."""
    res = update(S_SHEARED, 0.62, np.zeros(7), 0.3)
    S1 = res.S[0]

    def sig(S):
        return np.array([[S[0], S[3]], [S[4], S[1]]])

    a, b = sig(S_SHEARED), sig(S1)
    np.testing.assert_allclose(np.trace(b), np.trace(a), rtol=1e-14)
    np.testing.assert_allclose(np.linalg.det(b), np.linalg.det(a), rtol=1e-13)
    np.testing.assert_allclose(np.sum(b * b), np.sum(a * a), rtol=1e-14)
    np.testing.assert_allclose(S1[2], S_SHEARED[2], rtol=1e-15)
    np.testing.assert_allclose(np.hypot(S1[5], S1[6]), np.hypot(S_SHEARED[5], S_SHEARED[6]),
                               rtol=1e-14)
    assert not np.allclose(S1[:5], S_SHEARED[:5])
    assert res.e[0] == pytest.approx(0.62, abs=1e-15)


@pytest.mark.parametrize("S,e,D,code", [
    (np.array([1e3, 1e3, -1e3, 0, 0, 0, 0.0]), 0.6, np.zeros(7), TENSION),
    (S_ISO, 0.45, np.zeros(7), E_BELOW_ED),
    (S_ISO, 1.25, np.zeros(7), E_ABOVE_EI),
    (S_ISO * np.r_[1, np.nan, 1, 1, 1, 1, 1], 0.6, np.zeros(7), NOT_FINITE),
    (S_ISO, 0.6, np.r_[np.inf, np.zeros(6)], NOT_FINITE),
])
def test_inadmissible_states_are_reported_not_clamped(S, e, D, code):
    res = update(S, e, D, 0.0)
    assert res.status[0] == code
    assert not res.ok and res.failures()[0][0] == 0


def test_failure_reached_during_the_increment_is_reported():
    """A large extension drives the state to tension: reported, never clamped."""
    res = update(S_ISO, 0.6, np.r_[0.05, 0.05, 0.05, 0, 0, 0, 0], 0.0)
    assert res.status[0] != OK


def test_points_are_independent_and_vectorized():
    S = np.vstack([S_ISO, S_SHEARED, S_ISO])
    D = np.vstack([D_POLAR, D_POLAR, np.zeros(7)])
    res = update(S, [0.6, 0.62, 0.6], D, [0.0, 1e-5, 0.0])
    single = update(S_SHEARED, 0.62, D_POLAR, 1e-5)
    np.testing.assert_array_equal(res.S[1], single.S[0])
    np.testing.assert_array_equal(res.C[1], single.C[0])


@pytest.mark.parametrize("scheme,p_cut", [("rk23", 0.0), ("theta", 0.0), ("rk23", 100.0)])
def test_stress_only_update_is_bitwise_the_stress_of_a_tangent_update(scheme, p_cut):
    """The FE layer evaluates the stress alone where no Jacobian follows and relies on
    getting the iterate of an update with the tangent: same sub-steps, status and bits."""
    rng = np.random.default_rng(3)
    n = 400
    p = 10 ** rng.uniform(1.0, 6.5, n)
    S = -p[:, None] * (1.0 + rng.uniform(-0.4, 0.4, (n, 7)) * [1, 1, 1, 0, 0, 0, 0])
    S[:, 3:5] = p[:, None] * rng.uniform(-0.3, 0.3, (n, 2))
    S[:, 5:] = (p * QUARTZ_SAND.d50)[:, None] * rng.uniform(-0.2, 0.2, (n, 2))
    mag = 10 ** rng.uniform(-7, -2, n)
    dE = rng.normal(size=(n, 6)) * mag[:, None] * [1, 1, 1, 1, 1 / QUARTZ_SAND.d50,
                                                    1 / QUARTZ_SAND.d50]
    args = (S, rng.uniform(0.45, 1.0, n), dE, rng.normal(size=n) * mag,
            dataclasses.replace(QUARTZ_SAND, p_cut=p_cut), IntegratorSettings(scheme=scheme))
    full, stress = update_plane_strain(*args, tangent=True), update_plane_strain(*args,
                                                                                 tangent=False)
    assert stress.C is None and stress.C_spin is None
    ok = full.status == OK
    assert 0.5 * n < ok.sum() < n          # mostly admissible, some failures as well
    for name in ("status", "substeps", "below_e_d", "e"):
        np.testing.assert_array_equal(getattr(stress, name), getattr(full, name))
    np.testing.assert_array_equal(stress.S[ok], full.S[ok])


#: strain-rate path with curvature and non-symmetric strain, per unit time (k in 1/m)
POLAR_RATE = np.array([-1.0, 0.4, 0.0, 0.7, -0.3, 60.0, -40.0])


def _reference_polar_path(w, T):
    """solve_ivp end state of POLAR_RATE with spin rate w over time T from S_ISO, e = 0.65."""
    r = POLAR_RATE
    eps = np.array([[r[0], r[3], 0], [r[4], r[1], 0], [0, 0, 0]])
    kap = np.array([r[5], r[6], 0.0])
    W = np.array([[0, w, 0], [-w, 0, 0], [0, 0, 0.0]])
    sol = integrate_path(-P0 * np.eye(3), 0.65, lambda s, m, e: (eps, kap, W), T,
                         QUARTZ_SAND, True, t_eval=[T])
    return to_kernel_layout(sol.y[:, -1])


@pytest.mark.parametrize("scheme", ["rk23", "theta"])
def test_polar_strain_path_matches_independent_integration(scheme):
    """Strain-controlled path with curvature and non-symmetric strain (all polar terms)."""
    w, T, steps = 0.2, 0.02, 100
    S_ref, e_ref = _reference_polar_path(w, T)
    rate_D = POLAR_RATE
    S, e = S_ISO.copy(), 0.65
    settings = IntegratorSettings(scheme=scheme)
    for _ in range(steps):
        res = update(S, e, rate_D * T / steps, w * T / steps, settings=settings, tangent=False)
        assert res.ok
        S, e = res.S[0], res.e[0]
    assert abs(S_ref[5]) > 1.0          # the couple stresses are really exercised
    assert np.abs(S[:5] - S_ref[:5]).max() / np.abs(S_ref[:5]).max() < 1e-3
    assert np.abs(S[5:] - S_ref[5:]).max() / np.abs(S_ref[5:]).max() < 1e-3
    assert abs(e - e_ref) < 1e-10


def test_non_polar_mode_ignores_curvature_and_antisymmetric_strain():
    st = IntegratorSettings(polar=False)
    D1 = np.array([-1e-4, 0.5e-4, 0, 0.3e-4, 0.1e-4, 0.0, 0.0])
    D2 = np.array([-1e-4, 0.5e-4, 0, 0.2e-4, 0.2e-4, 50.0, 10.0])
    a = update(S_ISO, 0.6, D1, settings=st, tangent=False).S
    b = update(S_ISO, 0.6, D2, settings=st, tangent=False).S
    np.testing.assert_allclose(a, b, rtol=1e-14)
    assert a[0, 3] == a[0, 4] and np.all(a[0, 5:] == 0)


def test_hi_options():
    assert HypoplasticParameters(hi="consistent").h_i < QUARTZ_SAND.h_i


def test_spin_is_applied_to_second_order():
    """Regression: a single rotation before the integration made the spin error first
    order in the increment; the symmetric half/half split is second order."""
    w, T = 5.0, 0.02
    S_ref, _ = _reference_polar_path(w, T)
    rate_D = POLAR_RATE
    errors = []
    for n in (10, 30):
        S, e = S_ISO.copy(), 0.65
        for _ in range(n):
            res = update(S, e, rate_D * T / n, w * T / n, tangent=False,
                         settings=IntegratorSettings(tol=1e-9))
            S, e = res.S[0], res.e[0]
        errors.append(np.abs(S[:5] - S_ref[:5]).max() / np.abs(S_ref[:5]).max())
    order = np.log(errors[0] / errors[1]) / np.log(3.0)
    assert order > 1.8, errors


def test_stiffness_floor_is_off_by_default_and_exact_in_its_jacobian():
    low = np.array([-300.0, -200.0, -250.0, 40.0, 30.0, 0.01, 0.0])
    D = np.array([1e-5, -2e-5, 0.0, 1e-5, -0.5e-5, 0.02, 0.01])
    plain = update(low, 0.62, D, 0.0)
    floored_params = dataclasses.replace(QUARTZ_SAND, p_min=1e3)
    floored = update(low, 0.62, D, 0.0, params=floored_params)
    assert plain.ok and floored.ok
    # the floor stiffens the response at p << p_min, and its tangent stays consistent
    assert np.abs(floored.S[0] - low).max() > 2 * np.abs(plain.S[0] - low).max()
    # same settings as the update: its dyadic sub-step schedule is piecewise constant, so
    # tiny perturbations do not switch it (a tight tolerance would, at these low stresses)
    C_fd, _ = _central_difference_tangent(low, 0.62, D, 0.0, IntegratorSettings(), h=1e-10,
                                          params=floored_params)
    assert_blocks_close(floored.C[0], C_fd, KERNEL_BLOCKS, 1e-7)    # measured <= 1.2e-9


def _sheared_fd_tangent(D, **kw):
    """Central differences dS/dD of the update from S_SHEARED, e = 0.62 (step 1e-7 |D|,
    curvature components scaled by 1/d50); ``kw`` go to `update`."""
    h = 1e-7 * np.linalg.norm(D[:5])
    C = np.zeros((7, 7))
    for j in range(7):
        sc = 1.0 if j < 5 else 1.0 / QUARTZ_SAND.d50
        dp, dm = D.copy(), D.copy()
        dp[j] += h * sc
        dm[j] -= h * sc
        C[:, j] = (update(S_SHEARED, 0.62, dp, tangent=False, **kw).S[0]
                   - update(S_SHEARED, 0.62, dm, tangent=False, **kw).S[0]) / (2 * h * sc)
    return C


@pytest.mark.parametrize("scale", [1.0, 30.0, 300.0])
def test_tangent_exact_when_the_update_takes_several_substeps(scale):
    """Regression: continuous rk23 step-size control made the schedule depend smoothly on
    the increment, so the frozen-schedule tangent was not the derivative (Newton became
    linear). Dyadic sub-steps make the schedule piecewise constant."""
    D = D_POLAR * scale
    res = update(S_SHEARED, 0.62, D, 0.0)
    assert res.ok
    assert_blocks_close(res.C[0], _sheared_fd_tangent(D), KERNEL_BLOCKS, 1e-6)   # <= 1e-7


# ---- tension cut-off (HypoplasticParameters.p_cut) ----
CUT = dataclasses.replace(QUARTZ_SAND, p_cut=100.0)
S_LOW = np.array([-10e3, -12e3, -11e3, 500.0, 500.0, 0.2, -0.1])
D_OPEN = np.array([6e-3, 3e-3, 0.0, 3e-4, 3e-4, 0.0, 0.0])    # extension to zero stress


def test_without_cutoff_extension_to_zero_stress_is_the_tension_failure():
    res = update(S_LOW, 0.6, D_OPEN, 0.0)
    assert res.status[0] == TENSION


def test_cutoff_puts_an_opened_point_at_the_apex_with_zero_tangent():
    res = update(S_LOW, 0.6, D_OPEN, 1e-3, params=CUT)
    assert res.ok
    # (the half spin after the integration rotates the isotropic apex: round-off only)
    assert np.allclose(res.S[0], [-100.0, -100.0, -100.0, 0.0, 0.0, 0.0, 0.0], rtol=0, atol=1e-10)
    assert np.all(res.C[0] == 0.0) and np.abs(res.C_spin[0]).max() < 1e-6
    # the void ratio still follows Eq. 2.70
    assert res.e[0] == pytest.approx(1.6 * np.exp(D_OPEN[:3].sum()) - 1.0, rel=1e-14)
    # and a further opening increment keeps it there
    again = update(res.S, res.e, D_OPEN, 0.0, params=CUT)
    assert again.ok and np.allclose(again.S, res.S, rtol=0, atol=1e-10)


def test_cutoff_does_not_change_increments_that_stay_above_it():
    D = 0.2 * D_OPEN
    plain, cut = update(S_LOW, 0.6, D, 2e-4), update(S_LOW, 0.6, D, 2e-4, params=CUT)
    assert -plain.S[0, :3].sum() / 3 > 5 * CUT.p_cut
    assert np.array_equal(plain.S, cut.S) and np.array_equal(plain.C, cut.C)


def test_compression_from_the_apex_follows_the_law_with_a_consistent_tangent():
    apex = np.array([-100.0, -100.0, -100.0, 0.0, 0.0, 0.0, 0.0])
    D = np.array([-2e-4, -1e-4, 0.0, 0.5e-4, 0.3e-4, 0.02, 0.0])
    cut, plain = update(apex, 0.6, D, 0.0, params=CUT), update(apex, 0.6, D, 0.0)
    assert cut.ok and -cut.S[0, :3].sum() > 3 * 100.0
    assert np.array_equal(cut.S, plain.S)
    C_fd, _ = _central_difference_tangent(apex, 0.6, D, 0.0, IntegratorSettings(), h=1e-10,
                                          params=CUT)
    assert_blocks_close(cut.C[0], C_fd, KERNEL_BLOCKS, 1e-7)    # measured <= 1.2e-8


def test_dense_point_opened_to_the_apex_is_flagged_by_where_it_crosses_e_d():
    """A point admissible at 2 kPa (e_d = 0.502) pulled apart: e_d(p) rises faster than e
    as p drops. With the cut-off on, f_d = 0 below e_d: e = 0.505 crosses e_d(p) at 610 Pa,
    within DENSE_CUTOFF_FACTOR p_cut = 1 kPa (flag near the apex); e = 0.503 crosses it at
    1.42 kPa (flag beyond, counted as such). The law as written reports it."""
    S = np.array([-2e3, -2e3, -2e3, 0, 0, 0, 0])
    D = np.array([0.0, 3e-3, 0, 0, 0, 0, 0])
    res = update(S, 0.505, D, 0.0, params=CUT)
    assert res.ok and -res.S[0, :3].sum() / 3 < 300.0       # unloaded from 2 kPa
    assert res.below_e_d[0] == BELOW_ED_NEAR_APEX and res.n_below_e_d == 1
    assert res.n_below_e_d_far == 0
    far = update(S, 0.503, D, 0.0, params=CUT)
    assert far.ok and far.below_e_d[0] == BELOW_ED_FAR and far.n_below_e_d_far == 1
    assert update(S, 0.503, D, 0.0).status[0] == E_BELOW_ED
    # below e_d the tangent is still the derivative of the update (f_d = 0 there)
    S_dense = np.array([-3e2, -4e2, -3.5e2, 20.0, 20.0, 0.0, 0.0])
    D_small = np.array([-1e-5, 2e-5, 0.0, 1e-5, 1e-5, 0.0, 0.0])
    dense = update(S_dense, 0.503, D_small, 0.0, params=CUT)
    assert dense.ok and dense.below_e_d[0] == BELOW_ED_NEAR_APEX
    C_fd, _ = _central_difference_tangent(S_dense, 0.503, D_small, 0.0, IntegratorSettings(),
                                          h=1e-10, params=CUT)
    # mu = 0 and no curvature increment: mu stays 0 and sigma is even in kappa, so these
    # blocks are zero; the floor is the round-off of the differences, eps |S| / (2 h d50)
    zero = {"dsigma/dkappa (Pa m)": 1e-9, "dmu/deps (N/m)": 1e-9}
    assert_blocks_close(dense.C[0], C_fd, KERNEL_BLOCKS, 1e-7, zero=zero)   # measured 2e-10


def _iso(p):
    return np.array([-p, -p, -p, 0.0, 0.0, 0.0, 0.0])


def test_dense_state_far_from_the_apex_is_flagged_with_the_cutoff_on():
    """e < e_d(p) at 500 kPa (e_d = 0.441) and just above DENSE_CUTOFF_FACTOR p_cut: the
    cut-off evaluates them with f_d = 0 but flags them BELOW_ED_FAR (a run reports the
    count); a state given and a state reached alike. Without the cut-off they fail."""
    p_edge = 1.2 * DENSE_CUTOFF_FACTOR * CUT.p_cut
    assert 0.43 < CUT.limit_void_ratios(-3 * 500e3)[2] and 0.45 < CUT.limit_void_ratios(-3 * p_edge)[2]
    S = np.vstack([_iso(500e3), _iso(p_edge), _iso(500e3)])
    D = np.vstack([np.zeros(7), np.zeros(7), 1e-4 * np.r_[-1, 0.5, 0, 0.3, 0.3, 0, 0]])
    res = update(S, [0.43, 0.45, 0.43], D, 0.0, params=CUT)
    assert res.ok and list(res.below_e_d) == [BELOW_ED_FAR] * 3 and res.n_below_e_d_far == 3
    assert np.all(update(S, [0.43, 0.45, 0.43], D, 0.0).status == E_BELOW_ED)
    # a point admissible at 500 kPa (e = 0.445) that an extension takes below e_d
    reached = update(_iso(500e3), 0.445, 1e-3 * np.r_[1, 1, 1, 0, 0, 0, 0], 0.0, params=CUT)
    assert reached.ok and reached.below_e_d[0] == BELOW_ED_FAR


def test_dense_state_near_the_apex_is_accepted_and_counted():
    """e < e_d(p) at p = 2 p_cut and 0.9 DENSE_CUTOFF_FACTOR p_cut: admissible with f_d = 0
    and flagged near the apex in PointUpdate.below_e_d; the admissible point next to them
    is not flagged, the dense one at 500 kPa is flagged beyond."""
    p_near = 0.9 * DENSE_CUTOFF_FACTOR * CUT.p_cut
    S = np.vstack([_iso(2 * CUT.p_cut), _iso(p_near), _iso(100e3), _iso(500e3)])
    e = [0.45, 0.45, 0.6, 0.43]
    D = np.zeros((4, 7))
    D[0] = 1e-6 * np.r_[-1, 0.5, 0, 0.3, 0.3, 100.0, 0]        # stays below 10 p_cut
    res = update(S, e, D, 0.0, params=CUT)
    assert list(res.status) == [OK, OK, OK, OK]
    assert list(res.below_e_d) == [BELOW_ED_NEAR_APEX] * 2 + [0, BELOW_ED_FAR]
    assert res.n_below_e_d == 3 and res.n_below_e_d_far == 1
    assert -res.S[0, :3].sum() / 3 < DENSE_CUTOFF_FACTOR * CUT.p_cut
    # the law as written (p_cut = 0) reports every state below e_d
    assert list(update(S, e, D, 0.0).status) == [E_BELOW_ED, E_BELOW_ED, OK, E_BELOW_ED]


def test_cutoff_needs_the_rk23_scheme():
    with pytest.raises(ValueError, match="p_cut"):
        update(S_LOW, 0.6, D_OPEN, 0.0, params=CUT, settings=IntegratorSettings(scheme="theta"))


def test_loose_stress_free_point_compacts_without_stress_until_e_i():
    apex = np.array([-100.0, -100.0, -100.0, 0.0, 0.0, 0.0, 0.0])
    e_loose = 1.25                                   # above e_i(p_cut) = 1.194
    e_i = CUT.limit_void_ratios(-300.0)[0]
    assert update(apex, e_loose, np.zeros(7)).status[0] == E_ABOVE_EI   # law as written
    zero = update(apex, e_loose, np.zeros(7), params=CUT)
    assert zero.ok and np.all(zero.C == 0.0)
    small = -np.array([1e-3, 1e-3, 0.0, 0, 0, 0, 0])   # e stays above e_i
    res = update(apex, e_loose, small, params=CUT)
    assert res.ok and res.e[0] > e_i
    assert np.allclose(res.S[0], apex, rtol=0, atol=1e-10) and np.all(res.C[0] == 0.0)
    large = 20 * small                               # compacts past e_i: contact again
    res = update(apex, e_loose, large, params=CUT)
    assert res.ok and res.e[0] < e_i
    assert -res.S[0, :3].sum() > 10 * 3 * CUT.p_cut


# ---- the sub-step schedule kept within an increment (point_update.update(schedule=...)) ----
def _schedule_of(res):
    m = int(res.schedule[0, 0])
    return tuple(res.schedule[0, SCHEDULE_H0:SCHEDULE_H0 + m])


def _first_switch(S, e, D, scales):
    """Index i where the adaptive schedule of ``D * scales[i + 1]`` differs from that of
    ``D * scales[i]`` (both kept), or None."""
    prev = _schedule_of(update(S, e, D * scales[0], tangent=False))
    for i in range(len(scales) - 1):
        now = _schedule_of(update(S, e, D * scales[i + 1], tangent=False))
        if prev and now and now != prev:
            return i
        prev = now
    return None


def test_a_followed_schedule_is_bitwise_the_adaptive_update_it_came_from():
    D = D_POLAR * 100.0
    adaptive = update(S_SHEARED, 0.62, D, 0.01)
    assert adaptive.ok and adaptive.substeps[0] >= 3 and _schedule_of(adaptive)
    followed = update(S_SHEARED, 0.62, D, 0.01, schedule=adaptive.schedule)
    for name in ("S", "e", "C", "C_spin", "substeps", "schedule"):
        assert np.array_equal(getattr(followed, name), getattr(adaptive, name)), name


def test_a_followed_schedule_makes_the_update_smooth_where_adaptive_switches():
    """Across a switch of the adaptive schedule the adaptive update jumps (its first-order
    Taylor remainder is of the order of the tolerance); with the schedule of the left
    point kept it is smooth (remainder of second order) and its tangent is exact."""
    scales = np.linspace(100.0, 130.0, 301)
    i = _first_switch(S_SHEARED, 0.62, D_POLAR, scales)
    assert i is not None, "no switch of the adaptive schedule in the scanned range"
    lo, hi = scales[i], scales[i + 1]
    left_schedule = _schedule_of(update(S_SHEARED, 0.62, D_POLAR * lo, tangent=False))
    for _ in range(20):   # narrow the switch down to a relative width of about 1e-9
        mid = 0.5 * (lo + hi)
        if _schedule_of(update(S_SHEARED, 0.62, D_POLAR * mid, tangent=False)) == left_schedule:
            lo = mid
        else:
            hi = mid
    left, right = D_POLAR * lo, D_POLAR * hi
    base = update(S_SHEARED, 0.62, left, 0.0)
    follow = update(S_SHEARED, 0.62, right, 0.0, schedule=base.schedule)
    adapt = update(S_SHEARED, 0.62, right, 0.0)
    assert _schedule_of(follow) == _schedule_of(base) != _schedule_of(adapt)
    linear = base.S[0] + base.C[0] @ (right - left)
    scale = np.linalg.norm(follow.S[0] - base.S[0])
    rem_follow = np.linalg.norm(follow.S[0] - linear) / scale
    rem_adapt = np.linalg.norm(adapt.S[0] - linear) / scale
    # measured: 1.0e-5 against 1.8e4 (the jump is of the order of the tolerance, the
    # step of the bracket 1e-9 relative)
    assert rem_follow < 1e-2 * rem_adapt, (rem_follow, rem_adapt)
    # the tangent of a followed update is its derivative (schedule held)
    assert_blocks_close(follow.C[0], _sheared_fd_tangent(right, schedule=base.schedule),
                        KERNEL_BLOCKS, 1e-6)


def test_a_schedule_that_misses_the_tolerance_is_adapted_again():
    """One sub-step over the whole increment, given as the schedule of that very
    increment (so within reach) where rk23 needs several: the point re-adapts from the
    start, bitwise the adaptive update, and returns the adaptive schedule."""
    large = D_POLAR * 300.0
    adaptive = update(S_SHEARED, 0.62, large, 0.0)
    assert adaptive.substeps[0] > 1
    one_step = adaptive.schedule.copy()
    one_step[0, 0] = 1.0
    one_step[0, SCHEDULE_H0] = 1.0
    given = update(S_SHEARED, 0.62, large, 0.0, schedule=one_step)
    for name in ("S", "e", "C", "C_spin", "substeps", "schedule"):
        assert np.array_equal(getattr(given, name), getattr(adaptive, name)), name


def test_a_schedule_is_followed_only_near_the_increment_it_was_made_for():
    """The one-sub-step schedule of a small increment is not followed at 300 times that
    increment (out of reach: the point adapts), and is followed 1 % away (in reach)."""
    small = update(S_SHEARED, 0.62, D_POLAR, 0.0)
    assert _schedule_of(small) == (1.0,)
    far = update(S_SHEARED, 0.62, D_POLAR * 300.0, 0.0, schedule=small.schedule)
    assert np.array_equal(far.S, update(S_SHEARED, 0.62, D_POLAR * 300.0, 0.0).S)
    assert far.substeps[0] > 1
    near = update(S_SHEARED, 0.62, D_POLAR * 1.01, 0.0, schedule=small.schedule)
    assert near.substeps[0] == 1 and _schedule_of(near) == (1.0,)
    assert np.array_equal(near.schedule[0, 1:SCHEDULE_H0], small.schedule[0, 1:SCHEDULE_H0])


def test_a_schedule_of_the_wrong_shape_is_refused():
    res = update(S_SHEARED, 0.62, D_POLAR, 0.0)
    with pytest.raises(ValueError, match="schedule must have shape"):
        update(S_SHEARED, 0.62, D_POLAR, 0.0, schedule=res.schedule[:, :3])
