"""FE core against closed-form linear Cosserat elasticity: the sheared layer.

Layer 0 <= x2 <= h, base fixed (u = 0, omega = 0), top displaced by u1 = U (u2 = 0) with
omega = 0 ("fixed") or mu32 = 0 ("free"). Fields depend on x2 only; the 2D strip carries
the exact u1(x2), omega(x2) on its lateral sides. With sigma12 = tau constant:

    u1' = (tau - 2 Gc omega) / (G + Gc),
    B omega'' - k^2 B omega = 2 Gc tau / (G + Gc),   k^2 = 4 G Gc / (B (G + Gc)),

so omega = A cosh(k x2) + C sinh(k x2) - tau / (2 G), with A, C, tau from the boundary
conditions. The boundary layers of omega have the thickness 1/k (here a few elements at
the coarsest mesh), which the Cosserat FE must resolve.
"""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from soilbag_fenicsx.fem.problem import CosseratProblem
from soilbag_fenicsx.fem.stepping import StepControl, run_steps
from soilbag_fenicsx.material import LinearCosseratElastic

G, GC, BEND = 10e6, 5e6, 10e6 * (2e-3) ** 2     # Pa, Pa, N: internal length ~ 2 mm
H, WIDTH, U = 0.02, 0.01, 1e-4


def coefficients(top):
    """(A, C, tau, k) of the closed form for the top condition "fixed" or "free"."""
    k = np.sqrt(4 * G * GC / (BEND * (G + GC)))
    ch, sh = np.cosh(k * H), np.sinh(k * H)
    M = np.zeros((3, 3))
    M[0] = [1.0, 0.0, -1 / (2 * G)]                 # omega(0) = 0
    if top == "fixed":
        M[1] = [ch, sh, -1 / (2 * G)]               # omega(h) = 0
    else:
        M[1] = [k * sh, k * ch, 0.0]                # omega'(h) = 0
    # u1(h) = [tau h - 2 Gc int_0^h omega] / (G + Gc) = U
    M[2] = [-2 * GC * sh / k, -2 * GC * (ch - 1) / k, H + GC * H / G]
    A, C, tau = np.linalg.solve(M, [0.0, 0.0, U * (G + GC)])
    return A, C, tau, k


def profiles(top, lib):
    """u1(x2), omega(x2) of the closed form, with ``lib`` = numpy or ufl."""
    A, C, tau, k = coefficients(top)

    def omega(y):
        return A * lib.cosh(k * y) + C * lib.sinh(k * y) - tau / (2 * G)

    def u1(y):
        iw = A / k * lib.sinh(k * y) + C / k * (lib.cosh(k * y) - 1) - tau * y / (2 * G)
        return (tau * y - 2 * GC * iw) / (G + GC)

    return u1, omega


def solve(n, top):
    """Relative L2 errors of u1 and omega, and the max deviation of sigma12 from tau."""
    u1x, omx = profiles(top, np)
    tau = coefficients(top)[2]
    msh = mesh.create_rectangle(MPI.COMM_WORLD, [[0, 0], [WIDTH, H]], [max(1, n // 2), n],
                                mesh.CellType.triangle)
    law = LinearCosseratElastic(lam=10e6, G=G, Gc=GC, B=BEND)
    P = CosseratProblem(msh, law, lambda x: np.zeros((x.shape[0], 7)), 0.6, large=False)

    def facets(m):
        return mesh.locate_entities_boundary(msh, 1, m)

    sides = facets(lambda x: np.isclose(x[0], 0) | np.isclose(x[0], WIDTH))
    bottom = facets(lambda x: np.isclose(x[1], 0))
    top_f = facets(lambda x: np.isclose(x[1], H))
    boundary = np.concatenate([sides, bottom, top_f])
    U1, U2, Om = P.u_space(0), P.u_space(1), P.omega_space

    def pair(sub, f):
        return fem.locate_dofs_topological((sub, sub.collapse()[0]), 1, f)

    # lambda = 1 in one increment: the boundary values are the profiles themselves
    P.add_bc(U1, pair(U1, boundary), rate=1.0, profile=lambda x: u1x(x[1]))
    P.add_bc(U2, fem.locate_dofs_topological(U2, 1, boundary))
    om_facets = np.concatenate([sides, bottom] + ([top_f] if top == "fixed" else []))
    P.add_bc(Om, pair(Om, om_facets), rate=1.0, profile=lambda x: omx(x[1]))
    run_steps(P, 1.0, StepControl(1.0, 0.5, 1.0))

    dx = ufl.dx(domain=msh, metadata={"quadrature_degree": 8})
    y = ufl.SpatialCoordinate(msh)[1]
    ex_u1, ex_om = profiles(top, ufl)

    def l2(expr):
        return np.sqrt(msh.comm.allreduce(fem.assemble_scalar(fem.form(expr**2 * dx))))

    e_om = l2(P.omega - ex_om(y)) / l2(ex_om(y))
    e_u = l2(P.u[0] - ex_u1(y)) / l2(ex_u1(y))
    return e_u, e_om, float(np.abs(P.S_n[:, 3] / tau - 1).max())


@pytest.mark.parametrize("top", ["fixed", "free"])
def test_cosserat_elastic_shear_layer_converges_to_closed_form(top):
    errs = [solve(n, top) for n in (4, 8, 16)]
    e_u = np.array([e[0] for e in errs])
    e_om = np.array([e[1] for e in errs])
    rate_om = np.log2(e_om[:-1] / e_om[1:])
    rate_u = np.log2(e_u[:-1] / e_u[1:])
    # P1 rotation: second order in L2; P2 displacement at least second order
    assert rate_om[-1] > 1.8, (e_om, rate_om)
    assert rate_u[-1] > 1.8, (e_u, rate_u)
    # absolute levels at n = 16 (element size 1.25 mm against the boundary-layer thickness
    # 1/k = 1.7 mm): measured 1.3e-2 (omega) and 2.5e-4 (u1) for "fixed"
    assert e_om[-1] < 2e-2 and e_u[-1] < 1e-3
    # sigma12 is constant across the layer (equilibrium), to discretization accuracy
    assert errs[-1][2] < 2e-2
