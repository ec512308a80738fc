"""A random initial void ratio, one independent β-distributed value per mesh cell.

Thesis section 4.2.4 (Fig. 4.39): every element gets its own initial void ratio drawn from
the β-distribution of Eq. 4.42-4.47 (`soilbag_fenicsx.material.random_void_ratio`); all
quadrature points of a cell share it (correlation length: one cell, so the field depends
on the mesh, as in the thesis).

Reproducible and independent of the MPI partition: the whole global array of n_cells
values is drawn from the seeded generator on every rank and cell c takes entry
``original_cell_index[c]``, its index in the input mesh (the gmsh model, or the cell order
of ``create_interval``/``create_rectangle``), which does not depend on the number of ranks.
The draw costs n_cells doubles per rank (0.1 s and 8 MB for 10^6 cells).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..material.random_void_ratio import BetaVoidRatio


@dataclass(frozen=True)
class RandomVoidRatio:
    """Initial void ratio field: ``distribution`` (`BetaVoidRatio`) per cell, ``seed``.

    Pass it as ``e0`` to `Soilbag`, `ShearColumn`, `CosseratProblem` or `CosseratColumn`:
    the problems call `quadrature_values(rule)` for the initial state."""

    distribution: BetaVoidRatio
    seed: int = 0

    def global_values(self, n_cells: int) -> np.ndarray:
        """The values of all cells in input order (n_cells,)."""
        return self.distribution.sample(n_cells, self.seed)

    def cell_values(self, msh) -> np.ndarray:
        """Values of the locally owned cells of ``msh`` (size_local,), by input index."""
        tdim = msh.topology.dim
        im = msh.topology.index_map(tdim)
        original = np.asarray(msh.topology.original_cell_index)[: im.size_local]
        n_global = im.size_global
        if original.size and (original.min() < 0 or original.max() >= n_global):
            raise ValueError(f"original cell indices outside [0, {n_global}): the mesh "
                             f"has no usable input numbering")
        return self.global_values(n_global)[original]

    def quadrature_values(self, rule) -> np.ndarray:
        """Values at the owned quadrature points of a `QuadratureRule` (cell by cell)."""
        return np.repeat(self.cell_values(rule.mesh)[rule.cells], rule.n_per_cell)
