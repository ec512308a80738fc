"""Run under mpirun: realizations of the random-void-ratio soilbag as an ensemble on
sub-communicators; prints the values on rank 0.

``python ensemble_realizations.py GROUP_SIZE``: the seeds of `SEEDS` on groups of
GROUP_SIZE ranks (`soilbag_fenicsx.ensemble.run_ensemble`)."""

import sys
from pathlib import Path

from mpi4py import MPI

from soilbag_fenicsx.ensemble import run_ensemble
from soilbag_fenicsx.scene_file import resolve_scene
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag

sys.path.insert(0, str(Path(__file__).parents[1]))   # tests/ (mpi_run), also under mpirun
from mpi_run import print_result  # noqa: E402

SEEDS = (1, 2, 3)


def realization(seed, comm):
    """A coarse random soilbag (h = 4 cm, d = 0.0078) compressed to 1 mm: its F_v, p_v
    and u2 per increment and the ranks it ran on."""
    scene = resolve_scene({"geometry": {"h": 0.04},
                           "material": {"e0_std": 0.0078, "e0_seed": seed},
                           "loading": {"u2_end": 0.001},
                           "output": {"fields_every": 0, "checkpoint_every": 0}})
    run = build_soilbag(scene, comm=comm)
    hist, _ = run.scene.run(run.program, run.control)
    return {"u2": [st.u2 for st in hist], "F_v": [st.F_v for st in hist],
            "p_v": [st.p_v for st in hist], "ranks": comm.size}


if __name__ == "__main__":
    values = run_ensemble(SEEDS, realization, MPI.COMM_WORLD, int(sys.argv[1]))
    if MPI.COMM_WORLD.rank == 0:
        print_result({"values": values})
