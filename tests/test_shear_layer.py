"""The 1D Cosserat column and the sheared layer of thesis chapter 3 (case 1).

Elastic verification: the column with linear Cosserat elasticity against the closed form
of the sheared layer, here with the boundary conditions of the thesis layer: top
(x2 = h) u1 = 0, omega = 0; base (x2 = 0) u1 = U, mu32 = 0 (omega free). With
sigma12 = tau constant and the moment balance mu32' = sigma12 - sigma21:

    u1' = (tau - 2 Gc omega) / (G + Gc),
    B omega'' - k^2 B omega = 2 Gc tau / (G + Gc),   k^2 = 4 G Gc / (B (G + Gc)),

omega = A cosh(k x2) + C sinh(k x2) - tau / (2 G) with omega'(0) = 0, omega(h) = 0 and
u1(h) - u1(0) = -U fixing A, C, tau (the 2D test tests/test_fem_cosserat_elastic.py has the
same equations with the fixed end at the base).
"""

import sys
from pathlib import Path

import numpy as np
import pytest

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx; also when run under mpirun)
import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402
from mpi4py import MPI

from soilbag_fenicsx.fem.column import CosseratColumn, interval_column
from soilbag_fenicsx.fem.stepping import StepControl, run_steps
from soilbag_fenicsx.material import LinearCosseratElastic
from fd_jacobian import central_difference_jacobian  # noqa: E402
from mpi_run import needs_mpirun, print_result, run_on_ranks  # noqa: E402


G, GC, BEND, LAM = 10e6, 5e6, 10e6 * (2e-3) ** 2, 10e6   # Pa, Pa, N, Pa: 1/k = 1.7 mm
H, U, P_TOP = 0.02, 1e-4, 1e3


def coefficients():
    """(A, C, tau, k) of the closed form (see module docstring)."""
    k = np.sqrt(4 * G * GC / (BEND * (G + GC)))
    ch, sh = np.cosh(k * H), np.sinh(k * H)
    M = np.array([[0.0, k, 0.0],                                   # omega'(0) = 0
                  [ch, sh, -1 / (2 * G)],                          # omega(h) = 0
                  # u1(h) - u1(0) = [tau h - 2 Gc int_0^h omega] / (G + Gc) = -U
                  [-2 * GC * sh / k, -2 * GC * (ch - 1) / k, H + GC * H / G]])
    A, C, tau = np.linalg.solve(M, [0.0, 0.0, -U * (G + GC)])
    return A, C, tau, k


def profiles(lib):
    A, C, tau, k = coefficients()

    def omega(y):
        return A * lib.cosh(k * y) + C * lib.sinh(k * y) - tau / (2 * G)

    def u1(y):
        iw = A / k * lib.sinh(k * y) + C / k * (lib.cosh(k * y) - 1) - tau * y / (2 * G)
        return U + (tau * y - 2 * GC * iw) / (G + GC)

    return u1, omega


def elastic_column(n, w_degree, comm=MPI.COMM_WORLD):
    """Solve the elastic column (small strain, zero initial stress, top pressure P_TOP);
    returns the relative L2 errors of u1, omega, u2 and the largest deviations of
    sigma12 from tau and of sigma22 from -P_TOP, all relative."""
    msh = interval_column(comm, H, n)
    law = LinearCosseratElastic(lam=LAM, G=G, Gc=GC, B=BEND)
    P = CosseratColumn(msh, law, np.zeros(7), 0.6, large=False, w_degree=w_degree)
    U1, U2, Om = P.u_space(0), P.u_space(1), P.omega_space
    P.add_bc(U1, P.end_dofs(U1, "base")[0], rate=1.0)
    P.add_bc(U2, P.end_dofs(U2, "base")[0])
    P.add_bc(U1, P.end_dofs(U1, "top")[0])
    P.add_bc(Om, P.end_dofs(Om, "top")[0])
    P.add_traction(lambda lam: -P_TOP, "top")
    run_steps(P, U, StepControl(U, U / 2, U))   # linear: one increment
    dx = ufl.dx(domain=msh, metadata={"quadrature_degree": 10})
    y = ufl.SpatialCoordinate(msh)[0]
    ex_u1, ex_om = profiles(ufl)

    def l2(expr):
        return np.sqrt(comm.allreduce(fem.assemble_scalar(fem.form(expr**2 * dx))))

    u2_exact = -P_TOP * y / (LAM + 2 * G)
    tau = coefficients()[2]
    return dict(
        u1=l2(P.u[0] - ex_u1(y)) / l2(ex_u1(y)),
        omega=l2(P.omega - ex_om(y)) / l2(ex_om(y)),
        u2=l2(P.u[1] - u2_exact) / l2(u2_exact),
        tau=comm.allreduce(float(np.abs(P.S_n[:, 3] / tau - 1).max()), op=MPI.MAX),
        s22=comm.allreduce(float(np.abs(P.S_n[:, 1] / -P_TOP - 1).max()), op=MPI.MAX),
    )


@pytest.mark.parametrize("w_degree", [2, 1])
def test_elastic_column_converges_to_closed_form(w_degree):
    errs = [elastic_column(n, w_degree) for n in (8, 16, 32)]
    e_u = np.array([e["u1"] for e in errs])
    e_om = np.array([e["omega"] for e in errs])
    rate_u = np.log2(e_u[:-1] / e_u[1:])
    rate_om = np.log2(e_om[:-1] / e_om[1:])
    if w_degree == 2:
        # all P2: third order in L2 (measured rates 2.86, 2.96 for both fields); errors at
        # n = 16 (element 1.25 mm against 1/k = 1.7 mm): 2.3e-5 (u1), 4.7e-4 (omega)
        assert rate_u[-1] > 2.8 and rate_om[-1] > 2.8, (e_u, e_om)
        assert e_u[1] < 5e-5 and e_om[1] < 1e-3
    else:
        # P1 rotation limits both fields to second order (measured 1.98/2.00, 1.90/1.97)
        assert rate_u[-1] > 1.9 and rate_om[-1] > 1.9, (e_u, e_om)
        assert e_u[1] < 1e-3 and e_om[1] < 1.5e-2
    for e in errs:
        # P2 displacements: linear u2 exact, and both tractions hold at every quadrature
        # point (not only on element average): sigma22 = -p to round-off
        assert e["u2"] < 1e-12 and e["s22"] < 1e-11
    # sigma12 is uniform; its value converges with the fields (all P2: exact to round-off)
    assert errs[-1]["tau"] < (1e-10 if w_degree == 2 else 5e-4)


@pytest.mark.parametrize("polar,large", [(True, True), (True, False), (False, True)])
def test_column_jacobian_matches_finite_differences(polar, large):
    """Assembled Jacobian (UFL part with the stress fixed + material part C dE' +
    C_spin dW') against central differences of the residual, at a random small increment
    (one RK sub-step everywhere, so the discrete update is smooth there)."""
    from soilbag_fenicsx.material import HypoplasticLaw, IntegratorSettings

    law = HypoplasticLaw(settings=IntegratorSettings(polar=polar))
    S0 = np.array([-120e3, -100e3, -90e3, 5e3, 4e3, 1.0, -0.5])
    P = CosseratColumn(interval_column(MPI.COMM_SELF, 0.02, 3), law, S0, 0.62, large=large)
    P.add_traction(lambda lam: -100e3 * (1 + lam), "top")
    P.prepare(0.0, 0.1)
    problem = P._snes_problem
    snes, x, b, A = problem.solver, problem.x, problem.b, problem.A
    x0 = 1e-7 * np.random.default_rng(1).standard_normal(x.getLocalSize())
    x.setArray(x0)
    snes.computeFunction(x, b)
    snes.computeJacobian(x, A)
    J = A.convert("dense").getDenseArray()
    Jfd = central_difference_jacobian(snes, x, b, x0, lambda j: 1e-11)
    assert np.abs(J - Jfd).max() < 1e-7 * np.abs(Jfd).max()    # measured 1.5e-9 to 4e-9


@pytest.mark.parametrize("polar", [True, False])
def test_homogeneous_column_equals_simple_shear_element_test(polar):
    """Both ends free to rotate (no omega condition, mu32 = 0 on both ends) and an
    isotropic start: the column stays homogeneous and, in small strain, is the simple-shear
    element test (du1/dx2 = d per step, d11 = d33 = 0, sigma22 = -p0, polar: s12 = s21)
    driven through the FE residual instead of the mixed-control Newton."""
    from soilbag_fenicsx import element_test as et
    from soilbag_fenicsx.material import HypoplasticLaw, IntegratorSettings

    h0, gamma, steps, p0 = 0.02, 0.05, 25, 100e3
    settings = IntegratorSettings(polar=polar, tol=1e-7)
    S0 = np.zeros(7)
    S0[:3] = -p0
    P = CosseratColumn(interval_column(MPI.COMM_WORLD, h0, 3), HypoplasticLaw(settings=settings),
                       S0, 0.6, large=False)
    U1, U2 = P.u_space(0), P.u_space(1)
    P.add_bc(U1, P.end_dofs(U1, "base")[0], rate=-1.0)   # du1/dx2 = +d lambda / h0
    P.add_bc(U2, P.end_dofs(U2, "base")[0])
    P.add_bc(U1, P.end_dofs(U1, "top")[0])
    P.add_traction(lambda lam: -p0, "top")
    # every Newton iterate adapts its own sub-steps, as the element test's Newton does:
    # with the schedule of an increment's first iterate kept, the two Newton paths keep
    # different schedules and agree only to the kernel tolerance (4.5e-9 p0 measured)
    P.material_points.reuse_schedule = False
    states = []
    d = gamma * h0 / steps
    run_steps(P, gamma * h0, StepControl(d, d / 8, d, grow=1.0),
              on_commit=lambda lam, rec: states.append((P.S_n.copy(), P.e_n.copy())))
    rec = et.run("simple_shear", 0.6, p0, gamma, steps=steps, polar=polar, settings=settings)
    assert len(states) == steps
    for k, (S, e) in enumerate(states):
        assert np.abs(S - rec.S[k + 1]).max() < 1e-9 * p0        # measured 9e-11 p0
        assert np.abs(e - rec.e[k + 1]).max() < 1e-12


# ----- the hypoplastic layer (thesis section 3.2, case 1) -------------------------------
H0, P0 = 0.04, 100e3


def shear(d50, end, profiles_at=(), comm=MPI.COMM_WORLD, steps_per_h0=250):
    """The thesis layer (e0 = 0.6, p0 = 100 kPa, elements 1.25 mm) sheared to u1B/h0 =
    ``end`` with increments of at most h0/steps_per_h0 (the demo uses h0/1000: the
    measures below move by < 0.1 d50, 0.02 deg, 0.003 in e between the two)."""
    from soilbag_fenicsx.scenes.shear_layer import ShearColumn, thesis_law

    scene = ShearColumn(thesis_law(d50), 0.6, P0, h0=H0, comm=comm)
    d = H0 / steps_per_h0
    res = scene.run(end * H0, StepControl(d, H0 * 1e-7, d),
                    profiles_at=[t * H0 for t in profiles_at])
    return scene, res


@pytest.fixture(scope="module")
def base_case():
    """e0 = 0.6, d50 = 1 mm, p0 = 100 kPa to the thesis u1B/h0 = 1.4 (about 4 s)."""
    return shear(1e-3, 1.4, profiles_at=(0.2, 0.7))


def _solid_volume(scene):
    C = scene.column
    eq = C.rule.function((), "e")
    C.rule.write(eq, C.e_n)
    return C.comm.allreduce(fem.assemble_scalar(fem.form(1 / (1 + eq) * C.rule.dx)))


def test_layer_equilibrium_and_newton(base_case):
    """sigma22 = -p0 and a uniform sigma12 at every quadrature point (P2 displacements,
    see fem/column.py), at every stored state; quadratic Newton throughout, also after
    the peak (softening), without a single cut-back."""
    scene, res = base_case
    h = res.history.arrays()
    assert np.abs(h["sigma22"] / -P0 - 1).max() < 1e-12
    for pr in res.profiles:
        assert np.abs(pr.S[:, 1] / -P0 - 1).max() < 1e-12    # measured < 1e-13
        assert np.ptp(pr.S[:, 3]) < 1e-12 * P0
    assert all(r["converged"] for r in res.log.rows)
    assert h["iterations"][1:].max() <= 6                     # measured 5, mean 3.1
    # updated Lagrangian: the solid volume int dx2 / (1 + e) is conserved (measured 1.7e-5
    # after a height change of 3.3 %; the P1 node motion cannot follow the P2 stretch
    # inside an element exactly)
    from soilbag_fenicsx.scenes.shear_layer import ShearColumn, thesis_law

    fresh = ShearColumn(thesis_law(1e-3), 0.6, P0, h0=H0)
    assert abs(_solid_volume(scene) / _solid_volume(fresh) - 1) < 1e-4
    assert 1.02 < h["h"][-1] / H0 < 1.05                      # dilatancy: measured 1.033


def test_phi_m_peaks_then_tends_to_the_critical_state(base_case):
    """phi_m = arctan(sigma12/sigma22) peaks early and decreases monotonically towards a
    stationary value. Reference: the stationary phi_m of the simple-shear element test
    (d11 = d33 = 0 as in the layer) at gamma = 3 from dense and loose states, 28.66-29.02
    deg. The band still softens at u1B/h0 = 1.4 (-0.4 deg per h0, measured) and carries
    couple stresses, which the thesis (Appendix B) names as the cause of the deviation of
    the stationary phi_m from phi_c; both keep phi_m above the element value, so the
    tolerance is one-sided: within 2 deg above it (measured 30.33 vs 28.84), and within
    1 deg of phi_c = 30 deg ("close to the critical friction angle", section 3.2.1)."""
    from soilbag_fenicsx import element_test as et

    _, res = base_case
    h = res.history.arrays()
    x, phi = h["u1B"] / H0, h["phi_m"]
    i = int(np.argmax(phi))
    assert 31.0 < phi[i] < 34.0 and x[i] < 0.2                # measured 32.35 at 0.08
    assert np.all(np.diff(phi[i:]) < 1e-9)                    # no recovery after the peak
    ref = []
    for e0 in (0.6, 0.85):
        S = et.run("simple_shear", e0, P0, 3.0, steps=1000, polar=True).S[-1]
        ref.append(np.degrees(np.arctan(abs(S[3] / S[1]))))   # gamma > 0 there: s12 > 0
    phi_cs = float(np.mean(ref))
    assert abs(ref[0] - ref[1]) < 0.5
    assert phi_cs < phi[-1] < phi_cs + 2.0
    assert abs(phi[-1] - 30.0) < 1.0
    assert phi[i] - phi[-1] > 1.5
    slope = (phi[-1] - np.interp(1.2, x, phi)) / 0.2
    assert -1.0 < slope <= 0.0                                # nearly stationary


def test_band_at_the_base_reaches_the_critical_void_ratio(base_case):
    """The band sits on the base (zero couple stress there, omega largest there); at its
    centre (peak shear strain rate) e tends to e_c of Eq. 2.41 at the local stress trace:
    |e - e_c| 0.09 at u1B/h0 = 0.2, 0.002 at 0.7, 2e-4 at 1.4 (measured). The band is
    resolved: about 4.4 d50 = 3.5 elements of 1.25 mm by the strain rate (converged: the
    same to 0.01 d50 on 0.3125 mm); omega falls to a tenth of its base value within
    about 7.5 mm (6 elements)."""
    scene, res = base_case
    bands = [scene.band(pr) for pr in res.profiles]
    gaps = [abs(b.e_center - b.e_c_center) for b in bands]
    assert gaps[0] > gaps[1] > gaps[2] and gaps[-1] < 5e-3
    assert abs(bands[-1].e_c_center - 0.76) < 0.005           # the thesis value
    b = bands[-1]
    assert b.on_base and b.location < 1.25e-3
    assert 3.0 < b.thickness_d50 < 6.0                        # measured 4.35
    assert b.thickness / 1.25e-3 > 3
    assert 3.0 < b.thickness_gamma_d50 < 6.0                  # measured 4.07
    assert 7.0 < b.thickness_e_d50 < 13.0                     # measured 10.0
    pr = res.profiles[-1]
    assert pr.omega[0] > 1.0 and np.argmax(pr.omega) == 0     # extremal at the interface


def test_band_is_thicker_for_larger_grains(base_case):
    """Thesis Fig. 3.5: the localized zone is thicker for a larger d50 (in m), and omega at
    the interface is larger for the smaller d50. At u1B/h0 = 0.7: 3.8 mm (d50 = 1 mm)
    against 2.1 mm (0.5 mm) by the strain rate, 9.1 mm against 5.0 mm by the void ratio;
    omega_B 2.5 against 5.3 rad."""
    scene1, res1 = base_case
    scene05, res05 = shear(0.5e-3, 0.7)
    b1 = scene1.band(res1.profiles[1])
    b05 = res05.band
    assert res1.profiles[1].u1B == res05.profiles[-1].u1B == pytest.approx(0.7 * H0)
    assert b1.thickness > 1.5 * b05.thickness
    assert b1.thickness_e > 1.5 * b05.thickness_e
    assert res05.profiles[-1].omega[0] > 1.5 * res1.profiles[1].omega[0]
    # peak phi_m hardly depends on d50 at e0 = 0.6 (thesis section 3.2.1): 32.26 vs 32.35
    phi1 = res1.history.arrays()["phi_m"].max()
    phi05 = res05.history.arrays()["phi_m"].max()
    assert abs(phi1 - phi05) < 0.3



def _run(e0, d50, p0, end, element_size=1.25e-3, steps_per_h0=250):
    from soilbag_fenicsx.scenes.shear_layer import ShearColumn, thesis_law

    scene = ShearColumn(thesis_law(d50), e0, p0, h0=H0, element_size=element_size)
    d = H0 / steps_per_h0
    res = scene.run(end * H0, StepControl(d, H0 * 1e-7, d))
    return res.history.arrays(), res.band, res.profiles[-1]


@pytest.mark.slow
def test_base_case_converges_in_mesh_and_step(base_case):
    """Element 1.25 mm / steps h0/250 (the fast tests) against 0.625 mm / h0/1000, at
    u1B/h0 = 1.4 (measured: phi_m 30.33 vs 30.35 deg, band 4.38 vs 4.43 d50)."""
    _, res = base_case
    h0, b0 = res.history.arrays(), res.band
    h1, b1, _ = _run(0.6, 1e-3, P0, 1.4, element_size=0.625e-3, steps_per_h0=1000)
    assert abs(h0["phi_m"][-1] - h1["phi_m"][-1]) < 0.05
    assert abs(h0["phi_m"].max() - h1["phi_m"].max()) < 0.02
    assert abs(b0.thickness_d50 - b1.thickness_d50) < 0.15
    assert abs(b0.thickness_e_d50 - b1.thickness_e_d50) < 0.3
    assert abs(b0.e_center - b1.e_center) < 0.003
    assert abs(h0["omega_B"][-1] / h1["omega_B"][-1] - 1) < 0.03


@pytest.mark.slow
def test_pressure_trends():
    """Thesis Figs. 3.7, 3.8: a higher p0 gives a thicker band, a smaller omega at the
    interface, a higher shear stress, a lower peak phi_m and about the same final phi_m
    (measured at u1B/h0 = 1.4: band 4.4, 4.7, 5.0 d50; omega_B 5.6, 5.2, 4.7 rad; peak
    32.35, 31.85, 31.27 deg; final 30.35, 30.14, 29.89 deg)."""
    runs = [_run(0.6, 1e-3, p0, 1.4) for p0 in (100e3, 200e3, 400e3)]
    thick = [b.thickness for _, b, _ in runs]
    om = [h["omega_B"][-1] for h, _, _ in runs]
    peak = [h["phi_m"].max() for h, _, _ in runs]
    final = [h["phi_m"][-1] for h, _, _ in runs]
    tau = [-h["sigma12"][-1] for h, _, _ in runs]
    assert thick[0] < thick[1] < thick[2]
    assert om[0] > om[1] > om[2]
    assert peak[0] > peak[1] > peak[2]
    assert tau[0] < tau[1] < tau[2]
    assert max(final) - min(final) < 0.7


@pytest.mark.slow
def test_density_trends():
    """Thesis Figs. 3.5, 3.6 (d50 = 0.5 mm): denser sand peaks higher, has a thinner band
    and a larger omega at the interface (to u1B/h0 = 0.9: e0 = 0.55 reaches e_i at the
    band edge at 0.96, see docs/shear_layer.md)."""
    runs = [_run(e0, 0.5e-3, P0, 0.9) for e0 in (0.55, 0.6, 0.72)]
    peak = [h["phi_m"].max() for h, _, _ in runs]
    thick = [b.thickness for _, b, _ in runs]
    om = [h["omega_B"][-1] for h, _, _ in runs]
    assert peak[0] > peak[1] > peak[2]
    assert thick[0] < thick[1] < thick[2]
    assert om[0] > om[1] > om[2]
    # the loose layer contracts towards e_c without a peak and without a sharp band
    h, b, _ = _run(0.9, 1e-3, P0, 0.5)
    assert np.all(np.diff(h["phi_m"]) > -1e-9)
    assert h["h"][-1] < H0 and b.e_center < 0.9



@pytest.mark.slow
def test_locked_base_moves_the_band_to_the_middle():
    """omega = 0 at both ends (symmetric micro-polar conditions): the band forms in the
    middle of the layer (chapter 3 introduction); measured at u1B/h0 = 1.4: x2 = 20.7 mm
    of h = 41.2 mm, 7.4 d50 by the strain rate, e 0.760 at its centre (e_c 0.760)."""
    from soilbag_fenicsx.scenes.shear_layer import ShearColumn, thesis_law

    scene = ShearColumn(thesis_law(1e-3), 0.6, P0, h0=H0, base="locked")
    d = H0 / 250
    res = scene.run(1.4 * H0, StepControl(d, H0 * 1e-7, d))
    b = res.band
    assert abs(b.location - scene.height / 2) < 2e-3 and not b.on_base
    assert 5.0 < b.thickness_d50 < 10.0
    assert abs(b.e_center - b.e_c_center) < 5e-3
    pr = res.profiles[-1]
    assert abs(pr.omega[0]) < 1e-12 and abs(pr.omega).max() > 1.0


def _mpi_summary(comm):
    scene, res = shear(1e-3, 0.3, comm=comm)
    h = res.history.arrays()
    pr = res.profiles[-1]
    return dict(ranks=comm.size, phi_m=h["phi_m"].tolist(), h=h["h"].tolist(),
                omega_B=h["omega_B"].tolist(), e=pr.e.tolist(), omega=pr.omega.tolist(),
                thickness=res.band.thickness)


@needs_mpirun
def test_layer_on_two_ranks_equals_serial():
    par = run_on_ranks([__file__], timeout=600)
    assert par["ranks"] == 2
    ser = _mpi_summary(MPI.COMM_SELF)
    for key in ("phi_m", "h", "omega_B", "e", "omega"):
        a, b = np.array(par[key]), np.array(ser[key])
        assert a.shape == b.shape, key
        assert np.abs(a - b).max() < 1e-8 * max(1.0, np.abs(b).max()), key
    assert abs(par["thickness"] - ser["thickness"]) < 1e-9


def test_bad_input_names_the_parameter():
    from soilbag_fenicsx.scenes.shear_layer import ShearColumn, thesis_law

    law = thesis_law()
    for kwargs, name in [(dict(p0=-1.0), "p0"), (dict(h0=0.0), "h0"),
                         (dict(element_size=0.1), "element_size"), (dict(K0=0.0), "K0"),
                         (dict(base="rough"), "base"), (dict(e0=0.3), "e0")]:
        args = dict(dict(e0=0.6, p0=P0), **kwargs)
        with pytest.raises(ValueError, match=name):
            ShearColumn(law, **args)
    scene = ShearColumn(law, 0.6, P0)
    with pytest.raises(ValueError, match="u1B_end"):
        scene.run(-1e-3)


def test_demo_quick_writes_tables_and_figures(tmp_path):
    sys.path.insert(0, str(Path(__file__).parents[1] / "demos"))
    import ch3_shear_layer as demo

    results = demo.main(["--quick", "--cases", "base", "--end", "0.05", "--out",
                         str(tmp_path)])
    name = demo.case_name(0.6, 1e-3, 100e3)
    for f in ("summary.csv", "summary.md", f"history_{name}.csv", f"profile_{name}.csv",
              "fig3_5_profiles_e0_d50.png", "fig3_6_phi_m_e0_d50.png",
              "fig3_7_profiles_p0.png", "fig3_8_sigma12_phi_m_p0.png", "fig3_4_void_ratio.png",
              f"profiles_{name}.png"):
        assert (tmp_path / f).stat().st_size > 0, f
    r = results[(0.6, 1e-3, 100e3)]
    assert r["stop"].startswith("reached")
    assert len((tmp_path / f"history_{name}.csv").read_text().splitlines()) == \
        len(r["history"]["u1B"]) + 1


if __name__ == "__main__":    # run under mpirun by test_layer_on_two_ranks_equals_serial
    summary = _mpi_summary(MPI.COMM_WORLD)
    if MPI.COMM_WORLD.rank == 0:
        print_result(summary)
