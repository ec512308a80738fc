"""The 1D Cosserat column and the sheared layer of thesis chapter 3 (issue 5, case 1).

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

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from soilbag_fenicsx.fem.column import CosseratColumn, interval_column
from soilbag_fenicsx.fem.stepping import StepControl, run_steps
from soilbag_fenicsx.material import LinearCosseratElastic

MPIRUN = Path(sys.executable).parent / "mpirun"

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
    Jfd = np.zeros_like(J)
    h = 1e-11
    for j in range(x0.size):
        for sgn in (1, -1):
            xp = x0.copy()
            xp[j] += sgn * h
            x.setArray(xp)
            snes.computeFunction(x, b)
            Jfd[:, j] += sgn * b.getArray() / (2 * h)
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
    states = []
    d = gamma * h0 / steps
    run_steps(P, gamma * h0, StepControl(d, d / 8, d, grow=1.0),
              on_commit=lambda lam, rec: states.append((P.S_n.copy(), P.e_n.copy())))
    rec = et.run("simple_shear", 0.6, p0, gamma, steps=steps, polar=polar, settings=settings)
    assert len(states) == steps
    for k, (S, e) in enumerate(states):
        assert np.abs(S - rec.S[k + 1]).max() < 1e-9 * p0        # measured 9e-11 p0
        assert np.abs(e - rec.e[k + 1]).max() < 1e-12
