"""Quadrature-space fields: one rule shared by residual, Jacobian and stored state.

Points are numbered cell by cell over the locally *owned* cells, point by point within a
cell (the order of `basix.make_quadrature`). Values are computed on owned points only and
then scattered to the ghost copies, so every rank assembles with consistent data.
"""

from __future__ import annotations

import basix
import basix.ufl
import numpy as np
import ufl
from dolfinx import fem

#: Quadrature degree of every boundary and coupling form (bag work and perimeter, rotation
#: tie, follower pressure, penalty contact). Each such form is integrated with this one
#: explicit rule, in its residual and in its Jacobian alike: UFL estimates a degree from
#: the integrand, and the derivative of a non-polynomial integrand (|F tau|, atan2, max)
#: gets a different estimate than the residual, so the assembled Jacobian would not be
#: the derivative of the assembled residual (measured: 2 % on the corner rows of the
#: interlocked bag). Degree 4 is a 3-point Gauss rule per facet.
BOUNDARY_QUADRATURE_DEGREE = 4


#: The nodal rule of the frictional interface: Gauss-Lobatto with 3 points per facet at
#: the P2 nodes (facet coordinates 0, 1/2, 1; Simpson weights 1/6, 2/3, 1/6), so that a
#: history kept at the nodes is exact at the points and a P2 multiplier ties nodes.
NODAL_BOUNDARY_RULE = {"quadrature_rule": "GLL", "quadrature_degree": 3}


#: The rule of the frictionless limit of the frictional bag's truss (delta = 0: no friction
#: stress at the nodes to balance): 2 Gauss points per facet. The P2 bag has two
#: tangential unknowns per facet (the midpoint and one end), so its tangential equilibrium
#: fixes two values of the tension per facet. With the 3 nodal points the tension there is
#: fixed only in its Simpson mean, and the split between the ends and the midpoint follows
#: the soil's kinematics (measured, delta = 0, h = 1 cm, u2 = 0.5 cm: 9.9-13.5 MPa at the
#: points about the frictionless bag's uniform 12.3 MPa; re-anchored, the first point
#: reached sigma_limit at u2 = 1.800 cm, the facet means at 0.96 of it, and the run
#: stopped there); with 2 points both are fixed, and at delta = 0 the tension is uniform
#: at them (re-anchored: sigma_limit at 1.851 cm, the frictionless bag's 1.851 cm). With friction the truss
#: keeps the nodal rule of the friction it balances: on the Gauss points, a strip pulled
#: 2 mm over a block kept 62 % of its points in stick where the whole strip slips, and
#: delta = 20 at h = 2 cm stopped in the release of the start pressure (measured). The
#: rule is exact for the cubic integrands of a straight P2 truss, like the nodal one.
TRUSS_BOUNDARY_RULE = {"quadrature_degree": 3}


def truss_boundary_measure(ds):
    """The ``ds`` Measure with the truss rule `TRUSS_BOUNDARY_RULE`."""
    return ds.reconstruct(metadata=dict(TRUSS_BOUNDARY_RULE))


def nodal_boundary_measure(ds):
    """The ``ds`` Measure with the nodal Gauss-Lobatto rule `NODAL_BOUNDARY_RULE`."""
    return ds.reconstruct(metadata=dict(NODAL_BOUNDARY_RULE))


def boundary_measure(ds, degree: int = BOUNDARY_QUADRATURE_DEGREE):
    """The ``ds`` Measure (same facets and subdomain data) with the explicit quadrature
    degree shared by a coupling's residual and Jacobian."""
    return ds.reconstruct(metadata={"quadrature_degree": degree})


class QuadratureRule:
    """The quadrature rule of a mesh and the layout of its owned points."""

    def __init__(self, msh, degree: int):
        self.mesh = msh
        self.degree = degree
        self.points, self.weights = basix.make_quadrature(msh.basix_cell(), degree)
        tdim = msh.topology.dim
        self.cells = np.arange(msh.topology.index_map(tdim).size_local, dtype=np.int32)
        self.n_per_cell = self.points.shape[0]
        self.size = self.cells.size * self.n_per_cell
        self.dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": degree,
                                                            "quadrature_rule": "default"})
        self._spaces = {}
        self._layouts = {}

    def space(self, shape=()):
        """Quadrature function space of the given value shape (cached)."""
        shape = tuple(shape)
        if shape not in self._spaces:
            el = basix.ufl.quadrature_element(self.mesh.basix_cell(), value_shape=shape,
                                              degree=self.degree)
            self._spaces[shape] = fem.functionspace(self.mesh, el)
        return self._spaces[shape]

    def function(self, shape=(), name=None):
        return fem.Function(self.space(shape), name=name)

    def expression(self, expr):
        """A compiled `fem.Expression` evaluated at this rule's points."""
        return fem.Expression(expr, self.points)

    def evaluate(self, expression) -> np.ndarray:
        """Values at the owned points, shape (size, value_size)."""
        vals = expression.eval(self.mesh, self.cells)
        return vals.reshape(self.size, -1)

    def _dofs(self, f):
        """The dofs (blocks) of the owned points of f, in point order; a slice if they are
        the first ``size`` blocks in that order (dolfinx numbers a quadrature space's
        owned dofs so), which makes `write` and `read` plain copies."""
        V = f.function_space
        key = id(V)
        if key not in self._layouts:
            dofs = V.dofmap.list[self.cells].ravel()
            if np.array_equal(dofs, np.arange(dofs.size)):
                dofs = slice(0, dofs.size)
            self._layouts[key] = (V, dofs)      # V kept alive, so its id stays its own
        return self._layouts[key][1]

    def write(self, f, values) -> None:
        """Set a quadrature Function from (size, value_size) owned-point values."""
        bs = f.function_space.dofmap.bs
        f.x.array.reshape(-1, bs)[self._dofs(f)] = np.asarray(values).reshape(self.size, bs)
        f.x.scatter_forward()

    def read(self, f) -> np.ndarray:
        bs = f.function_space.dofmap.bs
        return f.x.array.reshape(-1, bs)[self._dofs(f)].copy()
