"""Interlocked soilbag: the rotation tie by a Lagrange multiplier or a penalty. Coarse
mesh (h = 2 cm), u2 to 1 mm in 0.25 mm steps, as tests/mpi/soilbag_short.py.

What "the tie holds" means for the P1 multiplier: the mismatch m = d omega - d theta of
the increment is L2-orthogonal to the P1 trace space, i.e. its nodal weighted means
int phi_i m ds / int phi_i ds vanish (to the solver tolerance); m itself keeps the part
of d theta (P2 displacement) that a continuous P1 rotation cannot follow.
"""

from pathlib import Path

import pytest

from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.material import HypoplasticLaw, IntegratorSettings
from soilbag_fenicsx.material.truss import BagParameters
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag
from mpi_run import needs_mpirun, run_on_ranks  # noqa: E402

K0 = 1e2 * BagParameters().E * BagParameters().t        # default rotation penalty (N/m)


def _scene(**kw):
    return Soilbag(build_mesh("rounded", h=0.02),
                   HypoplasticLaw(settings=IntegratorSettings(polar=True)), p_init=1e4,
                   confinement_release=None, interface="interlocked", **kw)


def _run(**kw):
    scene = _scene(**kw)
    hist, log = scene.run(0.001, StepControl(2.5e-4, 1e-6, 2.5e-4))
    return scene, hist[-1], log


@pytest.fixture(scope="module")
def runs():
    return {"lagrange": _run(rotation_tie="lagrange"),
            "penalty": _run(rotation_tie="penalty"),
            "penalty10": _run(rotation_tie="penalty", rotation_penalty=10 * K0)}


def test_multiplier_tie_holds_on_the_p1_trace(runs):
    scene, last, log = runs["lagrange"]
    b = scene.bag.state()
    assert b["tie_mismatch_nodal"] < 1e-10                # measured 1.3e-12 rad
    # the rest of m is the part of d theta outside the P1 trace: a fraction of d theta
    assert 0 < b["tie_mismatch_rms"] < 0.5 * b["bag_rotation_rms"]
    # after the first increment (contact set-up, 8), Newton takes 3 iterations a step
    assert max(r["iterations"] for r in log.rows[1:]) <= 4
    assert "functions" in scene.bag.state_arrays() and abs(scene.bag.moment.x.array).max() > 0


def test_penalty_mismatch_shrinks_like_one_over_k(runs):
    b1, b10 = runs["penalty"][0].bag.state(), runs["penalty10"][0].bag.state()
    assert b1["tie_mismatch_nodal"] / b10["tie_mismatch_nodal"] == pytest.approx(10, rel=0.05)
    assert b1["tie_mismatch_rms"] / b10["tie_mismatch_rms"] == pytest.approx(10, rel=0.1)


def test_penalty_converges_to_the_pointwise_tie_not_to_the_p1_multiplier(runs):
    """As k grows the penalty ties m = 0 in L2 (d theta itself pulled onto the P1 trace),
    a stronger constraint than the P1 multiplier's: F_v and sigma_bag converge, to values
    a few per cent above the multiplier's on this coarse mesh (docs/soilbag.md)."""
    lag, p1, p10 = (runs[k][1] for k in ("lagrange", "penalty", "penalty10"))
    for key in ("F_v", "sigma_bag"):
        a, b, c = (getattr(s, key) for s in (lag, p1, p10))
        # measured 1.1e-4 (F_v) with the flats glued to the platens; 1.6e-3 since they are
        # contact candidates (the tie then acts on the free flats too): bound 1e-3 -> 3e-3
        assert abs(c - b) < 3e-3 * c
        assert 0.9 * c < a < c - 10 * abs(c - b)           # measured -3.3 % (F_v)


@pytest.mark.parametrize("tie", ["lagrange", "penalty"])
def test_bag_and_soil_share_the_boundary(runs, tie):
    """The bag length of the truss (int |F tau| ds of the last increment) is the length of
    the moved soil boundary; the tension varies along it (interface shear)."""
    scene, last, _ = runs[tie]
    assert last.L == pytest.approx(scene.sm.length("bag"), rel=1e-5)
    assert last.L > scene.bag.L0
    assert last.sigma_bag_max > 2 * last.sigma_bag_min


@pytest.mark.parametrize("tie", ["lagrange", "penalty"])
def test_bag_stress_highest_at_mid_length_of_the_flats(runs, tie):
    scene, _, _ = runs[tie]
    x, sigma = scene.bag.distribution()
    half_width = abs(x[:, 0]).max()
    mid = abs(x[:, 0]) < 0.1 * half_width                  # middle of the top and bottom
    sides = abs(x[:, 0]) > 0.98 * half_width               # the short vertical sides
    assert mid.sum() >= 2 and sides.sum() >= 2
    assert sigma[mid].min() > sigma[sides].max()


@needs_mpirun
def test_multiplier_tie_on_two_ranks_equals_serial(runs):
    here = Path(__file__).parent
    par = run_on_ranks([here / "mpi" / "soilbag_short.py", "interface=interlocked",
                        "rotation_tie=lagrange"], timeout=900)
    _, last, log = runs["lagrange"]
    assert par["ranks"] == 2
    assert par["iterations"] == [r["iterations"] for r in log.rows]
    # 1e-6, Newton's residual tolerance; it was 1e-9 while every iterate adapted its own
    # sub-steps. A kept schedule is followed only while the iterate's strain increment
    # stays within 5 % of the one it was adapted to (`material.integrators`): round-off
    # between the partitions can flip that test at a point, which then changes its
    # update by up to the kernel tolerance (measured: F_v 6.5e-8 apart; 2e-14 with the
    # sub-steps adapted at every iterate)
    for key in ("F_v", "F_v_bottom", "sigma_bag", "sigma_bag_max", "L", "dV_over_V0"):
        assert par[key] == pytest.approx(getattr(last, key), rel=1e-6), key
    assert par["bag"]["tie_mismatch_nodal"] < 1e-10


def test_bad_rotation_tie_names_the_argument():
    with pytest.raises(ValueError, match="rotation_tie must be one of"):
        _scene(rotation_tie="glued")
    with pytest.raises(ValueError, match="rotation_tie = 'lagrange' needs interface"):
        Soilbag(build_mesh("rounded", h=0.02),
                HypoplasticLaw(settings=IntegratorSettings(polar=True)), p_init=1e4,
                confinement_release=None, rotation_tie="lagrange")
