"""Frictional soil-bag interface: the bag slides on the soil with Coulomb friction.

Between the two interfaces of the thesis (section 4.2: frictionless, interlocked) the bag
carries its own displacement. Its nodes are material points of the bag that start on the
soil's boundary nodes (node to node); the unknown is their displacement relative to the
soil, G = x_b - x_s (m, a P2 field on the cells along the bag whose dofs off the bag
facets are held at zero), so that on the mesh x_n of the last converged state

    x_b = x_n + du + G_n + dG,     t_b = F tau_n + grad(G_n + dG) tau_n

(t_b the bag tangent per unit boundary length on x_n, F = I + grad du of the soil, G_n
committed, dG the increment). The bag is the elastic-ideally plastic truss of
`BoundaryTruss` (thesis Eq. 4.8-4.10 with the thickness update t = t0/lambda) on that
tangent, plus a small stiffness in compression (`COMPRESSION_STIFFNESS`). With
t = F tau_n / |F tau_n| and n = (t2, -t1) the current soil tangent and outward normal,
the relative tangential displacement and the gap are

    g_T = G . t,    g_N = G . n + f(g_T) - c      (m),

f(s) the height of the soil's boundary over its tangent line at the point, s along it
(m, > 0 where the boundary bends away from the tangent), a quadratic spline of the
boundary of the last converged state x_n around the soil node, rebuilt at every
increment (`_set_height`, module `boundary_geometry`), and c the part of the jump of
the gap at that re-tie still to be taken out ("Node to node").

Normal contact: bilateral (no separation) by a stiff penalty, the pressure of the soil on
the bag p = -k_t g_N (Pa, positive in compression). The bag is in tension around a soil
in compression, so p_n >= 0 is expected; its smallest value is recorded (``p_n_min``).
With the nodal rule below the tie acts node by node (at a vertex along the mean of the
two facet normals).

Friction (Coulomb): the normal pressure on the interface is p_n = p + p_ext, with p_ext
the external pressures that reach the soil through the zero-thickness bag (the platens,
the confinement; `add_normal_pressure`). Within a Newton solve the friction limit takes
p_ext as a given field p_ext,n (p itself is implicit): with the penalty platens
(1e12 Pa/m) an implicit p_ext couples the friction of a slipping node to its vertical
displacement with tan(delta) 1e12 Pa/m, and Newton diverged as soon as points slipped
(measured, h = 2 cm, delta = 20: at u2 = 0.31 mm implicit, 0.91 mm with p_ext,n of the
last converged state; fully explicit p_n: 0.71 mm). p_ext,n is brought to the p_ext of
the converged iterate by further passes of the increment, like the active set
(`accept`), so that the committed state satisfies Coulomb's law with its own pressures.
With p_ext,n of the last converged state instead, the limit took the new p_ext only at
the next increment; the first residual of that increment then jumped by the change
(h = 2 cm, delta = 10: 6.4e3 N/m whatever the step, after 2e-7 at the end of the
increment before), Newton diverged at every step size, and the run stopped at
u2 = 0.5 mm; with the passes it runs on. A regularised stick stiffness k_t (Pa/m) and
the return map at the nodes (Simo & Laursen 1992, Wriggers 2006 ch. 5):

    tau_trial = k_t (g_T - s_n),   limit = tan(delta) <p + p_ext,n>
    stick (|tau_trial| < limit): tau = tau_trial
    slip:                        tau = limit sign(tau_trial)
    commit:                      s_{n+1} = g_T - tau / k_t

with s the committed slip (m), kept per facet at the 3 Gauss-Lobatto points
(`quadrature.NODAL_BOUNDARY_RULE`, the P2 nodes) in a DG2 field of the bag's facet
submesh: the history is exact at the points where the return map is evaluated, and every
form of this coupling uses that one rule in its residual and its Jacobian. The stick/slip
state and the slip direction are an active set (`stick_set`, `slip_sign`): Newton solves
an increment on a fixed set, with the exact (UFL) Jacobian of that smooth problem; then
`accept` evaluates the return map at the points and, where it disagrees, switches them and
the increment is solved again (`CosseratProblem.solve_increment`), until the set settles
(to `ACTIVE_SET_TOLERANCE`). The return map inside Newton instead (a conditional of the
iterate) cycled between stick and slip states. A point that still cycles between the
passes of an increment (`MAX_SWITCHES`) is, by ``cycling_points``:

    "stick" (default)  kept in stick for the rest of the increment; its friction may
                       then exceed the limit (``mobilisation_max`` in the history);
    "blend"            blended (`blend_set`): its friction follows a smooth, monotone
                       blend of the stick line into the limit (`blended_friction`, from
                       `BLEND_ONSET` times the limit), never above it, which Newton
                       solves without a switch; Coulomb's law holds there to
                       1 - `BLEND_ONSET` (the point slips from 0.9 times the limit),
                       and the point rejoins stick or slip at a commit where the blend is
                       exactly one of them (`committed_active_set`); ``blend_fraction``
                       in the history counts such points.

Measured at h = 1 cm (docs/frictional_interface.md): kept in stick, the friction reached
48.6 times the limit at points of a near-zero limit (delta = 20), blended 2.98 times
(the active-set tolerance at a small p_n); blended, delta = 20 and 30 reach 2.2 cm with
u2 at sigma_limit within 1 % of the kept-in-stick runs, but delta = 40 stops at the end of
the release of the start pressure (0.998 mm), which kept in stick it passes: hence the
default. In stick the elastic slip is tau / k_t;
k_t = ``stick_stiffness`` (default 1e11 Pa/m: 1.5 um at 150 kPa). delta = 90 degrees is
full stick (no slip criterion).

Cosserat rotation at the interface: in stick the grains at the boundary move with the bag
(interlocked, thesis 4.2.3), so the rotation increment of the soil is tied to the
rotation of the boundary, m = d omega - d theta = 0, d theta the rotation of F tau_n (rad),
by the penalty energy k_w/2 m^2 (k_w = ``rotation_penalty``, N/m, default 100 E t, the
`InterlockedBag` penalty tie); in stick the bag tangent rotates with the boundary up to
the gradient of the elastic slip. (A tie on the rotation of t_b itself acts on the bag's
own transverse motion, and its moment then reached the soil as normal pressures of
+-30 kPa on single nodes, measured at h = 2 cm, u2 = 0.3 mm, where Newton failed.) In
slip the rotation is a property of the interface of its own (``slip_rotation``), as the
thesis separates the sliding and the rotation resistance of the grains at a rough
surface (section 3.1: grains may rotate with or without a relative displacement):

    "tied" (default)  the grains slide along the bag without rolling on it: the tie
                      m = 0 holds in slip as in stick (a rough fabric that resists the
                      rotation of the grains it rubs);
    "free"            the bag resists no rotation of sliding grains: zero couple stress
                      (mu . n = 0, as the frictionless bag), the tie switched per point
                      by the active set.

With "free" the switch of the tie at points that start to slip made Newton fail within
the first mm or two (h = 2 cm, release of the start pressure over
5 mm: delta = 20 stopped at u2 = 1.25 mm, 30 at 0.73 mm, 40 at 0.88 mm); with "tied"
the same cases run to 22 mm. The limits: delta = 0 with "free" slips everywhere with free
rotation (the frictionless bag: uniform tension); full stick is the interlocked bag with
the penalty rotation tie, whatever ``slip_rotation``.

The virtual work of the coupling (residual of the soil field W and of dG):

    int_Gamma_n [ T d|t_b| - p dg_N + tau dg_T + chi k_w m dm ] ds_n,

chi = 1 (full stick, or ``slip_rotation`` "tied") or the stick set ("free").

Node to node: the bag node is tied to the boundary of x_n around its own soil node (its
height over the tangent line at the soil node, carried along with the soil node's
tangent and normal through the increment), not searched along the current boundary. A
tie to the tangent line (g_N = G . n) held a node slid by s off a convex boundary by
kappa s^2 / 2, and the tie's normal, that of the soil node, then pushed the bag along
itself: at delta = 0 the tension was not uniform (0.86-1.12 of the frictionless bag's at
u2 = 1 cm, h = 1 cm, slip 8 mm on the r = 2 cm corners) and F_v 3.8 % above the
frictionless bag's. A circle of the point's curvature kappa_0 (g_N = G . n + kappa_0
g_T^2 / 2) took the tension to 0.95-1.01, but it misses the boundary under a node that
slides past the end of a corner arc by the whole height there; the spline follows the
boundary past the ends of the arcs to 0.2 (h / r)^2 of s^2 / 2r
(tests/test_boundary_geometry.py). A spline of the start only cannot follow the boundary
as it deforms under a sliding node (h = 1 cm, delta = 0: the nodes 0.35 / 0.73 mm off it
at u2 = 1 / 1.5 cm, sigma_bag 50.6-56.1 MPa against the frictionless 52.6 at 1.5 cm),
hence the re-tie at
every increment: after a commit (the mesh moved to x_n) the splines are rebuilt on x_n,
which moves the gap of the committed state by the change of the boundary under each slid
node since the last re-tie (the jump, m); the increment takes out the part
min(1, d_lambda / `RETIE_TRAVEL`) of it (`_retie_gap`), so that the first residual of an
increment, and of its retries after a cut-back, jumps by no more than its step allows.
Taken out at once (or over 0.1 mm of travel), delta = 0 stopped at u2 = 1.32 (1.41) cm
instead of 1.78, with integrator failures at single points on the sides, where the tie's
pressure alternated by up to 1.5 MPa between neighbouring points (a jump of 1 um is
0.1 MPa at k_t = 1e11 Pa/m); the lagged curvature of x_n in a circle failed so too (at
h = 0.2 cm the first residual stayed at 194 kN/m however short the step, docs). The part not
yet taken out is the tie's error: `tie_gap_error` (in the history) searches the boundary
of the iterate for the node's distance from it (h = 1 cm, delta = 0: 30 / 108 um at u2 =
1 / 1.5 cm; docs/frictional_interface.md).

Re-anchoring: a tie of the bag node to its own soil node does not follow a slip of
several facets (the bag piece of a facet then lies over other facets; the tie was
0.3 mm off the boundary after 2 cm of slip at delta = 0, h = 1 cm, and at h = 0.2 cm
that stopped delta = 0 at u2 = 1.32 cm). So once a point has slid by more than
`REANCHOR_FRACTION` of the shortest bag facet, the committed bag is described anew on
the soil points it lies over (`_reanchor`, module `reanchor`): each point takes the bag
material that crosses its normal line, G becomes that material's position less the soil
point's (the bag does not move), and what the material carries is read there with the
facet's quadratic basis: its reference coordinates X0 (the truss's stress-free length
element |grad X0 tau_n| is the bag's, no longer the soil's), its elastic slip g_T - s_n
(so the trial friction stays), the committed gap, the predictor's rate, the committed
active set (at the nearest point) and the slip before (``slip_carried``, which the
outputs add). The plastic strain is not carried: a yielded bag is not re-anchored.

The truss's rule: the truss is integrated with the nodal rule of the friction it
balances, except at delta = 0 (no friction), where it takes 2 Gauss points per facet
(`quadrature.TRUSS_BOUNDARY_RULE`, which says why: with the nodal rule the tension at
the points of a facet is fixed only in its Simpson mean).

The yield set: with the updated section the capped truss law's tension T = sigma t0 /
lambda falls beyond the yield stretch, so below its peak T_limit / lambda_y a tension
has two stretches, elastic and yielded-and-stretched. Newton on the capped law landed
single truss points of a bag that had not yielded on the second one, a neck in
equilibrium: at delta = 0, h = 0.5 cm, u2 = 1.80 cm, one Gauss point of a facet on
each flat at lambda = 1.165 and 70 MPa beside its facet's other at 1.127 and 67.7 MPa
(the bag's tension, uniform to 1e-5, 0.97 of its peak). So the law is capped only on the
facets of the yield set (``yield_set``, one value per facet, it only grows); elsewhere
it is elastic, and `accept` adds a facet to the set once its elastic stress exceeds
sigma_limit at a truss point of a converged iterate and solves the increment again, so
a facet yields only where its elastic solution passes the limit, as the frictionless
bag's single tension does.
"""

from __future__ import annotations

import math

import basix
import numpy as np
import ufl
from dolfinx import fem
from dolfinx import mesh as dmesh
from petsc4py import PETSc

from .bag import BoundaryTruss, _measure_facets, _mpi_max, _mpi_min, la_insert_add
from .boundary_geometry import VERTEX_ROUNDING, FacetChain, height_splines
from .coulomb_active_set import (ACTIVE_SET_TOLERANCE, CYCLING_RULES, UFL_OPS,
                                 blended_friction, committed_active_set,
                                 switch_active_set)
from .coupling import Coupling
from .quadrature import (TRUSS_BOUNDARY_RULE, nodal_boundary_measure,
                         truss_boundary_measure)
from .reanchor import basis, crossings, interpolate

DEFAULT_STICK_STIFFNESS = 1.0e11   # Pa/m
#: stiffness of the bag in compression, a fraction of E: a slack bag (the truss law has
#: no compression stiffness) that slips has no tangential stiffness at all, so for
#: delta = 0 the Newton matrix is singular at the stress-free start, where the whole bag
#: is slack (measured, h = 2 cm); a slip-branch stiffness instead (1e-6 .. 1e-3 k_t, with
#: the return map inside Newton) left it in two-cycles. At a compressive strain of 1e-3
#: the added stress is 0.5 kPa (T = -0.16 N/m against T_limit = 21000 N/m).
COMPRESSION_STIFFNESS = 1.0e-3
#: passes of one increment that bring the friction limit's external pressure p_ext,n to
#: the converged iterate's p_ext (`FrictionalBag._external_pressure_settled`); the
#: change shrinks 4-70x per pass, 1-5 passes measured (h = 2 cm, delta = 10)
EXTERNAL_PRESSURE_PASSES = 8
ACTIVE_SET_PRESSURE = 1.0e3     # Pa
#: the Cosserat rotation at slipping points (module docstring)
SLIP_ROTATIONS = ("tied", "free")
#: how far along its tangent (m) the gap of a point follows the boundary of x_n
#: (`boundary_geometry`); beyond it the boundary is taken straight on
HEIGHT_REACH = 0.03
#: knots of a side a height spline may have beyond the most of the stress-free mesh
#: (`FrictionalBag._set_height`)
KNOT_MARGIN = 4
#: travel of the load parameter (m of platen travel in the soilbag) over which the jump
#: of the tie's gap at its re-tie to the moved mesh is taken out
#: (`FrictionalBag._retie_gap`)
RETIE_TRAVEL = 5.0e-4
#: the largest tangential relative displacement, as a fraction of the shortest bag
#: facet, before the bag is re-anchored onto the soil points it lies over
#: (`FrictionalBag._reanchor`)
REANCHOR_FRACTION = 0.5


def _local_size(index_map) -> int:
    return index_map.size_local + index_map.num_ghosts


def parent_nodes(V_sub, V_parent, cell_map) -> np.ndarray:
    """The parent-space node (block dof) of each local node of ``V_sub``, a space on a
    codim-0 submesh with the element of ``V_parent`` (``cell_map`` the submesh's
    `EntityMap` of cells): cell by cell, as a submesh cell keeps its parent's vertex
    order and both number their dofs alike."""
    n_cells = _local_size(V_sub.mesh.topology.index_map(V_sub.mesh.topology.dim))
    cells = np.arange(n_cells, dtype=np.int32)
    nodes = np.empty(_local_size(V_sub.dofmap.index_map), dtype=np.int32)
    nodes[V_sub.dofmap.list[cells].ravel()] = V_parent.dofmap.list[
        cell_map.sub_topology_to_topology(cells, False)].ravel()
    return nodes


def _assembled(*forms):
    """The arrays of the assembled vectors of ``forms``, ghost contributions added to
    their owners (the owners' entries are complete)."""
    out = []
    for form in forms:
        vec = fem.assemble_vector(form)
        vec.scatter_reverse(la_insert_add())
        out.append(vec.array)
    return out


def _mean_normals(x, n, x_all, n_all):
    """The unit normal at each point ``x`` (m, (k, 2)): the mean of the normals ``n_all``
    of every point of ``x_all`` at the same place (the facets of all ranks; at a vertex
    its two facets', as the tie acts there), ``n`` where there is none."""
    keys_all = np.round(x_all / VERTEX_ROUNDING).astype(np.int64)
    keys, inverse = np.unique(keys_all, axis=0, return_inverse=True)
    total = np.zeros((len(keys), 2))
    np.add.at(total, inverse.ravel(), n_all)
    lookup = {tuple(k): i for i, k in enumerate(keys)}
    rows = np.array([lookup.get(tuple(k), -1)
                     for k in np.round(x / VERTEX_ROUNDING).astype(np.int64)])
    mean = np.where((rows >= 0)[:, None], total[np.maximum(rows, 0)], n)
    return mean / np.linalg.norm(mean, axis=1)[:, None]


class FrictionalBag(BoundaryTruss, Coupling):
    """Coupling of a frictional bag to a `CosseratProblem` (see module docstring).

    ds               Measure of the bag facets
    bag              BagParameters (kept as ``material``)
    friction_angle   interface friction angle delta (degrees, 0..90; 90 = full stick)
    pin_vertices     vertices where the tangential relative displacement G_1 is
                     prescribed (the bottom centre of the soilbag: the sliding of the
                     bag around the soil is a zero-energy mode for delta = 0; zero there
                     by symmetry), increment ``pin_rate`` * d_lambda (m)
    stick_stiffness  k_t (Pa/m), also the stiffness of the normal tie
    rotation_penalty k_w (N/m)
    slip_rotation    the Cosserat rotation at slipping points, "tied" to the boundary's
                     rotation (default) or "free" (couple-stress free), see the module
                     docstring
    cycling_points   what becomes of a point that keeps switching within an increment,
                     "stick" (default) or "blend" (`CYCLING_RULES`, module docstring)
    """

    def __init__(self, problem, ds, bag, friction_angle, *, pin_vertices=None, pin_rate=0.0,
                 stick_stiffness=DEFAULT_STICK_STIFFNESS, rotation_penalty=None,
                 slip_rotation="tied", cycling_points="stick"):
        if not problem.large:
            raise ValueError("the frictional bag is an updated-Lagrangian coupling: it "
                             "needs large=True")
        if not 0.0 <= friction_angle <= 90.0:
            raise ValueError(f"friction_angle must be in [0, 90] degrees, got "
                             f"{friction_angle!r}")
        if not stick_stiffness > 0:
            raise ValueError(f"stick_stiffness must be > 0 (Pa/m), got {stick_stiffness}")
        if slip_rotation not in SLIP_ROTATIONS:
            raise ValueError(f"slip_rotation must be one of {SLIP_ROTATIONS}, got "
                             f"{slip_rotation!r}")
        if cycling_points not in CYCLING_RULES:
            raise ValueError(f"cycling_points must be one of {CYCLING_RULES}, got "
                             f"{cycling_points!r}")
        if problem.Vu.ufl_element().embedded_superdegree != 2:
            raise ValueError("the frictional bag's nodal rule needs a P2 displacement")
        self.material = bag
        self.friction_angle = float(friction_angle)
        self.full_stick = self.friction_angle == 90.0
        self.slip_rotation = slip_rotation
        self.cycling_points = cycling_points
        self.ds = nodal_boundary_measure(ds)
        # the truss's rule: that of the friction it balances, 2 Gauss points where there
        # is none (delta = 0; `quadrature.TRUSS_BOUNDARY_RULE`)
        self._truss_on_gauss_points = float(friction_angle) == 0.0
        self._truss_ds = (truss_boundary_measure(ds) if self._truss_on_gauss_points
                          else self.ds)
        msh = problem.mesh
        self.comm = msh.comm
        self._init_reference(msh)
        facets = _measure_facets(self.ds, msh)
        self._init_unknowns(problem, facets, pin_vertices, pin_rate)
        self._init_history(msh, facets)
        self._init_point_maps()
        self._height = None
        self._set_height(*self._point_geometry())
        self._retie = False
        self._k_t = fem.Constant(msh, PETSc.ScalarType(stick_stiffness))
        # a Constant, so that delta = 0 does not simplify the limit to a zero form
        self._mu = fem.Constant(msh, PETSc.ScalarType(
            0.0 if self.full_stick else math.tan(math.radians(self.friction_angle))))
        k_w = rotation_penalty if rotation_penalty is not None else 1e2 * bag.E * bag.t
        self._k_w = fem.Constant(msh, PETSc.ScalarType(k_w))
        self._p_ext = []
        self._friction = None
        self._kinematics(problem)
        self._init_truss(msh)
        self._last = None
        problem.add_coupling(self)

    @property
    def truss_ds(self):
        """The measure of the truss's virtual work and state: the nodal rule of the
        friction, or at delta = 0 (no friction) 2 Gauss points per facet
        (`quadrature.TRUSS_BOUNDARY_RULE`); the tie, the friction and the rotation tie
        keep the nodal rule of the history."""
        return self._truss_ds

    # -- set-up ------------------------------------------------------------------------------
    def _init_unknowns(self, problem, facets, pin_vertices, pin_rate):
        """dG and G_n (P2 vectors) on the cells along the bag (a submesh of the cells with a
        bag facet, so that the system has the bag's unknowns and not a second field on
        the whole mesh), their dofs off the bag facets held at zero, and the pin of G_1.

        The forms are integrated on the parent's facets with the parent's geometry (the
        cell map among ``entity_maps``), so grad G is that of the moving mesh x_n. Each
        sub cell has a bag facet, whose form couples all its dofs: every row of G has its
        diagonal in the sparsity pattern. (G on the whole parent mesh, held at zero off
        the bag, doubled the unknowns and gave MUMPS a second mesh of stored zeros to
        factor: 198,822 unknowns against 105,800 at h = 0.2 cm.)"""
        msh = problem.mesh
        msh.topology.create_connectivity(1, 2)
        cells = dmesh.compute_incident_entities(msh.topology, facets, 1, 2)
        layer, cell_map, vertex_map, _ = dmesh.create_submesh(msh, 2, cells)
        self._cell_map = cell_map
        Vg = fem.functionspace(layer, problem.Vu.ufl_element())
        self.dG = fem.Function(Vg, name="bag_dG")
        self.G_n = fem.Function(Vg, name="bag_G")
        self.unknowns = [self.dG]
        # the parent's P2 space, the layout of G in a checkpoint (`state_arrays`)
        Vp = fem.functionspace(msh, problem.Vu.ufl_element())
        self._G_parent = fem.Function(Vp, name="bag_G")
        self._G_rate_parent = fem.Function(Vp, name="bag_G_rate")
        # the predictor: dG / d_lambda of the last committed increment (m per unit load
        # parameter; `prepare`), and the step of the increment being solved
        self._G_rate = np.zeros_like(self.dG.x.array)
        self._dlam = 0.0
        self._parent_nodes = parent_nodes(Vg, Vp, cell_map)
        on_parent = np.zeros(_local_size(Vp.dofmap.index_map), dtype=bool)
        on_parent[fem.locate_dofs_topological(Vp, 1, facets)] = True
        off = np.flatnonzero(~on_parent[self._parent_nodes]).astype(np.int32)
        bcs = [fem.dirichletbc(np.zeros(2, dtype=PETSc.ScalarType), off, Vg)]
        self._pin_rate = pin_rate
        self._pin_value = fem.Constant(msh, PETSc.ScalarType(0.0))
        if pin_vertices is not None:
            sub_vertices = vertex_map.sub_topology_to_topology(
                np.asarray(pin_vertices, dtype=np.int32), True)
            sub_vertices = sub_vertices[sub_vertices >= 0]
            layer.topology.create_connectivity(0, 2)
            pin = fem.locate_dofs_topological(Vg.sub(0), 0, sub_vertices)
            bcs.append(fem.dirichletbc(self._pin_value, pin, Vg.sub(0)))
        self.dirichlet = bcs

    def _init_history(self, msh, facets):
        """The committed slip and the interface fields per facet point: DG2 on the bag's
        facet submesh (values at the Gauss-Lobatto points of each facet)."""
        sub, entity_map, _, _ = dmesh.create_submesh(msh, 1, facets)
        self.entity_maps = [entity_map, self._cell_map]
        D = fem.functionspace(sub, ("DG", 2))
        self.slip_n = fem.Function(D, name="bag_committed_slip")       # s_n (m)
        # the active set of the return map: 1 stick / 0 slip, and the slip direction
        self.p_ext_n = fem.Function(D, name="bag_external_pressure_n")   # Pa
        self.stick_set = fem.Function(D, name="bag_stick_set")
        self.slip_sign = fem.Function(D, name="bag_slip_sign")
        self.blend_set = fem.Function(D, name="bag_blend_set")         # 1 blended
        # the tie's gap g_N of the last commit, and the part of the jump of the gap at
        # its re-tie to the moved mesh still to be taken out (m; `_retie_gap`)
        self.gap_n = fem.Function(D, name="bag_committed_gap")
        self.gap_offset = fem.Function(D, name="bag_gap_offset")
        # the tangential relative displacement of the bag material at the point before
        # its last re-anchoring (m; `_reanchor`): what the slip and g_T of the outputs
        # add to those since then
        self.slip_carried = fem.Function(D, name="bag_carried_slip")
        # 1 on the facets whose truss law has its limit (module docstring, "The yield
        # set"; one value per facet); it only grows
        self.yield_set = fem.Function(D, name="bag_yield_set")
        self._gap_jump = np.zeros(self.gap_n.x.array.size)
        self.stick_set.x.array[:] = 1.0
        self._commit_set()
        self._flips = np.zeros(self.stick_set.x.array.size, dtype=np.int64)
        self._pressure_passes = 0
        self._resolving = False
        self._committed = False
        self.fields = {name: fem.Function(D, name=name) for name in (
            "bag_relative_tangential_displacement",    # g_T (m)
            "bag_friction_stress",                     # tau (Pa)
            "bag_interface_pressure",                  # p_n (Pa)
            "bag_stick")}                              # 1 stick, 0 slip
        psi = ufl.TestFunction(D)
        self._psi = psi
        self._weight_form = fem.form(psi * self.ds, entity_maps=self.entity_maps)
        self._point_forms = {}     # name -> compiled form of `_points`
        # the truss's points (`_truss_points`): moments against the DG1 basis of the
        # facets under the truss rule, and the rule's weighted basis on the reference facet
        D1 = fem.functionspace(sub, ("DG", 1))
        self._psi1 = ufl.TestFunction(D1)
        self._truss_weight_form = None
        self._truss_forms = {}
        points, weights = basix.make_quadrature(basix.CellType.interval,
                                                TRUSS_BOUNDARY_RULE["quadrature_degree"])
        xi = points[:, 0]
        self._truss_basis_inverse = np.linalg.inv(weights * np.vstack([1.0 - xi, xi]))
        self._sub_facets = facets

    def _init_point_maps(self):
        """Per point of the facet submesh (DG2 dofs): its node of G (block dof of the
        layer's P2 space) and its node of X0 (block dof, -1 where X0 has none: the
        midpoints of straight cells), found by their initial coordinates."""
        D = self.slip_n.function_space
        keys = np.round(D.tabulate_dof_coordinates()[:, :2], 9)

        def lookup(V, x):
            table = {tuple(k): i for i, k in enumerate(np.round(x[:, :2], 9))}
            return np.array([table.get(tuple(k), -1) for k in keys], dtype=np.int64)

        self._point_G_nodes = lookup(self.G_n.function_space,
                                     self.G_n.function_space.tabulate_dof_coordinates())
        self._point_X0_nodes = lookup(self.X0.function_space,
                                      self.X0.x.array.reshape(-1, 2))
        if np.any(self._point_G_nodes < 0):
            raise RuntimeError("a bag point without its node of G")
        # the bag's reference coordinates of the start (m): a checkpoint keeps X0 as
        # its shift from them (zero in a checkpoint of the code before re-anchoring)
        self._X_start = self.X0.x.array.copy()
        self._X0_shift = fem.Function(self.X0.function_space, name="bag_X0_shift")
        self.reanchored = 0

    def _kinematics(self, problem):
        du = problem.du
        tau = self._tau
        F = ufl.Identity(2) + ufl.grad(du)
        Ft = ufl.dot(F, tau)
        t = Ft / ufl.sqrt(ufl.dot(Ft, Ft))
        n = ufl.as_vector([t[1], -t[0]])
        G = self.G_n + self.dG
        t_b = Ft + ufl.dot(ufl.grad(G), tau)
        self._stretch_n = ufl.sqrt(ufl.dot(t_b, t_b))
        self.g_T = ufl.dot(G, t)
        # the gap to the boundary of x_n around the soil node, not to its tangent line: a
        # bag node slid by g_T along the tangent stands off the boundary by the
        # boundary's height over the tangent there, less the part of the last re-tie's
        # jump not yet taken out (module docstring, "Node to node")
        self.g_N = ufl.dot(G, n) + self.height(self.g_T) - self.gap_offset
        # the gap of the committed state (du = 0, dG = 0) on the moved mesh x_n, before
        # any offset: the re-tie's jump is this less the committed gap
        n_n = ufl.as_vector([tau[1], -tau[0]])
        self._g_N_retied = ufl.dot(self.G_n, n_n) + self.height(ufl.dot(self.G_n, tau))
        self._dtheta = ufl.atan2(tau[0] * Ft[1] - tau[1] * Ft[0], ufl.dot(tau, Ft))
        self._domega = problem.domega if problem.micropolar else None
        self._du = du

    def add_normal_pressure(self, pressure) -> None:
        """An external pressure (UFL, Pa) on the soil boundary that acts through the bag
        and so presses it onto the soil (a platen, the confinement): part of p_n."""
        if self._friction is not None:
            raise RuntimeError("add_normal_pressure after the forms were built")
        self._p_ext.append(pressure)

    def interface_pressure(self):
        """UFL p_n = p + p_ext (Pa)."""
        return self.p + sum(self._p_ext)

    @property
    def p(self):
        """UFL pressure of the soil on the bag from the normal tie, -k_n g_N (Pa)."""
        return -self._k_t * self.g_N

    def _return_map(self):
        """(friction stress tau in Pa, weight chi of the rotation tie) of the current
        iterate on the current active set (`accept` checks it against the return map)."""
        trial = self._trial()
        if self.full_stick:
            return trial, 1.0
        chi, limit = self.stick_set, self._limit()
        tau = chi * trial + (1.0 - chi) * limit * self.slip_sign
        if self.cycling_points == "blend":
            # a conditional, not a weight: a blend's products with a zero weight would
            # still be evaluated
            tau = ufl.conditional(ufl.gt(self.blend_set, 0.5),
                                  blended_friction(trial, limit, UFL_OPS), tau)
        return tau, (chi if self.slip_rotation == "free" else 1.0)

    def _trial(self):
        """UFL trial friction k_t (g_T - s_n) (Pa)."""
        return self._k_t * (self.g_T - self.slip_n)

    def _stick(self):
        """UFL stick indicator of the active set (1 stick, 0 slip)."""
        return (1.0 if self.full_stick else self.stick_set) + 0.0 * self.g_T

    def _limit(self):
        """tan(delta) <p + p_ext,n> (Pa), the external pressures of the last converged
        state (module docstring)."""
        return self._mu * ufl.max_value(self.p + self.p_ext_n, 0.0)

    def tension(self):
        """UFL tension (N/m): the truss law of `BoundaryTruss` on the facets of the yield
        set, its elastic branch elsewhere (``yield_set``, module docstring), plus the
        small compression stiffness `COMPRESSION_STIFFNESS` E t0 min(eps - eps_p, 0) of
        a slack bag."""
        # min(x, 0) written as x - max(x, 0): at the stress-free start (x = 0 exactly)
        # its derivative is then 1, not 0 as from min_value (no stiffness at all there)
        x = self.strain - self.eps_p
        slack = x - ufl.max_value(x, 0.0)
        m, stretch = self.material, self.stretch
        sigma = ufl.conditional(
            ufl.gt(self.yield_set, 0.5),
            m.stress(stretch, 1.0, self.eps_p, ufl.max_value, ufl.min_value),
            m.elastic_stress(stretch, 1.0, self.eps_p, ufl.max_value))
        return sigma * m.thickness(stretch, 1.0) + COMPRESSION_STIFFNESS * m.E * m.t * slack

    # -- coupling protocol ---------------------------------------------------------------------
    def residuals(self, problem):
        """Virtual work (module docstring) with the test functions of W and of dG."""
        self._friction, self._chi = self._return_map()
        T = self.tension()

        def work(w, v):
            interface = (-self.p * ufl.derivative(self.g_N, w, v)
                         + self._friction * ufl.derivative(self.g_T, w, v))
            if self._domega is not None:
                m = self._domega - self._dtheta
                interface = interface + self._chi * self._k_w * m * ufl.derivative(m, w, v)
            return (T * ufl.derivative(self._stretch_n, w, v) * self.truss_ds
                    + interface * self.ds)

        vG = ufl.TestFunction(self.dG.function_space)
        F_W = work(problem.dw, ufl.TestFunction(problem.W))
        F_G = work(self.dG, vG)
        return F_W, [F_G]

    def accept(self, problem) -> bool:
        """The return map at the points of a converged iterate against its active set:
        a stick point with |tau_trial| >= tan(delta) <p_n> slips (in the direction of
        tau_trial), a slip point whose tau_trial no longer exceeds the limit in its slip
        direction sticks, a point that keeps cycling is kept in stick or blended, by
        ``cycling_points`` (`switch_active_set`).
        True if no point changed (the increment satisfies Coulomb's law at the points, to
        the blend at blended ones); else the set is updated and the
        increment must be solved again, from the current iterate (collective). Before
        the friction, the truss: a facet off the yield set whose elastic stress exceeds
        sigma_limit at one of its truss points joins it (`_yield_onset`), and the
        increment is solved again."""
        if self._yield_onset():
            self._resolving = True
            return False
        if self.full_stick:
            return True
        trial = self._points("trial")
        limit = self._points("limit")
        stick = self.stick_set.x.array
        sign = self.slip_sign.x.array
        blend = self.blend_set.x.array
        tol = ACTIVE_SET_TOLERANCE * np.maximum(limit, math.tan(math.radians(
            self.friction_angle)) * ACTIVE_SET_PRESSURE)
        new_stick, new_sign, new_blend, flips = switch_active_set(
            stick > 0.5, sign, blend > 0.5, trial, limit, tol, self._flips,
            cycling=self.cycling_points)
        self._flips += flips
        owned = self.slip_n.function_space.dofmap.index_map.size_local
        # a point blended now changes its law too (once per increment: it stays blended)
        changed = int(np.sum((flips | (new_blend & (blend < 0.5)))[:owned]))
        if self.comm.allreduce(changed) == 0:
            return self._external_pressure_settled(stick, tol, owned)
        stick[:] = new_stick
        sign[:] = new_sign
        blend[:] = new_blend
        self._resolving = True
        return False

    def _yield_onset(self) -> bool:
        """The facets off the yield set with an elastic stress above sigma_limit at a
        truss point of the converged iterate join it; True if any did (collective)."""
        stress = self._truss_points("bag_stress")
        D = self.slip_n.function_space
        dofs = D.dofmap.list[:stress.shape[0]]
        over = ((self.yield_set.x.array[dofs[:, 0]] < 0.5)
                & (stress.max(axis=1) > self.material.sigma_limit))
        if self.comm.allreduce(int(np.sum(over))) == 0:
            return False
        self.yield_set.x.array[dofs[over].ravel()] = 1.0
        self.yield_set.x.scatter_forward()
        return True

    def _external_pressure_settled(self, stick, tol, owned) -> bool:
        """With the active set settled: True if the external pressure p_ext of the
        converged iterate moves no slipping point's friction limit by more than ``tol``
        from the one solved with (p_ext,n); else p_ext,n becomes that p_ext and the
        increment is solved again (at most `EXTERNAL_PRESSURE_PASSES` times; collective).
        Without these passes the limit took the new p_ext only at the next increment, and
        its first residual jumped by the change (h = 2 cm, delta = 10: 6.4e3 N/m whatever
        its step, against 2e-7 at the end of the increment before), which Newton did not
        survive."""
        if self._pressure_passes >= EXTERNAL_PRESSURE_PASSES:
            return True
        current = self._points("external_pressure")
        mu = math.tan(math.radians(self.friction_angle))
        moved = mu * np.abs(current - self.p_ext_n.x.array)   # bounds the limit's change
        moved[(stick > 0.5) | (self.blend_set.x.array > 0.5)] = 0.0
        if self.comm.allreduce(int(np.sum(moved[:owned] > tol[:owned]))) == 0:
            return True
        self.p_ext_n.x.array[:] = current
        self._pressure_passes += 1
        self._resolving = True
        return False

    def _commit_external_pressure(self):
        """p_ext at the points of the current iterate, the one of the next increment's
        friction limit (before the first increment: at the start)."""
        self.p_ext_n.x.array[:] = self._points("external_pressure")
        self._committed = True

    def _point_expression(self, name):
        """The UFL expression of the interface quantity ``name`` of `_points` (SI): the
        trial friction and its limit, the external pressure p_ext, the tie's gap g_N and
        that of the committed state re-tied to x_n before any offset ("gap_retied"), the
        fields of ``fields`` (g_T, tau, p_n, stick), the bag stress sigma_bag
        ("bag_stress", Pa, `BoundaryTruss.stress`; read at the truss's points,
        `_truss_points`), the coordinates x1, x2 and the outward normal n1, n2 on x_n,
        the bag's reference coordinates X01, X02 (m), the soil's displacement increment
        du1, du2 and the bag's relative displacement G1, G2 of the iterate."""
        if name in ("x1", "x2"):
            return ufl.SpatialCoordinate(self.X0.function_space.mesh)[int(name[1]) - 1]
        if name in ("n1", "n2"):
            return ufl.FacetNormal(self.X0.function_space.mesh)[int(name[1]) - 1]
        if name in ("X01", "X02"):
            return self.X0[int(name[-1]) - 1] + 0.0 * self.g_T
        if name in ("du1", "du2", "G1", "G2"):
            u = self._du if name[0] == "d" else self.G_n + self.dG
            return u[int(name[-1]) - 1] + 0.0 * self.g_T
        return {"trial": self._trial, "limit": self._limit,
                "external_pressure": lambda: sum(self._p_ext) + 0.0 * self.g_T,
                "gap": lambda: self.g_N,
                "gap_retied": lambda: self._g_N_retied,
                "bag_stress": self.stress,
                "bag_relative_tangential_displacement": lambda: self.g_T,
                "bag_friction_stress": lambda: self._friction,
                "bag_interface_pressure": self.interface_pressure,
                "bag_stick": self._stick}[name]()

    def _points(self, name):
        """Values of the interface quantity ``name`` (`_point_expression`) at the
        Gauss-Lobatto points (DG2 dof layout): the nodal-rule moments of it against the
        DG2 basis over the moments of 1, both on the current mesh x_n (weights of the
        initial mesh scaled every value by the boundary's stretch since the start:
        measured up to 0.4 % at u2 = 0.5 mm). Each form is compiled at its first use and
        kept: its coefficients and the mesh are read at every assembly."""
        form = self._moment_form(self._point_forms, name, self._psi, self.ds)
        vec, weight = _assembled(form, self._weight_form)
        return vec / weight

    def _moment_form(self, cache, name, test, measure):
        """The compiled moment form of the quantity ``name`` (`_point_expression`)
        against ``test`` under ``measure``, from ``cache`` or compiled into it (its
        coefficients and the mesh are read at every assembly)."""
        form = cache.get(name)
        if form is None:
            form = cache[name] = fem.form(self._point_expression(name) * test * measure,
                                          entity_maps=self.entity_maps)
        return form

    def _truss_points(self, name):
        """Values of the quantity ``name`` (`_point_expression`) at the truss's points of
        every owned facet: its 3 nodal points (n_facets, 3; `_points`) or at delta = 0
        its two Gauss points (n_facets, 2, order along the facet not kept), these from
        the moments of the quantity and of 1 against the DG1 basis under the truss rule,
        each the rule's weighted basis times the point values times the Jacobian, solved
        on the reference facet (forms compiled at the first use and kept)."""
        if not self._truss_on_gauss_points:
            D = self.slip_n.function_space
            return self._points(name)[D.dofmap.list[:D.mesh.topology.index_map(1).size_local]]
        if self._truss_weight_form is None:
            self._truss_weight_form = fem.form(self._psi1 * self.truss_ds,
                                               entity_maps=self.entity_maps)
        form = self._moment_form(self._truss_forms, name, self._psi1, self.truss_ds)
        vec, weight = _assembled(form, self._truss_weight_form)
        D1 = self._psi1.ufl_function_space()
        cells = D1.dofmap.list[:D1.mesh.topology.index_map(1).size_local]
        inv = self._truss_basis_inverse
        return (vec[cells] @ inv.T) / (weight[cells] @ inv.T)

    def prepare(self, problem, lam0, dlam):
        """Start the increment on the committed active set, from the bag's predictor
        where the soil's guess is its last committed increment scaled to the step
        (``problem.guess_is_extrapolated``: the stepper's predictor) and the bag has not
        yielded: dG = the rate dG / d_lambda of the last commit times d_lambda; otherwise
        from dG = 0 (the bag moves with the soil's guess). A new pass of `accept` keeps
        the iterate and the updated set. Set the pin.

        Measured (docs/frictional_interface.md, "The bag's predictor"): where the bag
        slips, half the Newton iterations. It is consistent only with the soil's
        predictor: against the platens' linear field as the soil's guess, on an
        increment of 10 um (h = 2 cm, delta = 5), the predicted slip lost Newton in its
        second pass (a point integrator failed). A yielded bag softens (its neck grows)
        and its last increment predicts the next one badly: after sigma_limit on
        `scenes/frictional.toml` the runs failed 40 attempts with the predictor, 27 with
        it off once the bag has yielded, 23 without it."""
        self._pin_value.value = self._pin_rate * dlam
        self._dlam = dlam
        if self._resolving:
            self._resolving = False
            return
        if not self._committed:
            self._commit_external_pressure()
        self._retie_gap(dlam)
        for f, a in zip(self._active_set, self._committed_set):
            f.x.array[:] = a
        self._flips[:] = 0
        self._pressure_passes = 0
        predict = problem.guess_is_extrapolated and not self._yielded()
        self.dG.x.array[:] = self._G_rate * dlam if predict else 0.0
        for bc in self.dirichlet:
            bc.set(self.dG.x.array)

    def _yielded(self) -> bool:
        """True once the bag has a committed plastic strain anywhere (collective)."""
        return self.comm.allreduce(float(self.eps_p.x.array.max(initial=0.0)),
                                   op=_mpi_max()) > 0.0

    def _point_geometry(self):
        """(x, n): the coordinates (m) and outward unit normals at the points (DG2 dofs) on
        the current mesh x_n."""
        return (self._current_point_coordinates(),
                np.column_stack([self._points(f"n{i + 1}") for i in range(2)]))

    def _set_height(self, x, n):
        """The height splines f(s) of the soil's boundary over the tangent line at each
        Gauss-Lobatto point (`boundary_geometry`), from the facets' quadratic geometry on
        the current mesh x_n: the owned facets of every rank are gathered into one chain,
        each rank tabulates its own points. The first call (at construction) sizes the
        spline fields: the most knots of a side on the stress-free mesh plus
        `KNOT_MARGIN` (the flats of the start have none, those of a deformed boundary
        have knots too); later calls (`prepare`, after the mesh has moved) refill them
        in place, so that the compiled forms stay valid (a side with more knots goes
        straight on beyond the last of them). ``x``, ``n``: `_point_geometry`."""
        chain, cells = self._gathered_chain(x, n)
        dofs = cells.ravel()
        facets = np.repeat(chain.facets_of(x[cells[:, 2]]), cells.shape[1])
        K = None if self._height is None else self._height[0].function_space.value_shape[0]
        splines = height_splines(chain, x[dofs], n[dofs], facets, HEIGHT_REACH, K)
        if self._height is None:
            K = self.comm.allreduce(splines[0].shape[1], op=_mpi_max()) + KNOT_MARGIN
            V = fem.functionspace(self.slip_n.function_space.mesh, ("DG", 2, (K,)))
            self._height = [fem.Function(V, name=f"bag_height_{name}") for name in (
                "knots_plus", "jumps_plus", "knots_minus", "jumps_minus")]
        for f, values in zip(self._height, splines):
            f.x.array[:] = 0.0
            f.x.array.reshape(-1, K)[dofs, :values.shape[1]] = values
            f.x.scatter_forward()

    def _retie_gap(self, dlam):
        """The tie of the increment (or of its retry): after a commit, the height splines
        are rebuilt on the moved mesh (`_set_height`), which moves the gap of the
        committed state by the change of the boundary under each slid node since the last
        re-tie (the jump, m); the increment takes out the part min(1, dlam /
        `RETIE_TRAVEL`) of it, so that a shorter step has a smaller jump to solve."""
        if self._retie:
            x, n = self._point_geometry()      # the mesh does not move in between
            self._reanchor(x, n)
            self._set_height(x, n)
            self._gap_jump[:] = self._points("gap_retied") - self.gap_n.x.array
            self._retie = False
        self.gap_offset.x.array[:] = (1.0 - min(1.0, dlam / RETIE_TRAVEL)) * self._gap_jump
        self.gap_offset.x.scatter_forward()

    def _reanchor(self, x, n):
        """Re-describe the committed bag on the soil points it lies over, once a point's
        tangential relative displacement exceeds `REANCHOR_FRACTION` of the shortest bag
        facet (on the moved mesh x_n, before the re-tie; collective): each point takes
        the bag point that crosses its normal line (`reanchor.crossings`; at a vertex
        the mean normal of its facets), G becomes that point's position less the soil
        point's, and the bag's reference coordinates X0, its elastic slip g_T - s_n, the
        committed gap, the predictor's rate and the committed active set are read there
        (the sets at the nearest point). Not once the bag has yielded (eps_p is not
        carried). ``x``, ``n``: `_point_geometry`."""
        owned = self.slip_n.function_space.dofmap.index_map.size_local
        tau = np.column_stack([-n[:, 1], n[:, 0]])
        G = self.G_n.x.array.reshape(-1, 2)[self._point_G_nodes]
        g_T = np.sum(G * tau, axis=1)
        D = self.slip_n.function_space
        cells = D.dofmap.list
        length = np.linalg.norm(x[cells[:, 1]] - x[cells[:, 0]], axis=1)
        shortest = self.comm.allreduce(float(length.min(initial=np.inf)), op=_mpi_min())
        largest = self.comm.allreduce(float(np.abs(g_T[:owned]).max(initial=0.0)),
                                      op=_mpi_max())
        if largest <= REANCHOR_FRACTION * shortest or self._yielded():
            return
        X0 = np.column_stack([self._points(f"X0{i + 1}") for i in range(2)])
        rate = self._G_rate.reshape(-1, 2)[self._point_G_nodes]
        elastic = g_T - self.slip_n.x.array
        point_values = dict(curve=x + G, X0=X0, elastic=elastic, gap=self.gap_n.x.array,
                            rate=rate, carried=self.slip_carried.x.array + g_T)
        point_values.update({f"set{k}": a for k, a in enumerate(self._committed_set)})
        mine = cells[:D.mesh.topology.index_map(1).size_local]
        facets = {k: np.concatenate(self.comm.allgather(v[mine]))
                  for k, v in point_values.items()}
        n_point = _mean_normals(
            x, n, np.concatenate(self.comm.allgather(x[mine])).reshape(-1, 2),
            np.concatenate(self.comm.allgather(n[mine])).reshape(-1, 2))
        reach = 2.0 * largest + 2.0 * self.comm.allreduce(float(length.max(initial=0.0)),
                                                          op=_mpi_max())
        f, xi, _ = crossings(facets["curve"], x, n_point, reach)
        if np.any(f < 0):
            raise RuntimeError("re-anchoring: a bag point over no bag facet")
        G_new = interpolate(facets["curve"], f, xi) - x
        g_T_new = np.sum(G_new * tau, axis=1)
        nearest = np.argmax(basis(xi), axis=1)
        node = self._point_G_nodes
        G_nodes = self.G_n.x.array.reshape(-1, 2)
        G_nodes[node] = G_new
        self._G_rate.reshape(-1, 2)[node] = interpolate(facets["rate"], f, xi)
        has = self._point_X0_nodes >= 0
        self.X0.x.array.reshape(-1, 2)[self._point_X0_nodes[has]] = interpolate(
            facets["X0"], f, xi)[has]
        self.slip_n.x.array[:] = g_T_new - interpolate(facets["elastic"], f, xi)
        self.slip_carried.x.array[:] = interpolate(facets["carried"], f, xi) - g_T_new
        self.gap_n.x.array[:] = interpolate(facets["gap"], f, xi)
        self._committed_set = tuple(facets[f"set{k}"][f, nearest]
                                    for k in range(len(self._committed_set)))
        for fn in (self.G_n, self.X0, self.slip_n, self.slip_carried, self.gap_n):
            fn.x.scatter_forward()
        self.reanchored += 1

    def height(self, s):
        """UFL height f(s) (m) of the soil's boundary over the tangent line at the point,
        s (m) along it (`_set_height`, module `boundary_geometry`)."""
        S_plus, J_plus, S_minus, J_minus = self._height
        f = 0.0
        for k in range(S_plus.function_space.value_shape[0]):
            f = (f + 0.5 * J_plus[k] * ufl.max_value(s - S_plus[k], 0.0)**2
                 + 0.5 * J_minus[k] * ufl.max_value(-s - S_minus[k], 0.0)**2)
        return f

    def commit(self, problem):
        """Record the state, then commit the slip and the external pressure at the
        points, the plastic strain, G and the active set (before the mesh moves). Every
        quantity of the converged iterate is taken before G_n takes the increment dG:
        after it, the forms' G_n + dG counts the increment twice (a plastic strain so
        taken is that of a bag strain too large by dG's, where the slip changes along
        the bag)."""
        self._last = self._measure()     # also sets the interface fields at the points
        g_T = self.fields["bag_relative_tangential_displacement"].x.array
        tau = self.fields["bag_friction_stress"].x.array
        if self.cycling_points == "blend":   # with the slip and p_ext,n of the increment
            self._pass_on_blended_points()
        self.slip_n.x.array[:] = g_T - tau / float(self._k_t.value)
        self.gap_n.x.array[:] = self._points("gap")
        self.gap_n.x.scatter_forward()
        self._commit_external_pressure()
        self._commit_plastic_strain()
        self.G_n.x.array[:] += self.dG.x.array
        # (a commit of the start, d_lambda = 0, leaves no rate)
        self._G_rate[:] = self.dG.x.array / self._dlam if self._dlam > 0.0 else 0.0
        self._commit_set()
        self._retie = True      # the next increment ties to the boundary the mesh moves to

    def _pass_on_blended_points(self):
        """The blended points of the current iterate that the blend puts exactly on the
        stick line or at the limit become stick or slip (`committed_active_set`)."""
        stick, sign, blend = (f.x.array for f in self._active_set)
        new_stick, sign[:], new_blend = committed_active_set(
            stick > 0.5, sign, blend > 0.5, self._points("trial"), self._points("limit"))
        stick[:], blend[:] = new_stick, new_blend

    @property
    def _active_set(self):
        return (self.stick_set, self.slip_sign, self.blend_set)

    def _commit_set(self):
        """The active set of the current iterate becomes the one each later increment
        starts from."""
        self._committed_set = tuple(f.x.array.copy() for f in self._active_set)

    # -- quantities ------------------------------------------------------------------------------
    def _point_values(self):
        """The interface fields at the Gauss-Lobatto points of the current iterate
        (exact: the DG2 test functions are the Lagrange basis at those points)."""
        for name, f in self.fields.items():
            f.x.array[:] = self._points(name)
            f.x.scatter_forward()

    def interface_state(self) -> dict:
        """Extremes of the interface fields of the current iterate (SI): the largest
        relative tangential displacement |g_T| and slip |s| (m), the largest friction
        stress and its largest mobilisation |tau| / (tan(delta) p_n) over the points with
        p_n > 0 (0 if there are none, and for full stick), the smallest and
        largest interface pressure p_n (Pa), the stick and the blended fractions of the
        points, and the largest bag stress at a truss point (Pa, `_truss_points`: a
        point reaches sigma_limit before the facet means of `truss_state` do); the
        relative displacement and the slip since the start (those carried from before
        the last re-anchoring added)."""
        self._point_values()
        owned = self.slip_n.function_space.dofmap.index_map.size_local
        f = {k: v.x.array[:owned] for k, v in self.fields.items()}
        carried = self.slip_carried.x.array[:owned]
        g_T = f["bag_relative_tangential_displacement"] + carried
        s = g_T - f["bag_friction_stress"] / float(self._k_t.value)
        mu = float(self._mu.value)           # 0 for full stick: no limit
        pn = f["bag_interface_pressure"]
        # the mobilisation is undefined where the bag does not press on the soil (p_n <= 0)
        pressed = pn > 0.0
        mob = (np.abs(f["bag_friction_stress"][pressed]) / (mu * pn[pressed]) if mu > 0
               else np.zeros(0))

        def red(a, op, empty):
            return self.comm.allreduce(op(a) if a.size else empty,
                                       op=_mpi_max() if op is np.max else _mpi_min())

        n_points = self.comm.allreduce(pn.size)

        def fraction(indicator):
            return self.comm.allreduce(int(np.sum(indicator > 0.5))) / max(n_points, 1)

        return dict(
            tie_gap_error=self.tie_gap_error(),
            slip_max=red(np.abs(s), np.max, 0.0),
            g_T_max=red(np.abs(g_T), np.max, 0.0),
            friction_max=red(np.abs(f["bag_friction_stress"]), np.max, 0.0),
            mobilisation_max=red(mob, np.max, 0.0),
            p_n_min=red(pn, np.min, 1e300), p_n_max=red(pn, np.max, -1e300),
            stick_fraction=fraction(f["bag_stick"]),
            blend_fraction=fraction(self.blend_set.x.array[:owned]),
            sigma_bag_point_max=red(self._truss_points("bag_stress").ravel(), np.max, 0.0))

    def _gathered_chain(self, x, n):
        """The `FacetChain` of the owned bag facets of every rank, from the coordinates
        ``x`` (m) and outward normals ``n`` at the points (DG2 dof layout), oriented
        along the UFL tangent (-n2, n1); and the owned cells' dofs (collective)."""
        D = self.slip_n.function_space
        cells = D.dofmap.list[:D.mesh.topology.index_map(1).size_local]
        mid = cells[:, 2]                                    # the facets' midpoints
        mine = (x[cells[:, 0]], x[cells[:, 1]], x[mid],
                np.column_stack([-n[mid, 1], n[mid, 0]]))
        return FacetChain(*[np.vstack(v) for v in zip(*self.comm.allgather(mine))]), cells

    def tie_gap_error(self) -> float:
        """The largest difference (m) over the bag's points between the distance of the
        bag node from the soil's boundary of the iterate (x_n + du, searched over all
        its facets: `FacetChain.signed_distance`) and the gap g_N of the node-to-node
        tie: how far the tie's boundary (that of x_n around the soil node, less the
        part of the re-tie's jump not yet taken out) has left the boundary under the
        node (collective)."""
        x = self._current_point_coordinates() + np.column_stack(
            [self._points(f"du{i + 1}") for i in range(2)])
        G = np.column_stack([self._points(f"G{i + 1}") for i in range(2)])
        n = np.column_stack([self._points(f"n{i + 1}") for i in range(2)])
        chain, cells = self._gathered_chain(x, n)
        dofs = cells.ravel()
        gap = self._points("gap")[dofs]
        err = np.abs(chain.signed_distance(x[dofs] + G[dofs]) - gap)
        return self.comm.allreduce(float(err.max(initial=0.0)), op=_mpi_max())

    def interface_distribution(self):
        """Owned points of the interface: (x1, x2 on the mesh x_n, g_T in m (since the
        start: that before the last re-anchoring added), tau in Pa,
        p_n in Pa, stick 0/1, sigma_bag in Pa by `_facet_truss_stress`), one row per
        facet point (call before the mesh moves)."""
        self._point_values()
        owned = self.slip_n.function_space.dofmap.index_map.size_local
        # the submesh geometry is the initial one: the points' x_n from the parent's
        X = self._current_point_coordinates()[:owned]
        g_T = (self.fields["bag_relative_tangential_displacement"].x.array[:owned]
               + self.slip_carried.x.array[:owned])
        cols = [g_T] + [self.fields[k].x.array[:owned] for k in (
            "bag_friction_stress", "bag_interface_pressure", "bag_stick")]
        return np.column_stack([X[:, 0], X[:, 1], *cols, self._facet_truss_stress()[:owned]])

    def _facet_truss_stress(self):
        """sigma_bag (Pa) at each point (DG2 dofs) where the truss law is evaluated
        there (the nodal rule), else (delta = 0) the mean of its facet's two truss
        points (`_truss_points`)."""
        if not self._truss_on_gauss_points:
            return self._points("bag_stress")
        D = self.slip_n.function_space
        cells = D.dofmap.list[:D.mesh.topology.index_map(1).size_local]
        out = np.zeros(D.dofmap.index_map.size_local + D.dofmap.index_map.num_ghosts)
        out[cells] = self._truss_points("bag_stress").mean(axis=1)[:, None]
        return out

    def _current_point_coordinates(self):
        """x_n at the DG2 dofs of the submesh (the parent mesh's current coordinates)."""
        return np.column_stack([self._points(f"x{i + 1}") for i in range(2)])

    def state_arrays(self) -> dict:
        """Committed state for a checkpoint (after a commit): ``functions`` on the parent
        mesh (per cell) the plastic strain and the committed relative displacement G_n
        (m; copied into the parent's P2 layout, zero off the cells along the bag) and
        the predictor's rate dG / d_lambda (``optional_functions``: a checkpoint may
        lack it, read as zero: no predictor); ``facet_points`` the point values on the
        bag's facet submesh, the committed slip (m), the external pressure of the next
        friction limit (Pa), the tie's gap of the commit (m: the next re-tie's jump is
        taken from it) and the active set, with `facet_point_keys` to find them again on
        any partition (``optional``: those a checkpoint may lack, read as zero);
        ``scalars`` the `state` of the last commit (none before it)."""
        functions = {"bag_committed_slip": self.slip_n, "bag_external_pressure_n": self.p_ext_n,
                     "bag_committed_gap": self.gap_n, "bag_carried_slip": self.slip_carried,
                     "bag_stick_set": self.stick_set, "bag_slip_sign": self.slip_sign,
                     "bag_blend_set": self.blend_set, "bag_yield_set": self.yield_set}
        for buffer, values in ((self._G_parent, self.G_n.x.array),
                               (self._G_rate_parent, self._G_rate)):
            buffer.x.array[:] = 0.0
            buffer.x.array.reshape(-1, 2)[self._parent_nodes] = values.reshape(-1, 2)
        self._X0_shift.x.array[:] = self.X0.x.array - self._X_start
        return {"functions": {"eps_p": self.eps_p, "G": self._G_parent,
                              "G_rate": self._G_rate_parent, "X0_shift": self._X0_shift},
                "optional_functions": ("G_rate", "X0_shift"),
                "facet_points": {"keys": self.facet_point_keys(), "functions": functions,
                                 # none blended, a zero gap, no yield set: what the
                                 # code before the blended state, the re-tie and the
                                 # yield set had (a yielded facet off the set joins it
                                 # when its elastic stress next exceeds the limit)
                                 "optional": ("bag_blend_set", "bag_committed_gap",
                                              "bag_carried_slip", "bag_yield_set")},
                "scalars": dict(self._last or {})}

    def facet_point_keys(self) -> np.ndarray:
        """(local DG2 dofs of the facet submesh, 4): the initial coordinates (m) of each
        point and of the midpoint of its facet, rounded to 1e-9 m. A point is unique by
        both (the two facets at a vertex each have a point there) and they do not depend
        on the partition (the submesh keeps the initial geometry)."""
        D = self.slip_n.function_space
        x = D.tabulate_dof_coordinates()[:, :2]
        cells = D.dofmap.list
        mid = np.empty_like(x)
        mid[cells.ravel()] = np.repeat(x[cells[:, 2]], cells.shape[1], axis=0)
        return np.round(np.hstack([x, mid]), 9)

    def load_state(self, state: dict) -> None:
        """The committed state of a checkpoint: the parent and the submesh functions are
        loaded in place (`state_arrays`); the active set of the next increment is the
        committed one, and the external pressure is committed."""
        for buffer, values in ((self._G_parent, self.G_n.x.array),
                               (self._G_rate_parent, self._G_rate)):
            values.reshape(-1, 2)[:] = buffer.x.array.reshape(-1, 2)[self._parent_nodes]
        self.X0.x.array[:] = self._X_start + self._X0_shift.x.array
        self._commit_set()
        self._committed = True
        self._retie = True      # to the boundary of the checkpoint's mesh
        self._last = dict(state["scalars"])

    def _measure(self) -> dict:
        return dict(self.truss_state(), **self.interface_state())

    def state(self) -> dict:
        """Bag quantities after the last commit (SI): those of `BoundaryTruss` and of
        `interface_state`."""
        return self._last if self._last is not None else self._measure()
