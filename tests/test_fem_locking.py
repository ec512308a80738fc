"""No volumetric locking of the P2/P1 Cosserat element.

A 2 x 1 block of a nearly incompressible material between rough platens (u1 = 0), top
compressed by 0.1 %: the deformation is non-homogeneous and isochoric in the limit, so a
locking element shows a platen force that grows with K/G on a fixed mesh. We require the
force, divided by G, to be independent of K/G between 1e4 and 1e6 on every mesh and to
converge on refinement. Measured: F/G = 0.01798, 0.01666, 0.01625 (n = 4, 8, 16) for
K/G = 1e4 and the same to 0.4 % for K/G = 1e6.
"""

import numpy as np
from dolfinx import fem, mesh
from mpi4py import MPI

from soilbag_fenicsx.fem.problem import CosseratProblem
from soilbag_fenicsx.fem.stepping import StepControl, run_steps
from soilbag_fenicsx.material import LinearCosseratElastic


def platen_force_over_G(n, bulk_over_shear):
    K = 1e9
    fluid = LinearCosseratElastic.fluid(K, shear_ratio=1.0 / bulk_over_shear)
    msh = mesh.create_rectangle(MPI.COMM_WORLD, [[0, 0], [2.0, 1.0]], [2 * n, n],
                                mesh.CellType.triangle)
    P = CosseratProblem(msh, fluid, lambda x: np.zeros((x.shape[0], 7)), 0.6, large=False)

    def facets(m):
        return mesh.locate_entities_boundary(msh, 1, m)

    top = facets(lambda x: np.isclose(x[1], 1.0))
    bottom = facets(lambda x: np.isclose(x[1], 0.0))
    U1, U2 = P.u_space(0), P.u_space(1)
    for f, rate in ((top, -1e-3), (bottom, 0.0)):
        P.add_bc(U2, fem.locate_dofs_topological(U2, 1, f), rate=rate)
        P.add_bc(U1, fem.locate_dofs_topological(U1, 1, f))
    direction = fem.Function(P.W)
    direction.x.array[fem.locate_dofs_topological(U2, 1, top)] = 1.0
    run_steps(P, 1.0, StepControl(1.0, 0.5, 1.0))
    return -P.internal_work(direction) / fluid.G


def test_no_volumetric_locking():
    meshes = (4, 8, 16)
    f4 = np.array([platen_force_over_G(n, 1e4) for n in meshes])
    f6 = np.array([platen_force_over_G(n, 1e6) for n in meshes])
    assert np.all(np.abs(f6 / f4 - 1.0) < 0.01), (f4, f6)
    d = np.abs(np.diff(f6))
    assert d[1] < 0.5 * d[0], f6
