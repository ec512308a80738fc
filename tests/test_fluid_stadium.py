"""Fluid-filled stadium bag against the semicircle model with K = 1 (DESIGN section 7).

The soil is replaced by an incompressible, inviscid fill (`fem.fluid.IncompressibleFill`:
one uniform pressure, the multiplier of the area constraint) over a continuum with a
small shear modulus G = 10 kPa that only fixes the otherwise free interior motion. The
bag has no cross-section update, as in the analytical model (T = E t0 dL/L0). The start is
pretensioned at p_init = 100 Pa (T0 = p_init H0/2 = 5 N/m, exact for a stadium), which
keeps the bag taut; the model starts at T = 0, a difference of 5 N/m against T of 2-6
kN/m at the compared displacements. The flat sides must stay semicircles, so the FE
contact pressure, bag tension and perimeter follow Eq. 4.33-4.39.
"""

import pytest

from soilbag_fenicsx import analytical as an
from soilbag_fenicsx.fem.fluid import IncompressibleFill
from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.material import LinearCosseratElastic
from soilbag_fenicsx.material.truss import BagParameters
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag

B0_STAR, H0 = 0.30, 0.10


def _fluid_run(h, u2_end):
    sm = build_mesh("stadium", B0_star=B0_STAR, H0=H0, h=h)
    G = 1.0e4
    law = LinearCosseratElastic(lam=0.0, G=G, Gc=G, B=G * 1e-6, micropolar=False)
    scene = Soilbag(sm, law, p_init=100.0, initial="pretensioned",
                    bag=BagParameters(update_section=False))
    fill = IncompressibleFill(scene.problem)
    hist, _ = scene.run(u2_end, StepControl(1e-4, 1e-6, 2e-3))
    return hist[-1], fill


def _errors(state, fill):
    ref = an.semicircle(state.u2, B0_STAR, H0, K=1.0)
    return dict(T=state.T / ref.T - 1, dL=state.dL_over_L0 / ref.dL_over_L0 - 1,
                p_fill=fill.p_n / ref.p_v - 1, p_v=state.p_v / ref.p_v - 1,
                dV=state.dV_over_V0)


def test_fluid_filled_stadium_follows_the_semicircle_model():
    """h = 1 cm, u2 = 3 mm. Measured: T -2.7 %, dL/L0 -2.8 %, fill pressure -2.0 %,
    platen pressure -0.9 %, dV/V0 -1.35e-3."""
    state, fill = _fluid_run(0.01, 0.003)
    err = _errors(state, fill)
    assert abs(err["T"]) < 0.04 and abs(err["dL"]) < 0.04
    assert abs(err["p_fill"]) < 0.03 and abs(err["p_v"]) < 0.04
    # the platens see the fill pressure (frictionless: no shear in the fill)
    assert state.p_v == pytest.approx(fill.p_n, rel=0.03)
    assert abs(err["dV"]) < 2e-3


def test_fluid_stadium_error_shrinks_with_the_mesh():
    """h = 1 and 0.5 cm at u2 = 3.5 mm (about 35 s). Measured errors, coarse -> fine:
    T -2.3 % -> -0.47 %, dL/L0 -2.4 % -> -0.60 %, fill pressure -1.6 % -> +0.14 %,
    dV/V0 -1.3e-3 -> -3.4e-4. The volume error is O(h^2): the moving mesh has P1
    geometry and drops the P2 bulge of every increment. (The platen pressure, force over
    the contact width read from the nodes, scatters by about 1 % at both sizes.)"""
    coarse = _errors(*_fluid_run(0.01, 0.0035))
    fine = _errors(*_fluid_run(0.005, 0.0035))
    for key in ("T", "dL", "p_fill", "dV"):
        assert abs(fine[key]) < 0.5 * abs(coarse[key]), (key, coarse, fine)
    assert abs(fine["T"]) < 0.01 and abs(fine["p_fill"]) < 0.01

