"""Frictionless bag around the soil: one uniform tension, exact as a global unknown.

With a frictionless soil-bag interface and frictionless platens no tangential load acts on
the membrane, so its force T (N per m depth) is the same everywhere and its strain is
(L - L_free)/L_free with L the current perimeter (DESIGN 4.4). The bag therefore acts on
the soil through the work T dL(u) of the perimeter

    L(u) = int_Gamma_n |F tau| ds_n,   F = I + grad du,  tau the unit tangent on x_n,

and the bag law T = T_bag(L) closes the system. Two couplings (``coupling=``):

* ``"lagrange"``: T and L are unknowns of a real space (T is the Lagrange multiplier of
  the constraint L = L(u)); residuals  T dL(u)  (soil),  L - L(u)  and  T - T_bag(L);
  the Newton Jacobian is exact and sparse (one dense row and column).
* ``"penalty"``: T = T_bag(L(u)) is evaluated from the iterate and held fixed in the
  Jacobian except for its geometric stiffness T d2L; no extra unknown, but the rank-one
  stiffness T_bag' dL x dL is missing, so Newton converges linearly.

The couple stress on the boundary is zero (mu.n = 0, natural). The bag law is
`soilbag_fenicsx.material.truss.BagParameters`.
"""

from __future__ import annotations

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc



def _perimeter_density(du, n, large):
    """|F tau| per unit reference length on the boundary (UFL)."""
    tau = ufl.as_vector([-n[1], n[0]])
    if not large:
        return ufl.sqrt(ufl.dot(tau, tau)) + ufl.dot(tau, ufl.dot(ufl.grad(du), tau))
    F = ufl.Identity(2) + ufl.grad(du)
    Ft = ufl.dot(F, tau)
    return ufl.sqrt(ufl.dot(Ft, Ft))


class UniformTensionBag:
    """Coupling of a frictionless bag to a `CosseratProblem` (see module docstring).

    ds       ufl Measure of the bag facets (the whole soil boundary)
    bag      BagParameters (E, t, sigma_limit, update_section)
    T0       initial tension (N/m); the stress-free length is chosen so that the bag
             carries T0 on the initial perimeter (pre-tension in equilibrium with p_init)
    """

    def __init__(self, problem, ds, bag, T0=0.0, coupling="lagrange"):
        if coupling not in ("lagrange", "penalty"):
            raise ValueError(f"coupling must be 'lagrange' or 'penalty', got {coupling!r}")
        self.bag = bag
        self.ds = ds
        self.coupling = coupling
        msh = problem.mesh
        self.comm = msh.comm
        n = ufl.FacetNormal(msh)
        self._density = _perimeter_density(problem._du, n, problem.large)
        self._length_form = fem.form(self._density * ds)
        self._ref_length_form = fem.form(fem.Constant(msh, 1.0) * ds)
        self.L0 = self.reference_length()
        self.L_free = bag.free_length(self.L0, T0)
        self.eps_p = 0.0
        self.L_n = self.L0
        self.T_n = float(bag.tension(self.L0, self.L_free, 0.0))
        self.history = []
        self._c_free = fem.Constant(msh, PETSc.ScalarType(self.L_free))
        self._c_eps_p = fem.Constant(msh, PETSc.ScalarType(0.0))
        self._c_gamma = fem.Constant(msh, PETSc.ScalarType(self.L0))     # |Gamma_n|
        self._c_T = fem.Constant(msh, PETSc.ScalarType(self.T_n))        # penalty: T fixed
        self._c_omega = fem.Constant(msh, PETSc.ScalarType(1.0))         # |Omega_n|
        self._area_form = fem.form(fem.Constant(msh, 1.0) * ufl.dx(domain=msh))
        if coupling == "lagrange":
            R = fem.functionspace(msh, basix.ufl.real_element(msh.basix_cell(), (2,)))
            self.R = fem.Function(R, name="bag_T_L")
            self.unknowns = [self.R]
        else:
            self.R = None
            self.unknowns = []
        self._set_unknowns(self.T_n, self.L_n)
        problem.add_coupling(self)

    # -- quantities --------------------------------------------------------------------
    def reference_length(self) -> float:
        """Perimeter of the bag facets on the current mesh (m)."""
        return self.comm.allreduce(fem.assemble_scalar(self._ref_length_form))

    def length(self) -> float:
        """L(u) at the current increment iterate (m)."""
        return self.comm.allreduce(fem.assemble_scalar(self._length_form))

    def tension_of(self, L):
        return float(self.bag.tension(L, self.L_free, self.eps_p))

    @property
    def T(self) -> float:
        """Tension of the current iterate (N/m)."""
        return float(self._c_T.value) if self.R is None else float(self.R.x.array[0])

    def _set_unknowns(self, T, L):
        if self.R is not None:
            self.R.x.array[:] = [T, L]

    # -- coupling interface ------------------------------------------------------------
    def residuals(self, problem):
        dwv = ufl.TestFunction(problem.W)
        dL = ufl.derivative(self._density * self.ds, problem.dw, dwv)
        if self.R is None:
            return self._c_T * dL, []
        T, L = self.R[0], self.R[1]
        q = ufl.TestFunction(self.R.function_space)
        msh = problem.mesh
        k = self.bag.E * self.bag.t / self.L0        # N/m per m: scales the length equation
        Tbag = self.bag.tension(L, self._c_free, self._c_eps_p, ufl.max_value, ufl.min_value)
        F_R = ((T - Tbag) * q[0] / self._c_omega * ufl.dx(domain=msh)
               + k * (L / self._c_gamma - self._density) * q[1] * self.ds)
        return T * dL, [F_R]

    def prepare(self, problem, lam0, dlam):
        self._c_gamma.value = self.reference_length()
        self._c_omega.value = self.comm.allreduce(fem.assemble_scalar(self._area_form))
        self._set_unknowns(self.T_n, self.L_n)
        if self.R is None:
            self._c_T.value = self.T_n

    def update_iterate(self, problem):
        """Penalty coupling: T = T_bag(L(u)) at the current iterate, before assembly."""
        if self.R is None:
            self._c_T.value = self.tension_of(self.length())

    def commit(self, problem):
        L = self.length()
        self.L_n = L
        self.T_n = self.tension_of(L)
        self.eps_p = float(self.bag.plastic_strain(L, self.L_free, self.eps_p))
        self._c_eps_p.value = self.eps_p

    # -- report ----------------------------------------------------------------------------
    def state(self) -> dict:
        """Bag quantities after the last commit (SI): L, dL/L0, T, T/T_limit, sigma_bag."""
        t = float(self.bag.thickness(self.L_n, self.L_free))
        return dict(L=self.L_n, dL_over_L0=self.L_n / self.L0 - 1.0, T=self.T_n,
                    T_over_T_limit=self.T_n / self.bag.T_limit, sigma_bag=self.T_n / t,
                    eps_p=self.eps_p)
