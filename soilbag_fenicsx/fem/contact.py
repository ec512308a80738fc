"""Rigid frictionless platens by a penalty: the comparison for the exact SNES VI bounds.

Two horizontal platens, the bottom one at x2 = 0 and the top one at x2 = H(lambda) at the
end of the increment. On the facets ``ds`` the gaps of the end configuration

    g_top = x2 + du2 - H(lambda),   g_bottom = -(x2 + du2)    (m; > 0 is penetration)

are penalized by the energy  k/2 int (<g_top>^2 + <g_bottom>^2) ds_n  with <g> = max(g, 0)
and the penalty stiffness ``k`` (Pa/m, contact pressure per metre of penetration), i.e.
the residual terms  k <g_top> v2 - k <g_bottom> v2. The platens are frictionless (only
the vertical component). The contact pressure is k <g>; the penetration is p / k, so the
error against the exact (VI) contact falls like 1/k while the conditioning grows with k.
The integral is evaluated on the mesh of the last converged state (x_n), the same
approximation as for the other boundary terms of the updated Lagrangian.
"""

from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem, la
from petsc4py import PETSc


class PenaltyPlatens:
    """Coupling (see `CosseratProblem.add_coupling`): penalty contact with two platens.

    problem  the `CosseratProblem`
    ds       facets that may touch the platens
    height   callable lambda -> H (m), the top platen position
    k        penalty stiffness (Pa/m)
    """

    def __init__(self, problem, ds, height, k: float):
        if not k > 0:
            raise ValueError(f"contact penalty k must be > 0 (Pa/m), got {k}")
        self.unknowns = []
        self._height = height
        msh = problem.mesh
        self.ds = ds
        self._k = fem.Constant(msh, PETSc.ScalarType(k))
        self._H = fem.Constant(msh, PETSc.ScalarType(height(0.0)))
        du = problem._du
        x2 = ufl.SpatialCoordinate(msh)[1] + du[1]
        self._p_top = self._k * ufl.max_value(x2 - self._H, 0.0)
        self._p_bottom = self._k * ufl.max_value(-x2, 0.0)
        self._force_forms = None
        problem.add_coupling(self)

    def residuals(self, problem):
        v = self._test(problem)
        return (self._p_top - self._p_bottom) * v[1] * self.ds, []

    def prepare(self, problem, lam0, dlam):
        self._H.value = self._height(lam0 + dlam)

    def update_iterate(self, problem):
        pass

    def commit(self, problem):
        pass

    def nodal_forces(self, problem) -> tuple[np.ndarray, np.ndarray]:
        """(top, bottom) contact forces of the current iterate per owned dof of W (N/m,
        compression > 0, nonzero on u2 dofs only); summed over the dofs that are not
        prescribed they give the platen forces that the penalty carries."""
        if self._force_forms is None:
            v = self._test(problem)
            self._force_forms = [fem.form(p * v[1] * self.ds)
                                 for p in (self._p_top, self._p_bottom)]
        out = []
        for form in self._force_forms:
            vec = fem.assemble_vector(form)
            vec.scatter_reverse(la.InsertMode.add)
            out.append(vec.array[: problem.w_owned_size].copy())
        return out[0], out[1]

    @staticmethod
    def _test(problem):
        v = ufl.TestFunction(problem.W)
        return ufl.split(v)[0] if problem.micropolar else v
