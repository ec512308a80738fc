"""Two rigid platens: the bottom one fixed at x2 = 0, the top one moved by a load program.

The top platen stands at x2 = H0 - u2 and is displaced horizontally by u1; it moves
parallel to itself (its rotation is fixed). Every boundary point is a unilateral contact
candidate of both platens. `segment` (a `load_program.Segment`) gives the platen path of
the current stage; u2 is prescribed, or, in a stage that holds the vertical force F_v, a
global unknown of the Newton system with the equation F_top(u2) = F_v.

Normal contact, by ``contact``:

* ``"vi"``: variable bounds on the vertical displacement increment of the boundary dofs
  (exact, no penetration; solved as `CosseratProblem.bound_solver` says); the reactions are
  the residual entries of the dofs at a bound. Frictionless only, displacement control only.
* ``"penalty"``: the penetrations of the end configuration
  g_top = x2 + du2 - (H0 - u2),  g_bottom = -(x2 + du2)  (m, > 0 penetrating)
  give the contact pressures p = k <g> (k = ``penalty``, Pa/m), i.e. the residual terms
  (p_top - p_bottom) v2; the penetration is p / k.

Friction (``friction``, penalty contact only): ``"frictionless"``, ``"coulomb"`` with
``friction_angle`` delta (degrees) or ``"rough"`` (no slip). The relative tangential
displacement of a boundary point against a platen, s = x1 + du1 - U1 (U1 the platen's
horizontal position), and its committed stick anchor a_n give the trial friction stress
tau_tr = k (s - a_n); the return mapping of Coulomb's law |tau| <= tan(delta) p is

    tau = tau_tr                          if |tau_tr| <= tan(delta) p   (stick)
    tau = tan(delta) p sign(tau_tr)       otherwise                    (slip),

with the residual term tau v1 and the exact derivative of this map (including its
dependence on p) in the Jacobian. After a converged increment the anchor becomes
a_n = s - tau / k (out of contact tau = 0, so nothing is stored). The frictional forms use
the Gauss-Lobatto rule of 3 points per facet, whose points are the P2 nodes of the facet,
for the normal and the tangential terms alike: the anchor is kept as a P2 Function and is
then exact at every quadrature point (no projection of a path-dependent state), and
|F_h| <= tan(delta) F_v holds exactly, with equality when every contact node slides.
Frictionless penalty contact keeps the Gauss rule of `quadrature.boundary_measure`.

Forces are per metre depth, compression positive: F_v (top), F_v_bottom, and the
horizontal forces the platens exert on the soil, F_h (top, positive along +x1) and
F_h_bottom.
"""

from __future__ import annotations

import math

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from .coupling import Coupling
from .parallel import global_max, global_min, global_sum
from .quadrature import boundary_measure

CONTACTS = ("vi", "penalty")
FRICTIONS = ("frictionless", "coulomb", "rough")
#: Gauss-Lobatto rule of the frictional forms: 3 points per facet, the P2 facet nodes
NODAL_RULE = {"quadrature_rule": "GLL", "quadrature_degree": 3}
PETSC_INF = 1.0e300


def _pressure(k, g):
    """Penalty contact pressure k <g> (Pa) of the penetration g (m). A closed gap (g = 0)
    counts as active, so its Jacobian holds the stiffness k: the predictor of an increment
    puts the flats exactly on the platens, and with the derivative of max(g, 0) there
    (zero) the first Newton matrix would leave the rigid modes free."""
    return ufl.conditional(ufl.ge(g, 0.0), k * g, 0.0)


class RigidPlatens(Coupling):
    """Coupling (`fem.coupling`) of the two rigid platens to a `CosseratProblem`.

    problem   the `CosseratProblem`
    facets    indices of the boundary facets that may touch a platen
    ds        their ufl Measure
    H0        initial height of the top platen (m)
    contact, penalty, friction, friction_angle
              see the module docstring (penalty in Pa/m, friction_angle in degrees)
    force_control
              whether a stage of the run holds F_v (then the top platen's u2 is an
              unknown of the Newton system in every stage; penalty contact only)
    """

    def __init__(self, problem, facets, ds, H0: float, *, contact="vi", penalty=1.0e12,
                 friction="frictionless", friction_angle=0.0, force_control=False,
                 tangential_penalty=None):
        if contact not in CONTACTS:
            raise ValueError(f"contact must be one of {list(CONTACTS)}, got {contact!r}")
        if friction not in FRICTIONS:
            raise ValueError(f"friction must be one of {list(FRICTIONS)}, got {friction!r}")
        if contact == "vi" and (friction != "frictionless" or force_control):
            raise ValueError("platen friction and force control need contact='penalty' "
                             "(the VI bounds are frictionless and displacement-driven)")
        if contact == "penalty" and not penalty > 0:
            raise ValueError(f"contact penalty must be > 0 (Pa/m), got {penalty!r}")
        if friction == "coulomb" and not 0 < friction_angle < 90:
            raise ValueError(f"friction_angle must lie in (0, 90) degrees for Coulomb "
                             f"friction, got {friction_angle!r}")
        self.problem = problem
        self.H0 = H0
        self.contact = contact
        self.friction = friction
        self.friction_angle = friction_angle
        self.force_control = force_control
        self.tangential_penalty = tangential_penalty
        msh = problem.mesh
        self.comm = msh.comm
        self.segment = None
        U2 = problem.u_space(1)
        V2, u2_dofs = U2.collapse()
        w_dofs, v_dofs = fem.locate_dofs_topological((U2, V2), 1, facets)
        owned = w_dofs < problem.w_owned_size
        self._contact_w = w_dofs[owned]
        self._contact_v = v_dofs[owned]
        self._V2 = V2
        self._u2_dofs = np.ravel(u2_dofs)
        self._u1_dofs = np.ravel(problem.u_space(0).collapse()[1])
        self.u1 = 0.0                  # committed platen position (m)
        self.u2 = 0.0
        self._u2_rate = 0.0            # du2/dlambda of the last committed increment,
        self._rate_stage = None        # in this stage
        self.unknowns = ()
        self._tau_top = self._tau_bottom = None
        if contact == "vi":
            problem.bounds = self._bounds
        else:
            self._init_penalty(problem, ds, penalty)
        problem.add_coupling(self)

    # -- penalty forms --------------------------------------------------------------------
    def _init_penalty(self, problem, ds, k):
        msh = problem.mesh
        frictional = self.friction != "frictionless"
        if frictional and problem.u_space(0).element.basix_element.degree != 2:
            raise ValueError("platen friction needs P2 displacements (its Gauss-Lobatto "
                             "points are the P2 facet nodes)")
        # one explicit rule for residual, Jacobian and force forms (module docstring)
        self.ds = ds(metadata=NODAL_RULE) if frictional else boundary_measure(ds)
        self._k = fem.Constant(msh, PETSc.ScalarType(k))
        self._kt = fem.Constant(msh, PETSc.ScalarType(self.tangential_penalty or k))
        self._U1 = fem.Constant(msh, PETSc.ScalarType(0.0))
        if self.force_control:
            R = fem.functionspace(msh, basix.ufl.real_element(msh.basix_cell(), ()))
            self.U2 = fem.Function(R, name="platen_u2")
            self.unknowns = (self.U2,)
            self._force_mode = fem.Constant(msh, PETSc.ScalarType(0.0))
            self._F_target = fem.Constant(msh, PETSc.ScalarType(0.0))
            self._U2_target = fem.Constant(msh, PETSc.ScalarType(0.0))
            self._gamma = fem.Constant(msh, PETSc.ScalarType(1.0))   # |Gamma_n| (m)
            self._gamma_form = fem.form(fem.Constant(msh, 1.0) * self.ds)
        else:
            self.U2 = fem.Constant(msh, PETSc.ScalarType(0.0))
        du = problem.du
        x = ufl.SpatialCoordinate(msh)
        x2 = x[1] + du[1]
        self._p_top = _pressure(self._k, x2 - (self.H0 - self.U2))
        self._p_bottom = _pressure(self._k, -x2)
        if frictional:
            V = fem.functionspace(msh, ("Lagrange", 2))
            self.anchor_top = fem.Function(V, name="anchor_top")
            self.anchor_bottom = fem.Function(V, name="anchor_bottom")
            s_top = x[0] + du[0] - self._U1
            s_bottom = x[0] + du[0]
            self._tau_top, self._slip_top = self._friction(
                s_top, self.anchor_top, self._p_top, x2 - (self.H0 - self.U2))
            self._tau_bottom, self._slip_bottom = self._friction(
                s_bottom, self.anchor_bottom, self._p_bottom, -x2)
            points = V.element.interpolation_points
            self._anchor_exprs = [
                (self.anchor_top, fem.Expression(s_top - self._tau_top / self._kt, points)),
                (self.anchor_bottom,
                 fem.Expression(s_bottom - self._tau_bottom / self._kt, points))]
            # at rest no friction is stored: a = s (with du = 0)
            for anchor, s_rest in ((self.anchor_top, x[0] - self._U1),
                                   (self.anchor_bottom, x[0])):
                anchor.interpolate(fem.Expression(s_rest, points))
                anchor.x.scatter_forward()
        self._force_forms = None

    def _friction(self, s, anchor, p, gap):
        """(friction stress tau (Pa), slip indicator 1/0) of the return mapping."""
        trial = self._kt * (s - anchor)
        if self.friction == "rough":
            return ufl.conditional(ufl.ge(gap, 0.0), trial, 0.0), 0.0 * p
        mu = math.tan(math.radians(self.friction_angle))
        limit = mu * p
        slips = ufl.gt(abs(trial), limit)
        tau = ufl.conditional(slips, limit * ufl.sign(trial), trial)
        return tau, ufl.conditional(ufl.And(slips, ufl.gt(p, 0.0)), 1.0, 0.0)

    def residuals(self, problem):
        if self.contact == "vi":
            return None, []
        v = problem.v
        term = (self._p_top - self._p_bottom) * v[1] * self.ds
        if self._tau_top is not None:
            term = term + (self._tau_top + self._tau_bottom) * v[0] * self.ds
        if not self.force_control:
            return term, []
        q = ufl.TestFunction(self.U2.function_space)
        c = self._force_mode
        # force mode: F_top - F_v; displacement mode: k H0 (u2 - u2_target), both N/m
        equation = (c * (self._p_top - self._F_target / self._gamma)
                    + (1 - c) * self._k * self.H0 * (self.U2 - self._U2_target) / self._gamma)
        return term, [equation * q * self.ds]

    @property
    def pressure(self):
        """Penalty contact: UFL contact pressure p_top + p_bottom of the current iterate
        (Pa), e.g. for a bag pressed on the soil by the platens."""
        if self.contact != "penalty":
            raise ValueError("the contact pressure is a field of the penalty contact only")
        return self._p_top + self._p_bottom

    # -- the path ---------------------------------------------------------------------------
    def set_segment(self, segment) -> None:
        """Follow the platen path of ``segment`` (a `load_program.Segment`) from now on."""
        if segment.force_held and not self.force_control:
            raise ValueError("a stage that holds F_v needs the platens built with "
                             "force_control=True")
        self.segment = segment

    def u2_prescribed(self, lam: float) -> float:
        """The top platen's u2 (m) at lam as prescribed by the path (while the force is
        held: the committed position)."""
        seg = self.segment
        return self.u2 if seg.force_held else seg.u2_at(lam)

    def prepare(self, problem, lam0, dlam):
        self._lam = lam = lam0 + dlam     # the increment being solved (and committed)
        self._dlam = dlam
        if self.contact == "vi":
            return
        seg = self.segment
        self._U1.value = seg.u1_at(lam)
        if not self.force_control:
            self.U2.value = seg.u2_at(lam)
            return
        self._gamma.value = global_sum(self.comm, fem.assemble_scalar(self._gamma_form))
        self._force_mode.value = 1.0 if seg.force_held else 0.0
        self._F_target.value = seg.stage.F_v if seg.force_held else 0.0
        self._U2_target.value = self.u2 if seg.force_held else seg.u2_at(lam)
        # the unknown starts (also on a retry) from the prescribed position, or while
        # the force is held from the committed one moved at the rate of the last
        # increment of the stage, as the increment of the soil is extrapolated
        rate = self._u2_rate if self._rate_stage == seg.index else 0.0
        start = self.u2 + rate * dlam if seg.force_held else seg.u2_at(lam)
        self.U2.x.array[:] = start

    def predictor(self, lam0: float, dlam: float):
        """First Newton guess of an increment without a previous one to extrapolate:
        the homogeneous motion du2 = -dU2 x2 / H, du1 = dU1 x2 / H (H the current top
        height), which puts both platens in contact at once (with du = 0 only the top
        one would be active and the vertical translation would be free)."""
        seg = self.segment
        P = self.problem
        guess = np.zeros_like(P.dw.x.array)
        height = self.H0 - self.u2_prescribed(lam0)
        y = self._V2.tabulate_dof_coordinates()[:, 1]     # the mesh has moved to x_n
        if seg.rate_u2:
            guess[self._u2_dofs] = -(dlam * seg.rate_u2) * y / height
        if seg.rate_u1:
            guess[self._u1_dofs] = (dlam * seg.rate_u1) * y / height
        return guess

    def _bounds(self, lam0, dlam):
        nw = self.problem.w_owned_size
        lo = np.full(nw, -PETSC_INF)
        hi = np.full(nw, PETSC_INF)
        _, y = self.heights()
        lo[self._contact_w] = -y
        hi[self._contact_w] = self.H0 - self.segment.u2_at(lam0 + dlam) - y
        return lo, hi

    # -- results ------------------------------------------------------------------------------
    @property
    def contact_dofs(self):
        """Owned entries of the W block at the boundary u2 dofs (the contact candidates)."""
        return self._contact_w

    def heights(self):
        """Current x1, x2 of the boundary u2 dofs (the mesh has moved to x_n)."""
        X = self._V2.tabulate_dof_coordinates()[self._contact_v]
        return X[:, 0], X[:, 1]

    def iterate_u2(self, lam: float) -> float:
        """The top platen's u2 (m) of the current iterate."""
        if self.contact == "penalty" and self.force_control:
            return float(self.U2.x.array[0])
        return self.u2_prescribed(lam)

    def forces(self) -> tuple[float, float]:
        """Penalty contact: (top, bottom) vertical platen forces int p ds of the current
        iterate (N/m, compression > 0)."""
        return tuple(self._assemble()[:2])

    def _assemble(self):
        if self._force_forms is None:
            exprs = [self._p_top, self._p_bottom]
            if self._tau_top is not None:
                contact_top = ufl.conditional(ufl.gt(self._p_top, 0.0), 1.0, 0.0)
                contact_bottom = ufl.conditional(ufl.gt(self._p_bottom, 0.0), 1.0, 0.0)
                exprs += [-self._tau_top, -self._tau_bottom, self._slip_top,
                          contact_top, self._slip_bottom, contact_bottom]
            self._force_forms = [fem.form(e * self.ds) for e in exprs]
        return [global_sum(self.comm, fem.assemble_scalar(f)) for f in self._force_forms]

    def reactions(self, lam: float) -> dict:
        """Platen forces (N/m), contact widths (m), the largest tensile nodal contact
        reaction (N/m; zero for a sound contact) and the sliding share of each contact
        length (0..1; 0 without friction) of the current iterate at lam."""
        P = self.problem
        x, y = self.heights()
        x2 = y + P.dw.x.array[self._contact_w]
        u2 = self.iterate_u2(lam)
        out = dict(u1=self.segment.u1_at(lam), u2=u2, F_h=0.0, F_h_bottom=0.0,
                   sliding_top=0.0, sliding_bottom=0.0)
        if self.contact == "vi":       # the reactions on the dofs at the bounds
            r = P.residual_at_solution()[self._contact_w]
            tol = 1e-7 * self.H0
            top = np.abs(x2 - (self.H0 - u2)) < tol
            bot = np.abs(x2) < tol
            # the platen pushes down on the top (r < 0) and up on the bottom (r > 0)
            F_top = -global_sum(self.comm, r[top].sum())
            F_bot = global_sum(self.comm, r[bot].sum())
            pulls = np.concatenate([r[top], -r[bot]])
            tension = global_max(self.comm, pulls.max() if pulls.size else 0.0)
        else:                          # penalty: k <g> >= 0 wherever it acts
            top = x2 - (self.H0 - u2) > 0.0
            bot = x2 < 0.0
            values = self._assemble()
            F_top, F_bot = values[:2]
            if len(values) > 2:
                Fh, Fh_bot, s_top, c_top, s_bot, c_bot = values[2:]
                out.update(F_h=Fh, F_h_bottom=Fh_bot,
                           sliding_top=s_top / c_top if c_top > 0 else 0.0,
                           sliding_bottom=s_bot / c_bot if c_bot > 0 else 0.0)
            tension = 0.0

        def width(xs):
            big = 1e30
            hi_ = global_max(self.comm, xs.max() if xs.size else -big)
            lo_ = global_min(self.comm, xs.min() if xs.size else big)
            return max(hi_ - lo_, 0.0)

        out.update(F_v=F_top, F_v_bottom=F_bot, contact_top=width(x[top]),
                   contact_bottom=width(x[bot]), contact_tension=max(tension, 0.0))
        return out

    # -- state --------------------------------------------------------------------------------
    def commit(self, problem):
        """Committed platen position and friction anchors (before the mesh moves)."""
        u2 = self.iterate_u2(self._lam)
        if self._dlam > 0:
            self._u2_rate = (u2 - self.u2) / self._dlam
            self._rate_stage = self.segment.index
        self.u2 = u2
        self.u1 = self.segment.u1_at(self._lam)
        if self._tau_top is not None:
            self._update_anchors()

    def _update_anchors(self):
        """a_n = s - tau / k at the nodes, from the current increment."""
        for anchor, expr in self._anchor_exprs:
            anchor.interpolate(expr)
            anchor.x.scatter_forward()

    def state_arrays(self) -> dict:
        """Committed state for a checkpoint: ``scalars`` the platen position u1, u2 (m)
        and the rate of u2 of the last increment (its stage: -1 for none); ``functions``
        the friction anchors (m, loaded in place)."""
        functions = {}
        if self._tau_top is not None:
            functions = {"anchor_top": self.anchor_top, "anchor_bottom": self.anchor_bottom}
        stage = -1 if self._rate_stage is None else self._rate_stage
        return {"scalars": dict(u1=self.u1, u2=self.u2, u2_rate=self._u2_rate,
                                rate_stage=stage), "functions": functions}

    def load_state(self, state: dict) -> None:
        sc = state["scalars"]
        self.u1, self.u2, self._u2_rate = sc["u1"], sc["u2"], sc["u2_rate"]
        self._rate_stage = None if sc["rate_stage"] < 0 else sc["rate_stage"]
        if self.contact == "penalty" and self.force_control:
            self.U2.x.array[:] = self.u2
