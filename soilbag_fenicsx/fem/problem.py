"""One incremental, updated-Lagrangian Cosserat problem solved by PETSc SNES.

The constitutive law enters only through ``law.update(S, e, dE, dW, tangent)`` (see
`soilbag_fenicsx.material.laws`); this module knows nothing of hypoplasticity.

Per Newton iterate of an increment:

1. the generalized strain increment dE and the spin dW are evaluated at the quadrature
   points by one compiled `fem.Expression`;
2. the law returns the end-of-increment stresses and the consistent tangent, written into
   quadrature Functions (the committed history is untouched);
3. residual and Jacobian are assembled with the same quadrature rule. The Jacobian is the
   UFL derivative with the quadrature stress held fixed (geometric part, follower loads)
   plus the material part: the virtual work of dS = C dE'(dw) + C_spin dW'(dw).

After a converged increment `commit` stores the new state, accumulates the total fields
and moves the mesh (large deformation).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.petsc import NonlinearProblem, assemble_jacobian, assemble_residual
from petsc4py import PETSc

from .kinematics import (WEAK_FORM_COMPONENTS, follower_pressure_work,
                         generalized_strain_increment, stress_vector_work)
from .quadrature import QuadratureRule

DEFAULT_PETSC_OPTIONS = {
    "snes_type": "newtonls",
    "snes_linesearch_type": "basic",
    "snes_rtol": 1.0e-10,
    "snes_atol": 1.0e-10,
    "snes_stol": 0.0,
    "snes_max_it": 25,
    "ksp_type": "preonly",
    "pc_type": "lu",
    "pc_factor_mat_solver_type": "mumps",
    "mat_mumps_icntl_14": 200,   # extra MUMPS workspace (VI reduced systems, dense bag rows)
}


@dataclass
class IncrementBC:
    """Dirichlet condition on the increment on ``dofs`` of the sub-space ``space`` (e.g.
    `CosseratProblem.u_space(1)` for du2): value = rate * d_lambda, or
    value_fn(lambda0, d_lambda) if given (m or rad), times ``profile(x)`` if given (then
    ``dofs`` is the pair located on (space, space.collapse()[0]))."""

    space: object
    dofs: object
    rate: float = 0.0
    value_fn: object = None
    profile: object = None
    value: object = field(init=False)

    def __post_init__(self):
        if self.profile is None:
            self.value = None
            return
        V, _ = self.space.collapse()
        self.value = fem.Function(V)
        self.value.interpolate(self.profile)
        self._shape = self.value.x.array.copy()

    def increment_value(self, lam0: float, dlam: float) -> float:
        return self.value_fn(lam0, dlam) if self.value_fn is not None else self.rate * dlam

    def set_increment(self, lam0: float, dlam: float) -> None:
        if self.profile is None:
            self.value.value = self.increment_value(lam0, dlam)
        else:
            self.value.x.array[:] = self._shape * self.increment_value(lam0, dlam)


@dataclass
class Pressure:
    """Follower pressure p(lambda) (Pa, positive in compression) on facets ``ds``."""

    p: object            # callable lambda -> Pa
    ds: object           # ufl.Measure restricted to the loaded facets


@dataclass
class IncrementRecord:
    """Outcome of one attempted increment."""

    converged: bool
    iterations: int
    residuals: list
    reason: int
    message: str
    seconds: float
    timers: dict      # seconds spent in: law (kernel + quadrature bookkeeping), residual and
                      # jacobian assembly; the rest of ``seconds`` is mostly the linear solve


class CosseratProblem:
    """Plane-strain Cosserat continuum with a point law evaluated in quadrature space.

    msh       dolfinx mesh (coordinates in m), updated in place if ``large``
    law       object with ``update(S, e, dE, dW, tangent) -> PointUpdate``
    S0, e0    initial state at the owned quadrature points: (n, 7) Pa and (n,) (or
              callables of the point coordinates (n, 2) returning them)
    u_degree, w_degree, quad_degree
              Lagrange degrees of u and omega, and the one quadrature degree
    large     updated Lagrangian with mesh motion (True) or small strain (False)
    """

    def __init__(self, msh, law, S0, e0, *, u_degree=2, w_degree=1, quad_degree=2,
                 large=True, petsc_options=None, prefix="cosserat_"):
        self.mesh = msh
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
        else:   # leave the rotation out: a classical continuum
            self.W = self.Vu = fem.functionspace(msh, Pu)
            self._u_map = slice(None)
            self.omega = None
        self.dw = fem.Function(self.W, name="increment")
        self.u = fem.Function(self.Vu, name="u")

        X = ufl.SpatialCoordinate(msh)
        xq = self.rule.evaluate(self.rule.expression(X))
        self.S_n = np.array(S0(xq) if callable(S0) else S0, dtype=float).reshape(self.rule.size, 7)
        self.e_n = np.array(e0(xq) if callable(e0) else np.broadcast_to(e0, (self.rule.size,)),
                            dtype=float).copy()
        self.S_q = self.rule.function((7,), "S")
        self.C_q = self.rule.function((6, 6), "C")
        self.Cw_q = self.rule.function((6,), "C_spin")
        self.rule.write(self.S_q, self.S_n)
        self.S_trial = self.S_n.copy()
        self.e_trial = self.e_n.copy()
        self._kin_trial = None
        self.last_increment = None   # [dE, dW] (n, 7) of the last committed increment

        if self.micropolar:
            du, dom = ufl.split(self.dw)
            v, eta = ufl.TestFunctions(self.W)
        else:
            du, dom = self.dw, None
            v, eta = ufl.TestFunction(self.W), None
        trial = ufl.TrialFunction(self.W)
        dE, dW = generalized_strain_increment(du, dom, large)
        self._kin_expr = self.rule.expression(ufl.as_vector([*dE, dW]))
        S6 = ufl.as_vector([self.S_q[k] for k in WEAK_FORM_COMPONENTS])
        dx = self.rule.dx
        self._F_internal = stress_vector_work(S6, v, eta, du, large) * dx
        dS = self.C_q * ufl.derivative(dE, self.dw, trial) + self.Cw_q * ufl.derivative(
            dW, self.dw, trial)
        self._J_material = stress_vector_work(dS, v, eta, du, large) * dx
        self._du, self._dom, self._v, self._eta = du, dom, v, eta
        self.bcs: list[IncrementBC] = []
        self.pressures: list[Pressure] = []
        self.couplings = []
        self.bounds = None
        self.petsc_options = dict(DEFAULT_PETSC_OPTIONS, **(petsc_options or {}))
        self.prefix = prefix
        self._snes_problem = None
        self.timers = dict(law=0.0, residual=0.0, jacobian=0.0)
        self.last_failure = ""
        self._geometry_map = None

    # ----- set-up ------------------------------------------------------------------------
    def u_space(self, i: int):
        """Sub-space of the displacement component u_i (i = 0, 1) in W."""
        return (self.W.sub(0) if self.micropolar else self.W).sub(i)

    @property
    def omega_space(self):
        """Sub-space of the Cosserat rotation in W (None for a classical continuum)."""
        return self.W.sub(1) if self.micropolar else None

    def add_bc(self, space, dofs, rate=0.0, value_fn=None, profile=None) -> IncrementBC:
        bc = IncrementBC(space, dofs, rate, value_fn, profile)
        if profile is None:
            bc.value = fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        self.bcs.append(bc)
        self._snes_problem = None
        return bc

    def add_pressure(self, p, ds) -> Pressure:
        load = Pressure(p, ds)
        load.constant = fem.Constant(self.mesh, PETSc.ScalarType(p(0.0)))
        self.pressures.append(load)
        self._snes_problem = None
        return load

    def add_coupling(self, coupling) -> None:
        """Attach a component with extra unknowns and residual terms (e.g. the bag).

        A coupling has ``unknowns`` (list of Functions, e.g. in a real space),
        ``residuals(problem)`` -> (term added to the residual of W or None, list with one
        residual form per unknown), ``prepare(problem, lam0, dlam)`` (before an increment),
        ``update_iterate(problem)`` (per Newton iterate, before assembly) and
        ``commit(problem)`` (after a converged increment, before the mesh moves).
        """
        self.couplings.append(coupling)
        self._snes_problem = None

    @property
    def unknowns(self) -> list:
        return [self.dw] + [u for c in self.couplings for u in c.unknowns]

    def _build(self):
        n = ufl.FacetNormal(self.mesh)
        F = self._F_internal
        for load in self.pressures:
            F = F - follower_pressure_work(load.constant, self._v, self._du, n, self.large) * load.ds
        extra_F = []
        for c in self.couplings:
            term, forms = c.residuals(self)
            if term is not None:
                F = F + term
            extra_F += forms
        unknowns = self.unknowns
        self._dirichlet = [fem.dirichletbc(bc.value, bc.dofs, bc.space) for bc in self.bcs]
        options = dict(self.petsc_options)
        # factor-matrix options are read at the first PC set-up, after NonlinearProblem
        # has removed its options again: keep them in the database under our prefix
        db = PETSc.Options()
        for key in [k for k in options if k.startswith("mat_mumps")]:
            db[f"{self.prefix}{key}"] = options.pop(key)
        if self.bounds is not None:
            options.setdefault("snes_type", "vinewtonrsls")
            if options["snes_type"] == "newtonls":
                options["snes_type"] = "vinewtonrsls"
        if extra_F:
            Fs = [F] + extra_F
            J = [[ufl.derivative(Fi, uj, ufl.TrialFunction(uj.function_space))
                  for uj in unknowns] for Fi in Fs]
            J[0][0] = J[0][0] + self._J_material
            problem = NonlinearProblem(Fs, unknowns, bcs=self._dirichlet, J=J, kind="mpi",
                                       petsc_options_prefix=self.prefix, petsc_options=options)
            u_ctx = unknowns
        else:
            J = ufl.derivative(F, self.dw, ufl.TrialFunction(self.W)) + self._J_material
            problem = NonlinearProblem(F, self.dw, bcs=self._dirichlet, J=J,
                                       petsc_options_prefix=self.prefix, petsc_options=options)
            u_ctx = self.dw
        snes = problem.solver
        fctx = {"u": u_ctx, "residual": problem.F, "jacobian": problem.J,
                "bcs": self._dirichlet}
        if (blocks := problem.b.getAttr("_blocks")) is not None:
            fctx["_blocks"] = blocks
        jctx = {"u": u_ctx, "jacobian": problem.J, "preconditioner": None,
                "bcs": self._dirichlet}
        self._u_ctx = u_ctx
        snes.setFunction(self._residual, problem.b, kargs=fctx)
        snes.setJacobian(self._jacobian, problem.A, None, kargs=jctx)
        self._residuals = []
        snes.setMonitor(lambda _s, _it, rnorm: self._residuals.append(float(rnorm)))
        self._snes_problem = problem
        self._x_evaluated = problem.x.duplicate()
        self._x_work = problem.x.duplicate()
        self._lower = problem.x.duplicate()
        self._upper = problem.x.duplicate()
        self._evaluated = False

    @property
    def w_owned_size(self) -> int:
        """Owned entries of the W block at the front of the (block) solution vector."""
        im = self.W.dofmap.index_map
        return im.size_local * self.W.dofmap.index_map_bs

    # ----- SNES callbacks ----------------------------------------------------------------
    def _evaluate_law(self, x):
        """Kernel at the current iterate; returns False if any point failed (all ranks)."""
        x.copy(self._x_evaluated)
        self._evaluated = True
        t0 = time.perf_counter()
        kin = self.rule.evaluate(self._kin_expr)
        res = self.law.update(self.S_n, self.e_n, np.ascontiguousarray(kin[:, :6]),
                              np.ascontiguousarray(kin[:, 6]), tangent=True)
        local_ok = res.ok
        ok = self.mesh.comm.allreduce(local_ok, op=_land())
        if not local_ok:
            fails = res.failures()
            i, msg = fails[0]
            self.last_failure = (f"{msg} at quadrature point {i} (rank {self.mesh.comm.rank}"
                                 f", {len(fails)} points failed; S = {np.round(self.S_n[i], 1)}"
                                 f", e = {self.e_n[i]:.4f}, increment = {kin[i]})")
        if not ok:
            self.timers["law"] += time.perf_counter() - t0
            return False
        self.S_trial, self.e_trial, self._kin_trial = res.S, res.e, kin
        self.rule.write(self.S_q, res.S)
        self.rule.write(self.C_q, res.C.reshape(self.rule.size, 36))
        self.rule.write(self.Cw_q, res.C_spin)
        self.timers["law"] += time.perf_counter() - t0
        return True

    def _residual(self, snes, x, b, **ctx):
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        fem.petsc.assign(x, self._u_ctx)
        if not self._evaluate_law(x):
            b.set(np.inf)
            return
        for c in self.couplings:
            c.update_iterate(self)
        t0 = time.perf_counter()
        assemble_residual(snes, x, b, **ctx)
        self.timers["residual"] += time.perf_counter() - t0

    def _evaluated_at(self, x) -> bool:
        """True if the quadrature fields belong to the iterate x."""
        if not self._evaluated:
            return False
        self._x_evaluated.copy(self._x_work)
        self._x_work.axpy(-1.0, x)
        return self._x_work.norm(PETSc.NormType.NORM_INFINITY) == 0.0

    def _jacobian(self, snes, x, A, P, **ctx):
        if not self._evaluated_at(x):
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            fem.petsc.assign(x, self._u_ctx)
            self._evaluate_law(x)
        t0 = time.perf_counter()
        assemble_jacobian(snes, x, A, P, **ctx)
        self.timers["jacobian"] += time.perf_counter() - t0

    # ----- one increment -----------------------------------------------------------------
    def prepare(self, lam0: float, dlam: float) -> None:
        """Compile (once) and set the Dirichlet values and loads of an increment."""
        if self._snes_problem is None:
            self._build()
        for bc in self.bcs:
            bc.set_increment(lam0, dlam)
        for load in self.pressures:
            load.constant.value = load.p(lam0 + dlam)
        for c in self.couplings:
            c.prepare(self, lam0, dlam)

    @property
    def snes_objects(self):
        """(SNES, solution vector, residual vector, Jacobian matrix), after `prepare`."""
        p = self._snes_problem
        return p.solver, p.x, p.b, p.A

    def solve_increment(self, lam0: float, dlam: float, guess=None) -> IncrementRecord:
        """Solve for the increment from load factor lam0 to lam0 + dlam (state unchanged
        until `commit`). ``guess``: initial increment array (e.g. a scaled predictor)."""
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
        fem.petsc.assign(self._u_ctx, problem.x)
        if self.bounds is not None:
            self._set_bounds(lam0, dlam)
        snes.solve(None, problem.x)
        reason = snes.getConvergedReason()
        problem.x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        fem.petsc.assign(problem.x, self._u_ctx)
        converged = reason > 0
        if converged and not self._evaluated_at(problem.x):
            # the stored trial state must belong to the converged iterate
            converged = self._evaluate_law(problem.x)
        message = "converged" if converged else (self.last_failure or _reason_text(reason))
        return IncrementRecord(converged, snes.getIterationNumber(), list(self._residuals),
                               reason, message, time.perf_counter() - t0, dict(self.timers))

    def _set_bounds(self, lam0, dlam):
        """Variable bounds of the VI solver; ``self.bounds(lam0, dlam)`` gives (lower,
        upper) for the owned W entries, the other blocks stay unbounded."""
        lo, hi = self.bounds(lam0, dlam)
        nw = self.w_owned_size
        big = PETSc.INFINITY
        for vec, part in ((self._lower, lo), (self._upper, hi)):
            arr = vec.getArray()
            arr[:] = -big if vec is self._lower else big
            arr[:nw] = part
            vec.setArray(arr)
        self._snes_problem.solver.setVariableBounds(self._lower, self._upper)

    def residual_at_solution(self):
        """Owned W entries of the residual at the current solution, assembled without
        Dirichlet conditions: the reactions on prescribed and on bound-active dofs."""
        problem = self._snes_problem
        b = problem.b.duplicate()
        b.zeroEntries()
        if (blocks := problem.b.getAttr("_blocks")) is not None:
            b.setAttr("_blocks", blocks)
        fem.petsc.assemble_vector(b, problem.F)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        out = b.getArray()[: self.w_owned_size].copy()
        b.destroy()
        return out

    def commit(self) -> None:
        """Accept the solved increment: history, total fields, mesh motion."""
        self.S_n = self.S_trial.copy()
        self.e_n = self.e_trial.copy()
        self.last_increment = self._kin_trial
        du = self.dw.x.array[self._u_map]
        self.u.x.array[:] += du
        if self.micropolar:
            self.omega.x.array[:] += self.dw.x.array[self._w_map]
        for c in self.couplings:
            c.commit(self)
        if self.large:
            self._move_mesh()

    def _move_mesh(self):
        if self._geometry_map is None:
            V1 = fem.functionspace(self.mesh, ("Lagrange", 1, (2,)))
            gdm = self.mesh.geometry.dofmaps[0]
            vdm = V1.dofmap.list
            gmap = np.empty(self.mesh.geometry.x.shape[0], dtype=np.int64)
            gmap[gdm.ravel()] = vdm.ravel()
            self._geometry_map = (V1, fem.Function(V1), gmap)
        V1, f, gmap = self._geometry_map
        f.interpolate(self.dw.sub(0).collapse() if self.micropolar else self.dw)
        f.x.scatter_forward()
        self.mesh.geometry.x[:, :2] += f.x.array.reshape(-1, 2)[gmap]

    # ----- post-processing helpers -------------------------------------------------------
    def internal_work(self, direction) -> float:
        """Global internal virtual work of the current stress on a Function ``direction``
        of W (e.g. 1 on the top u2 dofs gives the platen force), N per m depth."""
        dv, deta = ufl.split(direction) if self.micropolar else (direction, None)
        S6 = ufl.as_vector([self.S_q[k] for k in WEAK_FORM_COMPONENTS])
        form = fem.form(stress_vector_work(S6, dv, deta, self._du, self.large) * self.rule.dx)
        return self.mesh.comm.allreduce(fem.assemble_scalar(form))


def _land():
    from mpi4py import MPI

    return MPI.LAND


def _reason_text(reason: int) -> str:
    names = {v: k for k, v in PETSc.SNES.ConvergedReason.__dict__.items() if isinstance(v, int)}
    return f"SNES diverged ({names.get(reason, reason)})"
