"""An incompressible, inviscid fill: one uniform pressure as a Lagrange multiplier.

The fluid-filled bag of DESIGN section 7 replaces the soil by a material that keeps its
volume and carries no shear. A nearly incompressible, nearly shear-free *elastic* solid
cannot do this in the updated-Lagrangian rate form: its shear modulus must stay well above
the pressure, or the initial-stress stiffness -p (...) makes the tangent indefinite and
Newton fails (measured: G/p ~ 0.1 fails, G/p ~ 4 converges but carries shear and gives a
platen force 2.6 times the fluid value). Here the fill is exact instead:

* the stress of the fill is sigma = -p I with one uniform pressure p (Pa) per body, an
  unknown of a real space;
* p is the Lagrange multiplier of the volume (area per unit depth) constraint
  A(u) = int_{Omega_n} det(I + grad du) dx_n = A_0;
* residuals: -p int tr(grad_{n+1} v) J dx_n (soil rows; the virtual work of -p I) and
  k (A_0 - A(u)) (multiplier row, scaled by ``k`` in Pa so that both are forces).

The law of the continuum underneath stays in the problem and regularizes the otherwise
undetermined interior motion (any isochoric flow); give it a shear modulus far below p
(e.g. `LinearCosseratElastic.fluid` with lam = 0) and its stresses are a small, stated
perturbation. This module knows nothing of the material laws.
"""

from __future__ import annotations

import basix.ufl
import ufl
from dolfinx import fem
from petsc4py import PETSc

from .coupling import Coupling
from .kinematics import stress_vector_work


class IncompressibleFill(Coupling):
    """Coupling (see `CosseratProblem.add_coupling`): uniform pressure p, constant area.

    problem   the `CosseratProblem` whose whole mesh is the fill
    p0        initial pressure (Pa), compression positive
    k         scale of the constraint row (Pa); any positive value gives the same solution
    """

    def __init__(self, problem, p0: float = 0.0, k: float = 1.0e6):
        if not k > 0:
            raise ValueError(f"k must be > 0 (Pa), got {k}")
        msh = problem.mesh
        self.comm = msh.comm
        self._area_form = fem.form(fem.Constant(msh, 1.0) * ufl.dx(domain=msh))
        self.A0 = self.area()
        self._c_A0 = fem.Constant(msh, PETSc.ScalarType(self.A0))
        self._c_An = fem.Constant(msh, PETSc.ScalarType(self.A0))     # |Omega_n|
        self._k = k
        R = fem.functionspace(msh, basix.ufl.real_element(msh.basix_cell(), ()))
        self.p = fem.Function(R, name="fill_pressure")
        self.p.x.array[:] = p0
        self.p_n = float(p0)
        self.unknowns = [self.p]
        problem.add_coupling(self)

    def area(self) -> float:
        """Area of the current mesh (m^2 per m depth)."""
        return self.comm.allreduce(fem.assemble_scalar(self._area_form))

    # -- coupling interface ------------------------------------------------------------
    def residuals(self, problem):
        du, v = problem.du, problem.v
        p = self.p
        zero = 0.0 * p
        work = stress_vector_work(ufl.as_vector([-p, -p, zero, zero, zero, zero]), v, None,
                                  du, problem.large)
        J = ufl.det(ufl.Identity(2) + ufl.grad(du)) if problem.large else 1.0 + ufl.div(du)
        q = ufl.TestFunction(self.p.function_space)
        dx = problem.rule.dx
        constraint = self._k * (self._c_A0 / self._c_An - J) * q * dx
        return work * dx, [constraint]

    def prepare(self, problem, lam0, dlam):
        self._c_An.value = self.area()
        self.p.x.array[:] = self.p_n

    def commit(self, problem):
        self.p_n = float(self.p.x.array[0])

    def state(self) -> dict:
        """Pressure (Pa) and area change after the last commit."""
        return dict(p_fill=self.p_n, dA_over_A0=self.area() / self.A0 - 1.0)
