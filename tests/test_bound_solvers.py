"""The platen bounds solved on the full matrix (active set) and by PETSc's vinewtonrsls."""

import dataclasses

import pytest
from petsc4py import PETSc

from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.material import QUARTZ_SAND, HypoplasticLaw
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag


def _run(bound_solver):
    """2 cm mesh to u2 = 4 mm: the confinement is released and the contact widths grow
    (measured: the active set changes 10 times in 65 residuals, 66 to 74 active bounds).
    Returns the history, the step log, the number of MUMPS analyses (symbolic
    factorizations) of the run and the MUMPS ordering it used (INFOG(7))."""
    sm = build_mesh("rounded", h=0.02)
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0))
    scene = Soilbag(sm, law, p_init=1e4)
    scene.problem.bound_solver = bound_solver
    event = PETSc.Log.Event("MatLUFactorSym")
    n0 = event.getPerfInfo()["count"]
    hist, log = scene.run(4e-3, StepControl(5e-4, 1e-6, 5e-4))
    factor = scene.problem.snes_objects[0].getKSP().getPC().getFactorMatrix()
    return hist, log, event.getPerfInfo()["count"] - n0, factor.getMumpsInfog(7)


def test_active_set_takes_the_iterates_of_vinewtonrsls_with_one_analysis():
    PETSc.Log.begin()
    hist_a, log_a, analyses_a, ordering_a = _run("active_set")
    hist_r, log_r, analyses_r, ordering_r = _run("vinewtonrsls")
    # one analysis: the ordering of the least fill (PORD); one per iteration: the
    # cheapest analysis (AMD)
    assert (ordering_a, ordering_r) == (4, 0)
    # the same active sets and projections: the same increments and Newton iterations
    assert [(r["lambda0"], r["iterations"], r["converged"]) for r in log_a.rows] == \
        [(r["lambda0"], r["iterations"], r["converged"]) for r in log_r.rows]
    for a, r in zip(hist_a, hist_r):
        for key in ("F_v", "F_v_bottom", "T", "contact_top", "contact_bottom"):
            assert getattr(a, key) == pytest.approx(getattr(r, key), rel=1e-9, abs=1e-9), key
        assert a.contact_tension <= 1e-6 * max(a.F_v, 1.0)
    assert hist_a[-1].contact_top > 0.3          # the flats and the corners carry F_v
    newton = sum(r["iterations"] for r in log_a.rows)
    # vinewtonrsls factorizes a new reduced matrix (a new analysis) at every Jacobian;
    # the full matrix keeps its pattern and MUMPS analyses it once
    assert analyses_r >= newton
    assert analyses_a == 1


def test_active_set_with_the_multiplier_blocks_of_the_interlocked_bag():
    """The rotation-tie multiplier blocks have no diagonal entries (zeroing the active
    columns as well failed there, PETSc error 73): the same increments and forces as
    vinewtonrsls."""
    out = {}
    for solver in ("active_set", "vinewtonrsls"):
        sm = build_mesh("rounded", h=0.02, geometry_degree=2)
        scene = Soilbag(sm, HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0)),
                        p_init=1e4, interface="interlocked", rotation_tie="lagrange")
        scene.problem.bound_solver = solver
        hist, log = scene.run(5e-4, StepControl(2.5e-4, 1e-6, 2.5e-4))
        out[solver] = ([r["iterations"] for r in log.rows], hist[-1])
    (its_a, a), (its_r, r) = out["active_set"], out["vinewtonrsls"]
    assert its_a == its_r
    for key in ("F_v", "F_v_bottom", "T"):
        assert getattr(a, key) == pytest.approx(getattr(r, key), rel=1e-9), key


def test_unknown_bound_solver_is_rejected():
    sm = build_mesh("rounded", h=0.04)
    scene = Soilbag(sm, HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0)))
    scene.problem.bound_solver = "reduced"
    with pytest.raises(ValueError, match="bound_solver"):
        scene.run(5e-4, StepControl(5e-4, 1e-6, 5e-4))
