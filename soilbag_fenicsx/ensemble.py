"""Ensembles on sub-communicators: many independent runs in one ``mpirun``.

A study of many cases (random void-ratio realizations, a parameter sweep) runs its cases
on groups of ``group_size`` ranks each: ``mpirun -n P`` splits the world communicator into
P // group_size groups (``MPI.Comm.Split`` by rank // group_size), case i goes to group
i mod (number of groups), and each group runs its cases one after the other on its own
communicator. The results, one picklable value per case, are gathered on world rank 0 in
case order. A case on a group of one rank is a serial run, so its result is the same bit
for bit whatever P; on larger groups it is a parallel run, the same to solver tolerance.
This scales past one machine where a process pool does not (it spawns on one host).

A case that raises is recorded as a `CaseFailure` (the exception's text) in its slot, so
that one bad case neither hides the others nor leaves ranks waiting; an exception on only
some ranks of a group cannot be caught that way (the group's collectives would wait), so a
``run_case`` must fail on all ranks of its group alike, as the FE runs here do. A
``run_case`` must return values, not objects that hold PETSc or dolfinx objects: those are
freed collectively after each case.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

from mpi4py import MPI

from .fem.parallel import free_finished_runs


@dataclass(frozen=True)
class CaseFailure:
    """The result slot of a case whose ``run_case`` raised: the exception's type and text."""

    case: Any
    error: str


@dataclass(frozen=True)
class Groups:
    """The split of a communicator into groups of ``size`` ranks: this rank's group
    ``index`` of ``count`` and its communicator ``comm`` (collective on the parent)."""

    comm: MPI.Comm
    index: int
    count: int
    size: int

    def cases(self, n: int) -> list[int]:
        """Indices of the cases (of ``n``) this group runs: i with i mod count = index."""
        return list(range(self.index, n, self.count))


def split(comm: MPI.Comm, group_size: int) -> Groups:
    """Split ``comm`` into groups of ``group_size`` consecutive ranks. ``group_size`` must
    divide the number of ranks (a ValueError on every rank otherwise)."""
    if not isinstance(group_size, int) or group_size < 1:
        raise ValueError(f"group_size must be an integer >= 1, got {group_size!r}")
    if comm.size % group_size:
        raise ValueError(f"group_size {group_size} does not divide the {comm.size} ranks")
    index = comm.rank // group_size
    return Groups(comm.Split(color=index, key=comm.rank), index, comm.size // group_size,
                  group_size)


def run_ensemble(cases: Sequence, run_case: Callable[[Any, MPI.Comm], Any],
                 comm: MPI.Comm = MPI.COMM_WORLD, group_size: int = 1,
                 on_result: Callable[[int, Any], None] | None = None) -> list | None:
    """Run ``run_case(case, group_comm)`` for every case of ``cases`` on groups of
    ``group_size`` ranks of ``comm`` (module docstring); collective on ``comm``.

    The value a group keeps for a case is that of ``run_case`` on the group's first rank
    (a `CaseFailure` if it raised there). ``on_result(i, value)``, if given, is called on
    that rank as soon as case i is done (progress, a file per case: nothing is lost if a
    later case crashes the job). Returns the list of values in case order on rank 0 of
    ``comm``, None on the other ranks."""
    free_finished_runs()      # runs before the ensemble: freed on every rank at once
    groups = split(comm, group_size)
    try:
        mine = {}
        for i in groups.cases(len(cases)):
            try:
                value = run_case(cases[i], groups.comm)
            except Exception as err:  # noqa: BLE001  (recorded in the case's slot)
                value = CaseFailure(cases[i], f"{type(err).__name__}: {err}")
            if groups.comm.rank == 0:
                mine[i] = value
                if on_result is not None:
                    on_result(i, value)
            del value
            free_finished_runs()  # the case's run, on every rank of the group at once
        gathered = comm.gather(mine if groups.comm.rank == 0 else {}, root=0)
    finally:
        groups.comm.Free()
    if comm.rank != 0:
        return None
    values = {i: v for part in gathered for i, v in part.items()}
    return [values[i] for i in range(len(cases))]
