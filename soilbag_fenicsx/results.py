"""Reading the field output of a run (`soilbag_fenicsx.fem.output.FieldWriter`) with
pyvista: one `pyvista.UnstructuredGrid` per frame in the deformed configuration (m), with
the point data u (m) and omega (rad) and the cell data e, s11 ... m32 (Pa, Pa m), p (Pa)
and the rates dvol_rate, ddev_rate (1/m), curv_rate, k31_rate, k32_rate (1/m^2) per metre
of platen travel.

    series = FieldSeries("results/run")
    grid = series.mesh(series.at(0.019))       # the frame nearest u2 = 1.9 cm
    grid = series.mesh(series.labelled("sigma_limit"))
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .fem.output import read_pvd

PVD = "fields.pvd"
EDGE = 1e-6


@dataclass(frozen=True)
class Frame:
    """One frame of the series: u2 (m), the increment it was written at, why (labels
    such as "initial", "u2 = 0.5 cm", "sigma_limit", "final") and its .pvtu file."""

    u2: float
    increment: int
    labels: tuple[str, ...]
    path: Path


class FieldSeries:
    """The frames of ``directory``/fields.pvd (or of the .pvd file given), in order."""

    def __init__(self, directory):
        path = Path(directory)
        self.path = path / PVD if path.is_dir() else path
        if not self.path.is_file():
            raise FileNotFoundError(f"no field output {self.path} (output.fields_every = 0?)")
        self.frames = [Frame(d["timestep"], d["increment"],
                             tuple(s for s in d["label"].split(", ") if s),
                             self.path.parent / d["file"])
                       for d in read_pvd(self.path)]

    def __len__(self):
        return len(self.frames)

    @property
    def u2(self) -> np.ndarray:
        """u2 (m) of the frames."""
        return np.array([f.u2 for f in self.frames])

    def at(self, u2: float) -> int:
        """Index of the frame nearest the platen displacement ``u2`` (m)."""
        return int(np.argmin(np.abs(self.u2 - u2)))

    def labelled(self, label: str) -> int | None:
        """Index of the first frame with ``label`` (None if there is none)."""
        return next((i for i, f in enumerate(self.frames) if label in f.labels), None)

    def mesh(self, index: int):
        """Frame ``index`` as a `pyvista.UnstructuredGrid` (the pieces of all ranks)."""
        import pyvista

        return pyvista.read(self.frames[index].path)


def section(grid, x1: float, fields, n: int = 101) -> dict:
    """Profile of ``fields`` (names of point or cell data) of the frame ``grid`` along the
    material line X1 = ``x1`` (m) of the undeformed section (the vertical line there, moved
    with the body): {"X2": reference heights (m), "x2": current heights (m), field: values
    (first component)} at ``n`` points from the bottom to the top of the undeformed
    section (each end moved inside by EDGE of the height: the cell search can miss a point
    on the boundary), where the line lies inside it."""
    reference = grid.copy()
    reference.points = grid.points - grid.point_data["u"]
    y0, y1 = reference.bounds[2], reference.bounds[3]
    y0, y1 = y0 + EDGE * (y1 - y0), y1 - EDGE * (y1 - y0)
    line = reference.sample_over_line((x1, y0, 0.0), (x1, y1, 0.0), resolution=n - 1)
    inside = np.asarray(line["vtkValidPointMask"]) == 1
    X2 = np.asarray(line.points[inside, 1])
    out = {"X2": X2, "x2": X2 + np.asarray(line["u"])[inside, 1]}
    for name in fields:
        values = np.asarray(line[name])
        out[name] = (values if values.ndim == 1 else values[:, 0])[inside]
    return out


def history(series: FieldSeries, X, fields) -> dict:
    """State at a material point over the frames: the cell means ``fields`` (cell data
    names) of the cell that holds the reference point ``X`` = (x1, x2) (m) of the
    undeformed section, {"u2": (m), field: values}. ValueError if no cell holds X."""
    return histories(series, {"X": X}, fields)["X"]


def histories(series: FieldSeries, points: dict, fields) -> dict:
    """`history` at each of ``points`` (name -> reference point (x1, x2), m), reading
    every frame once: {name: {"u2": (m), field: values}}."""
    first = series.mesh(0)
    reference = first.copy()
    reference.points = first.points - first.point_data["u"]
    cells = {}
    for name, X in points.items():
        cells[name] = int(reference.find_containing_cell((X[0], X[1], 0.0)))
        if cells[name] < 0:
            raise ValueError(f"no cell holds the point x1 = {X[0]} m, x2 = {X[1]} m")
    out = {name: {field: [] for field in fields} for name in points}
    for i in range(len(series)):
        grid = first if i == 0 else series.mesh(i)
        for name, cell in cells.items():
            for field in fields:
                out[name][field].append(grid.cell_data[field][cell])
    return {name: {"u2": series.u2, **{k: np.asarray(v) for k, v in values.items()}}
            for name, values in out.items()}
