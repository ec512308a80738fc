"""The frictional soil-bag interface (`fem.frictional_bag.FrictionalBag`).

* Closed form: an elastic truss strip of length l pressed by a pressure p0 onto a rigid
  block; its left end is held while the block slides by Delta under it. Friction
  drags the strip: slipping over 0 < s < s* from the held end (T = mu p0 (s* - s)),
  stuck beyond, where it moves with the block (T = 0). The strip's stretch over the
  slip zone takes up Delta = mu p0 s*^2 / (2 E t), so the held end carries
  R = mu p0 min(s*, l): below mu p0 l the strip beyond s* does not slip, and once s*
  reaches l the whole strip slips and R = tan(delta) x the normal force p0 l.
* The assembled block Jacobian against central differences of the assembled residual,
  each block against its own norm: on the soilbag in full stick (delta = 90 degrees)
  and with stick and slip points (delta = 5 degrees), and on the strip while it slips
  everywhere (the friction stress then follows the interface pressure).
* The limits on a coarse soilbag (h = 2 cm): delta = 0 with free rotation in slip
  against the frictionless `UniformTensionBag`, full stick against the `InterlockedBag`
  with the penalty rotation tie (the same tie), both with the penalty platens.
* An intermediate delta through the release of the start pressure, where the run with
  free rotation in slip stopped.
"""

import dataclasses
import functools
import math

import numpy as np
import pytest
import ufl

import dolfinx.fem.petsc  # noqa: F401
from dolfinx import fem
from dolfinx import mesh as dmesh
from mpi4py import MPI

from soilbag_fenicsx.fem.coulomb_active_set import (blend_excess, blended_friction,
                                                   committed_active_set, switch_active_set)
from soilbag_fenicsx.fem.bag import _measure_facets
from soilbag_fenicsx.fem.frictional_bag import FrictionalBag, parent_nodes
from soilbag_fenicsx.fem.problem import CosseratProblem
from soilbag_fenicsx.fem.stepping import StepControl, StepSizeError
from soilbag_fenicsx.material import (QUARTZ_SAND, HypoplasticLaw, IntegratorSettings,
                                      LinearCosseratElastic)
from soilbag_fenicsx.material.truss import BagParameters
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag
from block_jacobian import (assembled_and_fd, block_errors, block_sizes, dirichlet_dofs,
                            solved_increment)
from mpi_run import needs_mpirun, run_on_ranks

ELL, HEIGHT, P0, DELTA = 0.1, 0.02, 1.0e5, 30.0     # m, m, Pa, degrees


def _strip(n_cells):
    """Rigid block (every dof prescribed: du1 = d_lambda) under a strip on its top."""
    msh = dmesh.create_rectangle(MPI.COMM_WORLD, [[0, 0], [ELL, HEIGHT]], [n_cells, 2])
    law = LinearCosseratElastic(lam=1e7, G=1e7, Gc=1e7, B=1.0, micropolar=False)
    P = CosseratProblem(msh, law, lambda x: np.zeros((x.shape[0], 7)), 0.6)
    top = dmesh.locate_entities_boundary(msh, 1, lambda x: np.isclose(x[1], HEIGHT))
    tags = dmesh.meshtags(msh, 1, top, np.full(top.size, 1, dtype=np.int32))
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags)(1)
    for i, rate in ((0, 1.0), (1, 0.0)):
        U = P.u_space(i)
        V, _ = U.collapse()
        dofs = fem.locate_dofs_geometrical((U, V), lambda x: np.full(x.shape[1], True))
        P.add_bc(U, dofs[0], rate=rate)
    end = dmesh.locate_entities_boundary(
        msh, 0, lambda x: np.isclose(x[0], 0.0) & np.isclose(x[1], HEIGHT))
    # the held end: G1 = -(block displacement), the strip's end stays in place
    bag = FrictionalBag(P, ds, BagParameters(sigma_limit=1e9, update_section=False), DELTA,
                        pin_vertices=end, pin_rate=-1.0)
    bag.add_normal_pressure(fem.Constant(msh, P0))
    return P, bag


def _held_end_force(bag):
    """|int tau ds| (N/m): the friction resultant on the strip, equal to the reaction at
    its held end (the strip's only other load)."""
    form = fem.form(bag._friction * bag.ds, entity_maps=bag.entity_maps)
    return abs(fem.assemble_scalar(form))


def test_strip_pulled_over_a_rigid_block():
    P, bag = _strip(20)
    Et, mu = bag.material.E * bag.material.t, math.tan(math.radians(DELTA))
    lam = 0.0
    seen = set()
    for dlam in (2e-4, 3e-4, 5e-4, 1e-3, 1e-3):
        rec = P.solve_increment(lam, dlam)
        assert rec.converged, rec.message
        lam += dlam
        s_star = math.sqrt(2 * Et * lam / (mu * P0))
        R, R_exact = _held_end_force(bag), mu * P0 * min(s_star, ELL)
        X = bag.interface_distribution()
        x, g_T, tau, stick, sigma = X[:, 0], X[:, 2], X[:, 3], X[:, 5], X[:, 6]
        # the strip's stress at the points: T = mu p0 (min(s*, l) - s) over the slip zone,
        # zero beyond, with s the distance of the point's soil point from the held end's
        # on x_n (the block moved by the committed lambda; the friction acts per unit
        # length of x_n); t = t0. Measured: 1.1e-3, 5.0e-4, 7.3e-5 of the largest stress
        # partly stuck, 1e-14 all slipping
        s = x - (lam - dlam)
        sigma_exact = mu * P0 * np.maximum(min(s_star, ELL) - s, 0.0) / bag.material.t
        away = np.abs(s - s_star) > ELL / 20        # not in the cell of the slip front
        assert np.abs(sigma - sigma_exact)[away].max() <= 5e-3 * sigma_exact.max()
        if s_star < ELL:            # partly stuck: the strip beyond s* does not slip
            seen.add("partial")
            assert R == pytest.approx(R_exact, rel=5e-3)
            beyond = x > s_star + ELL / 20      # one cell off the front
            assert beyond.any() and np.all(stick[beyond] > 0.5)
            # the stuck part moves with the block: its g_T is the elastic slip tau / k_t
            assert np.abs(g_T[beyond]).max() <= 1.01 * np.abs(tau).max() / 1e11
            assert R < mu * P0 * ELL * (1 - 1e-3)
        else:                       # whole strip slipping: tan(delta) x normal force
            seen.add("full")
            assert R == pytest.approx(mu * P0 * ELL, rel=1e-9)
            assert np.all(stick < 0.5)
            assert np.abs(tau) == pytest.approx(np.full(tau.size, mu * P0), rel=1e-9)
        P.commit()
    assert seen == {"partial", "full"}


RTOL = 1e-6
W_STEP = 1e-9


def _soilbag(delta, stick_stiffness=1e11, slip_rotation="tied", cycling_points="stick",
             h=0.04, sigma_limit=1e6):
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0),
                         IntegratorSettings(polar=True))
    sm = build_mesh("rounded", h=h, geometry_degree=2)
    return Soilbag(sm, law, p_init=1e4, confinement_release=None, interface="frictional",
                   friction_angle=delta, contact="penalty", stick_stiffness=stick_stiffness,
                   slip_rotation=slip_rotation, cycling_points=cycling_points,
                   bag=BagParameters(sigma_limit=sigma_limit))


def _compare(scene, u2, dlam=1e-5, seed=0, blend_all=False, w_step=W_STEP, g_step=1e-11):
    """Block errors at the converged increment after a run to u2 plus a small random
    perturbation, and the interface state (``blend_all``: the increment with every point
    blended; ``w_step``, ``g_step``: the difference steps of the soil's and the bag's
    unknowns, m). (Not at the predictor: it puts the boundary nodes exactly on the platens,
    at the kink of the penalty contact.)"""
    hist, _ = scene.run(u2, StepControl(2.5e-4, 1e-6, 2.5e-4))
    P = scene.problem
    lam0 = hist[-1].u2
    if blend_all:
        stick, sign, blend = (a.copy() for a in scene.bag._committed_set)
        stick[:], sign[:], blend[:] = 0.0, 0.0, 1.0
        scene.bag._committed_set = (stick, sign, blend)
    x0, sizes, names, fixed = solved_increment(scene, lam0, dlam)
    rng = np.random.default_rng(seed)
    noise = 1e-8 * rng.standard_normal(x0.size)
    noise[sizes[0]:] *= 1e-2             # the bag's relative displacement: 1e-10 m
    # not on the boundary u2: the penalty platens' kink <g> sits within 1e-8 m of the
    # contact edge nodes (measured: 2 % on a few rows, also without the bag)
    noise[scene.platens.contact_dofs] = 0.0
    noise[fixed] = 0.0
    x0 += noise
    steps = np.full(x0.size, w_step)
    steps[sizes[0]:] = g_step
    J, Jfd = assembled_and_fd(P, x0, steps)
    return block_errors(J, Jfd, sizes, names, skip=fixed), scene.bag.interface_state()


def _assert_blocks(errors, floor=1e-12):
    """Every block whose norm is not round-off against the largest one (the W-row
    coupling to nothing but a vanishing gap) agrees to RTOL."""
    big = max(v[1] for v in errors.values())
    bad = {k: v for k, v in errors.items() if v[1] > floor * big and not v[0] < RTOL}
    assert not bad, "blocks off (rel error, |Jfd|, |J|): " + repr(bad)


@pytest.mark.parametrize("delta, slip_rotation", [(90.0, "tied"), (5.0, "tied"),
                                                   (5.0, "free")])
def test_soilbag_jacobian(delta, slip_rotation):
    errors, st = _compare(_soilbag(delta, slip_rotation=slip_rotation), 4e-4)
    print(delta, {k: f"{v[0]:.1e}" for k, v in errors.items()}, st["stick_fraction"])
    assert {("W", "W"), ("W", "bag_dG"), ("bag_dG", "W"), ("bag_dG", "bag_dG")} <= set(errors)
    if delta < 90:
        assert 0 < st["stick_fraction"] < 1      # stick and slip points
    _assert_blocks(errors)


def test_soilbag_jacobian_of_the_frictionless_limit():
    """delta = 0 (rotation free in slip): every point slips, and the truss is integrated
    on its 2 Gauss points per facet, the tie and the rotation tie on the nodal points."""
    errors, st = _compare(_soilbag(0.0, slip_rotation="free"), 4e-4)
    print({k: f"{v[0]:.1e}" for k, v in errors.items()}, st["stick_fraction"])
    assert {("W", "W"), ("W", "bag_dG"), ("bag_dG", "W"), ("bag_dG", "bag_dG")} <= set(errors)
    assert st["stick_fraction"] == 0.0
    _assert_blocks(errors)


def test_soilbag_jacobian_with_yielded_facets():
    """The same with a bag of sigma_limit 203 kPa, within the spread of its facet stresses
    at the increment (199 kPa mean, 206 kPa largest with sigma_limit 1 MPa, measured):
    the facets whose elastic stress passed the limit are in the yield set (their law
    capped, the tension sigma_limit t0 / lambda), the others elastic."""
    scene = _soilbag(0.0, slip_rotation="free", sigma_limit=2.03e5)
    errors, st = _compare(scene, 4e-4)
    yielded = scene.bag.yield_set.x.array
    print({k: f"{v[0]:.1e}" for k, v in errors.items()}, yielded.mean())
    assert 0.0 < yielded.mean() < 1.0                 # capped and elastic facets
    _assert_blocks(errors)


def test_soilbag_jacobian_with_blended_points():
    """Every point blended, on the increment of the delta = 5 case: the points that
    stuck lie on the stick branch of the blend, and some of those that slipped on its
    tanh branch (between 0.9 and 1 times the limit, not yet rounded to it)."""
    scene = _soilbag(5.0, cycling_points="blend")
    # a short increment, so that slipping points stay near the limit; the tanh's
    # curvature (its width is 0.1 L, a few hundred Pa, against k_t 1e-11 m = 1 Pa per
    # step) needs 4x shorter difference steps (measured: the bag block 1.1e-6 with the
    # default steps, 7e-8 with these)
    errors, st = _compare(scene, 4e-4, dlam=3e-7, blend_all=True, w_step=2.5e-10,
                          g_step=2.5e-12)
    bag = scene.bag
    trial = bag._points("trial")
    limit = bag._points("limit")
    excess = blend_excess(trial, limit)
    print({k: f"{v[0]:.1e}" for k, v in errors.items()}, np.sum(excess > 0),
          np.sum((excess > 0) & (excess < 4.6)))
    assert np.all(bag.blend_set.x.array == 1.0)
    assert np.sum(excess <= 0) > 0 and np.sum((excess > 0) & (excess < 4.6)) > 0
    _assert_blocks(errors)


def test_strip_jacobian_in_slip():
    P, bag = _strip(8)
    lam = 0.0
    for dlam in (2e-3, 1e-3):                   # the whole strip slips (s* > l)
        assert P.solve_increment(lam, dlam).converged
        lam += dlam
        P.commit()
    P.prepare(lam, 1e-4)
    P.dw.x.array[:] = 0.0
    for bc in P._dirichlet:
        bc.set(P.dw.x.array)
    snes, x, _, _ = P.snes_objects
    fem.petsc.assign(P.unknowns, x)
    sizes = block_sizes(P)
    fixed = dirichlet_dofs(P)
    x0 = x.getArray().copy()
    noise = 1e-10 * np.random.default_rng(1).standard_normal(x0.size)
    noise[fixed] = 0.0
    x0 += noise
    J, Jfd = assembled_and_fd(P, x0, np.full(x0.size, 1e-11))
    errors = block_errors(J, Jfd, sizes, ["W", "bag_dG"], skip=fixed)
    print({k: f"{v[0]:.1e}" for k, v in errors.items()})
    assert bag.interface_state()["stick_fraction"] == 0.0
    assert ("bag_dG", "bag_dG") in errors
    _assert_blocks(errors)


LIMIT_U2 = 1.5e-3       # m
LIMIT_RTOL = 0.03       # the frictionless and the interlocked bag differ by 20-30 % here


@functools.lru_cache(maxsize=None)
def _limit_case(items):
    return _limit_run(**dict(items))


def _limit_run(**kw):
    """History of the coarse soilbag (h = 2 cm) to u2 = 1.5 mm, the confinement kept (as
    in the Jacobian tests: released, it leaves the coarse mesh's sides at the tension
    cut-off, where delta = 0 stopped at u2 = 1 mm)."""
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0),
                         IntegratorSettings(polar=True))
    sm = build_mesh("rounded", h=0.02, geometry_degree=2)
    scene = Soilbag(sm, law, p_init=1e4, contact="penalty", confinement_release=None, **kw)
    hist, _ = scene.run(LIMIT_U2, StepControl(2.5e-4, 1e-6, 2.5e-4))
    st = hist[-1]
    return dict(F_v=st.F_v, p_v=st.p_v, sigma_bag=st.sigma_bag,
                sigma_bag_max=st.sigma_bag_max, L=st.L)


@pytest.mark.parametrize("reference, delta", [
    (dict(interface="frictionless"), 0.0),
    (dict(interface="interlocked", rotation_tie="penalty"), 90.0)])
def test_limits(reference, delta):
    """delta = 0 with free rotation in slip is the frictionless bag, full stick the
    interlocked one (F_v, p_v, the
    mean and largest bag stress, the bag length at u2 = 1.5 mm); the other limit is
    far off, so the comparison can tell them apart. (u2 at sigma_limit: the study,
    docs/frictional_interface.md.)"""
    def run(**kw):      # each run once per session (both limits use both references)
        return _limit_case(tuple(sorted(kw.items())))

    ref = run(**reference)
    got = run(interface="frictional", friction_angle=delta, slip_rotation="free")
    other = run(**(dict(interface="interlocked", rotation_tie="penalty")
                   if delta == 0 else dict(interface="frictionless")))
    print(f"delta = {delta}: {got}\n  reference {ref}\n  other limit {other}")
    for k in ("F_v", "p_v", "sigma_bag", "sigma_bag_max"):
        assert got[k] == pytest.approx(ref[k], rel=LIMIT_RTOL), k
    for k in ("F_v", "p_v"):
        assert abs(other[k] / ref[k] - 1) > 2 * LIMIT_RTOL, k   # the test tells them apart
    assert got["L"] == pytest.approx(ref["L"], rel=1e-3)


@needs_mpirun
@pytest.mark.parametrize("delta, reanchor", [(90.0, None), (0.0, None), (0.0, 0.0)])
def test_soilbag_on_two_ranks_equals_serial(delta, reanchor):
    """The frictional soilbag (tests/mpi/soilbag_short.py: h = 2 cm, u2 = 1 mm) on 1 and
    2 ranks: the bag's parent-mesh field, the history on the facet submesh (ghosts), the
    active-set check (delta = 0 with free rotation in slip: every point slips), the
    interface extremes and the tie's distance from the boundary searched over the facets
    of all ranks; and (``reanchor`` 0) the bag re-anchored at every commit, its search
    over the facets of all ranks."""
    import sys
    from pathlib import Path

    here = Path(__file__).parent
    sys.path.insert(0, str(here / "mpi"))
    from soilbag_short import run

    args = dict(interface="frictional", friction_angle=delta, contact="penalty")
    if delta == 0.0:
        # the frictionless limit; with the rotation tied in slip this case (confinement
        # kept, the law's default tension cut-off) stops at u2 = 0.625 mm, serially too
        args["slip_rotation"] = "free"
    if reanchor is not None:
        args["reanchor_fraction"] = reanchor
    serial = run(**dict(args))
    par = run_on_ranks([here / "mpi" / "soilbag_short.py",
                        *[f"{k}={v}" for k, v in args.items()]], timeout=900)
    assert par["ranks"] == 2
    if reanchor is not None:
        assert serial["reanchored"] > 0 and par["reanchored"] == serial["reanchored"]
    for key in ("F_v", "F_v_bottom", "T", "L", "sigma_bag_max", "dV_over_V0",
                "friction_max", "p_n_min", "tie_gap_error"):
        assert par[key] == pytest.approx(serial[key], rel=1e-6, abs=1e-9), key
    if delta == 0.0:
        # the search of the boundary gathers the facets of both ranks: δ = 0 slips, so
        # the tie is off the boundary by a measurable amount (full stick: 0)
        assert serial["tie_gap_error"] > 1e-7
    assert par["stick_fraction"] == serial["stick_fraction"]


def test_the_friction_limit_of_a_committed_state_has_its_own_external_pressure():
    """Intermediate delta (10 degrees) on the coarse soilbag: the run passes the second
    increment (it stopped there while the limit took the platens' pressure of the last
    converged state: the first residual of the next increment jumped by its change) and
    at every commit the limit's p_ext,n is the p_ext of the committed state, to the
    active-set tolerance, at the slipping points."""
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0),
                         IntegratorSettings(polar=True))
    sm = build_mesh("rounded", h=0.02, geometry_degree=2)
    scene = Soilbag(sm, law, p_init=1e4, contact="penalty", confinement_release=5e-3,
                    interface="frictional", friction_angle=10.0)
    bag = scene.bag
    mu = math.tan(math.radians(10.0))
    excess, slipping_points = [], []
    commit = bag.commit

    def checked_commit(problem):
        used = bag.p_ext_n.x.array.copy()
        slipping = bag.stick_set.x.array < 0.5
        commit(problem)     # takes the p_ext of the committed state, and its friction
        moved = mu * np.abs(bag.p_ext_n.x.array - used)
        tol = 1e-2 * np.maximum(np.abs(bag.fields["bag_friction_stress"].x.array), mu * 1e3)
        excess.append(float(np.max((moved / tol)[slipping], initial=0.0)))
        slipping_points.append(int(np.sum(slipping)))

    bag.commit = checked_commit
    hist, _ = scene.run(1.5e-3, StepControl(5e-4, 1e-6, 5e-4))
    assert hist[-1].u2 == pytest.approx(1.5e-3)
    assert sum(n > 0 for n in slipping_points) >= 3     # the check sees slipping points
    assert max(excess) <= 1.0 + 1e-9, excess


@pytest.mark.parametrize("slip_rotation, reaches", [("tied", True), ("free", False)])
def test_intermediate_delta_runs_through_the_release_of_the_start_pressure(
        slip_rotation, reaches):
    """delta = 20 degrees on the scene defaults at h = 2 cm (the start pressure released
    over the first mm), to u2 = 2.5 mm with points in slip: with the rotation tied in
    slip the run gets there; with the tie switched off at slipping points it stops
    within the release (measured: at u2 = 0.97 mm), so this test tells them apart."""
    from soilbag_fenicsx.scene_file import resolve_scene
    from soilbag_fenicsx.scenes.soilbag_build import build_soilbag

    built = build_soilbag(resolve_scene({
        "geometry": {"h": 0.02}, "platens": {"contact": "penalty"},
        "bag": {"interface": "frictional", "friction_angle": 20.0,
                "slip_rotation": slip_rotation}}))
    scene = built.scene
    u2 = 2.5e-3
    try:
        hist, _ = scene.run(u2, built.control)
        last = hist[-1]
    except StepSizeError:
        last = scene.history[-1]
    assert (last.u2 == pytest.approx(u2)) is reaches, last.u2
    if reaches:
        st = scene.bag.state()
        assert 0.0 < st["stick_fraction"] < 0.99
        assert st["slip_max"] > 100 * 2e5 / 1e11      # beyond the elastic slip
        # the largest mobilisation is taken over the points pressed onto the soil only:
        # at a point with p_n <= 0 and friction it is undefined (it was 1e300 there)
        now = scene.bag.interface_state()
        tau, p_n = scene.bag.interface_distribution()[:, 3:5].T
        pressed = p_n > 0
        assert np.any(~pressed & (np.abs(tau) > 0)), "no point that tells the rule apart"
        mu = math.tan(math.radians(20.0))
        assert now["mobilisation_max"] == pytest.approx(
            np.max(np.abs(tau[pressed]) / (mu * p_n[pressed])), rel=1e-12)


def test_the_active_set_check_at_the_points():
    """`switch_active_set` on one point of each kind (limit 100 Pa, tolerance 1 Pa): a
    stick point over the limit slips in the direction of its trial friction, one within
    it stays; a slip point whose trial falls below the limit in its direction sticks
    again, also on a reversal, but not where the limit vanishes; a blended point stays
    blended; and a point that has switched twice in the increment and would switch again
    is kept in stick or blended, uncounted (so that the passes end)."""
    stick = np.array([True, True, True, False, False, False, False, True, False])
    sign = np.array([0.0, 0.0, 0.0, 1.0, 1.0, -1.0, 1.0, 0.0, 0.0])
    blend = np.array([False] * 8 + [True])
    trial = np.array([150.0, -150.0, 99.5, 50.0, -200.0, -120.0, 50.0, 150.0, 500.0])
    limit = np.array([100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 0.5, 100.0, 100.0])
    switches = np.zeros(9, dtype=int)
    new_stick, new_sign, new_blend, flips = switch_active_set(stick, sign, blend, trial,
                                                              limit, 1.0, switches)
    assert new_stick.tolist() == [False, False, True, True, True, False, False, False, False]
    assert new_sign.tolist() == [1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 1.0, 0.0]
    assert new_blend.tolist() == [False] * 8 + [True]
    assert flips.tolist() == [True, True, False, True, True, False, False, True, False]
    # after two switches: a stick point over the limit and a slip point that wants to
    # stick are kept in stick or blended, neither counted; a point that keeps its state
    # is unaffected
    cycled = np.array([2, 2, 2])
    args = (np.array([True, False, False]), np.array([0.0, -1.0, 1.0]),
            np.zeros(3, dtype=bool), np.array([-150.0, -50.0, 150.0]),
            np.array([100.0] * 3), 1.0, cycled)
    kept = switch_active_set(*args)
    assert [a.tolist() for a in kept] == [[True, True, False], [0.0, 0.0, 1.0],
                                          [False, False, False], [False, False, False]]
    blended = switch_active_set(*args, cycling="blend")
    assert [a.tolist() for a in blended] == [[False, False, False], [0.0, 0.0, 1.0],
                                             [True, True, False], [False, False, False]]


def test_blended_friction():
    """The friction of a blended point (limit 100 Pa): the stick friction up to 90 Pa,
    then increasing towards the limit and never above it, with a continuous slope (C1),
    odd in the trial, and zero where the limit vanishes."""
    trial = np.linspace(-400.0, 400.0, 80001)
    tau = blended_friction(trial, np.full_like(trial, 100.0))
    below = np.abs(trial) <= 90.0
    assert np.array_equal(tau[below], trial[below])
    assert np.all(np.abs(tau) <= 100.0)
    assert np.all(np.diff(tau) >= 0.0)
    assert np.all(np.diff(tau[np.abs(trial) < 150.0]) > 0.0)     # tanh not yet 1 - 1e-5
    slope = np.diff(tau) / np.diff(trial)
    assert np.max(np.abs(np.diff(slope))) < 1e-3          # no kink at the onset
    assert np.allclose(tau, -tau[::-1])
    assert tau[-1] == pytest.approx(100.0, abs=1e-4 * 100.0)
    assert np.all(blended_friction(trial, np.zeros_like(trial)) == 0.0)


def test_the_active_set_a_commit_passes_on():
    """`committed_active_set` (limit 100 Pa): a blended point in the stick range sticks,
    one within 1e-4 of the limit slips in the direction of its trial, one in between
    stays blended; stick and slip points keep their state."""
    stick = np.array([False, False, False, True, False])
    sign = np.array([0.0, 0.0, 0.0, 0.0, -1.0])
    blend = np.array([True, True, True, False, False])
    trial = np.array([80.0, -200.0, 95.0, 50.0, -300.0])
    limit = np.full(5, 100.0)
    new_stick, new_sign, new_blend = committed_active_set(stick, sign, blend, trial, limit)
    assert new_stick.tolist() == [True, False, False, True, False]
    assert new_sign.tolist() == [0.0, -1.0, 0.0, 0.0, -1.0]
    assert new_blend.tolist() == [False, False, True, False, False]
    tau = blended_friction(trial[1:2], limit[1:2])
    assert abs(tau[0]) == pytest.approx(100.0, rel=2e-5)


def _arc_points(sm, x):
    """Mask of the points x (n, 2) strictly inside the four corner arcs of the rounded
    section (m), and the centre of each point's arc."""
    c1, r = sm.B0 / 2 - sm.r, sm.r
    centre = np.column_stack([np.sign(x[:, 0]) * c1,
                              np.where(x[:, 1] < sm.H0 / 2, r, sm.H0 - r)])
    d = x - centre
    inside = ((np.abs(np.linalg.norm(d, axis=1) - r) < 1e-9)
              & (np.abs(x[:, 0]) > c1 + 1e-9)
              & ((x[:, 1] < r - 1e-9) | (x[:, 1] > sm.H0 - r + 1e-9)))
    return inside, centre


def _gap_soilbag(h=0.005):
    """(mesh, `Soilbag`) with the frictional bag at delta = 0, free rotation in slip."""
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0),
                         IntegratorSettings(polar=True))
    sm = build_mesh("rounded", h=h, geometry_degree=2)
    return sm, Soilbag(sm, law, p_init=1e4, contact="penalty", confinement_release=None,
                       interface="frictional", friction_angle=0.0, slip_rotation="free")


def _gap_scene(h=0.005):
    sm, scene = _gap_soilbag(h)
    return sm, scene.bag


def _set_G(bag, G):
    bag.G_n.x.array[:] = G.ravel()
    bag.G_n.x.scatter_forward()


def _flat_slide(sm, bag, s):
    """(nodes of the bag's relative displacement, 2): the bottom flat's bag slid and
    stretched along itself, G1 = s (1 - (x1/c)^2) (m) with c the half length of the
    flat, zero elsewhere: a strain of -2 s x1 / c^2, up to 2 s / c at x1 = -c."""
    c = sm.B0 / 2 - sm.r
    xg = bag.G_n.function_space.tabulate_dof_coordinates()[:, :2]
    flat = (np.abs(xg[:, 1]) < 1e-12) & (np.abs(xg[:, 0]) <= c + 1e-12)
    G1 = np.where(flat, s * (1.0 - (xg[:, 0] / c) ** 2), 0.0)
    return np.column_stack([G1, np.zeros_like(G1)])


def test_the_gap_follows_the_arc_of_the_boundary():
    """A bag that slides along a corner arc by s = 1 mm (G the rotation of each arc node
    about the arc's centre) stays on the boundary: its gap is a few per cent of
    kappa s^2 / 2, the gap a tie to the tangent line gives it, and the search of the
    boundary (`tie_gap_error`) finds the nodes where the tie puts them."""
    sm, bag = _gap_scene()
    s = 1e-3
    xg = bag.G_n.function_space.tabulate_dof_coordinates()[:, :2]
    arc_g, centre = _arc_points(sm, xg)
    phi = s / sm.r
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    d = xg - centre
    _set_G(bag, np.where(arc_g[:, None], d @ rot.T - d, 0.0))
    x = bag.slip_n.function_space.tabulate_dof_coordinates()[:, :2]
    on_arc, _ = _arc_points(sm, x)
    g_N = bag._points("gap")
    tangent_line_gap = 0.5 * s**2 / sm.r
    ratio = np.max(np.abs(g_N[on_arc])) / tangent_line_gap
    error = bag.tie_gap_error()
    print(f"largest |g_N| / (kappa s^2 / 2) {ratio:.2e}, tie_gap_error {error:.2e} m")
    assert ratio < 0.05          # measured 0.030 (h = 0.5 cm); the tangent line: 1.01
    assert error < 0.05 * tangent_line_gap


def test_the_gap_follows_the_boundary_past_the_end_of_an_arc():
    """The bottom flat slid by s = 5 mm along itself towards the right-hand corner: its
    nodes within s of the corner now lie under the arc, off the boundary by
    r - sqrt(r^2 - e^2) (e how far past the arc's start; up to 0.64 mm). The tie's gap
    there (the height of the boundary over the flat's tangent line) is that distance
    within 2 % of the largest, and the search of the boundary agrees to 5 % (a circle of
    the flat's own curvature, zero, would give the gap 0: the error of the whole
    distance)."""
    sm, bag = _gap_scene()
    s, c1 = 5e-3, sm.B0 / 2 - sm.r
    xg = bag.G_n.function_space.tabulate_dof_coordinates()[:, :2]
    flat = (np.abs(xg[:, 1]) < 1e-12) & (np.abs(xg[:, 0]) <= c1 + 1e-12)
    _set_G(bag, np.where(flat[:, None], np.array([s, 0.0]), 0.0))
    D = bag.slip_n.function_space
    x = D.tabulate_dof_coordinates()[:, :2]
    cells = D.dofmap.list
    whole = np.zeros(len(x), dtype=bool)          # points of facets slid as a whole
    on_flat = (np.abs(x[:, 1]) < 1e-12) & (np.abs(x[:, 0]) <= c1 + 1e-12)
    whole[cells[np.all(on_flat[cells], axis=1)].ravel()] = True
    e = np.maximum(x[:, 0] + s - c1, 0.0)
    exact = np.where(whole, sm.r - np.sqrt(sm.r**2 - np.minimum(e, sm.r)**2), 0.0)
    g_N = bag._points("gap")
    error = bag.tie_gap_error()
    print(f"largest distance {exact.max():.3e} m, largest |g_N - distance| "
          f"{np.max(np.abs(g_N - exact)[whole]):.2e} m, tie_gap_error {error:.2e} m")
    assert exact.max() > 5e-4                     # the case has the signal it tests
    assert np.max(np.abs(g_N - exact)[whole]) < 0.02 * exact.max()    # measured 0.3 %
    # over all points, 3.4 % (h = 0.5 cm): the arc's first facet, slid at its first node
    # only, has there the normal of its own quadratic geometry, which differs from the
    # flat's by the kink of the P2 boundary at the arc's end (about 4e-3 rad: 5 mm x 4e-3)
    assert error < 0.05 * exact.max()


def test_the_tie_follows_the_moved_boundary():
    """The bottom flat slid by s = 5 mm along itself, then the mesh bent by
    u2 = a (1 - cos k x1) (a = 1 mm, k = 200 1/m: curvature up to a k^2 = 40 1/m, slope
    up to 0.2): the boundary then stands up to a k^2 s^2 / 2 = 0.5 mm off the tangent line
    at the distance s. The tie of the last re-tie (the flat of the start) misses by that
    much; re-tied to the moved mesh (`FrictionalBag._retie_gap`) it is within 5 % of it
    again, once the jump of its gap is taken out: by the increment's part of it, nothing
    at zero length (the committed gap), all of it after `RETIE_TRAVEL`."""
    from soilbag_fenicsx.fem.frictional_bag import RETIE_TRAVEL

    sm, bag = _gap_scene()
    s, a, k = 5e-3, 1e-3, 200.0
    xg = bag.G_n.function_space.tabulate_dof_coordinates()[:, :2]
    flat = (np.abs(xg[:, 1]) < 1e-12) & (np.abs(xg[:, 0]) <= sm.B0 / 2 - sm.r - s)
    _set_G(bag, np.where(flat[:, None], np.array([s, 0.0]), 0.0))
    before = bag.tie_gap_error()
    x = bag.X0.function_space.mesh.geometry.x   # the parent mesh
    x[:, 1] += a * (1.0 - np.cos(k * x[:, 0]))
    # the bend as the increment a commit ends: the tie of the last re-tie on the moved mesh
    bag.gap_n.x.array[:] = bag._points("gap")
    missed = bag.tie_gap_error()
    bag._retie = True
    errors = []
    for part in (0.0, 0.25, 1.0):
        bag._retie_gap(part * RETIE_TRAVEL)
        errors.append(bag.tie_gap_error())
    signal = 0.5 * a * k**2 * s**2
    print(f"tie_gap_error before the bend {before:.2e} m, after it {missed:.2e} m; re-tied "
          f"after 0, 1/4, all of RETIE_TRAVEL: " + ", ".join(f"{e:.2e}" for e in errors))
    assert before < 0.02 * signal              # the flat of the start: exact
    assert missed > 0.8 * signal               # the bend is the signal the test needs
    assert abs(errors[0] - missed) < 0.02 * missed
    assert 0.6 * missed < errors[1] < 0.9 * missed
    assert errors[2] < 0.05 * signal


def test_the_bag_unknowns_live_on_the_cells_along_the_bag():
    """G is a field of the cells with a bag facet, not of the whole mesh: on the 1 cm
    soilbag it has a small fraction of the displacement's nodes; the nodes off the bag
    facets are held (zero), the rest are the bag's; and `parent_nodes` finds each node's
    parent node: a smooth field interpolated into both spaces agrees there."""
    bag = _soilbag(20.0, h=0.01).bag
    Vg, Vp = bag.dG.function_space, bag._G_parent.function_space
    n_g, n_p = (V.dofmap.index_map.size_global for V in (Vg, Vp))
    print(f"G nodes {n_g} of {n_p}")
    assert n_g < 0.5 * n_p          # the whole mesh before: n_g = n_p
    nodes = parent_nodes(Vg, Vp, bag._cell_map)

    def field(x):
        return np.vstack([np.sin(7 * x[0]) + x[1], np.cos(5 * x[1]) * x[0]])

    g, p = fem.Function(Vg), fem.Function(Vp)
    g.interpolate(field)
    p.interpolate(field)
    gv, pv = g.x.array.reshape(-1, 2), p.x.array.reshape(-1, 2)
    assert np.abs(gv - pv[nodes]).max() < 1e-12 * np.abs(pv).max()
    # every node is either held at zero or a node of a bag facet
    held = np.zeros(gv.shape[0], dtype=bool)
    held[bag.dirichlet[0].dof_indices()[0] // Vg.dofmap.bs] = True   # unrolled indices
    facets = _measure_facets(bag.ds, bag.X0.function_space.mesh)
    on = np.zeros(pv.shape[0], dtype=bool)
    on[fem.locate_dofs_topological(Vp, 1, facets)] = True
    assert np.array_equal(held, ~on[nodes])
    assert 0 < (~held).sum() < held.size


def test_reanchoring_keeps_the_bag():
    """The bottom flat's bag slid and stretched along itself (G1 = s (1 - (x1/c)^2), s =
    5 mm, up to a strain of 2 s / c = 6 %: 32 MPa), with an elastic slip of 1 um at
    every point, re-anchored onto the soil points it lies over (`_reanchor`): its length,
    mean and extreme stresses and the tie's gap stay (to the error of the quadratic
    facets), the trial friction stays at every point, G is taken out (the bag material
    at each point is now the one over it: X0 moved by the slide), and the slip of the
    outputs is still the material's displacement along the flat."""
    sm, bag = _gap_scene()
    s, c = 5e-3, sm.B0 / 2 - sm.r
    _set_G(bag, _flat_slide(sm, bag, s))
    g_T = bag._points("bag_relative_tangential_displacement")
    bag.slip_n.x.array[:] = g_T - 1e-6
    before = bag.truss_state()
    trial = bag._points("trial")
    gap = bag.tie_gap_error()
    bag._reanchor(*bag._point_geometry())
    after = bag.truss_state()
    print({k: (before[k], after[k]) for k in before})
    assert bag.reanchored == 1
    assert before["sigma_bag_max"] > 2e7                 # the case has the signal
    for k in ("L", "sigma_bag", "T"):               # over the whole bag (measured 1e-7)
        assert after[k] == pytest.approx(before[k], rel=1e-6), k
    # the facet means are over other pieces of the material now (the facets cut the slid
    # bag elsewhere): within the stress gradient E 2 s / c^2 over half a facet (measured
    # 2.1e4 Pa of the 4e5 Pa bound)
    bound = bag.material.E * 2.0 * s / c**2 * 0.5 * 0.005
    for k in ("sigma_bag_min", "sigma_bag_max"):
        assert abs(after[k] - before[k]) < bound, k
    assert np.allclose(bag._points("trial"), trial, rtol=1e-6, atol=1e-6 * np.abs(trial).max())
    assert np.abs(bag.G_n.x.array).max() < 1e-3 * s
    assert bag.tie_gap_error() < 1e-9 + gap
    x = bag._current_point_coordinates()
    X0 = np.column_stack([bag._points(f"X0{i + 1}") for i in range(2)])
    # the outputs' slip (`interface_distribution`): g_T since the re-anchoring plus the
    # carried one
    g_T_total = bag._points("bag_relative_tangential_displacement") + bag.slip_carried.x.array
    moved = (np.abs(x[:, 1]) < 1e-12) & (np.abs(x[:, 0]) < c - s)
    assert np.abs(X0[moved, 0] - x[moved, 0]).max() > 0.5 * s
    assert np.allclose(g_T_total[moved], x[moved, 0] - X0[moved, 0], atol=1e-9)


def test_a_commit_takes_the_plastic_strain_of_its_iterate():
    """An increment that slides the bottom flat's bag along itself (dG1 = s (1 -
    (x1/c)^2), s = 8 mm: a strain up to 2 s / c = 8.9 %, 47 MPa, below sigma_limit =
    70 MPa) committed: no plastic strain, and the committed state (G_n with the
    increment, dG = 0) has the bag stresses of the iterate. Taken after G_n had the
    increment, the plastic strain was that of G_n + dG, twice the slide (17.8 % of
    strain, 4.7 % over the yield strain at the ends of the flat)."""
    sm, scene = _gap_soilbag()
    bag = scene.bag
    bag.residuals(scene.problem)          # the forms of the friction the commit reads
    s, c = 8e-3, sm.B0 / 2 - sm.r
    bag.dG.x.array[:] = _flat_slide(sm, bag, s).ravel()
    bag.dG.x.scatter_forward()
    iterate = bag.truss_state()
    assert iterate["sigma_bag_max"] > 4e7                  # the case has the signal
    assert 2 * 2 * s / c > bag.material.sigma_limit / bag.material.E
    bag.commit(scene.problem)
    assert bag.eps_p.x.array.max() == 0.0
    bag.dG.x.array[:] = 0.0
    committed = bag.truss_state()
    for k in ("L", "sigma_bag", "sigma_bag_min", "sigma_bag_max", "T"):
        assert committed[k] == pytest.approx(iterate[k], rel=1e-12), k


YIELD_SIGMA_LIMIT = 3.0e6      # Pa: reached at u2 of about 2.5 mm


@functools.lru_cache(maxsize=None)
def _to_sigma_limit(interface):
    """(u2 at sigma_limit in m, F_v there in N/m, the mean and the smallest facet stress
    in Pa of the first increment at or past it) of the coarse soilbag (h = 2 cm, confinement kept) with a bag of
    sigma_limit 3 MPa, run to u2 = 3.5 mm or to where the necking bag stops it: the
    frictionless bag, or the frictional one at delta = 0 with free rotation in slip."""
    from soilbag_fenicsx.soilbag_report import history_limit_u2

    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0),
                         IntegratorSettings(polar=True))
    sm = build_mesh("rounded", h=0.02, geometry_degree=2)
    kw = (dict(friction_angle=0.0, slip_rotation="free") if interface == "frictional"
          else {})
    scene = Soilbag(sm, law, p_init=1e4, contact="penalty", confinement_release=None,
                    interface=interface, bag=BagParameters(sigma_limit=YIELD_SIGMA_LIMIT),
                    **kw)
    try:
        scene.run(3.5e-3, StepControl(2.5e-4, 1e-6, 2.5e-4, limit_step=5e-5))
    except StepSizeError:        # the yielded bag necks past its limit
        pass
    hist = scene.history
    u = history_limit_u2(hist, YIELD_SIGMA_LIMIT)
    F = float(np.interp(u, [st.u2 for st in hist], [st.F_v for st in hist]))
    first = next(st for st in hist if st.u2 >= u)
    return u, F, first.sigma_bag, first.sigma_bag_min


def test_delta_zero_reaches_sigma_limit_with_the_frictionless_bag():
    """delta = 0 reaches sigma_limit where the frictionless bag does (u2 and F_v there),
    with the bag's mean stress at the limit (the frictionless bag's is uniform; at this
    mesh the facets of the frictional bag spread by 4 % there, measured). The
    increments are 0.25 mm long, the limit is approached in steps of 0.05 mm.
    Measured: 1.8652 against 1.8696 mm, F_v 35.09 against 35.07 kN/m (the same with
    the truss law capped everywhere: this mesh does not show the falling branch the
    yield set keeps Newton off, `test_the_yield_set`)."""
    u_ref, F_ref, _, _ = _to_sigma_limit("frictionless")
    u, F, mean, bottom = _to_sigma_limit("frictional")
    print(f"frictionless: u2 {u_ref}, F_v {F_ref}; delta = 0: u2 {u}, F_v {F}, "
          f"sigma_bag {mean} (min {bottom})")
    assert u_ref is not None and u is not None
    assert u == pytest.approx(u_ref, abs=5e-5)
    assert F == pytest.approx(F_ref, rel=0.02)
    assert mean == pytest.approx(YIELD_SIGMA_LIMIT, rel=LIMIT_RTOL)


def test_the_yield_set():
    """The bottom flat's bag stretched along itself (G1 = s (1 - (x1/c)^2), s = 12 mm: a
    strain up to 2 s / c = 13.3 %, beyond the yield strain 13.1 % near x1 = -c): off the
    yield set the truss law is elastic (above sigma_limit there, with the tension of
    the elastic branch, not the capped sigma_limit t0 / lambda of the falling one); the
    onset check adds exactly the facets with a point above the limit, whose stress is
    then capped, and leaves the rest as they were; a second check adds none."""
    sm, bag = _gap_scene()
    _set_G(bag, _flat_slide(sm, bag, 12e-3))
    limit = bag.material.sigma_limit
    elastic = bag._truss_points("bag_stress")
    over = elastic.max(axis=1) > limit
    assert 0 < over.sum() < 0.1 * over.size            # the case has the signal
    assert bag.yield_set.x.array.max() == 0.0
    assert bag._yield_onset()
    D = bag.slip_n.function_space
    in_set = bag.yield_set.x.array[D.dofmap.list[:over.size]]
    assert np.array_equal(in_set.min(axis=1) > 0.5, over)
    assert np.array_equal(in_set.max(axis=1) > 0.5, over)
    capped = bag._truss_points("bag_stress")
    assert np.allclose(capped, np.minimum(elastic, limit), rtol=1e-12, atol=0.0)
    assert not bag._yield_onset()
