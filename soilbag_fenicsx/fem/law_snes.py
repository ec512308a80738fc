"""The SNES machinery shared by the incremental problems with a quadrature-space law.

`QuadratureLawProblem` holds what `CosseratProblem` (2D) and `CosseratColumn` (1D) have in
common: the law evaluated at the quadrature points inside the SNES callbacks (in the
residual callback with the consistent tangent only if a Jacobian is expected at that
iterate, see `QuadratureLawProblem._jacobian_expected`; in the Jacobian callback again, with
the tangent, if the stored fields do not hold the tangent of its iterate), the failure
report of a material point, the solve of one increment and the commit of the history.

The state of the law at the points is a `material_points.MaterialPoints`
(``material_points``: committed and trial arrays by the names the law declares), made by
`_init_state_and_forms`. A subclass provides, before `_attach_snes` is called: ``mesh``,
``law``, ``rule`` (a `QuadratureRule`), ``material_points``,
``S_q``/``C_q``/``Cw_q`` (quadrature Functions of the stress and the tangent blocks), ``_kin_expr`` (the [dE, dW] Expression), ``dw`` (increment Function),
``u``/``omega`` with ``_u_map``/``_w_map``, ``micropolar``, ``large``, ``bcs`` and the
methods ``prepare(lam0, dlam)`` and ``_move_mesh()``. Hooks: ``_before_assembly()`` (per
iterate), ``_after_residual(x, b)`` and ``_after_jacobian(A)`` (per assembly) and
``_before_solve(lam0, dlam)`` (per increment).
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass, field

import numpy as np
from dolfinx import fem
from dolfinx.fem.petsc import NonlinearProblem, assemble_jacobian
from mpi4py import MPI
from petsc4py import PETSc

from ..material.state import STRESS, VOID_RATIO
from .material_points import MaterialPoints
from .residual_assembly import assemble_residual_lifted_if_needed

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
    # PORD ordering. With the default full-matrix contact (`problem.BOUND_SOLVERS`) the
    # analysis is done once per run and the numeric factorization is what counts: at
    # h = 0.2 cm PORD needs 0.53x the elimination flops of AMD (METIS 0.63x), and the linear
    # solve took 0.78x the CPU time of AMD on 1 rank and 0.76x the wall time on 2 (METIS
    # 0.79x / 0.86x), the same iterates (BENCHMARKS.md). The VI solvers, which analyse at
    # every iteration, take AMD (`VI_ORDERING`), whose analysis is the cheapest.
    "mat_mumps_icntl_7": 4,
}


#: MUMPS ordering (ICNTL(7)) of the VI solvers, which analyse a new reduced matrix at
#: every Newton iteration: AMD. At h = 0.5 cm METIS cost 5x AMD in the analysis for the
#: same numeric factorization time (linear solve 0.62x with AMD).
VI_ORDERING = 0

#: PETSc's error code of a failure in an external library (PETSC_ERR_LIB)
PETSC_ERR_LIB = 76

#: line search of the second try of an increment whose full Newton steps ran out of
#: iterations or stagnated (`QuadratureLawProblem.solve_increment`). Near localization the full steps
#: can end in a two-cycle: one quadrature point toggling between the tension cut-off apex
#: (zero tangent) and the law, every iteration, at any step size (measured: the
#: frictionless soilbag at h = 2 cm stopped at u2 = 2.1 mm, its residual alternating at
#: 1.2e-6 and 1.5e-6 F_v against the tolerance 1e-6 F_v). Backtracking damps the toggle;
#: it costs about 7 % more law evaluations than full steps where both converge (h = 1 cm),
#: so it is the fallback, not the default.
RETRY_LINE_SEARCH = "bt"

#: Newton stops early and goes to the retry when its best residual of the last
#: STAGNATION_WINDOW iterations is not below STAGNATION_RATIO times the best of the
#: window before, and the residuals of both windows lie within a factor STAGNATION_BAND
#: (`stagnating`): a two-cycle (the apex toggle above) or a plateau, where the remaining
#: full steps up to snes_max_it only waste iterations (measured: 25 of them before each
#: retry). Quadratic or linear convergence faster than a factor 0.9 per window is never
#: stopped, nor a Newton that wanders (residuals over more than the band) and may still
#: converge: a coarse soilbag with a yielding bag converged at iteration 18 after its
#: residual had gone from 32 up to 1580 N/m and back (a stop at 9 there cut the step).
STAGNATION_WINDOW = 4
STAGNATION_RATIO = 0.9
STAGNATION_BAND = 10.0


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
    points_below_e_d_far: int = 0   # points of the last law evaluation (all ranks) that
                                    # the law flagged as evaluated below e_d far from its
                                    # tension cut-off apex (`PointUpdate.n_below_e_d_far`)
    pass_iterations: list = None    # Newton iterations of each pass over the couplings'
                                    # active sets (`CosseratProblem.solve_increment`);
                                    # default: one pass, [iterations]

    def __post_init__(self):
        if self.pass_iterations is None:
            self.pass_iterations = [self.iterations]


def stagnating(residuals, window: int = STAGNATION_WINDOW, ratio: float = STAGNATION_RATIO,
               band: float = STAGNATION_BAND) -> bool:
    """True if the best of the last ``window`` residual norms (Newton's, in order, the
    start's first) is not below ``ratio`` times the best of the ``window`` before, and
    the last 2 ``window`` norms lie within a factor ``band`` of each other."""
    r = residuals
    if len(r) <= 2 * window:
        return False
    last = r[-2 * window:]
    return (min(r[-window:]) >= ratio * min(r[-2 * window:-window])
            and max(last) <= band * min(last))


def reason_text(reason: int) -> str:
    names = {v: k for k, v in PETSc.SNES.ConvergedReason.__dict__.items() if isinstance(v, int)}
    return f"SNES diverged ({names.get(reason, reason)})"


def weak_callback(method):
    """``method`` (a bound method) called through a weak reference.

    A PETSc object keeps the Python callables set on it (SNES function, Jacobian,
    monitor) where the garbage collector cannot see them, so a strong bound method makes
    problem -> SNES -> method -> problem an uncollectable cycle: every problem of a process
    stayed alive with its mesh and the mesh's MPI communicators, and a long test session
    ran out of MPICH's 2048 context ids ("Too many communicators", exit code 15)."""
    ref = weakref.WeakMethod(method)

    def call(*args, **kwargs):
        return ref()(*args, **kwargs)

    return call


def nonlinear_problem(F, u, J, bcs, prefix, options, kind=None,
                      entity_maps=None) -> NonlinearProblem:
    """`NonlinearProblem` whose factor-matrix options (``mat_mumps_*``) and the options of
    the sub-solvers of a field split (``fieldsplit_*``) survive: they are read at the
    first PC set-up, after NonlinearProblem has removed its options again, so they are
    kept in the database under the prefix. ``entity_maps``: for forms with unknowns on a
    submesh (see `dolfinx.fem.form`)."""
    options = dict(options)
    db = PETSc.Options()
    for key in [k for k in options if k.startswith(("mat_mumps", "fieldsplit_"))]:
        db[f"{prefix}{key}"] = options.pop(key)
    return NonlinearProblem(F, u, bcs=bcs, J=J, kind=kind, petsc_options_prefix=prefix,
                            petsc_options=options, entity_maps=entity_maps)


def geometry_degree(msh) -> int:
    """Degree of the coordinate element of ``msh`` (1: straight-sided cells)."""
    return msh.geometry.cmaps[0].degree


class QuadratureLawProblem:
    """Base class: the law in the SNES callbacks, one increment, commit (see module)."""

    #: whether the guess of the increment being prepared is the last committed increment
    #: scaled to its step (set by `solve_increment` around its `prepare`)
    guess_is_extrapolated = False

    def _init_spaces(self, u_degree, w_degree):
        """W = P(u_degree)^2 x P(w_degree) for a micro-polar law, else the displacement
        space alone (the rotation is left out); total fields u, omega and increment dw."""
        import basix.ufl

        msh = self.mesh
        cell = msh.basix_cell()
        Pu = basix.ufl.element("Lagrange", cell, u_degree, shape=(2,))
        self.micropolar = bool(getattr(self.law, "micropolar", True))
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
        self.bcs: list[IncrementBC] = []

    def u_space(self, i: int):
        """Sub-space of the displacement component u_i (i = 0, 1) in W."""
        return (self.W.sub(0) if self.micropolar else self.W).sub(i)

    @property
    def omega_space(self):
        """Sub-space of the Cosserat rotation in W (None for a classical continuum)."""
        return self.W.sub(1) if self.micropolar else None

    def add_bc(self, space, dofs, rate=0.0, value_fn=None, profile=None) -> IncrementBC:
        """Dirichlet condition on the increment (see `IncrementBC`)."""
        bc = IncrementBC(space, dofs, rate, value_fn, profile)
        if profile is None:
            bc.value = fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        self.bcs.append(bc)
        self._snes_problem = None
        return bc

    def _init_state_and_forms(self, S0, e0, xq, strain_increment, work):
        """History from S0, e0 (arrays, or callables of the point coordinates xq; e0
        also a field with ``quadrature_values(rule)``, e.g. `random_field.RandomVoidRatio`),
        the quadrature Functions, and the internal residual and material Jacobian forms
        built from the kinematics ``strain_increment(du, dom, large) -> (dE, dW)`` and the
        virtual work ``work(stress6, v, eta, du, large)`` (UFL)."""
        import ufl

        from .kinematics import WEAK_FORM_COMPONENTS

        n = self.rule.size
        S = S0(xq) if callable(S0) else S0
        if hasattr(e0, "quadrature_values"):
            e = e0.quadrature_values(self.rule)
        else:
            e = e0(xq) if callable(e0) else e0
        self.material_points = MaterialPoints(self.law, n,
                                              {STRESS.name: S, VOID_RATIO.name: e})
        tangent, spin = self.law.tangent_blocks
        self.S_q = self.rule.function((STRESS.size,), "S")
        self.C_q = self.rule.function((spin.size, spin.size), tangent.name)
        self.Cw_q = self.rule.function((spin.size,), spin.name)
        self.rule.write(self.S_q, self.S_n)
        self._init_law_state()
        if self.micropolar:
            du, dom = ufl.split(self.dw)
            v, eta = ufl.TestFunctions(self.W)
        else:
            du, dom = self.dw, None
            v, eta = ufl.TestFunction(self.W), None
        trial = ufl.TrialFunction(self.W)
        dE, dW = strain_increment(du, dom, self.large)
        self._kin_expr = self.rule.expression(ufl.as_vector([*dE, dW]))
        S6 = ufl.as_vector([self.S_q[k] for k in WEAK_FORM_COMPONENTS])
        dx = self.rule.dx
        self._F_internal = work(S6, v, eta, du, self.large) * dx
        dS = self.C_q * ufl.derivative(dE, self.dw, trial) + self.Cw_q * ufl.derivative(
            dW, self.dw, trial)
        self._J_material = work(dS, v, eta, du, self.large) * dx
        # the public handles of the couplings (`fem.coupling`): the UFL increment and the
        # test functions of the displacement and of the rotation (None if not micro-polar)
        self.du, self.domega, self.v, self.eta = du, dom, v, eta

    def _init_law_state(self):
        self.timers = dict(law=0.0, residual=0.0, jacobian=0.0)
        self.last_failure = ""
        self.points_below_e_d_far = 0
        self._snes_problem = None
        self._geometry_map = None

    @property
    def S_n(self) -> np.ndarray:
        """Committed stress (n, 7) of the points (Pa; couple stresses N/m)."""
        return self.material_points.committed[STRESS.name]

    @property
    def e_n(self) -> np.ndarray:
        """Committed void ratio (n,) of the points."""
        return self.material_points.committed[VOID_RATIO.name]

    @property
    def last_increment(self):
        """[dE, dW] (n, 7) of the last committed increment (None before the first)."""
        return self.material_points.last_increment

    def _attach_snes(self, problem, u_ctx, bcs=None):
        """Route the SNES callbacks of ``problem`` through the law evaluation; ``bcs``
        all Dirichlet conditions of ``problem`` (default: those of the field)."""
        snes = problem.solver
        bcs = self._dirichlet if bcs is None else bcs
        fctx = {"u": u_ctx, "residual": problem.F, "jacobian": problem.J, "bcs": bcs}
        if (blocks := problem.b.getAttr("_blocks")) is not None:
            fctx["_blocks"] = blocks
        jctx = {"u": u_ctx, "jacobian": problem.J, "preconditioner": None, "bcs": bcs}
        self._u_ctx = u_ctx
        snes.setFunction(weak_callback(self._residual), problem.b, kargs=fctx)
        snes.setJacobian(weak_callback(self._jacobian), problem.A, None, kargs=jctx)
        self._residuals = []
        snes.setMonitor(weak_callback(self._monitor))
        self._snes_problem = problem
        self._x_evaluated = problem.x.duplicate()
        self._x_work = problem.x.duplicate()
        self._x_start = problem.x.duplicate()   # the start of Newton, for its retry
        self._stagnated = False
        self._evaluated = False
        self._evaluated_tangent = False

    def _monitor(self, snes, iteration, rnorm):
        """Record the residual norm; stop a stagnating Newton (`STAGNATION_WINDOW`)."""
        self._residuals.append(float(rnorm))
        if snes.getConvergedReason() == 0 and stagnating(self._residuals):
            self._stagnated = True
            snes.setConvergedReason(PETSc.SNES.ConvergedReason.DIVERGED_DTOL)

    @property
    def snes_objects(self):
        """(SNES, solution vector, residual vector, Jacobian matrix), after `prepare`."""
        p = self._snes_problem
        return p.solver, p.x, p.b, p.A

    # ----- SNES callbacks ----------------------------------------------------------------
    def _evaluate_law(self, x, tangent):
        """Law at the current iterate x: the stress and, with ``tangent``, the consistent
        tangent into the quadrature Functions; returns False if any point failed (all
        ranks). A stress-only update gives bitwise the stress of an update with the tangent
        (same sub-steps), so the iterates do not depend on which callback evaluated."""
        x.copy(self._x_evaluated)
        self._evaluated = True
        self._evaluated_tangent = tangent
        t0 = time.perf_counter()
        kin = self.rule.evaluate(self._kin_expr)
        res = self.material_points.update(kin, tangent=tangent)
        comm = self.mesh.comm
        local_ok = res.ok
        # one collective per evaluation: the failed ranks and the flagged points
        failed, far = comm.allreduce(
            np.array([0 if local_ok else 1, res.n_below_e_d_far]), op=MPI.SUM)
        ok = failed == 0
        self.points_below_e_d_far = int(far)
        if not local_ok:
            self.last_failure = self.material_points.failure_message(res, kin, comm.rank)
        if ok:
            self.rule.write(self.S_q, self.material_points.trial[STRESS.name])
            if tangent:
                self.rule.write(self.C_q, res.C.reshape(self.rule.size, 36))
                self.rule.write(self.Cw_q, res.C_spin)
        self.timers["law"] += time.perf_counter() - t0
        return ok

    def _before_assembly(self):
        """Hook per iterate, after the law and before the residual assembly."""

    def _before_solve(self, lam0, dlam):
        """Hook per increment, just before SNES starts (e.g. VI bounds)."""

    def _after_residual(self, x, b):
        """Hook per residual, after its assembly at the iterate x (e.g. the active set of
        the bounds)."""

    def _after_jacobian(self, A):
        """Hook per Jacobian, after its assembly (e.g. the rows of the active bounds)."""

    def _jacobian_expected(self, snes) -> bool:
        """Whether SNES will ask for the Jacobian at the iterate whose residual is about to
        be evaluated: not at its last iteration, and not if the residual norm extrapolated
        from the last two at their ratio is below the tolerance (the check of a converged
        iterate, about a fifth of the residuals of a soilbag run).

        The residual callback evaluates the tangent only then. An update with the tangent
        costs 2.2-3.5 stress-only ones, so the stress alone in every residual and the tangent
        again in each Jacobian would cost more than it saves (1.2x the law time, measured); a
        wrong guess costs an unused tangent or one extra stress-only update, never a
        different iterate."""
        r = self._residuals
        rtol, atol, _, max_it = snes.getTolerances()
        if len(r) >= max_it:
            return False
        if len(r) < 2 or r[-2] <= 0.0:
            return True
        return r[-1] * r[-1] / r[-2] >= max(atol, rtol * r[0])

    def _residual(self, snes, x, b, **ctx):
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        fem.petsc.assign(x, self._u_ctx)
        if not self._evaluate_law(x, tangent=self._jacobian_expected(snes)):
            b.set(np.inf)
            return
        self._before_assembly()
        t0 = time.perf_counter()
        assemble_residual_lifted_if_needed(snes, x, b, **ctx)
        self._after_residual(x, b)
        self.timers["residual"] += time.perf_counter() - t0

    def _evaluated_at(self, x) -> bool:
        """True if the quadrature fields belong to the iterate x."""
        if not self._evaluated:
            return False
        self._x_evaluated.copy(self._x_work)
        self._x_work.axpy(-1.0, x)
        return self._x_work.norm(PETSc.NormType.NORM_INFINITY) == 0.0

    def _jacobian(self, snes, x, A, P, **ctx):
        """SNES Jacobian: the law is evaluated again, with the tangent, unless the stored
        fields hold the tangent of the iterate x."""
        if not (self._evaluated_tangent and self._evaluated_at(x)):
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            fem.petsc.assign(x, self._u_ctx)
            self._evaluate_law(x, tangent=True)
        t0 = time.perf_counter()
        assemble_jacobian(snes, x, A, P, **ctx)
        self._after_jacobian(A)
        self.timers["jacobian"] += time.perf_counter() - t0

    # ----- one increment -----------------------------------------------------------------
    def solve_increment(self, lam0: float, dlam: float, guess=None,
                        extrapolated: bool = False) -> IncrementRecord:
        """Solve for the increment from load factor lam0 to lam0 + dlam (state unchanged
        until `commit`). ``guess``: initial increment array (e.g. a scaled predictor);
        ``extrapolated``: it is the last committed increment scaled to this step (the
        stepper's predictor), so that `prepare` may extrapolate other unknowns alike
        (``guess_is_extrapolated``)."""
        self.guess_is_extrapolated = bool(extrapolated and guess is not None)
        try:
            self.prepare(lam0, dlam)
        finally:
            self.guess_is_extrapolated = False     # it describes this guess only
        self.dw.x.array[:] = 0.0 if guess is None else guess
        for bc in self._dirichlet:
            bc.set(self.dw.x.array)
        self.dw.x.scatter_forward()
        self._residuals = []
        self.last_failure = ""
        self.timers = dict(law=0.0, residual=0.0, jacobian=0.0)
        t0 = time.perf_counter()
        problem = self._snes_problem
        fem.petsc.assign(self._u_ctx, problem.x)
        self._before_solve(lam0, dlam)
        problem.x.copy(self._x_start)
        retried = 0
        stagnated = False
        self._stagnated = False
        try:
            snes = self._snes_solve(problem)
            if (self._stagnated or snes.getConvergedReason()
                    == PETSc.SNES.ConvergedReason.DIVERGED_MAX_IT):
                retried, stagnated = snes.getIterationNumber(), self._stagnated
                snes = self._retry_with_line_search(snes, problem, self._x_start)
        except PETSc.Error as err:
            # an error of an external library inside SNES (MUMPS failing on a singular
            # matrix) is a failed increment, cut back like a divergence, not a crash; it
            # leaves the SNES vectors locked, so the solver is built anew for the next
            # attempt. Any other error propagates: e.g. an exception raised in a callback
            # (PETSc error 101), such as the stop at once on a second signal.
            if err.ierr != PETSC_ERR_LIB:
                raise
            iterations = problem.solver.getIterationNumber()
            self._snes_problem = None
            return IncrementRecord(False, iterations, list(self._residuals), -1,
                                   f"linear solve failed (PETSc error {err.ierr})",
                                   time.perf_counter() - t0, dict(self.timers),
                                   self.points_below_e_d_far)
        reason = snes.getConvergedReason()
        problem.x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        fem.petsc.assign(problem.x, self._u_ctx)
        converged = reason > 0
        if reason == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE:
            self._reset_linear_solver(snes)
        if converged and not self._evaluated_at(problem.x):
            # the stored trial state must belong to the converged iterate
            converged = self._evaluate_law(problem.x, tangent=False)
        failure = ("the residual stagnated" if self._stagnated
                   else self.last_failure or reason_text(reason))
        message = "converged" if converged else failure
        if retried:
            why = ", which stagnated" if stagnated else ""
            message += (f" (retried with the {RETRY_LINE_SEARCH} line search after {retried} "
                        f"full steps{why})")
        return IncrementRecord(converged, retried + snes.getIterationNumber(),
                               list(self._residuals),
                               reason, message, time.perf_counter() - t0, dict(self.timers),
                               self.points_below_e_d_far)

    def _reset_linear_solver(self, snes):
        """After a failed linear solve: a failed factorization (e.g. a singular matrix:
        law points at zero stiffness) leaves MUMPS in an error state that the next solve
        raises as error 76 in MatSolve; a reset of the PC makes the next increment
        factorize afresh."""
        snes.getKSP().getPC().reset()

    def _retry_with_line_search(self, snes, problem, start):
        """Newton again from ``start`` with the `RETRY_LINE_SEARCH` line search on the SNES
        ``snes`` that ran out of iterations; its own line search is restored after."""
        line_search = snes.getLineSearch()
        kind = line_search.getType()
        start.copy(problem.x)
        self._residuals = []
        line_search.setType(RETRY_LINE_SEARCH)
        self._stagnated = False
        try:
            return self._snes_solve(problem)
        finally:
            line_search.setType(kind)

    def _snes_solve(self, problem):
        """Run Newton on ``problem.x`` (start: the guess with the Dirichlet values); returns
        the SNES that ran. Hook: `periodic.PeriodicCosseratProblem` solves a reduced system."""
        problem.solver.solve(None, problem.x)
        return problem.solver

    def _commit_history(self) -> None:
        """History and total fields of the solved increment."""
        self.material_points.commit()
        self.u.x.array[:] += self.dw.x.array[self._u_map]
        if self.micropolar:
            self.omega.x.array[:] += self.dw.x.array[self._w_map]

    # ----- checkpoint interface ------------------------------------------------------------
    def state_arrays(self) -> dict:
        """The committed state for a checkpoint (`soilbag_fenicsx.checkpoint`):
        ``points``: owned quadrature-point arrays (n_points, k), the committed state by
        the law's variable names (`MaterialPoints.arrays`: for the laws here the stress
        in Pa, Pa m and the void ratio) and the last increment [dE, dW] (if any);
        ``functions``: the
        live Functions u (m), omega (rad) and the last increment dw (the next Newton
        guess), which a loader overwrites in place. The mesh geometry is not included."""
        points = self.material_points.arrays()
        functions = {"u": self.u, "dw": self.dw}
        if self.micropolar:
            functions["omega"] = self.omega
        return {"points": points, "functions": functions}

    def load_state(self, state: dict) -> None:
        """Set the committed quadrature state from ``state["points"]`` (as given by
        `state_arrays`, owned points); the Functions are loaded by the caller."""
        self.material_points.load(state["points"])
        self.rule.write(self.S_q, self.S_n)

    def _geometry_node_map(self, V):
        """Map from geometry nodes to the dofs of a Lagrange space of the geometry's
        degree (same cell-wise layout)."""
        gdm = self.mesh.geometry.dofmaps[0]
        gmap = np.empty(self.mesh.geometry.x.shape[0], dtype=np.int64)
        gmap[gdm.ravel()] = V.dofmap.list.ravel()
        return gmap
