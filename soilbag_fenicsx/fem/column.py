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

import time

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem, mesh
from dolfinx.fem.petsc import NonlinearProblem, assemble_jacobian, assemble_residual
from mpi4py import MPI
from petsc4py import PETSc

from .problem import DEFAULT_PETSC_OPTIONS, IncrementBC, IncrementRecord, _reason_text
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


class CosseratColumn:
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
        cell = msh.basix_cell()
        Pu = basix.ufl.element("Lagrange", cell, u_degree, shape=(2,))
        self.micropolar = bool(getattr(law, "micropolar", True))
        if self.micropolar:
            Pw = basix.ufl.element("Lagrange", cell, w_degree)
            self.W = fem.functionspace(msh, basix.ufl.mixed_element([Pu, Pw]))
            self.Vu, u_map = self.W.sub(0).collapse()
            self.Vw, w_map = self.W.sub(1).collapse()
            self._u_map, self._w_map = np.ravel(u_map), np.ravel(w_map)
            self.omega = fem.Function(self.Vw, name="omega")
        else:
            self.W = self.Vu = fem.functionspace(msh, Pu)
            self._u_map, self._w_map = slice(None), None
            self.omega = None
        self.dw = fem.Function(self.W, name="increment")
        self.u = fem.Function(self.Vu, name="u")

        self._x_expr = self.rule.expression(ufl.SpatialCoordinate(msh)[0])
        xq = self.points()
        self.S_n = np.array(S0(xq) if callable(S0) else np.broadcast_to(S0, (xq.size, 7)),
                            dtype=float).reshape(self.rule.size, 7).copy()
        self.e_n = np.array(e0(xq) if callable(e0) else np.broadcast_to(e0, (xq.size,)),
                            dtype=float).copy()
        self.S_q = self.rule.function((7,), "S")
        self.C_q = self.rule.function((6, 6), "C")
        self.Cw_q = self.rule.function((6,), "C_spin")
        self.rule.write(self.S_q, self.S_n)
        self.S_trial, self.e_trial = self.S_n.copy(), self.e_n.copy()
        self._kin_trial = None
        self.last_increment = None   # [dE, dW] (n, 7) of the last committed increment

        if self.micropolar:
            du, dom = ufl.split(self.dw)
            v, eta = ufl.TestFunctions(self.W)
        else:
            du, dom = self.dw, None
            v, eta = ufl.TestFunction(self.W), None
        trial = ufl.TrialFunction(self.W)
        dE, dW = column_strain_increment(du, dom, large)
        self._kin_expr = self.rule.expression(ufl.as_vector([*dE, dW]))
        S6 = ufl.as_vector([self.S_q[k] for k in WEAK_FORM_COMPONENTS])
        dx = self.rule.dx
        self._F_internal = column_work(S6, v, eta, du, large) * dx
        dS = self.C_q * ufl.derivative(dE, self.dw, trial) + self.Cw_q * ufl.derivative(
            dW, self.dw, trial)
        self._J_material = column_work(dS, v, eta, du, large) * dx
        self._du, self._v, self._eta = du, v, eta
        self.bcs: list[IncrementBC] = []
        self.tractions = []          # (callable lambda -> t2 in Pa, Constant, measure)
        self.petsc_options = dict(DEFAULT_PETSC_OPTIONS, **(petsc_options or {}))
        self.prefix = prefix
        self._snes_problem = None
        self.timers = dict(law=0.0, residual=0.0, jacobian=0.0)
        self.last_failure = ""
        self._geometry_map = None

    # ----- set-up ------------------------------------------------------------------------
    def u_space(self, i: int):
        """Sub-space of u_i (i = 0: u1, 1: u2) in W."""
        return (self.W.sub(0) if self.micropolar else self.W).sub(i)

    @property
    def omega_space(self):
        return self.W.sub(1) if self.micropolar else None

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

    def add_bc(self, space, dofs, rate=0.0, value_fn=None) -> IncrementBC:
        """Increment value rate * d_lambda (or value_fn(lambda0, d_lambda)) on ``dofs``."""
        bc = IncrementBC(space, dofs, rate, value_fn)
        bc.value = fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        self.bcs.append(bc)
        self._snes_problem = None
        return bc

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
            F = F - sign * const * self._v[1] * ds
        self._dirichlet = [fem.dirichletbc(bc.value, bc.dofs, bc.space) for bc in self.bcs]
        J = ufl.derivative(F, self.dw, ufl.TrialFunction(self.W)) + self._J_material
        options = dict(self.petsc_options)
        db = PETSc.Options()
        for key in [k for k in options if k.startswith("mat_mumps")]:
            db[f"{self.prefix}{key}"] = options.pop(key)
        problem = NonlinearProblem(F, self.dw, bcs=self._dirichlet, J=J,
                                   petsc_options_prefix=self.prefix, petsc_options=options)
        snes = problem.solver
        fctx = {"u": self.dw, "residual": problem.F, "jacobian": problem.J,
                "bcs": self._dirichlet}
        jctx = {"u": self.dw, "jacobian": problem.J, "preconditioner": None,
                "bcs": self._dirichlet}
        snes.setFunction(self._residual, problem.b, kargs=fctx)
        snes.setJacobian(self._jacobian, problem.A, None, kargs=jctx)
        self._residuals = []
        snes.setMonitor(lambda _s, _it, rnorm: self._residuals.append(float(rnorm)))
        self._snes_problem = problem
        self._x_evaluated = problem.x.duplicate()
        self._x_work = problem.x.duplicate()
        self._evaluated = False

    # ----- SNES callbacks ----------------------------------------------------------------
    def _evaluate_law(self, x):
        """Kernel at the current iterate; False if any point failed (on any rank)."""
        x.copy(self._x_evaluated)
        self._evaluated = True
        t0 = time.perf_counter()
        kin = self.rule.evaluate(self._kin_expr)
        res = self.law.update(self.S_n, self.e_n, np.ascontiguousarray(kin[:, :6]),
                              np.ascontiguousarray(kin[:, 6]), tangent=True)
        local_ok = res.ok
        ok = self.comm.allreduce(local_ok, op=MPI.LAND)
        if not local_ok:
            fails = res.failures()
            i, msg = fails[0]
            self.last_failure = (f"{msg} at quadrature point {i} (rank {self.comm.rank}, "
                                 f"{len(fails)} points failed; S = {np.round(self.S_n[i], 1)}"
                                 f", e = {self.e_n[i]:.4f}, increment = {kin[i]})")
        if ok:
            self.S_trial, self.e_trial, self._kin_trial = res.S, res.e, kin
            self.rule.write(self.S_q, res.S)
            self.rule.write(self.C_q, res.C.reshape(self.rule.size, 36))
            self.rule.write(self.Cw_q, res.C_spin)
        self.timers["law"] += time.perf_counter() - t0
        return ok

    def _residual(self, snes, x, b, **ctx):
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        fem.petsc.assign(x, self.dw)
        if not self._evaluate_law(x):
            b.set(np.inf)
            return
        t0 = time.perf_counter()
        assemble_residual(snes, x, b, **ctx)
        self.timers["residual"] += time.perf_counter() - t0

    def _evaluated_at(self, x) -> bool:
        if not self._evaluated:
            return False
        self._x_evaluated.copy(self._x_work)
        self._x_work.axpy(-1.0, x)
        return self._x_work.norm(PETSc.NormType.NORM_INFINITY) == 0.0

    def _jacobian(self, snes, x, A, P, **ctx):
        if not self._evaluated_at(x):
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            fem.petsc.assign(x, self.dw)
            self._evaluate_law(x)
        t0 = time.perf_counter()
        assemble_jacobian(snes, x, A, P, **ctx)
        self.timers["jacobian"] += time.perf_counter() - t0

    # ----- one increment -----------------------------------------------------------------
    def prepare(self, lam0: float, dlam: float) -> None:
        if self._snes_problem is None:
            self._build()
        for bc in self.bcs:
            bc.set_increment(lam0, dlam)
        for t2, const, _, _ in self.tractions:
            const.value = t2(lam0 + dlam)

    def solve_increment(self, lam0: float, dlam: float, guess=None) -> IncrementRecord:
        """Solve the increment lam0 -> lam0 + dlam (state unchanged until `commit`)."""
        self.prepare(lam0, dlam)
        self.dw.x.array[:] = 0.0 if guess is None else guess
        for bc in self._dirichlet:
            bc.set(self.dw.x.array)
        self.dw.x.scatter_forward()
        self._residuals = []
        self.last_failure = ""
        self.timers = dict(law=0.0, residual=0.0, jacobian=0.0)
        t0 = time.perf_counter()
        problem = self._snes_problem
        snes = problem.solver
        fem.petsc.assign(self.dw, problem.x)
        snes.solve(None, problem.x)
        reason = snes.getConvergedReason()
        problem.x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        fem.petsc.assign(problem.x, self.dw)
        converged = reason > 0
        if converged and not self._evaluated_at(problem.x):
            converged = self._evaluate_law(problem.x)
        message = "converged" if converged else (self.last_failure or _reason_text(reason))
        return IncrementRecord(converged, snes.getIterationNumber(), list(self._residuals),
                               reason, message, time.perf_counter() - t0, dict(self.timers))

    def commit(self) -> None:
        """Accept the solved increment: history, total fields, node motion in x2."""
        self.S_n = self.S_trial.copy()
        self.e_n = self.e_trial.copy()
        self.last_increment = self._kin_trial
        self.u.x.array[:] += self.dw.x.array[self._u_map]
        if self.micropolar:
            self.omega.x.array[:] += self.dw.x.array[self._w_map]
        if self.large:
            self._move_mesh()

    def _move_mesh(self):
        if self._geometry_map is None:
            V1 = fem.functionspace(self.mesh, ("Lagrange", 1))
            gdm = self.mesh.geometry.dofmaps[0]
            gmap = np.empty(self.mesh.geometry.x.shape[0], dtype=np.int64)
            gmap[gdm.ravel()] = V1.dofmap.list.ravel()
            self._geometry_map = (V1, fem.Function(V1), gmap)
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
