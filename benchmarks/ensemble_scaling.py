"""Wall time of an ensemble of random-void-ratio soilbags on sub-communicators.

Run the same command under ``mpirun -n P`` with ``--group-size k`` for the groupings to
compare, one after the other on the same machine:

    NUMBA_NUM_THREADS=1 .venv/bin/mpirun -n 1 .venv/bin/python benchmarks/ensemble_scaling.py
    NUMBA_NUM_THREADS=1 .venv/bin/mpirun -n 2 .venv/bin/python benchmarks/ensemble_scaling.py --group-size 1
    NUMBA_NUM_THREADS=1 .venv/bin/mpirun -n 2 .venv/bin/python benchmarks/ensemble_scaling.py --group-size 2

Each case is the frictionless soilbag with a random initial void ratio (the thesis's
d = 0.0078, one seed per case) at ``--h``, compressed to ``--u2`` through the scene
defaults. Prints one JSON line on rank 0: ranks, group size, wall time of the ensemble
(s, after a warm-up case that compiles), F_v at the end per seed (N/m).
"""

from __future__ import annotations

import argparse
import json
import time

import soilbag_fenicsx  # noqa: F401  (before dolfinx)
from mpi4py import MPI

from soilbag_fenicsx.ensemble import run_ensemble
from soilbag_fenicsx.scene_file import resolve_scene
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag


def realization(h, u2):
    def run(seed, comm):
        scene = resolve_scene({"geometry": {"h": h},
                               "material": {"e0_std": 0.0078, "e0_seed": seed},
                               "loading": {"u2_end": u2},
                               "output": {"fields_every": 0, "checkpoint_every": 0}})
        built = build_soilbag(scene, comm=comm)
        hist, _ = built.scene.run(built.program, built.control)
        return hist[-1].F_v
    return run


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.01, help="element size (m)")
    ap.add_argument("--u2", type=float, default=0.003, help="final platen displacement (m)")
    ap.add_argument("--cases", type=int, default=4, help="realizations (seeds 1..N)")
    ap.add_argument("--group-size", type=int, default=1)
    args = ap.parse_args()
    comm = MPI.COMM_WORLD
    run = realization(args.h, args.u2)
    run_ensemble([0] * (comm.size // args.group_size), run, comm, args.group_size)
    comm.Barrier()
    t0 = time.perf_counter()
    F_v = run_ensemble(list(range(1, args.cases + 1)), run, comm, args.group_size)
    wall = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    if comm.rank == 0:
        print(json.dumps({"ranks": comm.size, "group_size": args.group_size, "h": args.h,
                          "u2": args.u2, "cases": args.cases, "wall": round(wall, 2),
                          "F_v": F_v}), flush=True)


if __name__ == "__main__":
    main()
