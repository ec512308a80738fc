"""Collective helpers: reductions of per-rank numpy data to global values (same result on
every rank), the gathering of per-rank rows on rank 0, and the freeing of finished runs at
one point on every rank."""

from __future__ import annotations

import gc

import numpy as np
from mpi4py import MPI


def _reduce(comm, local, op):
    shape = np.shape(local)
    buf = np.ascontiguousarray(local, dtype=float).reshape(-1)
    out = np.empty_like(buf)
    comm.Allreduce(buf, out, op=op)
    return out.reshape(shape) if shape else float(out[0])


def global_sum(comm, local):
    return _reduce(comm, local, MPI.SUM)


def global_max(comm, local):
    return _reduce(comm, local, MPI.MAX)


def global_min(comm, local):
    return _reduce(comm, local, MPI.MIN)


def global_mean_rows(comm, rows):
    """Mean over the rows of all ranks of a (n_local, k) array (or (n_local,))."""
    rows = np.asarray(rows, dtype=float)
    total = global_sum(comm, rows.sum(axis=0))
    count = comm.allreduce(rows.shape[0])
    return total / count


def gather_on_rank0(comm, *arrays):
    """Each rank's ``arrays`` (rows of its owned points, the same number of arrays on
    every rank) joined rank after rank on rank 0: one array for one, a tuple for several;
    None on the other ranks (collective)."""
    parts = comm.gather(arrays, root=0)
    if comm.rank != 0:
        return None
    joined = tuple(np.concatenate([p[k] for p in parts]) for k in range(len(arrays)))
    return joined[0] if len(arrays) == 1 else joined


def free_finished_runs() -> None:
    """Free, now, the objects of runs that are no longer referenced; call it at the same
    point on every rank of their communicators (collective by contract).

    A finished problem is freed by Python's cyclic garbage collector (its dolfinx and
    petsc4py objects form reference cycles), and the PETSc objects it holds are destroyed
    collectively: MUMPS's termination, for one, is a collective on the problem's
    communicator. Left to the collector, each rank frees them whenever its own
    collection happens to run. One rank then waits in such a destroy while the others are
    in the collectives of the next run, and all wait for ever (seen: two soilbags run one
    after the other in one process on 2 ranks; the second hung at u2 = 0.25 cm, rank 0 in
    `SNESDestroy` of the first run's solver, rank 1 in a matrix assembly).
    `cli.run_scene` (before its first collective), `scenes.soilbag_build.build_soilbag`
    and `ensemble.run_ensemble` call it; a script that builds several problems itself on
    more than one rank calls it between them, before anything collective of the next one
    (its mesh), and after its last one before the ranks part ways (rank 0 alone drawing
    figures while the others exit: the same wait, the others in petsc4py's collective
    clean-up at exit).
    ``tests/mpi/collector_on_rank0.py`` runs a script with the collector off on all
    ranks but 0 and a full collection on rank 0 before each figure and each mesh: a
    script that misses the call before rank 0 draws alone, or before the next run's
    mesh, hangs there every time (a call missed before another collective may not)."""
    gc.collect()
