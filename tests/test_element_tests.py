"""Element tests on the kernel against an independent solve_ivp integration."""

import numpy as np
import pytest

from hypoplastic_reference import integrate_path, mixed_rate, rates, to_kernel_layout
from soilbag_fenicsx import element_test as et
from soilbag_fenicsx.material import QUARTZ_SAND, HypoplasticParameters, density_factor

P0 = 100e3

# fsolve in the reference warns on the first right-hand side at the isotropic start, where
# the |D| term is not differentiable; the tolerances below show the solves converge.
pytestmark = pytest.mark.filterwarnings("ignore:The iteration is not making good progress")


def _spin(w):
    return np.array([[0, w, 0], [-w, 0, 0], [0, 0, 0.0]])


def _reference(test, e0, strain, steps, par=QUARTZ_SAND, polar=False):
    """solve_ivp twin of element_test.run at the same output strains."""
    t_eval = np.linspace(0.0, strain, steps + 1)
    Z = np.zeros(3)
    if test == "biaxial":
        def build(x):
            return np.diag([x[0], -1.0, 0.0]), Z, np.zeros((3, 3))
        fn = mixed_rate(1, build, [(0, 0)], par, polar)
    elif test == "triaxial":
        def build(x):
            return np.diag([x[0], -1.0, x[1]]), Z, np.zeros((3, 3))
        fn = mixed_rate(2, build, [(0, 0), (2, 2)], par, polar)
    elif test == "simple_shear":
        def build(x):
            w = x[1] if polar else 0.0
            eps = np.array([[0, 1.0 + w, 0], [-w, x[0], 0], [0, 0, 0]])
            return eps, Z, _spin(0.5)
        if polar:
            # sigma22 rate zero and (sigma12 - sigma21) rate zero
            def fn(sig, mu, e, _x=[np.zeros(2)]):
                from scipy.optimize import fsolve

                def cond(xv):
                    ds, _, _ = rates(sig, mu, e, *build(xv), par, polar)
                    return [ds[1, 1], ds[0, 1] - ds[1, 0]]
                _x[0] = fsolve(cond, _x[0], xtol=1e-13)
                return build(_x[0])
        else:
            fn = mixed_rate(1, lambda x: build(np.array([x[0], 0.0])), [(1, 1)], par, polar)
    else:
        raise AssertionError(test)
    sol = integrate_path(-P0 * np.eye(3), e0, fn, strain, par, polar, t_eval=t_eval)
    S, e = to_kernel_layout(sol.y)
    return S.T, e


@pytest.mark.parametrize("test,e0,strain", [
    ("biaxial", 0.60, 0.08),     # dense: peak then softening
    ("biaxial", 0.85, 0.08),     # loose: contractant hardening
    ("triaxial", 0.60, 0.08),
    ("simple_shear", 0.60, 0.15),
])
def test_element_test_matches_independent_integration(test, e0, strain):
    steps = 160
    rec = et.run(test, e0, P0, strain, steps=steps, polar=False)
    S_ref, e_ref = _reference(test, e0, strain, steps)
    scale = np.max(np.abs(S_ref[:, :5]), axis=1)
    rel = np.max(np.abs(rec.S[:, :5] - S_ref[:, :5]), axis=1) / scale
    assert rel.max() < 1e-3, f"max relative stress error {rel.max():.2e}"
    # e: the kernel holds the solved free strain rates constant over each of the 160 steps,
    # the reference lets them vary continuously; this first-order difference of the mixed
    # control (not of the point integrator) reaches 4e-6 in simple shear, hence 1e-5.
    assert np.max(np.abs(rec.e - e_ref)) < 1e-5
    phi_ref = et.mobilized_friction_angle(S_ref)
    assert abs(rec.peak_phi_m - phi_ref.max()) < 0.05


def test_polar_simple_shear_matches_independent_integration():
    """Polar simple shear: the Cosserat rotation is solved for (s12 = s21)."""
    steps, strain = 120, 0.12
    rec = et.run("simple_shear", 0.60, P0, strain, steps=steps, polar=True)
    S_ref, _ = _reference("simple_shear", 0.60, strain, steps, polar=True)
    scale = np.max(np.abs(S_ref[:, :5]), axis=1)
    rel = np.max(np.abs(rec.S[:, :5] - S_ref[:, :5]), axis=1) / scale
    assert rel.max() < 1e-3
    assert abs(rec.peak_phi_m - et.mobilized_friction_angle(S_ref).max()) < 0.05


def test_isotropic_compression_stays_on_ei_line_with_consistent_hi():
    """Eq. 2.41: from e = e_i the state follows e_i(p) exactly only with the consistent h_i."""
    par = HypoplasticParameters(hi="consistent")
    p0 = 10e3
    ei0, _, _ = par.limit_void_ratios(-3 * p0)
    rec = et.run("isotropic", float(ei0), p0, 0.05, steps=100, params=par)
    ei, _, _ = par.limit_void_ratios(rec.S[:, 0] + rec.S[:, 1] + rec.S[:, 2])
    assert np.max(np.abs(rec.e / ei - 1.0)) < 1e-6
    # the thesis form of Eq. 2.39, (3 + sin phi_c), leaves the e_i line (the DESIGN 4.1 trap)
    thesis = et.run("isotropic", float(ei0), p0, 0.05, steps=100)
    ei_t, _, _ = QUARTZ_SAND.limit_void_ratios(thesis.S[:, :3].sum(axis=1))
    assert np.max(np.abs(thesis.e / ei_t - 1.0)) > 1e-3


def _norm_ratio(S):
    """||sigma_hat^d|| / a_hat (Eq. 2.42 evaluated independently)."""
    tr = S[:3].sum()
    sh = np.array([[S[0], S[3], 0], [S[4], S[1], 0], [0, 0, S[2]]]) / tr
    shd = sh - np.eye(3) / 3
    ssd = 0.5 * (shd + shd.T)
    c = np.sum(ssd**2)
    cos3 = -np.sqrt(6) * np.trace(ssd @ ssd @ ssd) / c**1.5
    s = np.sin(np.radians(QUARTZ_SAND.phi_c))
    a = s / (3 - s) * (np.sqrt((8 / 3 - 3 * c + np.sqrt(1.5) * c**1.5 * cos3)
                               / (1 + np.sqrt(1.5) * c**0.5 * cos3)) - np.sqrt(c))
    return np.linalg.norm(shd) / a


def test_long_shearing_tends_to_critical_state():
    """Monotonic simple shear to gamma = 3 from a dense and a loose state: f_d -> 1 (e -> e_c)
    from both sides, ||sigma_hat^d|| -> a_hat and one stationary phi_m. The approach is
    asymptotic (at gamma = 3: f_d = 0.994 dense, 1.003 loose), hence the tolerances."""
    dense = et.run("simple_shear", 0.60, P0, 3.0, steps=1000)
    loose = et.run("simple_shear", 0.85, P0, 3.0, steps=1000)
    fd = [density_factor(r.e[-1], r.S[-1, :3].sum(), QUARTZ_SAND) for r in (dense, loose)]
    assert fd[0] < 1.0 < fd[1]
    assert max(abs(f - 1.0) for f in fd) < 0.01
    for r in (dense, loose):
        assert abs(_norm_ratio(r.S[-1]) - 1.0) < 0.01
    assert abs(dense.phi_m[-1] - loose.phi_m[-1]) < 0.5


def test_polar_reduces_to_non_polar_under_coaxial_deformation():
    for test in ("biaxial", "triaxial", "oedometer"):
        a = et.run(test, 0.6, P0, 0.05, steps=50, polar=False)
        b = et.run(test, 0.6, P0, 0.05, steps=50, polar=True)
        np.testing.assert_allclose(b.S, a.S, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(b.S[:, 5:], 0.0)


def test_mixed_control_newton_converges_fast():
    """Quadratic convergence of the mixed control on the consistent tangent."""
    rec = et.run("biaxial", 0.6, P0, 0.05, steps=50)
    assert rec.iterations[1:].max() <= 4


@pytest.mark.parametrize("kwargs,name", [
    (dict(test="cube"), "test"),
    (dict(p0=-1.0), "p0"),
    (dict(strain=0.0), "strain"),
    (dict(steps=0), "steps"),
    (dict(e0=0.3), "e0"),
    (dict(e0=1.5), "e0"),
])
def test_bad_element_test_input(kwargs, name):
    args = dict(test="biaxial", e0=0.6, p0=P0, strain=0.05)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        et.run(**args)


@pytest.mark.parametrize("steps", [20, 40])
def test_polar_simple_shear_with_large_steps_on_loose_sand(steps):
    """Regression: the mixed control used to start from omega = 0 and diverge for loose
    sand with large steps; the exact first-step rotation -gamma/2 is now the predictor."""
    rec = et.run("simple_shear", 0.85, P0, 1.0, steps=steps, polar=True)
    assert rec.iterations[1:].max() <= 6
    ref = et.run("simple_shear", 0.85, P0, 1.0, steps=steps, polar=False)
    np.testing.assert_allclose(rec.S[:, :5], ref.S[:, :5], rtol=1e-8, atol=1e-6)
