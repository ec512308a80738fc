"""Results on disk: a crash-safe history table and ParaView field files.

* `HistoryWriter`: CSV of global quantities, one row per converged increment, written by
  rank 0 and flushed at once, so a killed run keeps every completed increment.
* `FieldWriter`: a VTK series (``.pvd`` of ``.pvtu`` frames, read by ParaView and by
  pyvista) and optionally VTX (ADIOS2, ParaView only) of the total displacement u, the
  Cosserat rotation omega and cell averages of the quadrature fields: every component of
  every state variable the law declares (`material_points.MaterialPoints`; for the laws
  here the void ratio e and the seven stress components), the mean pressure p of the
  stress, and of the last increment the volumetric
  strain d_kk, the deviatoric norm ||d^d||, the curvature norm |k| and the curvature
  components k31, k32, each divided by
  the increment's load-parameter step (rates per unit load, i.e. per metre of platen
  travel when lambda is the displacement).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from dolfinx import fem, io

from ..material.state import STRESS

RATE_NAMES = ("dvol_rate", "ddev_rate", "curv_rate", "k31_rate", "k32_rate")


def cell_field_names(law) -> tuple[str, ...]:
    """The cell fields of `FieldWriter` for ``law``, in this order: the components of its
    state variables, p (if it has a stress) and the rates."""
    names = tuple(c for v in law.state_variables for c in v.components)
    return names + (("p",) if STRESS in law.state_variables else ()) + RATE_NAMES


class HistoryWriter:
    """Append-only CSV written on rank 0; ``columns`` fixes the header. The file starts
    with the header and the given ``rows`` (dicts; e.g. the history of a restarted run,
    which drops any row written after its checkpoint)."""

    def __init__(self, path, columns, comm, rows=()):
        self.path = Path(path)
        self.columns = list(columns)
        self.comm = comm
        rows = [self._values(r) for r in rows]
        if comm.rank == 0:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self.path.open("w", newline="") as f:
                w = csv.writer(f)
                w.writerow(self.columns)
                w.writerows(rows)

    def _values(self, row: dict) -> list:
        missing = set(self.columns) - set(row)
        if missing:
            raise KeyError(f"history row lacks {sorted(missing)}")
        return [row[c] for c in self.columns]

    def write(self, row: dict) -> None:
        values = self._values(row)
        if self.comm.rank == 0:
            with self.path.open("a", newline="") as f:
                csv.writer(f).writerow(values)


def cell_averages(rule, values) -> np.ndarray:
    """Quadrature-weighted cell means of (n_points, k) owned-point values."""
    v = np.asarray(values).reshape(rule.cells.size, rule.n_per_cell, -1)
    w = rule.weights / rule.weights.sum()
    return np.einsum("cqk,q->ck", v, w)


def strain_rate_measures(increment, d_lambda: float):
    """(d_kk, ||d^d||, |k|) at the points of a generalized strain increment
    [dE, dW] (n, >= 6) divided by its load step d_lambda: the volumetric strain rate, the
    norm of the deviatoric strain rate (plane strain, d33 = 0, with the non-symmetric
    shear components d12, d21 of the Cosserat strain) and the curvature rate norm (1/m)."""
    d = np.asarray(increment)[:, :6] / d_lambda
    vol = d[:, 0] + d[:, 1]
    dev11, dev22, dev33 = d[:, 0] - vol / 3, d[:, 1] - vol / 3, -vol / 3
    dev = np.sqrt(dev11**2 + dev22**2 + dev33**2 + d[:, 2] ** 2 + d[:, 3] ** 2)
    return vol, dev, np.hypot(d[:, 4], d[:, 5])


def rate_fields(increment, d_lambda: float) -> tuple:
    """The point values of the rate fields `RATE_NAMES` of a generalized strain increment
    [dE, dW] (n, >= 6) and its load step d_lambda: those of `strain_rate_measures` and
    the two curvature rates k31, k32 (1/m^2 when lambda is in m; thesis Figs. 4.17, 4.31)."""
    d = np.asarray(increment)[:, :6] / d_lambda
    return (*strain_rate_measures(increment, d_lambda), d[:, 4], d[:, 5])


class FieldWriter:
    """Field output of a `CosseratProblem` at chosen increments (call `write`).

    pvd_path  the series index ``NAME.pvd`` (VTK, read by ParaView and by pyvista, see
              `soilbag_fenicsx.results`); one frame per call in the folder ``NAME/``
              (``frame_<increment>``: a .pvd of that frame alone, its .pvtu and one .vtu
              per rank). Each frame holds the current (deformed) geometry with the point
              fields u (m) and omega (rad) on the Lagrange element of u (degree 2:
              6-node curved triangles; omega of lower degree interpolated exactly) and
              the cell means of the components of the law's state variables
              (`cell_field_names`; here e and the stress components s11..m31, m32 in
              Pa, Pa m), p = -(s11 + s22 + s33)/3 (Pa) and the rates of the last increment
              dvol_rate, ddev_rate, curv_rate, k31_rate, k32_rate (per unit load: 1/m,
              1/m, 1/m^2 when
              lambda is in m; NaN in a frame without an increment).
              The DataSet entries carry ``timestep`` = lambda, ``increment`` and
              ``label`` (why the frame was written).
    vtx_path  also VTX (ADIOS2, ``.bp``, ParaView only): the point fields in
              ``vtx_path``, the cell fields in ``<vtx_path stem>_cells.bp``; None: none.
    keep_until
              continue an existing series: its frames of increments <= keep_until stay
              (a restart from the checkpoint of that increment; later frames, written
              after the checkpoint, are dropped and written again). None: a new series.
    """

    def __init__(self, problem, pvd_path, vtx_path=None, keep_until=None):
        self.problem = problem
        msh = problem.mesh
        self.comm = msh.comm
        self.cell_fields = {name: self._dg0(name) for name in cell_field_names(problem.law)}
        degree = problem.Vu.ufl_element().embedded_superdegree
        self.u_out = fem.Function(fem.functionspace(msh, ("Lagrange", degree, (2,))),
                                  name="u")
        self.point_fields = [self.u_out]
        if problem.micropolar:
            self.omega_out = fem.Function(fem.functionspace(msh, ("Lagrange", degree)),
                                          name="omega")
            self.point_fields.append(self.omega_out)
        self.pvd_path = Path(pvd_path)
        self.frame_dir = self.pvd_path.with_suffix("")
        self.frames = []
        if keep_until is not None and self.pvd_path.is_file():
            self.frames = [f for f in read_pvd(self.pvd_path) if f["increment"] <= keep_until]
        if self.comm.rank == 0:
            self.frame_dir.mkdir(parents=True, exist_ok=True)
        self.comm.barrier()
        self._vtx = []
        if vtx_path is not None:
            self._vtx = [io.VTXWriter(self.comm, str(vtx_path), self.point_fields),
                         io.VTXWriter(self.comm, str(Path(vtx_path).with_suffix(""))
                                      + "_cells.bp", list(self.cell_fields.values()))]

    def _dg0(self, name):
        return fem.Function(fem.functionspace(self.problem.mesh, ("DG", 0)), name=name)

    def _update(self, d_lambda):
        P = self.problem
        self.u_out.interpolate(P.u)
        if P.micropolar:
            self.omega_out.interpolate(P.omega)
        avg = {}
        for var in P.law.state_variables:
            means = cell_averages(P.rule, P.material_points.committed[var.name])
            avg.update({c: means[:, k] for k, c in enumerate(var.components)})
        if STRESS in P.law.state_variables:
            s11, s22, s33 = (avg[c] for c in STRESS.components[:3])
            avg["p"] = -(s11 + s22 + s33) / 3.0
        if d_lambda is None or P.last_increment is None:
            avg.update(dict.fromkeys(RATE_NAMES, np.nan))
        else:
            rates = rate_fields(P.last_increment, d_lambda)
            avg.update({n: cell_averages(P.rule, v)[:, 0] for n, v in zip(RATE_NAMES, rates)})
        dofs = next(iter(self.cell_fields.values())).function_space.dofmap.list[P.rule.cells, 0]
        for name, f in self.cell_fields.items():
            f.x.array[dofs] = avg[name]
            f.x.scatter_forward()

    def write(self, t: float, increment: int, d_lambda=None, label: str = "") -> None:
        """Write the committed state at load ``t`` as frame ``increment`` (collective);
        the rates use the last increment and its load step ``d_lambda`` (None: no rates,
        e.g. the initial state)."""
        self._update(d_lambda)
        stem = self.frame_dir / f"frame_{increment:05d}"
        with io.VTKFile(self.comm, str(stem.with_suffix(".pvd")), "w") as f:
            f.write_function(self.point_fields + list(self.cell_fields.values()), t)
        for w in self._vtx:
            w.write(t)
        if self.comm.rank == 0:
            data = read_pvd(stem.with_suffix(".pvd"))[0]["file"]
            self.frames = [f for f in self.frames if f["increment"] < increment]
            self.frames.append(dict(timestep=t, increment=increment, label=label,
                                    file=f"{self.frame_dir.name}/{data}"))
            write_pvd(self.pvd_path, self.frames)
        self.comm.barrier()

    def close(self) -> None:
        for w in self._vtx:
            w.close()


def write_pvd(path, frames) -> None:
    """The PVD collection ``path`` of ``frames`` (dicts of `FieldWriter.frames`), written
    to a temporary file and renamed over the old one."""
    import xml.etree.ElementTree as ET

    root = ET.Element("VTKFile", type="Collection", version="0.1")
    coll = ET.SubElement(root, "Collection")
    for f in frames:
        ET.SubElement(coll, "DataSet", timestep=repr(float(f["timestep"])), part="0",
                      increment=str(f["increment"]), label=f["label"], file=f["file"])
    tmp = Path(path).with_name(Path(path).name + ".tmp")
    ET.ElementTree(root).write(tmp, xml_declaration=True, encoding="utf-8")
    tmp.replace(path)


def read_pvd(path) -> list[dict]:
    """DataSet entries of a PVD collection: timestep (float), increment (int, -1 if
    absent), label ("" if absent) and file (relative to the .pvd)."""
    import xml.etree.ElementTree as ET

    return [dict(timestep=float(d.get("timestep", "nan")),
                 increment=int(d.get("increment", -1)), label=d.get("label", ""),
                 file=d.get("file"))
            for d in ET.parse(path).getroot().iter("DataSet")]


def band_cells(problem, d_lambda: float, quantity: str = "ddev_rate"):
    """Per-cell inputs of `soilbag_fenicsx.shear_bands.measure` for the owned cells of
    ``problem`` (a `CosseratProblem`) in the current configuration (the mesh moves with
    the body): centroids (n, 2) and areas (n,) in m and m^2 (exact for curved cells),
    the localization field (n,) and the distance (m) of each centroid to the nearest
    boundary facet midpoint (of all ranks; collective).

    quantity  "ddev_rate": the norm of the deviatoric strain rate of the last increment
              per unit load (1/m when the load is a displacement; ``d_lambda`` is that
              increment's load step); "e": the void ratio. Cell means are quadrature-
              weighted (area means on affine cells).
    """
    import ufl
    from dolfinx import mesh as dmesh
    from scipy.spatial import cKDTree

    P = problem
    msh = P.mesh
    rule = P.rule
    if quantity == "ddev_rate":
        if P.last_increment is None:
            raise ValueError("no committed increment: the strain rate is not defined")
        values = cell_averages(rule, strain_rate_measures(P.last_increment, d_lambda)[1])
    elif quantity == "e":
        values = cell_averages(rule, P.e_n)
    else:
        raise ValueError(f"quantity must be 'ddev_rate' or 'e', got {quantity!r}")
    V0 = fem.functionspace(msh, ("DG", 0))
    v = ufl.TestFunction(V0)
    x = ufl.SpatialCoordinate(msh)
    dofs = V0.dofmap.list[rule.cells, 0]
    moments = [fem.assemble_vector(fem.form(c * v * ufl.dx)).array[dofs]
               for c in (1.0, x[0], x[1])]
    areas = moments[0]
    centroids = np.column_stack([moments[1] / areas, moments[2] / areas])
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim - 1, tdim)
    facets = dmesh.exterior_facet_indices(msh.topology)
    mids = dmesh.compute_midpoints(msh, tdim - 1, facets)[:, :2]
    mids = np.concatenate(msh.comm.allgather(mids))
    distance = cKDTree(mids).query(centroids)[0]
    return centroids, areas, values[:, 0], distance
