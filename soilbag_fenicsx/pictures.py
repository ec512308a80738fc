"""Pictures of the field frames (`soilbag_fenicsx.results`) drawn with pyvista offscreen:
contour plots on the deformed section, one panel per state (cf. thesis Figs. 4.20-4.23,
4.35-4.36, 4.40-4.43). Curved (6-node) cells are subdivided into flat pieces before
drawing, so the picture follows the curved edges.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: field -> (colour-bar label, factor from the stored SI value to the drawn one)
FIELDS = {
    "e": ("e", 1.0),
    "dvol_rate": ("strain rate trace (1/m)", 1.0),
    "ddev_rate": ("deviatoric strain rate norm (1/m)", 1.0),
    "omega": ("omega (rad)", 1.0),
    "s11": ("sigma11 (kPa)", 1e-3),
    "s22": ("sigma22 (kPa)", 1e-3),
    "s12": ("sigma12 (kPa)", 1e-3),
    "p": ("p (kPa)", 1e-3),
}
BACKGROUND = "white"
#: the curved edges are drawn as 2^k straight pieces, k at most MAX_SUBDIVISION and no
#: larger than needed for pieces of PIECE_PIXELS: in a 1100 x 330 pixel panel the 2 cm
#: mesh gets k = 3, the 0.5 cm mesh k = 1 and the thesis's 0.2 cm mesh (about 2.4 pixels
#: a cell) straight cells, whose contour plots drew 4.9x faster than with k = 3
MAX_SUBDIVISION = 3
PIECE_PIXELS = 4.0
TITLE_HEIGHT = 36  # pixels of the title line above the panels


def subdivision(grid, pixels_per_m):
    """The subdivision level k of the curved cells of ``grid`` drawn at ``pixels_per_m``:
    the smallest k for which an edge of the mean cell size sqrt(area / cells) falls into
    pieces of at most PIECE_PIXELS, capped at MAX_SUBDIVISION."""
    x0, x1, y0, y1 = grid.bounds[:4]
    cell = math.sqrt((x1 - x0) * (y1 - y0) / max(grid.n_cells, 1)) * pixels_per_m
    return min(MAX_SUBDIVISION, max(0, math.ceil(math.log2(max(cell / PIECE_PIXELS, 1.0)))))


def surface(grid, field, level=MAX_SUBDIVISION):
    """The flat-piece surface (subdivision ``level``) of ``grid`` (a frame) in cm carrying
    ``field`` in the units of FIELDS (cell or point data, as stored)."""
    surf = grid.extract_surface(nonlinear_subdivision=level, algorithm="dataset_surface")
    surf.points *= 100.0
    data = surf.point_data if field in grid.point_data else surf.cell_data
    values = np.asarray(data[field])
    data[field] = (values if values.ndim == 1 else values[:, 0]) * FIELDS[field][1]
    return surf


def draw(plotter, grid, field, text, clim=None, size=None):
    """Draw ``field`` of the frame ``grid`` into the active subplot of ``plotter``: the
    section seen along -x3, filling the subplot (``size`` (width, height) in pixels;
    None: the window divided evenly) left of a vertical colour bar, ``text`` in the upper
    left corner; ``clim`` the colour range in drawn units (None: the field's)."""
    label = FIELDS[field][0]
    x0, x1, y0, y1 = (v * 100 for v in grid.bounds[:4])
    width, height = size or (plotter.window_size[0] / plotter.shape[1],
                             plotter.window_size[1] / plotter.shape[0])
    room = 0.74   # of the subplot's width, left of the colour bar
    scale = 0.55 * max(y1 - y0, (x1 - x0) / room * height / width)   # half height, cm
    level = subdivision(grid, 100.0 * height / (2.0 * scale))
    # pyvista shares a colour bar between meshes of the same title: one title per panel
    plotter.add_mesh(surface(grid, field, level), scalars=field, cmap="viridis", clim=clim,
                     nan_color="lightgrey",
                     scalar_bar_args=dict(title=label + " " * len(plotter.scalar_bars),
                                          vertical=True, position_x=0.8, position_y=0.1,
                                          width=0.04, height=0.8, color="black",
                                          title_font_size=12, label_font_size=11,
                                          fmt="%.3g"))
    plotter.add_text(text, position="upper_left", font_size=9, color="black")
    cx, cy = x0 + (x1 - x0) / (2 * room), (y0 + y1) / 2
    cam = plotter.camera
    cam.focal_point, cam.position, cam.up = (cx, cy, 0.0), (cx, cy, 1.0), (0.0, 1.0, 0.0)
    cam.parallel_projection = True
    cam.parallel_scale = scale


def contour_figure(path, frames, field, title, width=1100, panel_height=330, columns=1,
                   clim=None):
    """PNG ``path`` of ``field`` on the deformed section, one panel per ``frames`` entry
    (pairs (frame grid, panel text); a grid None leaves the panel empty but for its
    text), row by row in ``columns`` columns of ``width`` pixels each, below a header
    of TITLE_HEIGHT pixels with ``title``; ``clim`` the colour range of all panels (None:
    each its own)."""
    import pyvista

    rows = -(-len(frames) // columns)
    plotter = pyvista.Plotter(off_screen=True, shape=(rows + 1, columns),
                              row_weights=[TITLE_HEIGHT / panel_height] + [1] * rows,
                              groups=[(0, np.s_[:])], border=False,
                              window_size=(width * columns, panel_height * rows + TITLE_HEIGHT))
    plotter.set_background(BACKGROUND)
    plotter.subplot(0, 0)
    plotter.add_text(title, position="upper_edge", font_size=11, color="black")
    for i, (grid, text) in enumerate(frames):
        plotter.subplot(i // columns + 1, i % columns)
        if grid is None:
            plotter.add_text(text, position="upper_left", font_size=9, color="black")
        else:
            draw(plotter, grid, field, text, clim, size=(width, panel_height))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    plotter.screenshot(str(path))
    plotter.close()
    return Path(path)


def problem_grid(problem, cell_values):
    """The current section of the soil of a live `fem.problem.CosseratProblem` as a grid
    of its (curved) cells in m, with the cell means of ``cell_values`` (name -> values at
    the problem's quadrature points, SI) as cell data; the pieces of all ranks on rank 0,
    None on the others (collective)."""
    import pyvista
    from dolfinx import plot

    from .fem.output import cell_averages

    msh = problem.mesh
    topology, types, x = plot.vtk_mesh(msh, msh.topology.dim, problem.rule.cells)
    means = {k: cell_averages(problem.rule, v)[:, 0] for k, v in cell_values.items()}
    parts = msh.comm.gather((topology, types, x, means), root=0)
    if msh.comm.rank != 0:
        return None
    offsets = np.cumsum([0] + [p[2].shape[0] for p in parts[:-1]])
    cells = []
    for (top, _, _, _), off in zip(parts, offsets):
        top = top.reshape(-1, top[0] + 1).copy()
        top[:, 1:] += off
        cells.append(top.ravel())
    grid = pyvista.UnstructuredGrid(np.concatenate(cells), np.concatenate([p[1] for p in parts]),
                                    np.concatenate([p[2] for p in parts]))
    for name in cell_values:
        grid.cell_data[name] = np.concatenate([p[3][name] for p in parts])
    return grid
