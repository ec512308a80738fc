"""Run under mpirun: homogeneous block against the element test; prints JSON on rank 0."""

import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

from soilbag_fenicsx import element_test as et
from soilbag_fenicsx.material import HypoplasticLaw, IntegratorSettings
from soilbag_fenicsx.scenes.homogeneous_block import HomogeneousBlock

sys.path.insert(0, str(Path(__file__).parents[1]))   # tests/ (mpi_run), also under mpirun
from mpi_run import print_result  # noqa: E402


def compare(e0, p0, strain, steps, polar, nx=3, ny=3, reuse_schedule=True):
    """The block against the element test; ``reuse_schedule`` False: every Newton iterate
    adapts its sub-steps as the element test does (the same algebra to round-off)."""
    law = HypoplasticLaw(settings=IntegratorSettings(polar=polar))
    block = HomogeneousBlock(law, e0, p0, nx=nx, ny=ny)
    block.problem.material_points.reuse_schedule = reuse_schedule
    hist, log = block.run(strain, steps)
    h = hist.arrays()
    rec = et.run("biaxial", e0, p0, strain, steps=steps, polar=polar)
    scale = np.abs(rec.S[1:, :3]).max(axis=1)
    return dict(
        stress_rel=float((np.abs(h["S"][:, :5] - rec.S[1:, :5]).max(axis=1) / scale).max()),
        e_rel=float(np.abs(h["e"] / rec.e[1:] - 1).max()),
        spread_rel=float((h["spread"][:, :5].max(axis=1) / scale).max()),
        iterations=[int(i) for i in h["iterations"]],
        F_v=float(h["F_v"][-1]),
        ranks=MPI.COMM_WORLD.size,
        log=[dict(it=r["iterations"], first=r["residual_first"], last=r["residual_last"])
             for r in log.rows],
    )


if __name__ == "__main__":
    out = compare(float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]),
                  sys.argv[5] == "polar")
    if MPI.COMM_WORLD.rank == 0:
        print_result(out)
