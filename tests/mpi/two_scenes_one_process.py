"""Run under mpirun: two soilbag scenes one after the other in one process; prints JSON
on rank 0.

Between the two, the first run's objects are left unreferenced and collected on rank 0
alone, as Python's collector may do at any moment on any one rank. The second scene must
still build and run (`fem.parallel.free_finished_runs` in `build_soilbag` frees the
same objects on the other ranks at the same point) and give the first one's result."""

import gc
import sys
from pathlib import Path

from mpi4py import MPI

from soilbag_fenicsx.scene_file import resolve_scene
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag

sys.path.insert(0, str(Path(__file__).parents[1]))   # tests/ (mpi_run), also under mpirun
from mpi_run import print_result  # noqa: E402

SCENE = {"geometry": {"h": 0.04}, "loading": {"u2_end": 0.001},
         "output": {"fields_every": 0, "checkpoint_every": 0}}


def one_run() -> float:
    """F_v (N/m) at the end of a short default-scene run."""
    built = build_soilbag(resolve_scene(SCENE))
    built.scene.run(SCENE["loading"]["u2_end"], built.control)
    return built.scene.history[-1].F_v


if __name__ == "__main__":
    first = one_run()
    if MPI.COMM_WORLD.rank == 0:
        gc.collect()
    second = one_run()
    if MPI.COMM_WORLD.rank == 0:
        print_result({"first": first, "second": second, "ranks": MPI.COMM_WORLD.size})
