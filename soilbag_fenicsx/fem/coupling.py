"""The protocol of a component coupled to a `CosseratProblem` (bag, platens, fill, ...).

A coupling adds residual terms to the field W = (u, omega) and, optionally, unknowns of
its own with one residual form each (a real-space tension, a multiplier on a boundary
submesh, a fill pressure). It sees the problem only through its public handles: the UFL
increment ``problem.du`` (and ``problem.domega``, None for a classical continuum), the
test functions ``problem.v`` and ``problem.eta``, the mixed space ``problem.W``, the
increment Function ``problem.dw``, ``problem.mesh``, ``problem.rule`` (the quadrature
rule of the soil), ``problem.large`` and ``problem.micropolar``.

The problem calls, in this order: `residuals` once when it compiles its forms; per
increment (and per retry of one) `prepare`; per Newton iterate, before assembly,
`update_iterate`; after Newton converged, `accept` (a False from any coupling solves the
increment again, see `CosseratProblem.solve_increment`); after a converged increment,
before the mesh moves, `commit`.
"""

from __future__ import annotations


class Coupling:
    """Base of the couplings: no unknowns and no-op hooks, so that a component defines
    only what it needs.

    unknowns      Functions of the coupling's own unknowns (block rows after W)
    entity_maps   `dolfinx.mesh.EntityMap` of unknowns on a submesh, for the forms
    dirichlet     `fem.DirichletBC` on the coupling's own unknowns (e.g. the dofs of a
                  parent-mesh field off the boundary where it lives); the coupling keeps
                  its unknowns at their values (in `prepare`)
    """

    unknowns: tuple = ()
    entity_maps: tuple = ()
    dirichlet: tuple = ()

    def residuals(self, problem):
        """(term added to the residual of W, or None; list with one residual form per
        unknown, in the order of ``unknowns``)."""
        raise NotImplementedError

    def prepare(self, problem, lam0: float, dlam: float) -> None:
        """Before an increment from lam0 to lam0 + dlam (also before a retry)."""

    def update_iterate(self, problem) -> None:
        """Per Newton iterate, after the law and before the assembly."""

    def accept(self, problem) -> bool:
        """After Newton converged: False if the coupling changed an active set of its own
        (e.g. stick and slip points), so that the increment must be solved again from the
        current iterate (the next `prepare` of it keeps that iterate)."""
        return True

    def commit(self, problem) -> None:
        """After a converged increment, before the mesh moves."""
