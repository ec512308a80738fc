"""Reductions of per-rank numpy data to global values (same result on every rank)."""

from __future__ import annotations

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
