"""Homogeneous block between frictionless rigid platens: the FE twin of the element test.

A rectangle 0 <= x1 <= width, 0 <= x2 <= height (m). Bottom platen: du2 = 0; top platen:
prescribed du2; both frictionless (u1 free, mu.n = 0). The left side x1 = 0 is a
symmetry line (du1 = 0). The right side is free or carries a follower pressure p0 (the
plane-strain biaxial test). The initial state is isotropic -p0 with void ratio e0.

Load parameter lambda = sum of the axial mid-point strain increments, so that every
increment applies D22 = -d_lambda exactly as `element_test.run("biaxial", ...)` does:
the top moves by du2 = -H_n d_lambda / (1 + d_lambda / 2) on the current height H_n.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from ..fem.parallel import global_max, global_mean_rows, global_min
from ..fem.problem import CosseratProblem
from ..fem.stepping import StepControl, StepLog, run_steps


@dataclass
class BlockHistory:
    """Per converged increment: axial strain lambda, mean stress state (7) and void ratio
    over all quadrature points, spread (max - min) of the stress across points, top
    platen force F_v (N/m, positive in compression), Newton iterations."""

    strain: list = field(default_factory=list)
    S: list = field(default_factory=list)
    e: list = field(default_factory=list)
    spread: list = field(default_factory=list)
    F_v: list = field(default_factory=list)
    iterations: list = field(default_factory=list)

    def arrays(self):
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


class HomogeneousBlock:
    """The block scene (see module docstring). ``law`` is any point law of
    `soilbag_fenicsx.material.laws`."""

    def __init__(self, law, e0: float, p0: float, *, width=0.1, height=0.1, nx=2, ny=2,
                 sides="pressure", large=True, comm=MPI.COMM_WORLD, u_degree=2, w_degree=1,
                 quad_degree=2, petsc_options=None):
        if sides not in ("pressure", "free"):
            raise ValueError(f"sides must be 'pressure' or 'free', got {sides!r}")
        if not p0 > 0:
            raise ValueError(f"p0 must be > 0 (Pa), got {p0}")
        self.comm = comm
        self.msh = mesh.create_rectangle(comm, [[0.0, 0.0], [width, height]], [nx, ny],
                                         mesh.CellType.triangle)
        S0 = np.zeros(7)
        S0[:3] = -p0

        def initial_stress(x):
            return np.tile(S0, (x.shape[0], 1))

        self.problem = CosseratProblem(self.msh, law, initial_stress, e0, u_degree=u_degree,
                                       w_degree=w_degree, quad_degree=quad_degree,
                                       large=large, petsc_options=petsc_options)
        P = self.problem
        fdim = self.msh.topology.dim - 1

        def facets(marker):
            return mesh.locate_entities_boundary(self.msh, fdim, marker)

        bottom = facets(lambda x: np.isclose(x[1], 0.0))
        top = facets(lambda x: np.isclose(x[1], height))
        left = facets(lambda x: np.isclose(x[0], 0.0))
        right = facets(lambda x: np.isclose(x[0], width))
        dofs = lambda sub, f: fem.locate_dofs_topological(sub, fdim, f)  # noqa: E731
        self.height = height
        U1, U2 = P.u_space(0), P.u_space(1)
        P.add_bc(U2, dofs(U2, bottom))
        self._top_dofs = dofs(U2, top)
        P.add_bc(U2, self._top_dofs, value_fn=self._top_increment)
        P.add_bc(U1, dofs(U1, left))
        if sides == "pressure":
            tags = mesh.meshtags(self.msh, fdim, np.sort(right), np.ones(right.size, np.int32))
            ds = ufl.Measure("ds", domain=self.msh, subdomain_data=tags, subdomain_id=1)
            P.add_pressure(lambda lam: p0, ds)
        # unit virtual displacement of the top platen: gives the platen force
        self._top_dir = fem.Function(P.W)
        self._top_dir.x.array[self._top_dofs] = 1.0
        self._last_top = 0.0

    def _top_increment(self, lam0, dlam):
        self._last_top = -self.height * dlam / (1.0 + 0.5 * dlam)
        return self._last_top

    def run(self, strain: float, steps: int, control: StepControl | None = None, echo=None):
        """Compress to the axial strain ``strain`` (sum of mid-point increments)."""
        d = strain / steps
        control = control or StepControl(d, d * 1e-3, d, grow=1.0)
        hist = BlockHistory()
        P = self.problem

        def record(lam, rec):
            if P.large:
                self.height += self._last_top
            S_all = P.S_n
            hist.strain.append(lam)
            hist.S.append(global_mean_rows(self.comm, S_all))
            hist.e.append(float(global_mean_rows(self.comm, P.e_n)))
            hist.spread.append(global_max(self.comm, S_all.max(axis=0))
                               - global_min(self.comm, S_all.min(axis=0)))
            hist.F_v.append(-P.internal_work(self._top_dir))
            hist.iterations.append(rec.iterations)

        log = run_steps(P, strain, control, on_commit=record, log=StepLog(echo=echo),
                        predictor=self._predictor)
        return hist, log

    def _predictor(self, lam0, dlam):
        """Homogeneous axial compression as the first Newton guess (with only the platen
        displacement applied, the top-layer elements start in extension)."""
        P = self.problem
        V2, dofs = P.u_space(1).collapse()
        y = V2.tabulate_dof_coordinates()[:, 1]
        guess = np.zeros_like(P.dw.x.array)
        guess[np.ravel(dofs)] = -dlam / (1.0 + 0.5 * dlam) * y
        return guess
