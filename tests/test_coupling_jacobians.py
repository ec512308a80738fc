"""Every coupling's assembled block Jacobian against central differences of the whole
assembled residual, block by block.

The soil is the polar hypoplastic law on a coarse curved-cell soilbag (h = 4 cm) under a
confining follower pressure of 10 kPa. Each scene is compressed by 1 mm with a low bag limit stress (1 MPa), so that the bag is
stretched and yielded (the interlocked bag partly: highest on the flats, elastic
elsewhere) and both platens are in contact; the next increment (0.1 mm) is solved, and
the comparison is made at that converged increment plus a small random perturbation.
Each block (soil and rotation field W, the bag's real-space tension and length, the
rotation-tie multiplier, the fill pressure) is compared against its own norm: a wrong
quadrature degree of a boundary form (UFL estimates a different one for the residual and
its derivative) was measured to leave 2 % on the interlocked bag's corner rows while the
soil block hid it. The frictionless penalty bag leaves one known term out of its Jacobian,
the rank-one stiffness T_bag'(L) dL x dL; its test checks that this is all it leaves out.
"""

import dataclasses

import numpy as np
import pytest

from soilbag_fenicsx.fem.fluid import IncompressibleFill
from soilbag_fenicsx.fem.load_program import LoadProgram, Stage
from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.material import (QUARTZ_SAND, HypoplasticLaw, IntegratorSettings,
                                      LinearCosseratElastic)
from soilbag_fenicsx.material.truss import BagParameters
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag
from block_jacobian import assembled_and_fd, block_errors, solved_increment

SIGMA_LIMIT = 1.0e6     # Pa: reached by the bag within the first 1 mm at h = 4 cm
RTOL = 1e-6             # per block; measured 1e-11 .. 3e-8 with the explicit degrees
W_STEP = 1e-9           # m (rad): truncation and round-off both below 1e-7 there


def _hypoplastic_scene(**kw):
    """The confinement is kept (a follower pressure, itself a boundary form under test):
    released, it leaves the coarse mesh's side cells near zero stress, where the next
    increment is not a smooth function of the iterate."""
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0),
                         IntegratorSettings(polar=True))
    sm = build_mesh("rounded", h=0.04, geometry_degree=2)
    kw.setdefault("bag", BagParameters(sigma_limit=SIGMA_LIMIT))
    return Soilbag(sm, law, p_init=1e4, confinement_release=None, **kw)


def _fluid_scene():
    sm = build_mesh("stadium", B0_star=0.30, H0=0.10, h=0.04, geometry_degree=2)
    G = 1.0e4
    law = LinearCosseratElastic(lam=0.0, G=G, Gc=G, B=G * 1e-6, micropolar=False)
    scene = Soilbag(sm, law, p_init=100.0, initial="pretensioned",
                    bag=BagParameters(update_section=False))
    IncompressibleFill(scene.problem)
    return scene


def _compare(scene, dlam=1e-4, seed=0, shear=False):
    """Block errors at the converged next increment (plus noise) and the pieces used;
    ``shear``: that increment moves the top platen sideways by dlam with F_v held."""
    hist, _ = scene.run(0.001, StepControl(5e-4, 1e-6, 5e-4))
    assert hist[-1].u2 == pytest.approx(0.001)
    assert hist[-1].contact_top > 0 and hist[-1].contact_bottom > 0
    P = scene.problem
    lam0 = hist[-1].u2
    if shear:
        program = LoadProgram([Stage(u2=lam0), Stage(F_v=hist[-1].F_v, u1=0.002)], lam0)
        scene.platens.set_segment(program.segment(1, lam0, 0.0, lam0))
    x0, sizes, names, fixed = solved_increment(scene, lam0, dlam)
    noise = 1e-8 * np.random.default_rng(seed).standard_normal(sizes[0])
    noise[fixed] = 0.0          # Dirichlet entries stay at their values (lifting)
    x0[: sizes[0]] += noise
    steps = np.full(x0.size, W_STEP)
    offset = sizes[0]
    for name, size in zip(names[1:], sizes[1:]):
        # real-space and multiplier unknowns: relative steps; the platen's position (m)
        # as the displacements (a larger step would cross stick-slip kinks)
        block = x0[offset:offset + size]
        steps[offset:offset + size] = (W_STEP if name == "platen_u2"
                                       else 1e-7 * max(np.abs(block).max(), 1.0))
        offset += size
    J, Jfd = assembled_and_fd(P, x0, steps)
    return J, Jfd, sizes, names, fixed, hist


def _assert_blocks(errors, expected):
    assert set(errors) == set(expected), f"blocks {sorted(errors)}"
    bad = {k: v for k, v in errors.items() if not v[0] < RTOL}
    assert not bad, "blocks off (rel error, |Jfd|, |J|): " + repr(bad)


W, TL = "W", "bag_T_L"
ALL4 = {(W, W), (W, TL), (TL, W), (TL, TL)}


@pytest.mark.parametrize("contact", ["vi", "penalty"])
def test_frictionless_multiplier_bag(contact):
    scene = _hypoplastic_scene(contact=contact)
    J, Jfd, sizes, names, fixed, hist = _compare(scene)
    assert scene.bag.T_n == pytest.approx(BagParameters(sigma_limit=SIGMA_LIMIT).T_limit,
                                          rel=0.02)        # yielded (thickness update)
    if contact == "penalty":
        assert hist[-1].F_v > 0
    _assert_blocks(block_errors(J, Jfd, sizes, names, skip=fixed), ALL4)


def test_frictionless_penalty_bag_leaves_out_only_the_rank_one_stiffness():
    scene = _hypoplastic_scene(bag_coupling="penalty", bag=BagParameters())  # elastic
    J, Jfd, sizes, names, fixed, _ = _compare(scene)
    bag, P = scene.bag, scene.problem
    L = bag.length()
    dT_dL = (bag.tension_of(L * (1 + 1e-7)) - bag.tension_of(L * (1 - 1e-7))) / (2e-7 * L)
    g = bag.length_gradient(P)
    missing = dT_dL * np.outer(g, g)
    without = block_errors(J, Jfd, sizes, names, skip=fixed)
    assert without[(W, W)][0] > 100 * RTOL           # the left-out term is visible
    _assert_blocks(block_errors(J + missing, Jfd, sizes, names, skip=fixed), {(W, W)})


@pytest.mark.parametrize("tie", ["lagrange", "penalty"])
def test_interlocked_bag(tie):
    scene = _hypoplastic_scene(interface="interlocked", rotation_tie=tie)
    J, Jfd, sizes, names, fixed, hist = _compare(scene)
    # partly yielded: the largest bag stress at the limit, the smallest well below it
    assert hist[-1].sigma_bag_max >= 0.999 * SIGMA_LIMIT
    assert hist[-1].sigma_bag_min < 0.5 * SIGMA_LIMIT
    M = "bag_tie_moment"
    expected = {(W, W), (W, M), (M, W)} if tie == "lagrange" else {(W, W)}
    _assert_blocks(block_errors(J, Jfd, sizes, names, skip=fixed), expected)


def test_frictional_platens_with_force_control_in_stick_and_slip():
    """Coulomb platens (20 degrees) and the top platen's u2 as the unknown of the held
    F_v, on a sheared increment where parts of each contact stick and parts slide."""
    scene = _hypoplastic_scene(interface="interlocked", rotation_tie="penalty",
                               contact="penalty", platen_friction="coulomb",
                               platen_friction_angle=20.0, force_control=True)
    J, Jfd, sizes, names, fixed, hist = _compare(scene, dlam=1e-5, shear=True)
    reactions = scene.platens.reactions(hist[-1].u2 + 1e-5)
    assert 0 < reactions["sliding_top"] < 1 and 0 < reactions["sliding_bottom"] < 1
    assert reactions["F_h"] > 0
    U = "platen_u2"
    _assert_blocks(block_errors(J, Jfd, sizes, names, skip=fixed),
                   {(W, W), (W, U), (U, W), (U, U)})


def test_fluid_fill():
    scene = _fluid_scene()
    J, Jfd, sizes, names, fixed, _ = _compare(scene)
    p = "fill_pressure"
    expected = ALL4 | {(W, p), (p, W)}
    _assert_blocks(block_errors(J, Jfd, sizes, names, skip=fixed), expected)
