"""Run under mpirun (or call `run`): the random initial void ratio in the
soilbag and the shear-column quadrature states; prints JSON on rank 0."""

import sys
from pathlib import Path

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
import numpy as np
from mpi4py import MPI

from soilbag_fenicsx.fem.output import cell_averages
from soilbag_fenicsx.fem.random_field import RandomVoidRatio
from soilbag_fenicsx.material import HypoplasticLaw
from soilbag_fenicsx.material.random_void_ratio import BetaVoidRatio
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.shear_layer import ShearColumn, thesis_law
from soilbag_fenicsx.scenes.soilbag import Soilbag

sys.path.insert(0, str(Path(__file__).parents[1]))   # tests/ (mpi_run), also under mpirun
from mpi_run import print_result  # noqa: E402

FIELD = RandomVoidRatio(BetaVoidRatio.from_relative_std(0.6, 0.013), seed=7)


def run(comm=MPI.COMM_WORLD):
    """Initial cell means of e in the soilbag, by input cell index, and the column's
    quadrature-point void ratios sorted by x2 (gathered on every rank)."""
    sm = build_mesh("rounded", h=0.02, comm=comm)
    scene = Soilbag(sm, HypoplasticLaw(), e0=FIELD, p_init=1e4, confinement_release=None)
    P = scene.problem
    n_local = P.rule.cells.size
    original = np.asarray(sm.mesh.topology.original_cell_index)[:n_local]
    e_cells = cell_averages(P.rule, P.e_n)[:, 0]
    per_cell = P.e_n.reshape(n_local, P.rule.n_per_cell)
    spread = comm.allreduce(float(np.ptp(per_cell, axis=1).max()), op=MPI.MAX)
    idx = np.concatenate(comm.allgather(original))
    vals = np.concatenate(comm.allgather(e_cells))
    e_bag = np.full(sm.mesh.topology.index_map(2).size_global, np.nan)
    e_bag[idx] = vals
    col = ShearColumn(thesis_law(), FIELD, 1e5, h0=0.04, element_size=2e-3, comm=comm)
    x2, e_col = col.column.gather_points(col.column.e_n)
    return {"ranks": comm.size, "e_bag": e_bag.tolist(), "spread_bag": spread, "x2_col": x2.tolist(),
            "e_col": e_col.tolist()}


if __name__ == "__main__":
    out = run()
    if MPI.COMM_WORLD.rank == 0:
        print_result(out)
