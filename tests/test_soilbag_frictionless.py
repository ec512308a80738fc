"""Frictionless soilbag: bag law, bag coupling Jacobian, global equilibrium."""

import numpy as np
import pytest

from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.material import HypoplasticLaw, IntegratorSettings, LinearCosseratElastic
from soilbag_fenicsx.material.truss import BagParameters
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag, step_control
from fd_jacobian import central_difference_jacobian  # noqa: E402
from mpi_run import needs_mpirun, run_on_ranks  # noqa: E402


def test_truss_law_elastic_ideally_plastic_no_compression():
    bag = BagParameters()
    L_free = 1.0
    eps_y = bag.sigma_limit / bag.E
    assert bag.stress(0.99, L_free, 0.0) == 0.0                          # no compression
    assert bag.stress(1.0 + 0.5 * eps_y, L_free, 0.0) == pytest.approx(0.5 * bag.sigma_limit)
    assert bag.stress(1.0 + 3 * eps_y, L_free, 0.0) == pytest.approx(bag.sigma_limit)
    eps_p = bag.plastic_strain(1.0 + 3 * eps_y, L_free, 0.0)
    assert eps_p == pytest.approx(2 * eps_y)
    # unloading from the plastic state is elastic with the same modulus
    assert bag.stress(1.0 + 2.5 * eps_y, L_free, eps_p) == pytest.approx(0.5 * bag.sigma_limit)
    # incompressible cross section: t L = t0 L_free
    assert bag.thickness(1.1, 1.0) * 1.1 == pytest.approx(bag.t)
    for update in (True, False):
        b = BagParameters(update_section=update)
        Lf = b.free_length(0.9, 500.0)
        assert b.tension(0.9, Lf, 0.0) == pytest.approx(500.0)


@pytest.mark.parametrize("name", ["E", "t", "sigma_limit"])
def test_bad_bag_parameters(name):
    with pytest.raises(ValueError, match=name):
        BagParameters(**{name: -1.0})


def _stadium_scene(coupling="lagrange"):
    sm = build_mesh("stadium", B0_star=0.10, H0=0.05, h=0.0125)
    law = LinearCosseratElastic.fluid(1e7, shear_ratio=1e-2, micropolar=False)
    return Soilbag(sm, law, p_init=1e4, initial="pretensioned", bag_coupling=coupling,
                   bag=BagParameters(update_section=True))


def test_bag_coupling_jacobian_matches_finite_differences():
    """Block Jacobian (soil, T, L) of the Lagrange bag coupling against differences."""
    scene = _stadium_scene()
    P = scene.problem
    P.prepare(0.0, 1e-4)
    snes, x, b, A = P.snes_objects
    from dolfinx import fem

    rng = np.random.default_rng(3)
    P.dw.x.array[:] = 1e-6 * rng.standard_normal(P.dw.x.array.size)
    for bc in P._dirichlet:          # prescribed values exact: no lifting terms in F(x)
        bc.set(P.dw.x.array)
    fem.petsc.assign(P.unknowns, x)
    x0 = x.getArray().copy()
    x0[P.w_owned_size] += 50.0       # T off its equilibrium value
    x.setArray(x0)
    snes.computeFunction(x, b)
    snes.computeJacobian(x, A)
    J = A.convert("dense").getDenseArray()
    n = x0.size
    Jfd = central_difference_jacobian(
        snes, x, b, x0, lambda j: 1e-9 if j < P.w_owned_size else 1e-6 * max(1.0, abs(x0[j])))
    # Dirichlet rows are identity in J but not in the raw residual differences
    free = np.ones(n, bool)
    for bc in P._dirichlet:
        dofs, _ = bc.dof_indices()
        free[dofs] = False
    err = np.abs(J - Jfd)[np.ix_(free, free)].max() / np.abs(Jfd).max()
    assert err < 1e-6


@pytest.fixture(scope="module")
def coarse_hypoplastic_run():
    sm = build_mesh("rounded", h=0.02)
    law = HypoplasticLaw(settings=IntegratorSettings(polar=False))
    scene = Soilbag(sm, law, p_init=1e4, confinement_release=None)
    hist, log = scene.run(0.001, StepControl(2.5e-4, 1e-6, 5e-4))
    return scene, hist, log


def test_soilbag_global_equilibrium_and_bag_consistency(coarse_hypoplastic_run):
    scene, hist, log = coarse_hypoplastic_run
    last = hist[-1]
    assert last.u2 == pytest.approx(0.001)
    # top and bottom platen forces balance (no body force)
    # exact to solver tolerance (regression: junction vertices of flats and corners were
    # counted twice, which left a 1 % imbalance at u2 = 7 mm)
    assert abs(last.F_v_bottom / last.F_v - 1) < 1e-6
    # the uniform tension is the bag law at the current perimeter
    bag = scene.bag
    assert last.T == pytest.approx(float(bag.material.tension(last.L, bag.L_free, bag.eps_p)),
                                   rel=1e-9)
    dl = np.array([s.dL_over_L0 for s in hist])
    assert np.all(np.diff(dl[1:]) > 0) and last.sigma_bag > 0
    assert abs(last.dV_over_V0) < 0.01
    assert max(r["iterations"] for r in log.rows if r["converged"]) <= 8


@needs_mpirun
def test_soilbag_on_two_ranks_equals_serial():
    """Block problem (soil, real-space bag unknowns) with VI contact bounds on 2 ranks."""
    import sys
    from pathlib import Path

    here = Path(__file__).parent
    sys.path.insert(0, str(here / "mpi"))
    from soilbag_short import run

    serial = run()
    par = run_on_ranks([str(here / "mpi" / "soilbag_short.py")], timeout=900)
    assert par["ranks"] == 2
    for key in ("F_v", "F_v_bottom", "T", "L", "dV_over_V0", "contact_top"):
        assert par[key] == pytest.approx(serial[key], rel=1e-7, abs=1e-12), key


def test_lagrange_and_lagged_penalty_bag_couplings_agree():
    """Same increments, same solution; the lagged penalty converges only linearly.
    Both are solved to the tight floor tolerance (residual_tolerance = 0): with the
    default 1e-6 F_v the linearly converging penalty stops 3e-6 away. The point
    integrator adapts at every iterate (the same law of the increment on both paths)."""
    out = {}
    for coupling in ("lagrange", "penalty"):
        sm = build_mesh("rounded", h=0.02)
        scene = Soilbag(sm, HypoplasticLaw(settings=IntegratorSettings(polar=False)),
                        p_init=1e4, confinement_release=None, bag_coupling=coupling,
                        residual_tolerance=0.0)
        # sub-steps adapted afresh at every iterate: the two Newton paths differ, so kept
        # schedules would differ too, and the two solutions agree only to the kernel
        # tolerance (F_v 2.3e-5 apart measured)
        scene.problem.material_points.reuse_schedule = False
        hist, log = scene.run(5e-4, StepControl(1e-4, 1e-7, 1e-4, grow=1.0))
        out[coupling] = (hist[-1], max(r["iterations"] for r in log.rows))
    (a, it_a), (b, it_b) = out["lagrange"], out["penalty"]
    assert b.F_v == pytest.approx(a.F_v, rel=1e-6)
    assert b.T == pytest.approx(a.T, rel=1e-6)
    assert it_a <= 5 < it_b          # measured: 4 against about 20


def test_confinement_release_ramps_the_confining_pressure_to_zero():
    import dataclasses

    from soilbag_fenicsx.fem.load_program import LoadProgram
    from soilbag_fenicsx.material import QUARTZ_SAND

    sm = build_mesh("rounded", h=0.02)
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0))
    scene = Soilbag(sm, law, p_init=1e4)       # the default release: over 1 mm
    P = scene.problem
    (load,) = P.pressures
    # the release follows the platen's u2 (here lambda, the travel of a compression)
    scene.platens.set_segment(LoadProgram.compression(0.002).segment(0, 0.0, 0.0, 0.0))
    for lam, expected in ((0.0, 1e4), (5e-4, 5e3), (2e-3, 0.0)):
        P.prepare(lam, 0.0)
        assert float(load.constant.value) == pytest.approx(expected)


def _frictionless_scene(h, p_cut, u2_end, **options):
    """Polar quartz sand, p_init = 10 kPa, tension cut-off p_cut (Pa), run to u2_end;
    returns the scene and the StepSizeError that stopped it (or None)."""
    import dataclasses

    from soilbag_fenicsx.fem.stepping import StepSizeError
    from soilbag_fenicsx.material import QUARTZ_SAND

    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=p_cut))
    if p_cut == 0:      # the law without cut-off cannot release the confinement
        options.setdefault("confinement_release", None)
    scene = Soilbag(build_mesh("rounded", h=h), law, p_init=1e4, **options)
    try:
        scene.run(u2_end, step_control())
        return scene, None
    except StepSizeError as err:
        return scene, err


def _frictionless_run(h, p_cut, u2_end):
    scene, err = _frictionless_scene(h, p_cut, u2_end)
    return scene.history, err


def _u2_at_sigma_limit(hist):
    from soilbag_fenicsx.soilbag_report import history_limit_u2

    return history_limit_u2(hist, BagParameters().sigma_limit)


def _tensile_reaction(scene):
    """Largest tensile nodal reaction (N/m) of the last increment over all boundary u2
    dofs on a platen, recomputed from the residual (independent of the history column)."""
    from dolfinx import fem

    P = scene.problem
    U2 = P.u_space(1)
    V2, _ = U2.collapse()
    w, v = fem.locate_dofs_topological((U2, V2), 1, scene.sm.facet_tags.indices)
    owned = w < P.w_owned_size
    w, v = w[owned], v[owned]
    r = P.residual_at_solution()[w]
    x2 = V2.tabulate_dof_coordinates()[v, 1]      # the mesh has moved: end positions
    H = scene.H0 - scene.history[-1].u2
    top, bottom = np.abs(x2 - H) < 1e-7 * H, np.abs(x2) < 1e-7 * H
    pulls = np.concatenate([r[top], -r[bottom]])
    return max(pulls.max(initial=0.0), 0.0)


def test_coarse_frictionless_run_reaches_sigma_limit():
    """The whole thesis loading on a 2 cm mesh (252 cells, about 10 s): the bag yields at
    u2 of 1.5-2.2 cm (thesis FE 1.9 cm; measured 1.86 cm here, 1.88 cm at h = 1 cm) and
    then stays at sigma_limit; the platen forces balance throughout."""
    scene, err = _frictionless_scene(0.02, 100.0, 0.022)
    hist = scene.history
    assert err is None
    # every boundary point is a unilateral candidate: no contact reaction pulls, at any
    # increment, beyond the Newton tolerance (1e-6 F_v); the flats were glued before
    # (tensile nodal reactions of up to 1.4 kN/m on their ends)
    assert all(s.contact_tension <= 1e-6 * max(s.F_v, 1.0) for s in hist)
    assert _tensile_reaction(scene) <= 1e-6 * hist[-1].F_v
    u2_limit = _u2_at_sigma_limit(hist)
    assert u2_limit is not None and 0.015 < u2_limit < 0.022
    after = [s for s in hist if s.u2 >= u2_limit]
    assert all(s.sigma_bag == pytest.approx(BagParameters().sigma_limit, rel=1e-9) for s in after)
    assert all(abs(s.F_v_bottom / s.F_v - 1) < 1e-6 for s in hist[1:])
    # measured -2.18 % here with 0.5 mm steps (-1.42 % at h = 1 cm, -1.24 % at 0.2 cm).
    # The bound was 2 % while steps of up to 2 mm were allowed: they gave -1.3 % on this
    # coarse mesh (and F_v 2 % lower), while at h = 1 cm 0.25-2 mm steps agree to 0.05 %
    assert abs(hist[-1].dV_over_V0) < 0.025


@pytest.mark.slow
def test_tension_cutoff_carries_the_1cm_mesh_to_sigma_limit():
    """Regression for the stop at u2 = 5-7 mm: without the cut-off, points in the wedge
    where a corner leaves a platen reach zero stress and the run stops before 1 cm; with
    p_cut = 100 Pa it reaches sigma_limit (measured 1.87 cm, thesis 1.9 cm). About 4 min."""
    hist, err = _frictionless_run(0.01, 0.0, 0.012)
    assert err is not None and hist[-1].u2 < 0.012
    hist, err = _frictionless_run(0.01, 100.0, 0.02)
    assert err is None
    assert 0.017 < _u2_at_sigma_limit(hist) < 0.02


def _bottom_penetration(scene):
    """Largest penetration (m) of a boundary vertex into the bottom platen (the mesh has
    moved to the last converged state)."""
    _, y = scene.platens.heights()
    return float(-y.min())


def test_penalty_platens_approach_the_vi_contact():
    """1 cm mesh to u2 = 2.6 cm: after the bag yields, a rolling corner presses on the
    bottom platen beyond the prescribed flats' ends (from about 2.2 cm; on the 2 cm mesh
    with 0.5 mm steps no corner node reaches a platen before 3 cm). The VI contact does not
    penetrate; the penalty (k in Pa/m) penetrates by k^-1 times a local pressure (measured
    k * penetration = 3.2 and 7.9 MPa at the corner, p_v = 1.66 MPa), and its F_v and T
    agree with the VI values. Measured F_v differences: 3.2e-3 (k = 1e10) and 1.9e-3
    (k = 1e11), T 4.9e-4 and 3.3e-4. They hardly shrink with k: past the bag's yield and
    with localized bands the path matters more than the penetration, so the check is a
    bound, not a rate. (Until the step control got its 0.5 mm maximum the test ran the
    2 cm mesh to 2.2 cm with up to 2 mm steps, where a corner touched, and bounded the F_v
    difference by 5e-4; that agreement belonged to the coarse path.)"""
    vi, err = _frictionless_scene(0.01, 100.0, 0.026)
    assert err is None and _bottom_penetration(vi) < 1e-12
    a = vi.history[-1]
    errors = []
    # the flats are penalty candidates too (they carry most of F_v): k = 1e10 Pa/m left
    # 1 % in F_v there, so the compared stiffnesses are 1e11 and 1e12
    for k in (1e11, 1e12):
        pen, err = _frictionless_scene(0.01, 100.0, 0.026, contact="penalty", contact_penalty=k)
        assert err is None
        b = pen.history[-1]
        # regression: the penalty integral took the quadrature degree of the terms it was
        # merged with in the residual, but not in the force form (imbalance 6.5e-5 to
        # 3.7e-4 of F_v, growing with k); one explicit degree for both
        assert abs(b.F_v_bottom / b.F_v - 1) < 1e-6
        assert pen.platens.forces()[1] > 0                       # compressive contact
        assert 0 < _bottom_penetration(pen) < 10 * a.p_v / k     # k^-1 x a local pressure
        assert b.F_v == pytest.approx(a.F_v, rel=5e-3)
        assert b.T == pytest.approx(a.T, rel=1e-3)
        errors.append(abs(b.F_v / a.F_v - 1))
    assert errors[1] < errors[0]                 # the penalty tends to the exact contact


def test_report_table_and_summary_share_one_u2_at_sigma_limit():
    """The thesis table of `soilbag report` took the first increment at the limit (1.89 cm
    for a run whose summary said 1.87 cm); both now use `limit_u2`."""
    from soilbag_fenicsx.soilbag_report import _cm, limit_u2, thesis_table

    u2 = np.array([0.0, 0.017, 0.018, 0.020])
    sig = np.array([0.0, 60e6, 65e6, 70e6])
    hist = {"u2": u2, "sigma_bag_max": sig, "dV_over_V0": np.zeros(4),
            "p_v": np.ones(4)}
    row = next(line for line in thesis_table(hist, None, 70e6, "frictionless")
               if "reaches sigma_limit" in line)
    assert f"| {_cm(limit_u2(u2, sig, 70e6))} |" in row and _cm(0.019) in row


def test_u2_at_sigma_limit_is_interpolated_within_the_increment():
    """The stress is capped at the limit: the crossing is extrapolated with the slope of
    the increment before, clipped to the increment."""
    from types import SimpleNamespace

    from soilbag_fenicsx.soilbag_report import history_limit_u2 as limit_u2

    def hist(*pairs):
        return [SimpleNamespace(u2=u, sigma_bag_max=s) for u, s in pairs]

    # 60 -> 65 MPa over 1 mm: 70 MPa is 1 mm after 0.018, inside (0.018, 0.020]
    assert limit_u2(hist((0.0, 0.0), (0.017, 60e6), (0.018, 65e6), (0.020, 70e6)),
                    70e6) == pytest.approx(0.019)
    # a steep slope before: the crossing is clipped to the start of the increment
    assert limit_u2(hist((0.0, 0.0), (0.017, 10e6), (0.018, 69.9e6), (0.020, 70e6)),
                    70e6) == pytest.approx(0.018, abs=1e-5)
    # a flat slope: clipped to its end
    assert limit_u2(hist((0.0, 0.0), (0.017, 64.9e6), (0.018, 65e6), (0.020, 70e6)),
                    70e6) == pytest.approx(0.020)
    assert limit_u2(hist((0.0, 0.0), (0.018, 60e6)), 70e6) is None


def test_p_init_at_or_below_the_tension_cutoff_is_rejected():
    """Regression (the stability table of docs/stability.md): p_init = p_cut = 100 Pa put every point at the
    cut-off apex (zero tangent) and the run failed at u2 = 0.7 mm on DIVERGED_MAX_IT."""
    import dataclasses

    from soilbag_fenicsx.material import QUARTZ_SAND

    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0))
    with pytest.raises(ValueError, match="p_cut"):
        Soilbag(build_mesh("rounded", h=0.04), law, p_init=100.0)


@pytest.mark.parametrize("interface", ["frictionless", "interlocked"])
def test_the_first_increment_at_sigma_limit_is_at_most_limit_step_long(interface):
    """A bag of sigma_limit = 8 MPa on the 2 cm mesh, 0.5 mm steps: without
    ``limit_step`` the increment that first reaches the limit is longer than 0.1 mm;
    with ``limit_step`` = 0.1 mm it is retried with half steps (the bag's own stress of
    the iterate, `iterate_stress_max`) until the first state at the limit is at most
    0.1 mm beyond the one before it. Both runs bracket one crossing (their intervals
    overlap) and the states before the coarse run's bracket are the same. The runs end
    at 4.5 mm, shortly after the limit: beyond it the bag yields and, on this coarse
    mesh, the response depends on the step sequence (docs/soilbag.md, "The increment
    after the release")."""
    import dataclasses

    from soilbag_fenicsx.material import QUARTZ_SAND
    from soilbag_fenicsx.scenes.soilbag import LIMIT_FRACTION

    bag = BagParameters(sigma_limit=8e6)
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0))
    limit_step = 1e-4
    runs = {}
    for step in (0.0, limit_step):
        scene = Soilbag(build_mesh("rounded", h=0.02), law, p_init=1e4, bag=bag,
                        interface=interface)
        hist, _ = scene.run(0.0045, step_control(5e-4, 5e-4, limit_step=step))
        at = next(i for i, st in enumerate(hist)
                  if st.sigma_bag_max >= LIMIT_FRACTION * bag.sigma_limit)
        runs[step] = (hist, at)
    (coarse, i), (fine, j) = runs[0.0], runs[limit_step]
    assert coarse[i].u2 - coarse[i - 1].u2 > 2 * limit_step
    assert fine[j].u2 - fine[j - 1].u2 <= limit_step * (1 + 1e-9)
    assert fine[j - 1].u2 < coarse[i].u2 and coarse[i - 1].u2 < fine[j].u2
    assert fine[j - 1].u2 >= coarse[i - 1].u2
    assert [st.F_v for st in fine[:i]] == pytest.approx([st.F_v for st in coarse[:i]],
                                                        rel=1e-9)
