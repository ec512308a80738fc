"""The residual without the lifting where the iterate meets its Dirichlet conditions
(`fem.residual_assembly`): bit for bit dolfinx's residual, with the lifting where it
does not."""

from __future__ import annotations

import dataclasses

import numpy as np

from dolfinx.fem.petsc import assemble_residual

from soilbag_fenicsx.fem.residual_assembly import (assemble_residual_lifted_if_needed,
                                                   conditions_met)
from soilbag_fenicsx.material import QUARTZ_SAND, HypoplasticLaw, IntegratorSettings
from soilbag_fenicsx.material.truss import BagParameters
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag
from block_jacobian import solved_increment


def test_the_residual_is_dolfinx_s_with_and_without_the_lifting():
    """The frictional soilbag (h = 4 cm), whose bag unknowns are held at zero off the bag
    facets: at its converged increment the iterate meets every condition, and the
    residual without the lifting is dolfinx's to the bit; with a held dof moved off its
    value the lifting is applied, again as dolfinx does, and the residual changes."""
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0),
                         IntegratorSettings(polar=True))
    scene = Soilbag(build_mesh("rounded", h=0.04, geometry_degree=2), law, p_init=1e4,
                    confinement_release=None, interface="frictional", friction_angle=20.0,
                    contact="penalty", bag=BagParameters(sigma_limit=1e6))
    P = scene.problem
    x0, _, _, fixed = solved_increment(scene, 0.0, 2e-4)
    assert fixed.size > 0
    snes, x, b, _ = P.snes_objects
    sp = P._snes_problem
    bcs = P._dirichlet + [bc for c in P.couplings for bc in c.dirichlet]
    ctx = dict(u=P.unknowns, residual=sp.F, jacobian=sp.J, bcs=bcs,
               _blocks=sp.b.getAttr("_blocks"))

    def both(x_values):
        x.setArray(x_values)
        snes.computeFunction(x, b)           # the law at x, as SNES evaluates it
        ours, theirs = b.duplicate(), b.duplicate()
        assemble_residual_lifted_if_needed(snes, x, ours, **ctx)
        met = conditions_met(P.unknowns, bcs)
        assemble_residual(snes, x, theirs, **ctx)
        return ours.getArray().copy(), theirs.getArray().copy(), met

    ours, theirs, met = both(x0)
    assert met
    assert np.array_equal(ours, theirs)
    assert np.abs(ours).max() > 0.0
    moved = x0.copy()
    moved[fixed[0]] += 1e-6
    ours_moved, theirs_moved, met = both(moved)
    assert not met
    assert np.array_equal(ours_moved, theirs_moved)
    assert ours_moved[fixed[0]] != ours[fixed[0]]
    assert not np.array_equal(np.delete(ours_moved, fixed), np.delete(ours, fixed))
