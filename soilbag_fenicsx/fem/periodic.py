"""Periodic sides without dolfinx_mpc: a prolongation matrix and the reduced Newton system.

Two matched boundaries x1 = x_left and x1 = x_right (the strip of thesis section 3.1, "the
displacements and the Cosserat rotation on the left and the right side are equal"): every
dof on the right side (a *slave*) equals the dof of the same component at the same x2 on
the left side (its *master*); all other dofs are free. With the reduced unknowns x_r (all
dofs except the slaves) the full vector is x = P x_r, where the prolongation P (PETSc
MPIAIJ, full owned rows x reduced owned columns) has one entry 1 per row: in the column
of the dof itself, or for a slave in the column of its master. Masters and slaves are
matched by dof coordinates across all ranks (a slave may be owned by another rank than its
master), once, on the initial mesh: the matching is topological and survives the mesh
motion (du is periodic, so the sides stay matched).

Reduced Newton (`PeriodicCosseratProblem`): residual F_r = P^T F(P x_r) and Jacobian
J_r = P^T J P (`J.ptap(P)`), where F and J are the full residual and Jacobian assembled as
in `law_snes` (law at the quadrature points, Dirichlet rows x - g).

Dirichlet conditions live on the reduced dofs: a reduced dof is Dirichlet if any full dof
it stands for is (a corner, x1 = 0 and x1 = b on the base, is both a slave and Dirichlet).
Its reduced row is replaced by x_r - g_r and its row and column of J_r by the identity, so
the physical equations of those dofs are dropped, as for any Dirichlet dof. The prescribed
values must agree on a master and its slaves (a periodic Dirichlet set: checked at every
increment, a clear error otherwise); then the full Dirichlet rows and the lifting (zero,
since the iterate satisfies the conditions) are consistent with the reduced ones.
"""

from __future__ import annotations

import numpy as np
from dolfinx.fem.petsc import assemble_matrix
from mpi4py import MPI
from petsc4py import PETSc

from .law_snes import weak_callback
from .parallel import global_max, global_min
from .problem import CosseratProblem


def leaf_subspaces(V) -> list:
    """The scalar sub-spaces of V (u1, u2, omega for the mixed Cosserat space), in order."""
    if V.num_sub_spaces == 0:
        return [V]
    return [leaf for i in range(V.num_sub_spaces) for leaf in leaf_subspaces(V.sub(i))]


class PeriodicMap:
    """Prolongation P from the reduced dofs to the dofs of W, x1 = x_left <-> x_right.

    W              the full function space (any blocked or mixed Lagrange space)
    x_left, x_right
                   x1 of the matched sides (m); None: the extent of the mesh
    tol            matching tolerance relative to the mesh extent

    Attributes: ``P`` (PETSc Mat), ``n_owned`` (owned full dofs), ``n_reduced`` (owned
    reduced dofs), ``offset`` (global index of the first owned reduced dof), ``keep``
    (owned local full dofs that are reduced dofs, in reduced order), ``slaves`` (owned
    local full dofs on the right side), ``pairs`` (global number of master-slave pairs) and
    ``off_rank_pairs`` (those whose master is owned by another rank than the slave).
    """

    def __init__(self, W, x_left=None, x_right=None, tol=1e-8):
        comm = W.mesh.comm
        X = W.mesh.geometry.x
        lo = global_min(comm, X[:, :2].min(axis=0) if X.size else np.full(2, np.inf))
        hi = global_max(comm, X[:, :2].max(axis=0) if X.size else np.full(2, -np.inf))
        x_left = lo[0] if x_left is None else float(x_left)
        x_right = hi[0] if x_right is None else float(x_right)
        if not x_right > x_left:
            raise ValueError(f"need x_right > x_left, got {x_left}, {x_right}")
        atol = tol * float(np.max(hi - lo))
        imap = W.dofmap.index_map
        bs = W.dofmap.index_map_bs
        n_owned = imap.size_local * bs
        n_local = n_owned + imap.num_ghosts * bs
        comp = np.full(n_local, -1, dtype=np.int64)
        coords = np.zeros((n_local, 2))
        for k, sub in enumerate(leaf_subspaces(W)):
            Vk, parent = sub.collapse()
            parent = np.ravel(parent)
            comp[parent] = k
            coords[parent] = Vk.tabulate_dof_coordinates()[:, :2]
        if (comp < 0).any():
            raise ValueError("PeriodicMap: some dofs of W belong to no scalar sub-space")
        comp, coords = comp[:n_owned], coords[:n_owned]
        left = np.abs(coords[:, 0] - x_left) < atol
        right = np.abs(coords[:, 0] - x_right) < atol

        keep = np.flatnonzero(~right)
        n_reduced = keep.size
        offset = comm.exscan(n_reduced) or 0
        columns = np.full(n_owned, -1, dtype=np.int64)
        columns[keep] = offset + np.arange(n_reduced)

        # masters of all ranks: (component, x2, reduced global index), sorted
        m_comp = np.concatenate(comm.allgather(comp[left]))
        m_x2 = np.concatenate(comm.allgather(coords[left, 1]))
        m_col = np.concatenate(comm.allgather(columns[left]))
        order = np.lexsort((m_x2, m_comp))
        m_comp, m_x2, m_col = m_comp[order], m_x2[order], m_col[order]
        slaves = np.flatnonzero(right)
        for i in slaves:
            a, b = np.searchsorted(m_comp, comp[i], "left"), np.searchsorted(m_comp, comp[i],
                                                                             "right")
            j = a + np.searchsorted(m_x2[a:b], coords[i, 1])
            near = [c for c in (j - 1, j) if a <= c < b and abs(m_x2[c] - coords[i, 1]) < atol]
            if len(near) != 1:
                raise ValueError(f"PeriodicMap: the dof of component {comp[i]} at x = "
                                 f"{coords[i]} on x1 = {x_right} has {len(near)} matching "
                                 f"dofs on x1 = {x_left} (the sides must carry matching "
                                 f"nodes)")
            columns[i] = m_col[near[0]]
        n_pairs = comm.allreduce(slaves.size)
        foreign = (columns[slaves] < offset) | (columns[slaves] >= offset + n_reduced)
        self.off_rank_pairs = comm.allreduce(int(foreign.sum()))
        if n_pairs != comm.allreduce(int(left.sum())):
            raise ValueError(f"PeriodicMap: {n_pairs} dofs on x1 = {x_right} but "
                             f"{comm.allreduce(int(left.sum()))} on x1 = {x_left}")
        N_red = comm.allreduce(n_reduced)
        self.P = PETSc.Mat().createAIJ(
            size=((n_owned, PETSc.DETERMINE), (n_reduced, N_red)),
            csr=(np.arange(n_owned + 1, dtype=PETSc.IntType), columns.astype(PETSc.IntType),
                 np.ones(n_owned)), comm=comm)
        self.P.assemble()
        self.n_owned, self.n_reduced, self.offset = n_owned, n_reduced, offset
        self.keep, self.slaves, self.pairs = keep, slaves, n_pairs
        self.x_left, self.x_right = x_left, x_right

    def create_reduced_vector(self):
        return self.P.createVecRight()

    def restrict(self, x_full, x_red) -> None:
        """Injection: x_red = the reduced dofs' entries of x_full (slave entries dropped)."""
        x_red.getArray()[:] = x_full.getArray(readonly=True)[self.keep]

    def prolong(self, x_red, x_full) -> None:
        """x_full = P x_red, ghost entries updated."""
        self.P.mult(x_red, x_full)
        x_full.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)


class PeriodicCosseratProblem(CosseratProblem):
    """`CosseratProblem` with periodic sides x1 = x_left <-> x_right (u1, u2, omega equal),
    solved by the reduced Newton of the module docstring. Same arguments as
    `CosseratProblem` plus ``x_left``/``x_right`` (m; default the mesh extent). Couplings
    and variable bounds are not supported (the reduced system has no block layout)."""

    def __init__(self, msh, law, S0, e0, *, x_left=None, x_right=None, prefix="periodic_",
                 **kwargs):
        super().__init__(msh, law, S0, e0, prefix=prefix, **kwargs)
        self.periodic = PeriodicMap(self.W, x_left, x_right)

    def add_coupling(self, coupling) -> None:
        raise NotImplementedError("PeriodicCosseratProblem does not support couplings")

    def _build(self):
        if self.bounds is not None:
            raise NotImplementedError("PeriodicCosseratProblem does not support bounds")
        super()._build()
        pm, problem = self.periodic, self._snes_problem
        P = pm.P
        self._ctx = dict(u=self.dw, residual=problem.F, jacobian=problem.J,
                         bcs=self._dirichlet)
        self._x_full = problem.x.duplicate()
        self._x_red = pm.create_reduced_vector()
        self._F_red = pm.create_reduced_vector()
        # the pattern of J_r = P^T J P needs an assembled J (values immaterial here)
        assemble_matrix(problem.A, problem.J, bcs=self._dirichlet, diag=1.0)
        problem.A.assemble()
        self._J_red = problem.A.ptap(P)
        # reduced Dirichlet dofs: images of the full Dirichlet dofs, with their counts
        self._bc_mask = problem.x.duplicate()
        self._bc_mask.zeroEntries()
        mask = self._bc_mask.getArray()
        for bc in self._dirichlet:
            dofs, n_owned_dofs = bc.dof_indices()
            mask[dofs[:n_owned_dofs]] = 1.0
        del mask                      # hand the array back to PETSc before using the Vec
        self._bc_count = pm.create_reduced_vector()
        P.multTranspose(self._bc_mask, self._bc_count)
        self._bc_local = np.flatnonzero(self._bc_count.getArray(readonly=True) > 0)
        self._bc_rows = (pm.offset + self._bc_local).astype(PETSc.IntType)
        self._g_red = np.zeros(self._bc_local.size)

        snes = PETSc.SNES().create(self.mesh.comm)
        prefix = f"{self.prefix}reduced_"
        snes.setOptionsPrefix(prefix)
        db = PETSc.Options()
        for key, value in self.petsc_options.items():
            db[f"{prefix}{key}"] = value
        snes.setFromOptions()
        for key in self.petsc_options:
            if key.startswith("mat_mumps"):
                db.delValue(f"{self.prefix}{key}")  # the full system is never factorized
            else:                                   # (mat_mumps_*: read at factorization)
                db.delValue(f"{prefix}{key}")
        snes.setFunction(weak_callback(self._residual_reduced), self._F_red)
        snes.setJacobian(weak_callback(self._jacobian_reduced), self._J_red)
        snes.setMonitor(weak_callback(self._monitor))
        self._snes_reduced = snes

    def _residual_reduced(self, snes, x_red, F_red):
        self.periodic.prolong(x_red, self._x_full)
        b = self._snes_problem.b
        self._residual(snes, self._x_full, b, **self._ctx)
        self.periodic.P.multTranspose(b, F_red)
        F = F_red.getArray()
        F[self._bc_local] = x_red.getArray(readonly=True)[self._bc_local] - self._g_red

    def _jacobian_reduced(self, snes, x_red, J, _P):
        self.periodic.prolong(x_red, self._x_full)
        A = self._snes_problem.A
        self._jacobian(snes, self._x_full, A, None, u=self.dw, jacobian=self._ctx["jacobian"],
                       preconditioner=None, bcs=self._dirichlet)
        A.ptap(self.periodic.P, result=J)
        J.zeroRowsColumns(self._bc_rows, 1.0)

    def _snes_solve(self, problem):
        """Reduced solve from problem.x (the guess with the Dirichlet values); the result is
        prolonged back into problem.x."""
        pm, P = self.periodic, self.periodic.P
        w, xr = self._x_full, self._x_red
        w.pointwiseMult(self._bc_mask, problem.x)       # g on the Dirichlet dofs, else 0
        P.multTranspose(w, xr)
        count = self._bc_count.getArray(readonly=True)[self._bc_local]
        self._g_red[:] = xr.getArray(readonly=True)[self._bc_local] / count
        pm.restrict(problem.x, xr)
        xr.getArray()[self._bc_local] = self._g_red
        # the Dirichlet values must be periodic: P x_r reproduces g on every Dirichlet dof
        P.mult(xr, w)
        mask = self._bc_mask.getArray(readonly=True) > 0
        g = problem.x.getArray(readonly=True)[mask]
        err = np.abs(w.getArray(readonly=True)[mask] - g)
        if self.mesh.comm.allreduce(bool((err > 1e-12 * (1.0 + np.abs(g))).any()),
                                    op=MPI.LOR):
            raise ValueError("PeriodicCosseratProblem: the Dirichlet values differ between "
                             "a dof on x1 = x_right and its master on x1 = x_left (the "
                             "conditions must be periodic)")
        self._snes_reduced.solve(None, xr)
        pm.prolong(xr, problem.x)
        return self._snes_reduced
