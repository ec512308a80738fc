"""The SNES residual as dolfinx assembles it, without the lifting that is zero.

dolfinx's `fem.petsc.assemble_residual` lifts the Dirichlet rows, b -= J (g - x), at
every residual: the action of the whole Jacobian on the constrained columns, its
coefficients packed again. Where the iterate meets every condition (x = g at the
constrained dofs: after the first Newton step of an increment, and from the start when
the guess meets them) that lifting is exactly zero, and skipping it leaves the residual
bit for bit the same. Measured: 0.075 of 0.135 s per residual of the frictional bag at
h = 0.2 cm, whose relative displacement is held at zero off the bag facets; 0.015 of
0.023 s for the interlocked bag there.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from dolfinx.fem.bcs import bcs_by_block
from dolfinx.fem.forms import extract_function_spaces
from dolfinx.fem.petsc import assemble_residual, assemble_vector, assign, set_bc
from mpi4py import MPI
from petsc4py import PETSc


def conditions_met(functions, bcs) -> bool:
    """True if every Function of ``functions`` holds the values of the Dirichlet
    conditions ``bcs`` on its space at the constrained dofs (owned and ghost; the
    comparison is exact). Collective over the Functions' communicator."""
    met = True
    spaces = [u.function_space._cpp_object for u in functions]   # as bcs_by_block wants
    for u, block in zip(functions, bcs_by_block(spaces, bcs)):
        if block:
            values = u.x.array.copy()
            for bc in block:
                bc.set(values)
            met = met and np.array_equal(values, u.x.array)
    comm = functions[0].function_space.mesh.comm
    return bool(comm.allreduce(int(met), op=MPI.MIN))


def assemble_residual_lifted_if_needed(snes, x, b, u, residual, jacobian, bcs,
                                       _blocks=None) -> None:
    """`dolfinx.fem.petsc.assemble_residual` with the same arguments, but where the
    iterate ``x`` meets every condition of ``bcs`` the residual is assembled without the
    lifting (module docstring); b at the constrained rows is then x - g = 0, as dolfinx
    sets it. (A nest vector goes to dolfinx's assembly as it is.)"""
    functions = list(u) if isinstance(u, Sequence) else [u]
    x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
    assign(x, u)
    if b.getType() == PETSc.Vec.Type.NEST or not conditions_met(functions, bcs):
        assemble_residual(snes, x, b, u, residual, jacobian, bcs, _blocks)
        return
    blocked = isinstance(residual, Sequence)
    if blocked:
        b.setAttr("_blocks", _blocks)
        x.setAttr("_blocks", _blocks)
    with b.localForm() as b_local:
        b_local.set(0.0)
    assemble_vector(b, residual)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    rows = bcs_by_block(extract_function_spaces(residual), bcs) if blocked else bcs
    set_bc(b, rows, x0=x, alpha=-1.0)
    b.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
