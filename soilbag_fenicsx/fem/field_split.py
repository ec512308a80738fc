"""The splits of a PCFIELDSPLIT preconditioner on the Newton system of a `CosseratProblem`.

The default linear solve of a Newton iteration is a direct MUMPS factorization
(`law_snes.DEFAULT_PETSC_OPTIONS`). With ``pc_type = fieldsplit`` in the problem's PETSc
options the system is solved by a Krylov method instead, preconditioned block by block.
The Jacobian of the soil with couplings is one monolithic matrix (``kind="mpi"``), whose
rows on each rank are the owned W entries (u and omega of the mixed space, interleaved in
the dofmap's order) followed by the owned entries of each coupling's unknowns (e.g. the
frictionless bag's tension T and perimeter L), so PETSc cannot find the blocks itself:
they are given as index sets, one per split, in one of the layouts of `FIELD_SPLITS`
(the splits are named by their number, so that the options of split i are those of the
prefix ``fieldsplit_<i>_``):

"coupled"   split 0: all of W; split 1 on: the unknowns of each coupling, in their
            order. With the frictionless bag these are two splits, as a Schur
            complement factorization needs (the bag block is 2 x 2).
"separate"  split 0: u, in node pairs (ux, uy) with block size 2; split 1: omega;
            split 2 on: the coupling unknowns.

The displacement split carries the near-null space of the in-plane rigid motions (two
translations and the rotation about the centroid; in "coupled" the rotation has
omega = 1, the Cosserat rotation of a rigid rotation) for an algebraic multigrid
(GAMG). The rigid motions are those of the mesh when the solver is built; the mesh moves
in a large-deformation run, but the modes are only a hint to the coarsening (the
updated-Lagrangian tangent with its geometric stiffness has no exact null space anyway).
Measured on the frictionless soilbag (BENCHMARKS.md, "A field-split preconditioner with
GMRES"): GAMG on W needs about 95 GMRES iterations per Newton iteration, some solves
fail, and the runs are 2.4x (h = 0.5 cm) and 4.7x (0.2 cm) slower than with MUMPS.
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

#: layouts of the splits (see the module docstring)
FIELD_SPLITS = ("coupled", "separate")


def set_field_splits(problem, snes_problem, layout: str) -> None:
    """Give the PC of ``snes_problem`` (the dolfinx NonlinearProblem of the
    `CosseratProblem` ``problem``) the index sets of ``layout`` and the near-null space of
    the displacement split."""
    if layout not in FIELD_SPLITS:
        raise ValueError(f"field_split must be one of {FIELD_SPLITS}, got {layout!r}")
    if not problem.micropolar:
        raise ValueError("the field splits need the micro-polar space W = (u, omega)")
    comm = problem.mesh.comm
    start = snes_problem.A.getOwnershipRange()[0]
    blocks = snes_problem.b.getAttr("_blocks")
    offsets = blocks[0] if blocks is not None else (0, problem.w_owned_size)
    n_owned = problem.w_owned_size
    pairs = np.reshape(problem._u_map, (-1, 2))          # W dofs (ux, uy) per u node
    owned = pairs[:, 0] < n_owned
    pairs = pairs[owned]
    x = problem.Vu.tabulate_dof_coordinates()[owned, :2]
    omega = problem._w_map[problem._w_map < n_owned]
    centroid = comm.allreduce(x.sum(axis=0)) / comm.allreduce(len(x))
    x = x - centroid
    if layout == "coupled":    # the W split in the W order: its positions are W's dofs
        splits = [("0", _index_set(comm, start + np.arange(n_owned), 1,
                                   _rigid_motions(comm, n_owned, pairs, x, omega)))]
    else:
        local = np.arange(pairs.size).reshape(-1, 2)
        splits = [("0", _index_set(comm, start + pairs.ravel(), 2,
                                   _rigid_motions(comm, pairs.size, local, x, None))),
                  ("1", _index_set(comm, start + omega, 1, None))]
    for lo, hi in zip(offsets[1:], offsets[2:]):
        splits.append((str(len(splits)), _index_set(comm, start + np.arange(lo, hi), 1, None)))
    snes_problem.solver.getKSP().getPC().setFieldSplitIS(*splits)


def _index_set(comm, rows, block_size, near_null_space):
    """IS of the global ``rows``; PCFIELDSPLIT passes its block size and a composed
    "nearnullspace" on to the split's matrix."""
    index_set = PETSc.IS().createGeneral(np.asarray(rows, dtype=PETSc.IntType), comm=comm)
    if block_size > 1:
        index_set.setBlockSize(block_size)
    if near_null_space is not None:
        index_set.compose("nearnullspace", near_null_space)
    return index_set


def _rigid_motions(comm, size, pairs, x, omega):
    """Orthonormal near-null space on a split of ``size`` owned entries: the translations
    in x1 and x2 and the rotation (u = (-x2, x1), omega = 1 at the entries ``omega`` if
    given), ``pairs`` the split positions of (ux, uy) of the nodes at ``x`` (m, from the
    centroid)."""
    vectors = []
    for mode in range(3):
        a = np.zeros(size)
        if mode < 2:
            a[pairs[:, mode]] = 1.0
        else:
            a[pairs[:, 0]], a[pairs[:, 1]] = -x[:, 1], x[:, 0]
            if omega is not None:
                a[omega] = 1.0
        vec = PETSc.Vec().createMPI((size, PETSc.DECIDE), comm=comm)
        vec.setArray(a)
        for v in vectors:
            vec.axpy(-vec.dot(v), v)
        vec.normalize()
        vectors.append(vec)
    return PETSc.NullSpace().create(vectors=vectors, comm=comm)
