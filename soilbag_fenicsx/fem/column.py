"""A 1D Cosserat column: the plane-strain continuum with every field depending on x2 only.

The infinite layer of thesis chapter 3 with homogeneous interface conditions has
d/dx1 = 0 everywhere (section 3.1: the periodic side constraints imply it), so the 2D
problem of `problem.CosseratProblem` reduces to a column. The mesh is a dolfinx interval
mesh whose coordinate x stands for x2 (0 = base, h = top; m); the unknowns of an
increment are du1(x2), du2(x2) (Lagrange degree ``u_degree``, a blocked 2-vector) and
domega(x2) (degree ``w_degree``; default P2, which measured an order more accurate than
P1 at the same cost and free of the Gauss-point zig-zag of e that P1 gives in a band, see
docs/shear_layer.md). The law enters only through
``law.update(S, e, dE, dW, tangent)`` at the quadrature points, as in the 2D problem.

Kinematics (updated Lagrangian on the last converged column x_n, primes = d/dx2 on x_n).
With G = grad_n du = [[0, du1'], [0, du2']]:

* incremental deformation gradient F = I + G, so F22 = J = 1 + du2' (the height changes,
  the column does not move in x1);
* mid-point strain measure L = G (I + G/2)^-1 = [[0, du1'/m], [0, du2'/m]] with
  m = 1 + du2'/2; the curvature uses the same mid-point map;
* dE = [d11, d22, d12, d21, k31, k32] = [0, du2'/m, du1'/m + domega, -domega, 0,
  domega'/m], macro spin dW = (L12 - L21)/2 = du1'/(2 m).

This is exactly `kinematics.generalized_strain_increment` with d/dx1 = 0.

Weak form: `kinematics.stress_vector_work` with d/dx1 = 0. On the end configuration,
grad_{n+1} v = grad_n v F^-1 has the only non-zero entries v1'/F22, v2'/F22, and
grad_{n+1} eta = (0, eta'/F22); the Cosserat virtual strain adds e_ij3 eta, i.e. +eta to
the 12 and -eta to the 21 component. Per unit length in x1, on x_n:

    int_0^h [s12 (v1'/F22 + eta) - s21 eta + s22 v2'/F22 + m32 eta'/F22] F22 dx2
        = int_0^h [s12 v1' + s22 v2' + (s12 - s21) F22 eta + m32 eta'] dx2.

s11 and m31 do no work (d11 = k31 = 0 for every virtual field). A traction t2 on an end
(the top pressure sigma22 = -p0 of the thesis) is the load term -t2 v2 there: in 2D the
follower pressure -p J F^-T N . v reduces on N = e2 to -p v2, since J F^-T e2 = e2.

Equilibrium at the quadrature points: with P2 displacements, v1' and v2' span every
piecewise-linear function (up to the end constraints) and the 2-point Gauss rule is exact
for them, so s22 = -p0 and s12 = const hold at every quadrature point to solver tolerance,
not only on element average (with P1 displacements only the element means would).

Structure as the 2D problem: the kernel runs inside the SNES residual callback on the
current iterate and fills quadrature Functions; the Jacobian is the UFL derivative with the
stress fixed plus the material part C dE'(dw) + C_spin dW'(dw); `commit` stores the
history after convergence, accumulates u and omega and moves the nodes in x2 by du2.
`stepping.run_steps` drives it with cut-back.
"""

from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI
from petsc4py import PETSc

from .law_snes import DEFAULT_PETSC_OPTIONS, QuadratureLawProblem, nonlinear_problem
from .quadrature import QuadratureRule

#: Order of the six stress components that enter the weak form, in the 7-component S.
WEAK_FORM_COMPONENTS = (0, 1, 3, 4, 5, 6)


def column_strain_increment(du, dom, large: bool):
    """(dE, dW) of the column (UFL), see the module docstring; ``dom`` None: non-polar."""
    a, b = du[0].dx(0), du[1].dx(0)
    m = 1.0 + 0.5 * b if large else 1.0
    L12, L22 = a / m, b / m
    if dom is None:
        return ufl.as_vector([0.0, L22, L12, 0.0, 0.0, 0.0]), 0.5 * L12
    dE = ufl.as_vector([0.0, L22, L12 + dom, -dom, 0.0, dom.dx(0) / m])
    return dE, 0.5 * L12


def column_work(stress6, v, eta, du, large: bool):
    """Virtual work density on x_n of [s11, s22, s12, s21, m31, m32] (any UFL 6-vector,
    the stress or its directional derivative), written term by term as the 2D form."""
    F22 = 1.0 + du[1].dx(0) if large else 1.0
    s22, s12, s21, m32 = stress6[1], stress6[2], stress6[3], stress6[5]
    w = s12 * v[0].dx(0) / F22 + s22 * v[1].dx(0) / F22
    if eta is not None:
        w = w + s12 * eta + s21 * (-eta) + m32 * eta.dx(0) / F22
    return w * F22


class CosseratColumn(QuadratureLawProblem):
    """1D Cosserat column in quadrature space (see module docstring).

    msh       dolfinx interval mesh, x in [0, h] standing for x2 (m); moved in place if
              ``large``
    law       object with ``update(S, e, dE, dW, tangent) -> PointUpdate``
    S0, e0    initial state at the owned quadrature points: (n, 7) Pa and (n,), or
              callables of the point coordinates x2 (n,) returning them
    u_degree, w_degree, quad_degree
              Lagrange degrees of (u1, u2) and omega, and the quadrature degree
    large     updated Lagrangian (True) or small strain on the initial column (False)
    """

    def __init__(self, msh, law, S0, e0, *, u_degree=2, w_degree=2, quad_degree=2,
                 large=True, petsc_options=None, prefix="column_"):
        if msh.topology.dim != 1:
            raise ValueError(f"the column needs an interval mesh, got dimension "
                             f"{msh.topology.dim}")
        self.mesh = msh
        self.comm = msh.comm
        self.law = law
        self.large = large
        self.rule = QuadratureRule(msh, quad_degree)
        self._init_spaces(u_degree, w_degree)

        self._x_expr = self.rule.expression(ufl.SpatialCoordinate(msh)[0])
        xq = self.points()
        self._init_state_and_forms(S0, e0, xq, column_strain_increment, column_work)
        self.tractions = []          # (callable lambda -> t2 in Pa, Constant, measure)
        self.petsc_options = dict(DEFAULT_PETSC_OPTIONS, **(petsc_options or {}))
        self.prefix = prefix

    # ----- set-up ------------------------------------------------------------------------
    def end_dofs(self, space, end: str):
        """Dofs of a sub-space at the end "base" (x = min) or "top" (x = max) of the
        initial column (call before the mesh moves)."""
        x = self.mesh.geometry.x[:, 0]
        lo = self.comm.allreduce(x.min() if x.size else np.inf, op=MPI.MIN)
        hi = self.comm.allreduce(x.max() if x.size else -np.inf, op=MPI.MAX)
        target = {"base": lo, "top": hi}[end]
        tol = 1e-9 * (hi - lo)
        facets = mesh.locate_entities_boundary(self.mesh, 0,
                                               lambda y: np.abs(y[0] - target) < tol)
        return fem.locate_dofs_topological(space, 0, facets), facets

    def add_traction(self, t2, end="top"):
        """Traction t2(lambda) (Pa, e.g. -p0 on the top: sigma22 = -p0 there) in x2 at an
        end of the column (an end-of-increment dead load in 1D, see module docstring)."""
        _, facets = self.end_dofs(self.u_space(1), end)
        tags = mesh.meshtags(self.mesh, 0, np.sort(facets).astype(np.int32),
                             np.ones(facets.size, np.int32))
        ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=tags, subdomain_id=1)
        const = fem.Constant(self.mesh, PETSc.ScalarType(t2(0.0)))
        self.tractions.append((t2, const, ds, 1.0 if end == "top" else -1.0))
        self._snes_problem = None

    def _build(self):
        F = self._F_internal
        for _, const, ds, sign in self.tractions:
            # traction vector t = sigma n; on the base n = -e2
            F = F - sign * const * self.v[1] * ds
        self._dirichlet = [fem.dirichletbc(bc.value, bc.dofs, bc.space) for bc in self.bcs]
        J = ufl.derivative(F, self.dw, ufl.TrialFunction(self.W)) + self._J_material
        problem = nonlinear_problem(F, self.dw, J, self._dirichlet, self.prefix,
                                    self.petsc_options)
        self._attach_snes(problem, self.dw)

    # ----- one increment -----------------------------------------------------------------
    def prepare(self, lam0: float, dlam: float) -> None:
        if self._snes_problem is None:
            self._build()
        for bc in self.bcs:
            bc.set_increment(lam0, dlam)
        for t2, const, _, _ in self.tractions:
            const.value = t2(lam0 + dlam)

    def commit(self) -> None:
        """Accept the solved increment: history, total fields, node motion in x2."""
        self._commit_history()
        if self.large:
            self._move_mesh()

    def _move_mesh(self):
        if self._geometry_map is None:
            V1 = fem.functionspace(self.mesh, ("Lagrange", 1))
            self._geometry_map = (V1, fem.Function(V1), self._geometry_node_map(V1))
        V1, f, gmap = self._geometry_map
        du = self.dw.sub(0).collapse() if self.micropolar else self.dw
        f.interpolate(du.sub(1).collapse())
        f.x.scatter_forward()
        self.mesh.geometry.x[:, 0] += f.x.array[gmap]

    # ----- post-processing helpers -------------------------------------------------------
    def points(self) -> np.ndarray:
        """Current x2 of the owned quadrature points (n,)."""
        return self.rule.evaluate(self._x_expr)[:, 0].copy()

    def gather_points(self, values):
        """(x2, values) of all quadrature points of all ranks, sorted by x2 (every rank)."""
        return _gather_sorted(self.comm, self.points(), np.asarray(values, dtype=float))

    def gather_nodal(self, f):
        """(x2, values) of the owned dofs of a scalar collapsed-space Function on all
        ranks, sorted by x2."""
        V = f.function_space
        n = V.dofmap.index_map.size_local
        x = V.tabulate_dof_coordinates()[:n, 0]
        return _gather_sorted(self.comm, x, f.x.array[:n])

    def column_range(self):
        """(x2 of the base, x2 of the top) of the current column."""
        x = self.mesh.geometry.x[:, 0]
        lo = self.comm.allreduce(x.min() if x.size else np.inf, op=MPI.MIN)
        hi = self.comm.allreduce(x.max() if x.size else -np.inf, op=MPI.MAX)
        return lo, hi


def _gather_sorted(comm, x, values):
    xs = np.concatenate(comm.allgather(np.asarray(x, dtype=float)))
    vs = np.concatenate(comm.allgather(values), axis=0)
    order = np.argsort(xs, kind="stable")
    return xs[order], vs[order]


def interval_column(comm, height: float, n_cells: int):
    """Interval mesh [0, height] with n_cells cells (x stands for x2)."""
    return mesh.create_interval(comm, n_cells, [0.0, height])
