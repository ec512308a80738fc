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

from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .field_split import set_field_splits
from .kinematics import (WEAK_FORM_COMPONENTS, follower_pressure_work,
                         generalized_strain_increment, stress_vector_work)
from .law_snes import (DEFAULT_PETSC_OPTIONS, VI_ORDERING, QuadratureLawProblem,
                       geometry_degree, nonlinear_problem, weak_callback)
from .quadrature import QuadratureRule, boundary_measure

#: How the VI bounds of `CosseratProblem.bounds` are solved:
#: "active_set": Newton (newtonls) on the full system, the active bounds as diagonal rows
#:     of the one Jacobian matrix (fixed sparsity pattern: MUMPS does its symbolic
#:     analysis once per run), the step projected onto the bounds; the active set and the
#:     projection are those of vinewtonrsls, so the iterates are the same;
#: "vinewtonrsls": PETSc's reduced-space VI solver (a new reduced matrix, and hence a new
#:     MUMPS analysis, at every Newton iteration);
#: "vinewtonssls": PETSc's semismooth VI solver (full system, Fischer-Burmeister).
BOUND_SOLVERS = ("active_set", "vinewtonrsls", "vinewtonssls")
#: A bound counts as active within this distance (m) if the residual pushes against it:
#: the default of PETSc's VI solvers (``snes_vi_zero_tolerance``), so that "active_set"
#: takes the active sets of vinewtonrsls.
VI_ZERO_TOLERANCE = 1.0e-8
#: Bounds of this size or larger (m) are no bounds. The PETSc VI solvers get them as
#: +-PETSc.INFINITY: with a finite 1e300 the Fischer-Burmeister function of vinewtonssls
#: is not finite.
UNBOUNDED = 1.0e300
#: passes of one increment over a coupling's active set (see `solve_increment`); the
#: frictional bag's passes over its external pressure count here too (12 stopped
#: delta = 10 at h = 2 cm at u2 = 5.8 mm with "not settled")
MAX_ACTIVE_SET_PASSES = 20


@dataclass
class Pressure:
    """Follower pressure p(lambda) (Pa, positive in compression) on facets ``ds``."""

    p: object            # callable lambda -> Pa
    ds: object           # ufl.Measure restricted to the loaded facets


class CosseratProblem(QuadratureLawProblem):
    """Plane-strain Cosserat continuum with a point law evaluated in quadrature space.

    msh       dolfinx mesh (coordinates in m), updated in place if ``large``
    law       object with ``update(S, e, dE, dW, tangent) -> PointUpdate``
    S0, e0    initial state at the owned quadrature points: (n, 7) Pa and (n,) (or
              callables of the point coordinates (n, 2) returning them)
    u_degree, w_degree, quad_degree
              Lagrange degrees of u and omega, and the one quadrature degree
    large     updated Lagrangian with mesh motion (True) or small strain (False)

    ``bounds(lam0, dlam)`` (set after construction) gives the VI bounds of an increment,
    solved as ``bound_solver`` says (one of `BOUND_SOLVERS`; set it before the first
    increment);
    ``absolute_tolerance()`` the SNES absolute residual tolerance of the next increment
    (e.g. relative to the current load level); None keeps the option value;
    ``field_split`` the layout of the splits (`field_split.FIELD_SPLITS`) if the PETSc
    options choose ``pc_type = fieldsplit`` (set it before the first increment).
    """

    def __init__(self, msh, law, S0, e0, *, u_degree=2, w_degree=1, quad_degree=2,
                 large=True, petsc_options=None, prefix="cosserat_"):
        self.mesh = msh
        self.law = law
        self.large = large
        self.rule = QuadratureRule(msh, quad_degree)
        self._init_spaces(u_degree, w_degree)

        X = ufl.SpatialCoordinate(msh)
        xq = self.rule.evaluate(self.rule.expression(X))
        self._init_state_and_forms(S0, e0, xq, generalized_strain_increment,
                                   stress_vector_work)
        self.pressures: list[Pressure] = []
        self.couplings = []
        self.bounds = None
        self.bound_solver = "active_set"
        self._active_set = False
        self._in_solve = False
        self._bounded = None
        self._diagonal = None
        self._active_rows = None
        self.absolute_tolerance = None
        self.field_split = "coupled"
        self._given_options = dict(petsc_options or {})
        self.petsc_options = dict(DEFAULT_PETSC_OPTIONS, **self._given_options)
        self.prefix = prefix

    # ----- set-up ------------------------------------------------------------------------
    def add_pressure(self, p, ds) -> Pressure:
        """Follower pressure p(lambda) (Pa) on the facets of ``ds``, integrated with the
        explicit boundary rule (`quadrature.boundary_measure`)."""
        load = Pressure(p, boundary_measure(ds))
        load.constant = fem.Constant(self.mesh, PETSc.ScalarType(p(0.0)))
        self.pressures.append(load)
        self._snes_problem = None
        return load

    def add_coupling(self, coupling) -> None:
        """Attach a component with extra unknowns and residual terms (e.g. the bag): a
        `fem.coupling.Coupling` (its protocol and the handles it may use are there)."""
        self.couplings.append(coupling)
        self._snes_problem = None

    @property
    def unknowns(self) -> list:
        return [self.dw] + [u for c in self.couplings for u in c.unknowns]

    def _build(self):
        n = ufl.FacetNormal(self.mesh)
        F = self._F_internal
        for load in self.pressures:
            F = F - follower_pressure_work(load.constant, self.v, self.du, n, self.large) * load.ds
        extra_F = []
        for c in self.couplings:
            term, forms = c.residuals(self)
            if term is not None:
                F = F + term
            extra_F += forms
        unknowns = self.unknowns
        self._dirichlet = [fem.dirichletbc(bc.value, bc.dofs, bc.space) for bc in self.bcs]
        options = dict(self.petsc_options)
        if self.bound_solver not in BOUND_SOLVERS:
            raise ValueError(f"bound_solver must be one of {BOUND_SOLVERS}, got "
                             f"{self.bound_solver!r}")
        active_set = self.bounds is not None and options["snes_type"] == "newtonls"
        if active_set and self.bound_solver != "active_set":
            options["snes_type"] = self.bound_solver
            active_set = False
            if "mat_mumps_icntl_7" not in self._given_options:
                options["mat_mumps_icntl_7"] = VI_ORDERING
        if extra_F:
            Fs = [F] + extra_F
            J = [[ufl.derivative(Fi, uj, ufl.TrialFunction(uj.function_space))
                  for uj in unknowns] for Fi in Fs]
            J[0][0] = J[0][0] + self._J_material
            entity_maps = [m for c in self.couplings for m in c.entity_maps]
            bcs = self._dirichlet + [bc for c in self.couplings for bc in c.dirichlet]
            problem = nonlinear_problem(Fs, unknowns, J, bcs, self.prefix, options,
                                        kind="mpi", entity_maps=entity_maps)
            self._attach_snes(problem, unknowns, bcs)
        else:
            J = ufl.derivative(F, self.dw, ufl.TrialFunction(self.W)) + self._J_material
            problem = nonlinear_problem(F, self.dw, J, self._dirichlet, self.prefix, options)
            self._attach_snes(problem, self.dw)
        if options["pc_type"] == "fieldsplit":
            if options["snes_type"] != "newtonls":
                raise ValueError("a field split needs the full system: bound_solver "
                                 f"'active_set', not {options['snes_type']!r}")
            set_field_splits(self, problem, self.field_split)
        self._lower = problem.x.duplicate()
        self._upper = problem.x.duplicate()
        self._bounded = None
        self._diagonal = None
        self._active_set = active_set
        if active_set:
            # zeroed rows keep their entries: the pattern, and with it the MUMPS
            # analysis, stays the same for every active set
            problem.A.setOption(PETSc.Mat.Option.KEEP_NONZERO_PATTERN, True)
            problem.solver.setLineSearchPreCheck(weak_callback(self._project_step))

    @property
    def w_owned_size(self) -> int:
        """Owned entries of the W block at the front of the (block) solution vector."""
        im = self.W.dofmap.index_map
        return im.size_local * self.W.dofmap.index_map_bs

    # ----- hooks of QuadratureLawProblem -------------------------------------------------
    def _before_assembly(self):
        for c in self.couplings:
            c.update_iterate(self)

    def _before_solve(self, lam0, dlam):
        if self.bounds is not None:
            self._set_bounds(lam0, dlam)
        if self.absolute_tolerance is not None:
            self._snes_problem.solver.setTolerances(atol=self.absolute_tolerance())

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

    def solve_increment(self, lam0: float, dlam: float, guess=None, extrapolated=False):
        """Solve the increment (`QuadratureLawProblem.solve_increment`) until every
        coupling accepts the converged iterate (`Coupling.accept`), at most
        ``MAX_ACTIVE_SET_PASSES`` times, each pass from the iterate of the last; the record
        sums the passes (``pass_iterations`` lists their Newton iterations)."""
        rec = super().solve_increment(lam0, dlam, guess, extrapolated)
        while rec.converged and not all([c.accept(self) for c in self.couplings]):
            if len(rec.pass_iterations) == MAX_ACTIVE_SET_PASSES:
                rec.converged = False
                rec.message = f"active set not settled after {MAX_ACTIVE_SET_PASSES} passes"
                break
            again = super().solve_increment(lam0, dlam, self.dw.x.array.copy())
            rec.converged, rec.reason, rec.message = again.converged, again.reason, again.message
            rec.iterations += again.iterations
            rec.residuals += again.residuals
            rec.seconds += again.seconds
            for k, v in again.timers.items():
                rec.timers[k] += v
            rec.points_below_e_d_far = again.points_below_e_d_far
            rec.pass_iterations.append(again.iterations)
        return rec

    def _set_bounds(self, lam0, dlam):
        """Variable bounds of an increment; ``self.bounds(lam0, dlam)`` gives (lower,
        upper) for the owned W entries (m or rad), the other blocks stay unbounded.
        "active_set": the bounded entries and their bounds are kept and the start of
        Newton is projected onto them; otherwise they go to the PETSc VI solver."""
        lo, hi = (np.asarray(b, dtype=float) for b in self.bounds(lam0, dlam))
        problem = self._snes_problem
        if self._active_set:
            idx = np.flatnonzero((lo > -UNBOUNDED) | (hi < UNBOUNDED)).astype(PETSc.IntType)
            start = problem.x.getOwnershipRange()[0]
            self._bounded = (idx, lo[idx], hi[idx], idx + start)
            x = problem.x.getArray()
            x[idx] = np.clip(x[idx], lo[idx], hi[idx])
            return
        nw = self.w_owned_size
        big = PETSc.INFINITY
        for vec, part in ((self._lower, lo), (self._upper, hi)):
            arr = vec.getArray()
            arr[:] = -big if vec is self._lower else big
            arr[:nw] = np.where(np.abs(part) >= UNBOUNDED, np.sign(part) * big, part)
            vec.setArray(arr)
        problem.solver.setVariableBounds(self._lower, self._upper)

    def _reset_linear_solver(self, snes):
        """The PC reset (`QuadratureLawProblem._reset_linear_solver`) also drops the
        index sets of a field split: they are given again."""
        super()._reset_linear_solver(snes)
        if self.petsc_options["pc_type"] == "fieldsplit":
            set_field_splits(self, self._snes_problem, self.field_split)

    def _snes_solve(self, problem):
        """Newton; the active-set rows of "active_set" exist only within it, so that the
        SNES callbacks called outside (e.g. a finite-difference check of the Jacobian)
        give the residual and Jacobian of the equations."""
        self._in_solve = True
        try:
            return super()._snes_solve(problem)
        finally:
            self._in_solve = False

    def _project_step(self, x, y):
        """Line-search pre-check of "active_set": the step y is changed so that the next
        iterate x - y is projected onto the bounds (as vinewtonrsls projects its)."""
        idx, lo, hi, _ = self._bounded
        xa, ya = x.getArray(readonly=True), y.getArray()
        ya[idx] = xa[idx] - np.clip(xa[idx] - ya[idx], lo, hi)

    def _after_residual(self, x, b):
        """"active_set": the active bounds of the iterate x, with the rule of vinewtonrsls
        (at a bound within `VI_ZERO_TOLERANCE` with the residual pushing against it); their
        residual entries are zeroed, so the Newton step leaves them at the bound and the
        residual norm is that of the inactive entries (the norm vinewtonrsls tests)."""
        if not (self._active_set and self._in_solve and self._bounded is not None):
            return
        idx, lo, hi, rows = self._bounded
        xa, f = x.getArray(readonly=True)[idx], b.getArray()
        fa = f[idx]
        active = (((xa <= lo + VI_ZERO_TOLERANCE) & (fa > 0.0))
                  | ((xa >= hi - VI_ZERO_TOLERANCE) & (fa < 0.0)))
        f[idx[active]] = 0.0
        self._active_rows = rows[active]

    def _after_jacobian(self, A):
        """"active_set": the rows of the active bounds become diagonal rows (entries kept
        as zeros: same pattern). Their residual is zero, so the step is zero there and
        their columns add nothing to the other rows: the system is that of vinewtonrsls.
        The diagonal is the largest diagonal entry of the bounded rows (N/m per m), so it
        is an acceptable MUMPS pivot next to the columns' entries. (MatZeroRowsColumns,
        which clears the columns as well, needs a diagonal entry in every row, and the
        multiplier blocks of the interlocked bag have none.)"""
        if not (self._active_set and self._in_solve and self._active_rows is not None):
            return
        if self._diagonal is None:
            self._diagonal = A.createVecLeft()
        A.getDiagonal(self._diagonal)
        d = np.abs(self._diagonal.getArray(readonly=True)[self._bounded[0]])
        scale = self.mesh.comm.allreduce(d.max(initial=0.0), op=MPI.MAX)
        A.zeroRows(self._active_rows, diag=scale if scale > 0.0 else 1.0)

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
        self._commit_history()
        for c in self.couplings:
            c.commit(self)
        if self.large:
            self._move_mesh()

    def _move_mesh(self):
        if self._geometry_map is None:
            V = fem.functionspace(self.mesh, ("Lagrange", geometry_degree(self.mesh), (2,)))
            self._geometry_map = (V, fem.Function(V), self._geometry_node_map(V))
        _, f, gmap = self._geometry_map
        f.interpolate(self.dw.sub(0).collapse() if self.micropolar else self.dw)
        f.x.scatter_forward()
        self.mesh.geometry.x[:, :2] += f.x.array.reshape(-1, 2)[gmap]

    # ----- post-processing helpers -------------------------------------------------------
    def internal_work(self, direction) -> float:
        """Global internal virtual work of the current stress on a Function ``direction``
        of W (e.g. 1 on the top u2 dofs gives the platen force), N per m depth."""
        dv, deta = ufl.split(direction) if self.micropolar else (direction, None)
        S6 = ufl.as_vector([self.S_q[k] for k in WEAK_FORM_COMPONENTS])
        form = fem.form(stress_vector_work(S6, dv, deta, self.du, self.large) * self.rule.dx)
        return self.mesh.comm.allreduce(fem.assemble_scalar(form))
