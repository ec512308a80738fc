"""The whole assembled (block) Jacobian of a problem against central differences of its
assembled residual, compared block by block.

A block is the coupling of one unknown's rows to one unknown's columns (the displacement
and rotation field W, a real-space bag unknown, a multiplier on a submesh, ...). Each block
is compared against its own norm, so a small block (e.g. the rows of a constraint scaled to
forces, or a multiplier column) cannot hide behind the soil stiffness. Rows and columns of
Dirichlet dofs are left out: Newton never changes those entries, and their rows are the
identity by construction.
"""

from __future__ import annotations

import numpy as np

from fd_jacobian import central_difference_jacobian


def block_sizes(problem) -> list[int]:
    """Owned sizes of the blocks of the (serial) block vector: W, then the coupling
    unknowns in the order of `CosseratProblem.unknowns`."""
    return [u.function_space.dofmap.index_map.size_local * u.function_space.dofmap.index_map_bs
            for u in problem.unknowns]


def dirichlet_dofs(problem) -> np.ndarray:
    """Owned entries of the (serial) block vector with a Dirichlet condition: those of W
    and those a coupling holds on its own unknowns (`Coupling.dirichlet`)."""
    dofs = [bc.dof_indices()[0][: bc.dof_indices()[1]] for bc in problem._dirichlet]
    offsets = np.concatenate([[0], np.cumsum(block_sizes(problem))])
    for c in problem.couplings:
        for bc in c.dirichlet:
            block = next(i for i, u in enumerate(problem.unknowns)
                         if u.function_space._cpp_object.contains(bc.function_space))
            local = bc.dof_indices()[0][: bc.dof_indices()[1]]
            dofs.append(offsets[block] + local)
    return np.unique(np.concatenate(dofs)) if dofs else np.zeros(0, dtype=np.int32)


def solved_increment(scene, lam0, dlam):
    """Solve the increment of a soilbag ``scene`` from lam0 by dlam (its platens'
    predictor as the start) and return the converged block vector, the block sizes and
    names, and the owned entries with a Dirichlet condition."""
    P = scene.problem
    rec = P.solve_increment(lam0, dlam, scene.platens.predictor(lam0, dlam))
    assert rec.converged, rec.message
    _, x, _, _ = P.snes_objects
    names = ["W"] + [u.name for u in P.unknowns[1:]]
    return x.getArray().copy(), block_sizes(P), names, dirichlet_dofs(P)


def assembled_and_fd(problem, x0, steps):
    """(assembled J, central-difference J) at the block vector x0 (dense arrays);
    ``steps`` the per-entry difference steps."""
    snes, x, b, A = problem.snes_objects
    x.setArray(x0)
    snes.computeFunction(x, b)
    assert np.all(np.isfinite(b.getArray())), "residual not finite at x0"
    snes.computeJacobian(x, A)
    J = A.convert("dense").getDenseArray().copy()
    Jfd = central_difference_jacobian(snes, x, b, x0, lambda j: steps[j])
    x.setArray(x0)
    snes.computeFunction(x, b)      # leave the quadrature fields at x0
    return J, Jfd


def block_errors(J, Jfd, sizes, names, skip=()):
    """{(row block, column block): (|J - Jfd|_F / |Jfd|_F, |Jfd|_F, |J|_F)} over the
    blocks where either is nonzero; ``skip``: global indices left out (Dirichlet)."""
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    keep = np.ones(J.shape[0], dtype=bool)
    keep[np.asarray(skip, dtype=int)] = False
    out = {}
    for i, ri in enumerate(names):
        rows = np.flatnonzero(keep[offsets[i]:offsets[i + 1]]) + offsets[i]
        for j, cj in enumerate(names):
            cols = np.flatnonzero(keep[offsets[j]:offsets[j + 1]]) + offsets[j]
            a, f = J[np.ix_(rows, cols)], Jfd[np.ix_(rows, cols)]
            na, nf = np.linalg.norm(a), np.linalg.norm(f)
            if na == 0.0 and nf == 0.0:
                continue
            out[(ri, cj)] = (np.linalg.norm(a - f) / max(nf, na), nf, na)
    return out
