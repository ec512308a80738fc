"""Curved (quadratic) cells for the soilbag: exact boundary and exact mesh motion.

With straight cells the updated-Lagrangian mesh moves only its vertices, so each commit
drops the P2 bulge of the increment: the next increment starts out of balance (bag length
and tension jump) and volume is lost. With quadratic cells the geometry nodes are the P2
displacement nodes and the motion is exact."""

import dataclasses

import pytest

import soilbag_fenicsx  # noqa: F401
from soilbag_fenicsx.material import QUARTZ_SAND, HypoplasticLaw
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag, step_control


def test_quadratic_cells_follow_the_arcs():
    """Measured at h = 2 cm: area and perimeter errors -3.2e-3 / -3.3e-3 with straight
    cells, -2.5e-5 / -5.0e-5 with quadratic ones."""
    errors = {}
    for degree in (1, 2):
        sm = build_mesh("rounded", h=0.02, geometry_degree=degree)
        errors[degree] = (abs(sm.area() / sm.A0 - 1), abs(sm.length("bag") / sm.L0 - 1))
    assert all(e > 1e-3 for e in errors[1])
    assert all(e < 1e-4 for e in errors[2])


def test_bad_geometry_degree_is_refused():
    with pytest.raises(ValueError, match="geometry_degree must be 1 or 2"):
        build_mesh("rounded", h=0.04, geometry_degree=3)


def _start_residual(degree, **scene):
    """First residual norm (N/m) of a 1e-9 m increment after 3 mm of compression: the
    imbalance the commits left behind."""
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0))
    # the confinement is kept: with the default release this 2 cm curved mesh stops at
    # u2 = 2.1-2.3 mm (Newton's two-cycle, docs/soilbag.md), before the compared state
    sc = Soilbag(build_mesh("rounded", h=0.02, geometry_degree=degree), law, p_init=1e4,
                 confinement_release=None, **scene)
    sc.run(0.003, step_control())
    rec = sc.problem.solve_increment(sc.history[-1].u2, 1e-9)
    assert rec.converged
    return rec.residuals[0], sc.history[-1].F_v


@pytest.mark.parametrize("scene", [dict(interface="frictionless"),
                                   dict(interface="interlocked", rotation_tie="lagrange")])
def test_commits_leave_the_next_increment_in_balance_on_quadratic_cells(scene):
    """Measured first residuals (F_v about 6-8e4 N/m): frictionless 77 (straight) against
    0.35 (curved); interlocked with the multiplier tie 1450 against 0.38. The tolerance
    of the converged increments is 1e-6 F_v, about 0.07 N/m."""
    straight, _ = _start_residual(1, **scene)
    curved, F_v = _start_residual(2, **scene)
    assert straight > 1e-4 * F_v
    assert curved < 2e-5 * F_v and curved < 1e-2 * straight
