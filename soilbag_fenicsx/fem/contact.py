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

import ufl
from dolfinx import fem
from petsc4py import PETSc

from .coupling import Coupling
from .parallel import global_sum
from .quadrature import boundary_measure


class PenaltyPlatens(Coupling):
    """Coupling (see `CosseratProblem.add_coupling`): penalty contact with two platens.

    problem  the `CosseratProblem`
    ds       facets that may touch the platens
    height   callable lambda -> H (m), the top platen position
    k        penalty stiffness (Pa/m)
    """

    def __init__(self, problem, ds, height, k: float):
        if not k > 0:
            raise ValueError(f"contact penalty k must be > 0 (Pa/m), got {k}")
        self._height = height
        msh = problem.mesh
        self.comm = msh.comm
        # one explicit rule for the residual, its Jacobian and the force forms: an
        # estimated degree would follow whatever the term is merged with, and the kink of
        # <g> would be sampled differently (measured: a 6.5e-5 force imbalance)
        self.ds = boundary_measure(ds)
        self._k = fem.Constant(msh, PETSc.ScalarType(k))
        self._H = fem.Constant(msh, PETSc.ScalarType(height(0.0)))
        du = problem.du
        x2 = ufl.SpatialCoordinate(msh)[1] + du[1]
        self._p_top = self._k * ufl.max_value(x2 - self._H, 0.0)
        self._p_bottom = self._k * ufl.max_value(-x2, 0.0)
        self._force_forms = None
        problem.add_coupling(self)

    @property
    def pressure(self):
        """UFL contact pressure k <g_top> + k <g_bottom> of the current iterate (Pa)."""
        return self._p_top + self._p_bottom

    def residuals(self, problem):
        return (self._p_top - self._p_bottom) * problem.v[1] * self.ds, []

    def prepare(self, problem, lam0, dlam):
        self._H.value = self._height(lam0 + dlam)

    def forces(self) -> tuple[float, float]:
        """(top, bottom) platen forces k int <g> ds of the current iterate (N/m,
        compression > 0)."""
        if self._force_forms is None:
            self._force_forms = [fem.form(p * self.ds) for p in (self._p_top, self._p_bottom)]
        return tuple(global_sum(self.comm, fem.assemble_scalar(f)) for f in self._force_forms)
