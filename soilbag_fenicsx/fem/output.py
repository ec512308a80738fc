"""Results on disk: a crash-safe history table and ParaView field files.

* `HistoryWriter`: CSV of global quantities, one row per converged increment, written by
  rank 0 and flushed at once, so a killed run keeps every completed increment.
* `FieldWriter`: VTX (ADIOS2, ``.bp`` folder, opens in ParaView) of the total displacement
  u, the Cosserat rotation omega and cell averages of the quadrature fields: void ratio e,
  the seven stress components, and of the last increment the volumetric strain
  d_kk, the deviatoric norm ||d^d|| and the curvature norm |k|, each divided by the
  increment's load-parameter step (rates per unit load, i.e. per metre of platen travel
  when lambda is the displacement).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from dolfinx import fem, io

STRESS_NAMES = ("s11", "s22", "s33", "s12", "s21", "m31", "m32")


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


class FieldWriter:
    """VTX output of a `CosseratProblem` at chosen increments (call `write(t)`)."""

    def __init__(self, problem, path):
        self.problem = problem
        msh = problem.mesh
        self.cell_fields = {name: self._dg0(name, ()) for name in
                            ("e", *STRESS_NAMES, "dvol_rate", "ddev_rate", "curv_rate")}
        V = fem.functionspace(msh, ("Lagrange", 1, (2,)))
        self.u1 = fem.Function(V, name="u")
        self.omega1 = None
        if problem.micropolar:
            self.omega1 = fem.Function(fem.functionspace(msh, ("Lagrange", 1)), name="omega")
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._point = io.VTXWriter(msh.comm, str(path), [self.u1] + (
            [self.omega1] if self.omega1 is not None else []))
        self._cells = io.VTXWriter(msh.comm, str(Path(path).with_suffix("")) + "_cells.bp",
                                   list(self.cell_fields.values()))

    def _dg0(self, name, shape):
        V = fem.functionspace(self.problem.mesh, ("DG", 0, shape))
        return fem.Function(V, name=name)

    def write(self, t: float, d_lambda: float = 1.0) -> None:
        """Write the committed state at load ``t`` (the mesh moves with the body: VTX
        writes the current geometry); rates use the last increment and its d_lambda."""
        P = self.problem
        increment = P.last_increment
        self.u1.interpolate(P.u)
        if self.omega1 is not None:
            self.omega1.interpolate(P.omega)
        avg = {"e": cell_averages(P.rule, P.e_n)[:, 0]}
        S = cell_averages(P.rule, P.S_n)
        for k, name in enumerate(STRESS_NAMES):
            avg[name] = S[:, k]
        if increment is not None:
            rates = strain_rate_measures(increment, d_lambda)
            for name, val in zip(("dvol_rate", "ddev_rate", "curv_rate"), rates):
                avg[name] = cell_averages(P.rule, val)[:, 0]
        for name, f in self.cell_fields.items():
            if name in avg:
                dofs = f.function_space.dofmap.list[P.rule.cells, 0]
                f.x.array[dofs] = avg[name]
                f.x.scatter_forward()
        self._point.write(t)
        self._cells.write(t)

    def close(self) -> None:
        self._point.close()
        self._cells.close()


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
