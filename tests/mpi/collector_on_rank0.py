"""Run a script (argv[1], its arguments after it) with Python's cyclic collector made
unlucky on purpose: off on every rank but 0, and on rank 0 a full collection before every
figure is saved and before every mesh is distributed (`dolfinx.io.gmsh.model_to_mesh`).
That is what the collector may do by chance on any run: free a finished problem on one
rank while the others are elsewhere. A finished problem's PETSc objects are destroyed
collectively (MUMPS's termination), so a script that leaves a run to the collector and
then lets rank 0 draw alone while the others exit, or builds the next scene's mesh,
hangs here every time instead of once in a while; a script that frees its runs on every
rank first (`fem.parallel.free_finished_runs`) ends. Prints ``RESULT {"ranks": N}`` on
rank 0 at the end."""

import gc
import runpy
import sys
from pathlib import Path

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
import dolfinx.io.gmsh as dgmsh   # on every rank: the first import initializes PETSc,
from matplotlib.figure import Figure   # a collective
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).parents[1]))   # tests/ (mpi_run), also under mpirun
from mpi_run import print_result  # noqa: E402

if MPI.COMM_WORLD.rank == 0:
    def collect_first(call):
        def collecting(*args, **kwargs):
            gc.collect()
            return call(*args, **kwargs)
        return collecting

    Figure.savefig = collect_first(Figure.savefig)
    dgmsh.model_to_mesh = collect_first(dgmsh.model_to_mesh)
else:
    gc.disable()

script = sys.argv[1]
sys.argv = sys.argv[1:]
runpy.run_path(script, run_name="__main__")
if MPI.COMM_WORLD.rank == 0:
    print_result({"ranks": MPI.COMM_WORLD.size})
