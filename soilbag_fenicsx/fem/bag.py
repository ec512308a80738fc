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

from .coupling import Coupling
from .law_snes import geometry_degree
from .quadrature import boundary_measure


def _perimeter_density(du, n, large):
    """|F tau| per unit reference length on the boundary (UFL)."""
    tau = ufl.as_vector([-n[1], n[0]])
    if not large:
        return ufl.sqrt(ufl.dot(tau, tau)) + ufl.dot(tau, ufl.dot(ufl.grad(du), tau))
    F = ufl.Identity(2) + ufl.grad(du)
    Ft = ufl.dot(F, tau)
    return ufl.sqrt(ufl.dot(Ft, Ft))


class UniformTensionBag(Coupling):
    """Coupling of a frictionless bag to a `CosseratProblem` (see module docstring).

    ds       ufl Measure of the bag facets (the whole soil boundary)
    bag      BagParameters (E, t, sigma_limit, update_section), kept as ``material``
    T0       initial tension (N/m); the stress-free length is chosen so that the bag
             carries T0 on the initial perimeter (pre-tension in equilibrium with p_init)
    """

    def __init__(self, problem, ds, bag, T0=0.0, coupling="lagrange"):
        if coupling not in ("lagrange", "penalty"):
            raise ValueError(f"coupling must be 'lagrange' or 'penalty', got {coupling!r}")
        self.material = bag
        self.ds = ds = boundary_measure(ds)
        self.coupling = coupling
        msh = problem.mesh
        self.comm = msh.comm
        n = ufl.FacetNormal(msh)
        self._density = _perimeter_density(problem.du, n, problem.large)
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
        self._dx = problem.rule.dx
        self._area_form = fem.form(fem.Constant(msh, 1.0) * self._dx)
        if coupling == "lagrange":
            R = fem.functionspace(msh, basix.ufl.real_element(msh.basix_cell(), (2,)))
            self.R = fem.Function(R, name="bag_T_L")
            self.unknowns = [self.R]
        else:
            self.R = None
        self._set_unknowns(self.T_n, self.L_n)
        problem.add_coupling(self)

    # -- quantities --------------------------------------------------------------------
    def reference_length(self) -> float:
        """Perimeter of the bag facets on the current mesh (m)."""
        return self.comm.allreduce(fem.assemble_scalar(self._ref_length_form))

    def length(self) -> float:
        """L(u) at the current increment iterate (m)."""
        return self.comm.allreduce(fem.assemble_scalar(self._length_form))

    def length_gradient(self, problem):
        """dL/dw of the current iterate (owned W entries, m per unit of each dof): with
        the penalty coupling the Jacobian leaves out the rank-one stiffness
        T_bag'(L) dL x dL in this direction (see the module docstring)."""
        from dolfinx.fem.petsc import assemble_vector

        dL = ufl.derivative(self._density * self.ds, problem.dw, ufl.TestFunction(problem.W))
        vec = assemble_vector(fem.form(dL))
        vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        out = vec.getArray()[: problem.w_owned_size].copy()
        vec.destroy()
        return out

    def tension_of(self, L):
        return float(self.material.tension(L, self.L_free, self.eps_p))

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
        k = self.material.E * self.material.t / self.L0        # N/m per m: scales the length equation
        Tbag = self.material.tension(L, self._c_free, self._c_eps_p, ufl.max_value, ufl.min_value)
        F_R = ((T - Tbag) * q[0] / self._c_omega * self._dx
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
        self.eps_p = float(self.material.plastic_strain(L, self.L_free, self.eps_p))
        self._c_eps_p.value = self.eps_p

    # -- checkpoint ------------------------------------------------------------------------
    def state_arrays(self) -> dict:
        """Committed bag state for a checkpoint: ``scalars`` L0, L_free, L_n (m), T_n (N/m)
        and the plastic strain eps_p (the real-space unknowns T, L restart from T_n, L_n)."""
        return {"scalars": dict(L0=self.L0, L_free=self.L_free, L_n=self.L_n, T_n=self.T_n,
                                eps_p=self.eps_p)}

    def load_state(self, state: dict) -> None:
        """Set the committed bag state from ``state["scalars"]`` (see `state_arrays`)."""
        sc = state["scalars"]
        self.L0, self.L_free, self.L_n = sc["L0"], sc["L_free"], sc["L_n"]
        self.T_n, self.eps_p = sc["T_n"], sc["eps_p"]
        self._c_free.value = self.L_free
        self._c_eps_p.value = self.eps_p
        self._set_unknowns(self.T_n, self.L_n)

    # -- report ----------------------------------------------------------------------------
    def iterate_stress_max(self) -> float:
        """The bag stress T / t (Pa) of the current increment iterate (uniform)."""
        L = self.length()
        return self.tension_of(L) / float(self.material.thickness(L, self.L_free))

    def state(self) -> dict:
        """Bag quantities after the last commit (SI): L, dL/L0, T, T/T_limit, sigma_bag (and
        its min and max, equal for a uniform tension)."""
        t = float(self.material.thickness(self.L_n, self.L_free))
        sigma = self.T_n / t
        return dict(L=self.L_n, dL_over_L0=self.L_n / self.L0 - 1.0, T=self.T_n,
                    T_over_T_limit=self.T_n / self.material.T_limit, sigma_bag=sigma,
                    sigma_bag_min=sigma, sigma_bag_max=sigma)


class BoundaryTruss:
    """The bag as a truss along the soil boundary with a tension T(s) varying along it
    (the interlocked and the frictional bag). Its stretch against the stress-free initial
    bag follows from the original coordinates X0 carried by the boundary nodes (a Function
    of the geometry degree; the mesh moves, X0 stays material):

        lambda = |t_b| / |grad_n X0 tau_n|,   eps = lambda - 1,
        T = sigma_bag(eps, eps_p) t,  t = t0 / lambda (incompressible) or t0,

    with t_b the current bag tangent per unit length of the boundary on x_n (``|t_b|`` is
    ``_stretch_n``, set by the subclass before `_init_truss`); the bag's virtual work is
    int_Gamma_n T d|t_b| ds_n. The plastic strain eps_p is kept per boundary cell (DG0; a
    cell with two bag facets shares one value) and updated from the facet mean of eps
    after each converged increment (`_commit_plastic_strain`).
    """

    @property
    def truss_ds(self):
        """The measure of the truss's forms (its state; a subclass's virtual work of the
        tension): the coupling's ``ds`` unless the subclass has a rule of its own."""
        return self.ds

    def _init_reference(self, msh):
        """X0 and the unit tangent ``_tau`` of the boundary on x_n (call first)."""
        # the original coordinates on the geometry's nodes: grad X0 is then exact on
        # curved (quadratic) cells too
        V1 = fem.functionspace(msh, ("Lagrange", geometry_degree(msh), (2,)))
        self.X0 = fem.Function(V1, name="X0")
        self.X0.interpolate(lambda x: x[:2])
        n = ufl.FacetNormal(msh)
        self._tau = ufl.as_vector([-n[1], n[0]])

    def _init_truss(self, msh):
        """Stretch, strain, plastic strain and the forms of the bag state (after
        ``_stretch_n`` is set)."""
        D0 = fem.functionspace(msh, ("DG", 0))
        self.eps_p = fem.Function(D0, name="bag_eps_p")
        self._test0 = ufl.TestFunction(D0)
        g0 = ufl.dot(ufl.grad(self.X0), self._tau)
        self._ref = ufl.sqrt(ufl.dot(g0, g0))                             # |grad X0 tau_n|
        self.stretch = self._stretch_n / self._ref
        self.strain = self.stretch - 1.0
        maps = self.entity_maps       # of unknowns on submeshes the stretch may carry
        self._eps_form = fem.form(self.strain * self._test0 * self.truss_ds, entity_maps=maps)
        self._len_form = fem.form(self._test0 * self.truss_ds, entity_maps=maps)
        self._L_form = fem.form(self._stretch_n * self.truss_ds, entity_maps=maps)
        self.L0 = self.comm.allreduce(fem.assemble_scalar(fem.form(1.0 * self.truss_ds)))
        self._state_forms = {}     # name -> compiled form of `_state_form`

    def tension(self):
        """UFL tension T(s) (N/m) of the current iterate."""
        stretch = self.stretch
        sig = self.material.stress(stretch, 1.0, self.eps_p, ufl.max_value, ufl.min_value)
        return sig * self.material.thickness(stretch, 1.0)

    def stress(self):
        """UFL bag stress sigma_bag = T / t (Pa) of the current iterate, at any point of
        the truss: the quantity the bag state (`_state_form`) integrates."""
        return self.tension() / self.material.thickness(self.stretch, 1.0)

    def _commit_plastic_strain(self):
        """eps_p from the facet-mean bag strain of the converged increment."""
        eps = fem.assemble_vector(self._eps_form)
        length = fem.assemble_vector(self._len_form)
        for v in (eps, length):
            v.scatter_reverse(la_insert_add())
        arr = self.eps_p.x.array
        has = length.array > 0
        mean = np.zeros_like(arr)
        mean[has] = eps.array[has] / length.array[has]
        arr[has] = np.maximum(arr[has], mean[has] - self.material.sigma_limit / self.material.E)
        self.eps_p.x.scatter_forward()

    def _state_form(self, name):
        """The compiled form ``name`` of the bag state: the integral over the stress-free
        bag (ds_0 = |grad X0 tau_n| ds_n) of the tension T ("tension") or of sigma_bag
        ("stress"), or the moments of T and sigma_bag against the DG0 basis of the
        boundary cells on x_n ("tension_cells", "stress_cells"). Each is compiled at its
        first use and kept: its coefficients (the displacements, eps_p) and the mesh are
        read at every assembly."""
        form = self._state_forms.get(name)
        if form is None:
            tension, stress = self.tension(), self.stress()
            integrand = {"tension": tension * self._ref, "stress": stress * self._ref,
                         "tension_cells": tension * self._test0,
                         "stress_cells": stress * self._test0}[name]
            form = self._state_forms[name] = fem.form(integrand * self.truss_ds,
                                                      entity_maps=self.entity_maps)
        return form

    def _facet_means(self, name):
        """Facet means per boundary cell (DG0 over the bag facets) of the quantity of the
        `_state_form` ``name`` ("tension_cells" or "stress_cells")."""
        num = fem.assemble_vector(self._state_form(name))
        den = fem.assemble_vector(self._len_form)
        for v in (num, den):
            v.scatter_reverse(la_insert_add())
        has = den.array > 0
        n_owned = self.eps_p.function_space.dofmap.index_map.size_local
        has[n_owned:] = False
        return num.array[has] / den.array[has], np.flatnonzero(has)

    def distribution(self):
        """(x1, x2 of the boundary cells, sigma_bag) along the bag, owned part (Pa)."""
        values, cells = self._facet_means("stress_cells")
        from dolfinx import mesh as dmesh

        msh = self.eps_p.function_space.mesh
        x = dmesh.compute_midpoints(msh, msh.topology.dim, cells.astype(np.int32))[:, :2]
        return x, values

    def truss_state(self) -> dict:
        """L, dL/L0, T and sigma_bag (mean over the stress-free length, min, max) and
        T_max / T_limit of the current increment iterate (evaluate before the mesh moves).
        The means are per unit length of the stress-free bag: integrals over ds_0 (the
        same rule on the initial facets as L0, so they divide by L0 exactly); integrals
        over ds_n divided by L0 carried the boundary's stretch since the start (5.7 % too
        high at u2 = 1 cm, h = 1 cm)."""
        def integral(name):
            return self.comm.allreduce(fem.assemble_scalar(self._state_form(name)))

        L = self.comm.allreduce(fem.assemble_scalar(self._L_form))
        T_int, s_int = integral("tension") / self.L0, integral("stress") / self.L0
        T_cells, _ = self._facet_means("tension_cells")
        s_cells, _ = self._facet_means("stress_cells")
        big = 1e300
        T_max = self.comm.allreduce(T_cells.max() if T_cells.size else -big, op=_mpi_max())
        s_min = self.comm.allreduce(s_cells.min() if s_cells.size else big, op=_mpi_min())
        s_max = self.comm.allreduce(s_cells.max() if s_cells.size else -big, op=_mpi_max())
        return dict(L=L, dL_over_L0=L / self.L0 - 1.0, T=T_int,
                    T_over_T_limit=T_max / self.material.T_limit, sigma_bag=s_int,
                    sigma_bag_min=s_min, sigma_bag_max=s_max)

    def iterate_stress_max(self) -> float:
        """The largest bag stress of the current increment iterate (Pa; the facet means of
        `truss_state`, as the history's sigma_bag_max; collective)."""
        return self.truss_state()["sigma_bag_max"]


ROTATION_TIES = ("penalty", "lagrange")


class InterlockedBag(BoundaryTruss, Coupling):
    """Interlocked interface: the bag shares the soil's boundary nodes (thesis 4.2.3).

    The bag is a `BoundaryTruss` whose tangent is the soil's, t_b = F tau_n.

    The Cosserat rotation increment of the soil at the boundary is tied to the rotation
    increment of the bag tangent, mismatch m = d omega - d theta with
    d theta = atan2(tau_n x F tau_n, tau_n . F tau_n) (rad), by ``rotation_tie``:

    * ``"penalty"``: the energy  k/2 int_Gamma m^2 ds, i.e. the W residual term
      int_Gamma k m dm[v] ds; k = ``rotation_penalty`` (N/m, default 100 E t);
    * ``"lagrange"``: a multiplier mu on a facet submesh of the bag curve (P1, the space
      of the P1 rotation trace, so the pair is inf-sup stable: the constraint operator
      restricted to omega is the boundary mass matrix); residuals
      int_Gamma mu dm[v] ds (W) and  k int_Gamma eta m ds (multiplier; k only scales
      the constraint rows to forces, N per m depth, so that the SNES tolerance on them
      means a mismatch of about atol/(k h)). The discrete tie is the projection of m on
      the P1 trace space vanishing: d omega = Pi_P1 d theta on the boundary.

    In both the tie moment per unit bag length (N m per m depth per m, i.e. N/m) is
    mu = k m (penalty) or the multiplier. The penalty does not tend to the multiplier
    solution as k grows: it drives all of m to zero (as 1/k), also the part of d theta
    (from the P2 displacement) outside the P1 trace, and so converges to a stiffer
    limit; the gap closes with the mesh (F_v 3.4 % at h = 2 cm, 0.35 % at h = 1 cm,
    docs/soilbag.md). The multiplier is the total interface
    moment (not an increment): each increment starts from the committed one
    (``moment_n``, kept on the P1 nodes of the parent mesh for the checkpoint).
    """

    def __init__(self, problem, ds, bag, rotation_penalty=None, rotation_tie="lagrange"):
        if not problem.micropolar:
            raise ValueError("the interlocked bag ties the Cosserat rotation: it needs a "
                             "micro-polar law")
        if rotation_tie not in ROTATION_TIES:
            raise ValueError(f"rotation_tie must be one of {list(ROTATION_TIES)}, got "
                             f"{rotation_tie!r}")
        self.material = bag
        self.ds = ds = boundary_measure(ds)
        self.rotation_tie = rotation_tie
        msh = problem.mesh
        self.comm = msh.comm
        self._init_reference(msh)
        du = problem.du
        self._F = ufl.Identity(2) + ufl.grad(du) if problem.large else ufl.Identity(2)
        Ft = ufl.dot(self._F, self._tau)
        self._stretch_n = ufl.sqrt(ufl.dot(Ft, Ft))                      # |F tau_n|
        self._init_truss(msh)
        self._dtheta = ufl.atan2(self._tau[0] * Ft[1] - self._tau[1] * Ft[0],
                                 ufl.dot(self._tau, Ft))
        k = rotation_penalty if rotation_penalty is not None else 1e2 * bag.E * bag.t
        self._k = fem.Constant(msh, PETSc.ScalarType(k))
        self._mismatch = problem.domega - self._dtheta
        P1 = fem.functionspace(msh, ("Lagrange", 1))
        q = ufl.TestFunction(P1)
        self._node_forms = (fem.form(self._mismatch * q * ds), fem.form(q * ds))
        self._sq_forms = (fem.form(self._mismatch ** 2 * ds), fem.form(self._dtheta ** 2 * ds))
        if rotation_tie == "lagrange":
            self._init_multiplier(msh, P1)
        else:
            self.moment = self.moment_n = None
        self._last = self._measure()
        problem.add_coupling(self)

    def _init_multiplier(self, msh, P1):
        """The multiplier mu (N/m) in P1 on the facet submesh of the bag facets, its
        entity map (for the mixed-dimensional forms) and the map of its dofs to the P1
        dofs of the parent mesh, where the committed ``moment_n`` lives."""
        from dolfinx import mesh as dmesh

        facets = _measure_facets(self.ds, msh)
        sub, entity_map, vertex_map, _ = dmesh.create_submesh(msh, 1, facets)
        Q = fem.functionspace(sub, ("Lagrange", 1))
        self.moment = fem.Function(Q, name="bag_tie_moment")
        self.moment_n = fem.Function(P1, name="bag_tie_moment_n")
        self.unknowns, self.entity_maps = [self.moment], [entity_map]
        sub_vertex_dof = _vertex_dofs(sub, Q)
        parent_vertex = vertex_map.sub_topology_to_topology(
            np.arange(sub_vertex_dof.size, dtype=np.int32), False)
        self._moment_dofs = np.empty(sub_vertex_dof.size, dtype=np.int64)
        self._moment_dofs[sub_vertex_dof] = _vertex_dofs(msh, P1)[parent_vertex]

    def state_arrays(self) -> dict:
        """Committed bag state for a checkpoint: ``functions`` the plastic strain per
        boundary cell and, with the multiplier tie, the committed tie moment (N/m, on the
        parent's P1 nodes; both live, loaded in place) and ``scalars`` the last `state`."""
        functions = {"eps_p": self.eps_p}
        if self.moment_n is not None:
            functions["tie_moment"] = self.moment_n
        return {"functions": functions, "scalars": dict(self._last)}

    def load_state(self, state: dict) -> None:
        """Set the last `state` from ``state["scalars"]`` (eps_p is loaded in place)."""
        self._last = dict(state["scalars"])

    def residuals(self, problem):
        """W residual: bag work plus the tie  int_Gamma mu dm[v] ds, mu = k m (penalty)
        or the multiplier; with the multiplier also its residual k int_Gamma eta m ds."""
        dwv = ufl.TestFunction(problem.W)
        work = self.tension() * ufl.derivative(self._stretch_n, problem.dw, dwv) * self.ds
        moment = self._k * self._mismatch if self.moment is None else self.moment
        tie = moment * ufl.derivative(self._mismatch, problem.dw, dwv) * self.ds
        if self.moment is None:
            return work + tie, []
        eta = ufl.TestFunction(self.moment.function_space)
        return work + tie, [self._k * eta * self._mismatch * self.ds]

    def prepare(self, problem, lam0, dlam):
        """Multiplier tie: start the increment (or its retry) from the committed moment."""
        if self.moment is not None:
            self.moment.x.array[:] = self.moment_n.x.array[self._moment_dofs]

    def commit(self, problem):
        """Record the bag state and update the plastic strain from the facet-mean bag
        strain of the converged increment (called before the mesh moves)."""
        self._last = self._measure()
        if self.moment is not None:
            self.moment_n.x.array[self._moment_dofs] = self.moment.x.array
        self._commit_plastic_strain()

    def state(self) -> dict:
        """Bag quantities after the last commit (SI): L, dL/L0, T and sigma_bag (mean
        over the length, min, max), T_max / T_limit, and the rotation tie mismatch of the
        last increment (see `tie_mismatch`)."""
        return self._last

    def tie_mismatch(self) -> dict:
        """Mismatch m = d omega - d theta of the current increment iterate (rad; call
        before the mesh moves): ``tie_mismatch_nodal`` the largest nodal weighted mean
        |int phi_i m ds| / int phi_i ds over the P1 boundary nodes (zero to the solver
        tolerance with the multiplier, mu/k with the penalty), ``tie_mismatch_rms``
        sqrt(int m^2 ds / L0) (the part of d theta outside the P1 trace remains in it) and,
        for scale, ``bag_rotation_rms`` sqrt(int d theta^2 ds / L0)."""
        num, den = (fem.assemble_vector(f) for f in self._node_forms)
        for v in (num, den):
            v.scatter_reverse(la_insert_add())
        n_owned = num.index_map.size_local
        has = den.array[:n_owned] > 0
        local = np.abs(num.array[:n_owned][has] / den.array[:n_owned][has])
        nodal = self.comm.allreduce(local.max() if local.size else 0.0, op=_mpi_max())
        rms = [float(np.sqrt(self.comm.allreduce(fem.assemble_scalar(f)) / self.L0))
               for f in self._sq_forms]
        return dict(tie_mismatch_nodal=nodal, tie_mismatch_rms=rms[0], bag_rotation_rms=rms[1])

    def _measure(self) -> dict:
        """`state` of the current increment iterate (evaluate before the mesh moves)."""
        return dict(self.truss_state(), **self.tie_mismatch())


def _measure_facets(ds, msh):
    """Sorted local indices of the facets of ``msh`` a ``ds`` Measure integrates over (its
    facet tags restricted to its subdomain ids, or every exterior facet)."""
    from dolfinx import mesh as dmesh

    tags, ids = ds.subdomain_data(), ds.subdomain_id()
    if ids == "everywhere":
        msh.topology.create_connectivity(1, 2)
        return dmesh.exterior_facet_indices(msh.topology)
    ids = ids if isinstance(ids, tuple) else (ids,)
    return np.unique(tags.indices[np.isin(tags.values, ids)]).astype(np.int32)


def _vertex_dofs(msh, V):
    """Dof of each local vertex of ``msh`` in its scalar P1 space V."""
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim, 0)
    vertices = msh.topology.index_map(0)
    out = np.empty(vertices.size_local + vertices.num_ghosts, dtype=np.int64)
    out[msh.topology.connectivity(tdim, 0).array.reshape(V.dofmap.list.shape)] = V.dofmap.list
    return out


def _mpi_max():
    from mpi4py import MPI

    return MPI.MAX


def _mpi_min():
    from mpi4py import MPI

    return MPI.MIN


def la_insert_add():
    from dolfinx import la

    return la.InsertMode.add
