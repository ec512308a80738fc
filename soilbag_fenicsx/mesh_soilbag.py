"""Soilbag cross-section (thesis section 4.2, Fig. 4.12): gmsh model and dolfinx mesh.

Two halves, in one module so that everything is importable from the package:

* gmsh side (pure ``gmsh``, no dolfinx): :func:`rounded_rectangle` and :func:`stadium`
  add the soil cross-section, its physical groups and its mesh-size fields to the
  *current* gmsh model; :func:`gmsh_session` opens/closes gmsh; :func:`write_msh` writes a
  ``.msh`` file. ``geometry/soilbag.py`` is the command-line gmsh script over these.
* dolfinx side: :func:`build_mesh` builds the gmsh model on one rank and distributes it
  with ``dolfinx.io.gmsh.model_to_mesh``; it returns a :class:`SoilbagMesh`.

Coordinates (metres): the section is centred on ``x1 = 0`` and sits on the bottom
platen ``x2 = 0``; the top platen is at ``x2 = H0``. The boundary is the bag. The rigid
frictionless platens are not meshed; they are described by :class:`Platens`.

Physical groups (see ``docs/geometry.md``)::

    1  soil                      surface
    10 bag                       whole boundary (gmsh/.msh only, see below)
    11 bag_bottom_flat           x2 = 0,       |x1| <= B0/2 - r
    12 bag_top_flat              x2 = H0,      |x1| <= B0/2 - r
    13 bag_side_right            x1 = +B0/2,   r <= x2 <= H0 - r
    14 bag_side_left             x1 = -B0/2
    15 bag_corner_bottom_right   quarter arc, centre (+(B0/2 - r), r)
    16 bag_corner_top_right      quarter arc, centre (+(B0/2 - r), H0 - r)
    17 bag_corner_top_left       quarter arc, centre (-(B0/2 - r), H0 - r)
    18 bag_corner_bottom_left    quarter arc, centre (-(B0/2 - r), r)
    21 bottom_centre             point (0, 0)
    22 top_centre                point (0, H0)

Pieces of zero length (the sides of a stadium ``r = H0/2``, the corners of a sharp
rectangle ``r = 0``, the flats of a circle) have no entity and no group. The group
"bag" (10) overlaps the pieces 11-18; a dolfinx ``MeshTags`` holds one value per facet,
so :func:`build_mesh` drops group 10 before ``model_to_mesh`` and represents "bag" as
the tuple of the piece tags (``ds(sm.tags["bag"])``, which is all of ``ds``).

Must be imported after ``soilbag_fenicsx`` (it is part of it), which loads MPI before
dolfinx. dolfinx is imported lazily, so the gmsh half works without it.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

# ---------------------------------------------------------------------------------------
# tags
# ---------------------------------------------------------------------------------------

SOIL = 1
BAG = 10
PIECES = {
    "bag_bottom_flat": 11,
    "bag_top_flat": 12,
    "bag_side_right": 13,
    "bag_side_left": 14,
    "bag_corner_bottom_right": 15,
    "bag_corner_top_right": 16,
    "bag_corner_top_left": 17,
    "bag_corner_bottom_left": 18,
}
POINTS = {"bottom_centre": 21, "top_centre": 22}

#: unions of pieces (tuples of facet tags, usable as ``ds(tags[name])``)
UNIONS = {
    "bag": tuple(PIECES.values()),
    "bag_flats": (11, 12),
    "bag_corners": (15, 16, 17, 18),
    "bag_right": (13, 15, 16),
    "bag_left": (14, 17, 18),
}

KINDS = ("rounded", "stadium")


# ---------------------------------------------------------------------------------------
# parameters (pure python, identical on every MPI rank)
# ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Platens:
    """Rigid frictionless platens (not meshed): lines ``x2 = bottom_x2`` and
    ``x2 = top_x2`` (initial position) for ``|x1 - centre_x1| <= half_width``.

    The soil lies between them (outward normal of the bottom platen's contact face
    ``+e2``, of the top platen's ``-e2``). The vertical compression ``u2`` moves the top
    platen to ``top_x2 - u2``. ``half_width`` exceeds any deformed bag half-width: a bag
    of perimeter ``L`` is at most ``L/4`` wide on each side, and the bag stretches by at
    most ``sigma_limit/E = 70/533 = 13 %`` (0.27 m for the thesis bag < 0.30 m)."""

    bottom_x2: float
    top_x2: float
    half_width: float
    centre_x1: float = 0.0
    friction: float = 0.0

    def top_at(self, u2: float) -> float:
        """Height of the top platen after a vertical compression ``u2`` (>= 0)."""
        return self.top_x2 - u2


@dataclass(frozen=True)
class SoilbagGeometry:
    """Geometry and mesh parameters of the section (SI units, m).

    ``B0`` total width, ``H0`` height, ``r`` corner radius, ``B0_star = B0 - 2 r`` the
    length of each flat part (for the stadium ``r = H0/2`` it is the thesis' ``B0*``),
    ``L0`` exact perimeter ``2(B0 - 2r) + 2(H0 - 2r) + 2 pi r``, ``A0`` exact area
    ``B0 H0 - (4 - pi) r^2``, ``h`` element size, ``h_boundary`` size at the curved
    boundary (None: uniform ``h``), ``quad`` quadrilateral cells, ``platens``.
    ``lengths`` exact length of each boundary piece present (name -> m)."""

    kind: str
    B0: float
    H0: float
    r: float
    h: float
    h_boundary: float | None
    quad: bool
    platens: Platens
    lengths: dict[str, float] = field(default_factory=dict)

    @property
    def B0_star(self) -> float:
        return self.B0 - 2.0 * self.r

    @property
    def L0(self) -> float:
        return 2.0 * (self.B0 - 2.0 * self.r) + 2.0 * (self.H0 - 2.0 * self.r) + 2.0 * math.pi * self.r

    @property
    def A0(self) -> float:
        return self.B0 * self.H0 - (4.0 - math.pi) * self.r ** 2

    @property
    def tags(self) -> dict[str, Any]:
        """Tags of the groups present: name -> int (physical group) or tuple (union)."""
        t: dict[str, Any] = {"soil": SOIL}
        t.update({n: PIECES[n] for n in PIECES if n in self.lengths})
        t.update(POINTS)
        for name, members in UNIONS.items():
            t[name] = tuple(m for m in members if m in t.values())
        return t


def _positive(name: str, value, *, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    ok = (v >= 0.0) if allow_zero else (v > 0.0)
    if not (ok and math.isfinite(v)):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return v


def rounded_rectangle_geometry(B0=0.40, H0=0.10, r=0.02, h=0.002, h_boundary=None,
                               quad=False, platen_factor=1.5, *, kind="rounded"):
    """Validate the parameters and return the :class:`SoilbagGeometry` (no gmsh).

    Raises ValueError naming the offending parameter: ``B0, H0, h, h_boundary > 0``,
    ``0 <= r <= min(B0, H0)/2``, ``h_boundary <= h``, ``platen_factor >= 1``."""
    B0 = _positive("B0", B0)
    H0 = _positive("H0", H0)
    r = _positive("r", r, allow_zero=True)
    h = _positive("h", h)
    if r > 0.5 * min(B0, H0) * (1.0 + 1e-12):
        raise ValueError(f"r must be <= min(B0, H0)/2 = {0.5 * min(B0, H0)!r}, got {r!r}")
    r = min(r, 0.5 * min(B0, H0))
    if h_boundary is not None:
        h_boundary = _positive("h_boundary", h_boundary)
        if h_boundary > h:
            raise ValueError(f"h_boundary must be <= h = {h!r}, got {h_boundary!r}")
    pf = _positive("platen_factor", platen_factor)
    if pf < 1.0:
        raise ValueError(f"platen_factor must be >= 1, got {platen_factor!r}")
    flat, side = B0 - 2.0 * r, H0 - 2.0 * r
    tol = 1e-12 * max(B0, H0)
    lengths = {}
    for name, length in (("bag_bottom_flat", flat), ("bag_top_flat", flat),
                         ("bag_side_right", side), ("bag_side_left", side)):
        if length > tol:
            lengths[name] = length
    if r > tol:
        for name in ("bag_corner_bottom_right", "bag_corner_top_right",
                     "bag_corner_top_left", "bag_corner_bottom_left"):
            lengths[name] = 0.5 * math.pi * r
    platens = Platens(bottom_x2=0.0, top_x2=H0, half_width=pf * 0.5 * B0)
    return SoilbagGeometry(kind=kind, B0=B0, H0=H0, r=r, h=h, h_boundary=h_boundary,
                           quad=bool(quad), platens=platens, lengths=lengths)


def stadium_geometry(B0_star=0.30, H0=0.10, h=0.002, h_boundary=None, quad=False,
                     platen_factor=1.5):
    """Stadium (flat part ``B0_star`` x ``H0`` with two semicircles of diameter ``H0``,
    the thesis' semicircle model): a rounded rectangle of total width ``B0_star + H0``
    and ``r = H0/2``. ``L0* = 2 B0* + pi H0``, ``A0* = B0* H0 + pi H0^2/4``."""
    B0_star = _positive("B0_star", B0_star, allow_zero=True)
    H0 = _positive("H0", H0)
    return rounded_rectangle_geometry(B0_star + H0, H0, 0.5 * H0, h, h_boundary, quad,
                                      platen_factor, kind="stadium")


def geometry(kind="rounded", **kwargs) -> SoilbagGeometry:
    """Dispatch on ``kind`` ('rounded' or 'stadium')."""
    if kind == "rounded":
        return rounded_rectangle_geometry(**kwargs)
    if kind == "stadium":
        return stadium_geometry(**kwargs)
    raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")


# ---------------------------------------------------------------------------------------
# gmsh side
# ---------------------------------------------------------------------------------------

@contextmanager
def gmsh_session(verbose: bool = False, name: str = "soilbag"):
    """Initialise gmsh (if it is not already), add a model ``name`` and make it current;
    on exit remove the model and finalise gmsh if this call initialised it (always, also
    on errors), so that repeated calls in one process work. Quiet unless ``verbose``."""
    import gmsh

    owner = not gmsh.isInitialized()
    if owner:
        gmsh.initialize(interruptible=False)
        previous = None
    else:  # somebody else's session: restore its model and terminal settings
        previous = (gmsh.model.getCurrent(), gmsh.option.getNumber("General.Terminal"),
                    gmsh.option.getNumber("General.Verbosity"))
    try:
        gmsh.option.setNumber("General.Terminal", 1 if verbose else 0)
        gmsh.option.setNumber("General.Verbosity", 5 if verbose else 0)
        gmsh.model.add(name)
        gmsh.model.setCurrent(name)
        yield gmsh
    finally:
        if owner:
            gmsh.finalize()
        else:
            try:
                gmsh.model.setCurrent(name)
                gmsh.model.remove()
            except Exception:  # noqa: BLE001  (model already gone)
                pass
            model, terminal, verbosity = previous
            try:
                gmsh.model.setCurrent(model)
            except Exception:  # noqa: BLE001  (it had no model)
                pass
            gmsh.option.setNumber("General.Terminal", terminal)
            gmsh.option.setNumber("General.Verbosity", verbosity)


def _build(geo: SoilbagGeometry, generate: bool, bag_group: bool) -> SoilbagGeometry:
    """Add the section of ``geo`` to the current gmsh model (built-in kernel)."""
    import gmsh

    B, H, r = geo.B0, geo.H0, geo.r
    a = 0.5 * B - r                     # |x1| of the arc centres / end of the flats
    scale = max(B, H)
    g = gmsh.model.geo
    points: dict[tuple[int, int], int] = {}

    def pt(x, y):
        key = (round(x / scale * 1e10), round(y / scale * 1e10))
        if key not in points:
            points[key] = g.addPoint(x, y, 0.0, geo.h)
        return points[key]

    curves: dict[str, list[int]] = {n: [] for n in PIECES}
    loop: list[int] = []

    def line(name, p, q):
        if name in geo.lengths:
            c = g.addLine(pt(*p), pt(*q))
            curves[name].append(c)
            loop.append(c)

    def arc(name, p, centre, q):
        if name in geo.lengths:
            c = g.addCircleArc(pt(*p), pt(*centre), pt(*q))
            curves[name].append(c)
            loop.append(c)

    # counter-clockwise, starting at the bottom-left end of the bottom flat; the flats
    # are split at x1 = 0 so that (0, 0) and (0, H0) are mesh vertices
    line("bag_bottom_flat", (-a, 0.0), (0.0, 0.0))
    line("bag_bottom_flat", (0.0, 0.0), (a, 0.0))
    arc("bag_corner_bottom_right", (a, 0.0), (a, r), (0.5 * B, r))
    line("bag_side_right", (0.5 * B, r), (0.5 * B, H - r))
    arc("bag_corner_top_right", (0.5 * B, H - r), (a, H - r), (a, H))
    line("bag_top_flat", (a, H), (0.0, H))
    line("bag_top_flat", (0.0, H), (-a, H))
    arc("bag_corner_top_left", (-a, H), (-a, H - r), (-0.5 * B, H - r))
    line("bag_side_left", (-0.5 * B, H - r), (-0.5 * B, r))
    arc("bag_corner_bottom_left", (-0.5 * B, r), (-a, r), (-a, 0.0))
    surf = g.addPlaneSurface([g.addCurveLoop(loop)])
    bottom, top = pt(0.0, 0.0), pt(0.0, H)
    g.synchronize()
    # arc centres are construction points, not part of the boundary
    m = gmsh.model
    m.addPhysicalGroup(2, [surf], SOIL, name="soil")
    if bag_group:
        m.addPhysicalGroup(1, loop, BAG, name="bag")
    for name, tag in PIECES.items():
        if curves[name]:
            m.addPhysicalGroup(1, curves[name], tag, name=name)
    m.addPhysicalGroup(0, [bottom], POINTS["bottom_centre"], name="bottom_centre")
    m.addPhysicalGroup(0, [top], POINTS["top_centre"], name="top_centre")

    # mesh size: uniform h, or h_boundary within 2 h_boundary of the arcs growing
    # linearly to h over a distance max(r, 4 h) (the thesis' finer elements "close to the
    # curved boundaries")
    opt = gmsh.option
    opt.setNumber("Mesh.MeshSizeFromPoints", 0)
    opt.setNumber("Mesh.MeshSizeFromCurvature", 0)
    opt.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    f = m.mesh.field
    arcs = [c for n in PIECES if n.startswith("bag_corner") for c in curves[n]]
    if geo.h_boundary is not None and geo.h_boundary < geo.h and arcs:
        hb = geo.h_boundary
        dist = f.add("Distance")
        f.setNumbers(dist, "CurvesList", arcs)
        f.setNumber(dist, "Sampling", max(20, int(math.ceil(0.5 * math.pi * r / hb)) * 4))
        thr = f.add("Threshold")
        f.setNumber(thr, "InField", dist)
        f.setNumber(thr, "SizeMin", hb)
        f.setNumber(thr, "SizeMax", geo.h)
        f.setNumber(thr, "DistMin", 2.0 * hb)
        f.setNumber(thr, "DistMax", 2.0 * hb + max(r, 4.0 * geo.h))
        f.setAsBackgroundMesh(thr)
    else:
        const = f.add("MathEval")
        f.setString(const, "F", repr(geo.h))
        f.setAsBackgroundMesh(const)

    if geo.quad:
        # Frontal-Delaunay for quads + simple full-quad recombination: all cells are
        # quadrilaterals (dolfinx needs a single cell type). Of the gmsh variants tried
        # this gives the best worst-cell quality at the thesis size (minSICN 0.71 at
        # h = 2 mm; blossom full-quad: 0.10), see docs/geometry.md
        opt.setNumber("Mesh.Algorithm", 8)
        opt.setNumber("Mesh.RecombinationAlgorithm", 2)
        opt.setNumber("Mesh.RecombineAll", 1)
        m.mesh.setRecombine(2, surf)
    else:
        opt.setNumber("Mesh.Algorithm", 6)       # Frontal-Delaunay
        opt.setNumber("Mesh.RecombineAll", 0)
    if generate:
        m.mesh.generate(2)
        if geo.quad:
            types = set(m.mesh.getElementTypes(2))
            if types != {3}:
                raise RuntimeError(f"gmsh did not produce an all-quadrilateral mesh "
                                   f"(element types {sorted(types)})")
    return geo


def rounded_rectangle(B0=0.40, H0=0.10, r=0.02, h=0.002, h_boundary=None, quad=False,
                      platen_factor=1.5, *, generate=True, bag_group=True) -> SoilbagGeometry:
    """Add the rounded-rectangle section ``B0 x H0`` with corner radius ``r`` (thesis:
    40 x 10 cm, r = 2 cm, h = 0.2 cm) to the current gmsh model and mesh it (unless
    ``generate=False``). gmsh must be initialised (see :func:`gmsh_session`). Returns the
    :class:`SoilbagGeometry` (tags, exact L0 and A0, platens)."""
    geo = rounded_rectangle_geometry(B0, H0, r, h, h_boundary, quad, platen_factor)
    return _build(geo, generate, bag_group)


def stadium(B0_star=0.30, H0=0.10, h=0.002, h_boundary=None, quad=False,
            platen_factor=1.5, *, generate=True, bag_group=True) -> SoilbagGeometry:
    """Add the stadium section (flat part ``B0_star``, semicircular ends of diameter
    ``H0``, total width ``B0_star + H0``) to the current gmsh model; as
    :func:`rounded_rectangle` with ``r = H0/2`` (no side pieces 13, 14)."""
    geo = stadium_geometry(B0_star, H0, h, h_boundary, quad, platen_factor)
    return _build(geo, generate, bag_group)


def build_gmsh(kind="rounded", *, generate=True, bag_group=True, **kwargs) -> SoilbagGeometry:
    """:func:`rounded_rectangle` or :func:`stadium` by ``kind``."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    builder = rounded_rectangle if kind == "rounded" else stadium
    return builder(generate=generate, bag_group=bag_group, **kwargs)


def gmsh_statistics() -> dict[str, int]:
    """Counts of the meshed current gmsh model: nodes, cells (triangles or quads),
    boundary segments (elements on the curves of the loop)."""
    import gmsh

    import numpy as np

    m = gmsh.model
    _, cell_tags, cell_nodes = m.mesh.getElements(2)
    cells = sum(len(t) for t in cell_tags)
    # nodes of the cells (the arc centres are construction points with a node each)
    nodes = np.unique(np.concatenate([np.asarray(n) for n in cell_nodes]))
    segs = sum(len(t) for t in m.mesh.getElements(1)[1])
    return {"nodes": int(len(nodes)), "cells": int(cells), "boundary_segments": int(segs)}


def write_msh(path, kind="rounded", *, verbose=False, bag_group=True, **kwargs):
    """Build, mesh and write the section to ``path`` (.msh, format 4.1; only the
    physical groups are saved). Returns ``(SoilbagGeometry, gmsh_statistics())``.

    With ``bag_group=True`` (default) the file has the overlapping group "bag" (10);
    pass ``False`` for files to be read by ``dolfinx.io.gmsh.read_from_msh``."""
    with gmsh_session(verbose) as gmsh:
        geo = build_gmsh(kind, bag_group=bag_group, **kwargs)
        stats = gmsh_statistics()
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.write(str(path))
    return geo, stats


# ---------------------------------------------------------------------------------------
# dolfinx side
# ---------------------------------------------------------------------------------------

@dataclass
class SoilbagMesh:
    """Distributed dolfinx mesh of the section.

    ``tags`` name -> facet/cell/vertex tag (int) for the physical groups, or a tuple of
    facet tags for the unions "bag" (all pieces = the whole boundary), "bag_flats",
    "bag_corners", "bag_right", "bag_left"; all can be passed to ``ds(...)``.
    ``vertex_tags`` marks the vertices (0, 0) and (0, H0) (21, 22), e.g. to remove the
    horizontal rigid-body mode that frictionless platens leave free."""

    mesh: Any
    cell_tags: Any
    facet_tags: Any
    vertex_tags: Any
    tags: dict[str, Any]
    geometry: SoilbagGeometry
    physical_groups: dict[str, Any] = field(default_factory=dict)

    # parameters --------------------------------------------------------------------
    kind = property(lambda self: self.geometry.kind)
    B0 = property(lambda self: self.geometry.B0)
    H0 = property(lambda self: self.geometry.H0)
    r = property(lambda self: self.geometry.r)
    L0 = property(lambda self: self.geometry.L0)
    A0 = property(lambda self: self.geometry.A0)
    platens = property(lambda self: self.geometry.platens)

    @property
    def comm(self):
        return self.mesh.comm

    def ds(self, name=None, **kwargs):
        """Boundary measure with the facet tags, restricted to ``name`` (a tag name,
        int or tuple of ints) if given."""
        import ufl

        m = ufl.Measure("ds", domain=self.mesh, subdomain_data=self.facet_tags, **kwargs)
        if name is None:
            return m
        return m(self.tags[name] if isinstance(name, str) else name)

    def dx(self, **kwargs):
        import ufl

        return ufl.Measure("dx", domain=self.mesh, subdomain_data=self.cell_tags, **kwargs)

    def _integral(self, measure) -> float:
        from dolfinx import fem

        one = fem.Constant(self.mesh, 1.0)
        local = fem.assemble_scalar(fem.form(one * measure))
        return float(self.comm.allreduce(local))

    def length(self, name="bag") -> float:
        """Length of the meshed boundary piece(s) ``name`` (sum of the facet lengths,
        over all ranks)."""
        return self._integral(self.ds(name))

    def area(self) -> float:
        """Area of the meshed section (over all ranks)."""
        return self._integral(self.dx())

    def statistics(self) -> dict[str, Any]:
        """Global counts (cells, vertices, boundary facets), measured perimeter and area
        and the exact values; identical on every rank."""
        topo = self.mesh.topology
        tdim = topo.dim
        n_cells = topo.index_map(tdim).size_global
        n_verts = topo.index_map(0).size_global
        ft = self.facet_tags
        owned_f = topo.index_map(tdim - 1).size_local
        n_bfacets = self.comm.allreduce(int((ft.indices < owned_f).sum()))
        return {
            "kind": self.kind, "ranks": self.comm.size, "cell_type": topo.cell_name(),
            "h": self.geometry.h, "h_boundary": self.geometry.h_boundary,
            "cells": int(n_cells), "vertices": int(n_verts),
            "boundary_facets": int(n_bfacets),
            "perimeter": self.length("bag"), "L0": self.L0,
            "area": self.area(), "A0": self.A0,
            "lengths": {n: self.length(n) for n in self.geometry.lengths},
        }


def build_mesh(kind="rounded", comm=None, rank=0, verbose=False, geometry_degree=1,
               **geometry_kwargs) -> SoilbagMesh:
    """Build the gmsh model on ``rank`` of ``comm`` (default ``MPI.COMM_WORLD``) and
    distribute it with ``dolfinx.io.gmsh.model_to_mesh(..., gdim=2)``.

    ``geometry_degree`` 1 (straight-sided cells) or 2 (quadratic cells, gmsh order 2:
    the boundary nodes lie on the arcs, and an updated-Lagrangian mesh can follow a P2
    displacement exactly).

    ``geometry_kwargs`` go to :func:`rounded_rectangle` (``B0, H0, r, h, h_boundary,
    quad, platen_factor``) or :func:`stadium` (``B0_star, H0, h, ...``). Parameters are
    validated on every rank first, so bad inputs raise ValueError everywhere; a gmsh
    failure on ``rank`` is raised on all ranks (RuntimeError on the others)."""
    from mpi4py import MPI
    import dolfinx.io.gmsh as dgmsh

    comm = MPI.COMM_WORLD if comm is None else comm
    if geometry_degree not in (1, 2):
        raise ValueError(f"geometry_degree must be 1 or 2, got {geometry_degree!r}")
    geo = geometry(kind, **geometry_kwargs)          # validation on every rank
    if comm.rank != rank:
        err = comm.bcast(None, root=rank)
        if err is not None:
            raise RuntimeError(f"gmsh failed on rank {rank}: {err}")
        data = dgmsh.model_to_mesh(None, comm, rank, gdim=2)
    else:
        import gmsh

        with gmsh_session(verbose):
            try:
                # no overlapping "bag" group: MeshTags hold one value per facet
                geo = build_gmsh(kind, bag_group=False, **geometry_kwargs)
                if geometry_degree == 2:
                    gmsh.model.mesh.setOrder(2)
                err = None
            except Exception as e:  # noqa: BLE001  (re-raised below on every rank)
                err = e
            comm.bcast(None if err is None else repr(err), root=rank)
            if err is not None:
                raise err
            data = dgmsh.model_to_mesh(gmsh.model, comm, rank, gdim=2)
    return SoilbagMesh(mesh=data.mesh, cell_tags=data.cell_tags, facet_tags=data.facet_tags,
                       vertex_tags=data.ridge_tags, tags=geo.tags, geometry=geo,
                       physical_groups=dict(data.physical_groups))


def _main(argv=None):
    """``python -m soilbag_fenicsx.mesh_soilbag [--kind ...] [--h ...] [--quad]``:
    build the dolfinx mesh (serial or under mpirun) and print its statistics as one
    JSON line ``RESULT {...}`` on rank 0."""
    import argparse
    import json

    from mpi4py import MPI

    p = argparse.ArgumentParser(description=_main.__doc__)
    p.add_argument("--kind", choices=KINDS, default="rounded")
    p.add_argument("--h", type=float, default=0.002)
    p.add_argument("--h-boundary", type=float, default=None)
    p.add_argument("--quad", action="store_true")
    a = p.parse_args(argv)
    sm = build_mesh(a.kind, h=a.h, h_boundary=a.h_boundary, quad=a.quad)
    s = sm.statistics()
    if MPI.COMM_WORLD.rank == 0:
        print("RESULT " + json.dumps(s), flush=True)


if __name__ == "__main__":
    _main()
