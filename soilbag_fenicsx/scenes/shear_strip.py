"""The sheared layer as a 2D strip with periodic sides (thesis sections 3.1, 3.3, 3.4).

A strip of width b and initial height h0 (x1 in [0, b], x2 in [0, h0], m) of the infinite
layer of `scenes.shear_layer`, with periodic sides x1 = 0 <-> x1 = b: u1, u2 and the
Cosserat rotation omega are equal left and right (section 3.1), imposed by the reduced
Newton of `fem.periodic` (no dolfinx_mpc). Structured quadrilateral mesh, Q2 displacement
and Q2 rotation (the column's P2/P2), 2 x 2 Gauss points: with fields independent of x1
the strip reproduces the column exactly (same x2 levels of nodes and points).

Boundary conditions (section 3.1):

* top (x2 = h): u1 = 0, omega = 0 and the follower pressure p0 (sigma22 = -p0 on the
  current top; the height is free, as in the column);
* base (x2 = 0): u1 = u1B (the load parameter, m), u2 = 0 and, by ``base``:

  - "case1": mu32 = 0 along the whole base (homogeneous; the column's case),
  - "case2": small bit-by-bit locking, omega = 0 on 5 mm followed by mu32 = 0 on 20 mm,
  - "case3": large bit-by-bit locking, omega = 0 on 12.5 mm followed by mu32 = 0 on
    12.5 mm,
  - or a pair (locked, free) of lengths (m).

  The thesis text (section 3.3, Fig. 3.9) gives the lengths and the order "locked
  followed by free"; each period here starts with its locked piece at x1 = k (locked +
  free) (the phase is immaterial with periodic sides). Locked pieces are closed: the
  nodes at both of their ends have omega = 0. b must be a whole number of periods (the
  conditions must be periodic).

Initial state: as the column (`ShearLayer._init_layer`: sigma22 = -p0, sigma11 = sigma33
= K0 sigma22, no shear, e0 a number or a function of x2, e.g. `shear_layer.stratified_e0`
for section 3.4).

Outputs: the column's `ShearHistory`, `Profile` and `BandMeasure`, with these 2D
definitions:

* mean stresses sigma12, sigma22: area means over the current strip (the x1 average of the
  base traction, by equilibrium of the periodic strip); phi_m = arctan(sigma12/sigma22);
* profiles across the height: x1 averages at the initial x2 levels (nodes: the integral
  mean of the Q2 (or Q1) function along the level on the initial mesh, i.e. weights 2 on
  the mid-side and 1 on the vertex positions in x1, without the slave copies at x1 = b;
  quadrature points: the mean over the points of one level, the Gauss mean on the
  initial mesh), x2 the mean current height of the level; e_c of Eq. 2.41 at the
  averaged stress; omega_B the x1 mean of omega on the base;
* band: the column's measure (`ShearLayer.band`) on those averaged profiles;
* `ShearStrip.base_phi_m`: phi_m along the interface (lowest row of Gauss points), the
  fluctuation of Fig. 3.12.
"""

from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from ..fem.periodic import PeriodicCosseratProblem
from .shear_layer import Profile, ShearLayer

#: base conditions of the thesis cases: None (mu32 = 0 everywhere) or (locked, free) in m
CASES = {"case1": None, "case2": (5.0e-3, 20.0e-3), "case3": (12.5e-3, 12.5e-3)}


def _x1_mean(comm, keys, values, x2, weights=None):
    """Weighted means over x1 of owned ``values`` (n, k) grouped by the integer ``keys``
    (n,) on all ranks; returns (mean current x2 per group, means (groups, k)) sorted by
    key. ``weights`` (n,) default 1."""
    keys = np.concatenate(comm.allgather(np.asarray(keys)))
    values = np.asarray(values, dtype=float)
    vals = np.concatenate(comm.allgather(values[:, None] if values.ndim == 1 else values))
    x2 = np.concatenate(comm.allgather(np.asarray(x2, dtype=float)))
    w = np.ones(keys.size) if weights is None else \
        np.concatenate(comm.allgather(np.asarray(weights, dtype=float)))
    _, inv = np.unique(keys, return_inverse=True)
    total = np.bincount(inv, w)
    mean_x2 = np.bincount(inv, w * x2) / total
    means = np.column_stack([np.bincount(inv, w * vals[:, j]) / total
                             for j in range(vals.shape[1])])
    return mean_x2, means


class ShearStrip(ShearLayer):
    """The sheared layer as a 2D periodic strip (see module docstring).

    law, e0, p0, h0, K0, large, petsc_options, comm: as `shear_layer.ShearColumn`
    b             width of the strip (m, thesis 10 cm); a whole number of locking periods
    element_size  side of the square elements (m, thesis 1.25 mm); b and h0 must be whole
                  multiples of it
    base          "case1", "case2", "case3" or (locked, free) lengths in m
    u_degree, w_degree, quad_degree: of `PeriodicCosseratProblem` (default Q2/Q2, 2x2)
    """

    X2 = 1

    def __init__(self, law, e0, p0: float, *, b: float = 0.1, h0: float = 0.04,
                 element_size: float = 1.25e-3, K0: float | None = None, base="case1",
                 u_degree: int = 2, w_degree: int = 2, quad_degree: int = 2,
                 large: bool = True, comm=MPI.COMM_WORLD, petsc_options=None):
        S0, options = self._init_layer(law, e0, p0, h0, element_size, K0, comm,
                                       petsc_options)
        self.b, self.element_size = float(b), float(element_size)
        nx, ny = self._cells(b, element_size), self._cells(h0, element_size)
        self.locking = self._locking(base, b, element_size)
        self.base = base
        self.msh = msh = mesh.create_rectangle(comm, [[0.0, 0.0], [b, h0]], [nx, ny],
                                               mesh.CellType.quadrilateral)
        e_init = (lambda xq: np.asarray(e0(xq[:, 1]), dtype=float) * np.ones(xq.shape[0])) \
            if callable(e0) else self._constant_or_field(e0)
        self.problem = P = PeriodicCosseratProblem(
            msh, law, S0, e_init, u_degree=u_degree, w_degree=w_degree,
            quad_degree=quad_degree, large=large, petsc_options=options)
        tol = 1e-9 * h0
        base_f = mesh.locate_entities_boundary(msh, 1, lambda x: np.abs(x[1]) < tol)
        top_f = mesh.locate_entities_boundary(msh, 1, lambda x: np.abs(x[1] - h0) < tol)
        U1, U2, Om = P.u_space(0), P.u_space(1), P.omega_space
        P.add_bc(U1, fem.locate_dofs_topological(U1, 1, base_f), rate=1.0)
        P.add_bc(U2, fem.locate_dofs_topological(U2, 1, base_f))
        P.add_bc(U1, fem.locate_dofs_topological(U1, 1, top_f))
        if Om is not None:
            P.add_bc(Om, fem.locate_dofs_topological(Om, 1, top_f))
            if self.locking is not None:
                P.add_bc(Om, fem.locate_dofs_topological(Om, 1, self._locked_facets(tol)))
        ds = ufl.Measure("ds", domain=msh, subdomain_data=mesh.meshtags(
            msh, 1, np.sort(top_f).astype(np.int32), np.ones(top_f.size, np.int32)),
            subdomain_id=1)
        P.add_pressure(lambda lam: self.p0, ds)
        self._init_averaging(tol)
        self._start()

    # ----- set-up ------------------------------------------------------------------------
    @staticmethod
    def _cells(length, size):
        n = int(round(length / size))
        if n < 1 or abs(n * size - length) > 1e-9 * length:
            raise ValueError(f"element_size = {size} m must divide the length {length} m")
        return n

    @staticmethod
    def _locking(base, b, size):
        if isinstance(base, str):
            if base not in CASES:
                raise ValueError(f"base must be one of {sorted(CASES)} or (locked, free) "
                                 f"lengths, got {base!r}")
            base = CASES[base]
        if base is None:
            return None
        locked, free = (float(v) for v in base)
        period = locked + free
        if not (locked > 0 and free > 0):
            raise ValueError(f"base: locked and free lengths must be > 0, got {base}")
        k = round(b / period)
        if k < 1 or abs(k * period - b) > 1e-9 * b:
            raise ValueError(f"base: b = {b} m must be a whole number of locking periods "
                             f"{period} m (periodic sides)")
        for v in (locked, free):
            if abs(round(v / size) * size - v) > 1e-9 * v:
                raise ValueError(f"base: the piece {v} m is not a whole number of elements "
                                 f"of {size} m")
        return locked, free

    def _locked_facets(self, tol):
        """Base facets inside the locked pieces [k p, k p + locked], p = locked + free."""
        locked, free = self.locking
        period = locked + free

        def inside(x):
            s = np.mod(x[0] + tol, period) - tol
            return (np.abs(x[1]) < tol) & (s <= locked + tol)

        return mesh.locate_entities_boundary(self.msh, 1, inside)

    def _init_averaging(self, tol):
        """Integer x2 levels of the owned nodes (without the copies at x1 = b) and points
        on the initial mesh, for the x1 averages."""
        P = self.problem
        res = 1e-7 * self.h0

        def levels(V):
            # x1 mean of a Q1/Q2 function along a level = Simpson/trapezoid on the
            # periodic row: weight 2 on nodes at element mid-sides in x1, 1 at vertices
            n = V.dofmap.index_map.size_local
            X = V.tabulate_dof_coordinates()[:n]
            sel = np.flatnonzero(np.abs(X[:, 0] - self.b) > tol)
            frac = np.mod(X[sel, 0] / self.element_size, 1.0)
            weight = np.where(np.abs(frac - 0.5) < 1e-6, 2.0, 1.0)
            return sel, np.rint(X[sel, 1] / res).astype(np.int64), weight

        self._u_levels = levels(P.Vu)
        self._w_levels = levels(P.Vw) if P.omega is not None else None
        self._X_ref = {id(V): V.tabulate_dof_coordinates()[:V.dofmap.index_map.size_local, :2]
                       for V in ((P.Vu, P.Vw) if P.omega is not None else (P.Vu,))}
        self._xq_expr = P.rule.expression(ufl.SpatialCoordinate(self.msh))
        xq0 = P.rule.evaluate(self._xq_expr)
        self._q_levels = np.rint(xq0[:, 1] / res).astype(np.int64)
        self._xq1_ref = xq0[:, 0].copy()
        self._S_mean = P.rule.function((7,), "S_mean")
        dx = P.rule.dx
        self._mean_forms = [fem.form(self._S_mean[k] * dx) for k in (3, 1)]
        self._area_form = fem.form(fem.Constant(self.msh, 1.0) * dx)

    # ----- state measures (hooks of ShearLayer) ------------------------------------------
    def _nodal_mean(self, V, f, levels):
        sel, keys, weight = levels
        X = V.tabulate_dof_coordinates()
        bs = V.dofmap.index_map_bs
        return _x1_mean(self.comm, keys, f.x.array.reshape(-1, bs)[sel], X[sel, 1], weight)

    def _range(self):
        x2, _ = self._nodal_mean(self.problem.Vu, self.problem.u, self._u_levels)
        return 0.0, float(x2[-1])     # the base keeps u2 = 0

    def _means(self):
        P = self.problem
        P.rule.write(self._S_mean, P.S_n)
        area = self.comm.allreduce(fem.assemble_scalar(self._area_form))
        s12, s22 = (self.comm.allreduce(fem.assemble_scalar(f)) / area
                    for f in self._mean_forms)
        return float(s12), float(s22)

    def _omega_base(self):
        P = self.problem
        if P.omega is None:
            return 0.0
        _, w = self._nodal_mean(P.Vw, P.omega, self._w_levels)
        return float(w[0, 0])

    def profile(self) -> Profile:
        """x1-averaged fields across the current strip (module docstring)."""
        P = self.problem
        x_u, u = self._nodal_mean(P.Vu, P.u, self._u_levels)
        if P.omega is not None:
            x_w, w = self._nodal_mean(P.Vw, P.omega, self._w_levels)
            w = w[:, 0]
        else:
            x_w, w = x_u, np.zeros(x_u.size)
        xq = P.rule.evaluate(self._xq_expr)
        local = np.column_stack([P.e_n, P.S_n, self._rate])
        x_q, vals = _x1_mean(self.comm, self._q_levels, local, xq[:, 1])
        S = vals[:, 1:8]
        return Profile(self.u1B, self.height, x_u, u[:, 0], u[:, 1], x_w, w, x_q, vals[:, 0],
                       S, vals[:, 8], self._e_c(S))

    def base_phi_m(self):
        """(x1 on the initial mesh (m), phi_m = arctan(sigma12/sigma22) in degrees) at the
        lowest row of Gauss points, sorted by x1: the fluctuation along the interface of
        Fig. 3.12 (its plain mean over the row is the thesis' "average value")."""
        P = self.problem
        lowest = self.comm.allreduce(int(self._q_levels.min()), op=MPI.MIN)
        row = self._q_levels == lowest
        x1 = np.concatenate(self.comm.allgather(self._xq1_ref[row]))
        S = np.concatenate(self.comm.allgather(P.S_n[row]))
        order = np.argsort(x1, kind="stable")
        return x1[order], np.degrees(np.arctan(S[order, 3] / S[order, 1]))

    def nodal(self, name: str):
        """(x1, x2) on the initial mesh (m) and values of all nodes of all ranks (each
        owned once): "u1", "u2" (m) or "omega" (rad)."""
        P = self.problem
        if name == "omega":
            V, f, c = P.Vw, P.omega, 0
        elif name in ("u1", "u2"):
            V, f, c = P.Vu, P.u, int(name[1]) - 1
        else:
            raise ValueError(f"name must be 'u1', 'u2' or 'omega', got {name!r}")
        X = self._X_ref[id(V)]
        vals = f.x.array.reshape(-1, V.dofmap.index_map_bs)[:X.shape[0], c]
        x1, x2, v = (np.concatenate(self.comm.allgather(a)) for a in (X[:, 0], X[:, 1], vals))
        return x1, x2, v
