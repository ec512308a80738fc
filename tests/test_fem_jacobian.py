"""The assembled consistent Jacobian against finite differences of the residual.

Small polar hypoplastic block, large deformation, follower pressure on one side, no
Dirichlet conditions (they would only replace rows by identity), at a random increment.
"""

import numpy as np
import pytest
import ufl
from dolfinx import mesh
from mpi4py import MPI

from soilbag_fenicsx.fem.problem import CosseratProblem
from soilbag_fenicsx.material import HypoplasticLaw, IntegratorSettings
from fd_jacobian import central_difference_jacobian  # noqa: E402


@pytest.mark.parametrize("polar,large", [(True, True), (False, True), (True, False)])
def test_jacobian_matches_finite_differences(polar, large):
    msh = mesh.create_rectangle(MPI.COMM_SELF, [[0, 0], [0.02, 0.02]], [2, 2],
                                mesh.CellType.triangle)
    law = HypoplasticLaw(settings=IntegratorSettings(polar=polar))
    S0 = np.array([-120e3, -100e3, -90e3, 5e3, 4e3, 1.0, -0.5])
    P = CosseratProblem(msh, law, lambda x: np.tile(S0, (x.shape[0], 1)), 0.62, large=large)
    tags = mesh.meshtags(msh, 1, np.sort(mesh.locate_entities_boundary(
        msh, 1, lambda x: np.isclose(x[0], 0.02))).astype(np.int32), 1)
    P.add_pressure(lambda lam: 100e3 * (1 + lam),
                   ufl.Measure("ds", domain=msh, subdomain_data=tags, subdomain_id=1))
    P.prepare(0.0, 0.1)
    snes, x, b, A = P.snes_objects
    rng = np.random.default_rng(1)
    # increments ~1e-4: every point takes one RK sub-step at x0 and at all perturbed x, so
    # the discrete update is smooth there (the tangent is the derivative of the update
    # with its sub-step schedule frozen; differences across a schedule switch are not)
    x0 = 1e-7 * rng.standard_normal(x.getLocalSize())
    x.setArray(x0)
    snes.computeFunction(x, b)
    assert np.all(np.isfinite(b.getArray()))
    snes.computeJacobian(x, A)
    J = A.convert("dense").getDenseArray()
    Jfd = central_difference_jacobian(snes, x, b, x0, lambda j: 1e-11)
    scale = np.abs(Jfd).max()
    assert np.abs(J - Jfd).max() < 1e-7 * scale    # measured ~1e-9
