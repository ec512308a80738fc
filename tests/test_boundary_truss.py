"""The bag state of the truss bags (interlocked, frictional) on a moved mesh.

The bag's integrals run on the mesh x_n of the last converged state, which has moved away
from the stress-free bag; the means of T and sigma_bag must be per unit length of the
stress-free bag, not carry the boundary's stretch since the start."""

import dataclasses

import numpy as np
import pytest

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
from soilbag_fenicsx.material import QUARTZ_SAND, HypoplasticLaw, IntegratorSettings
from soilbag_fenicsx.material.truss import BagParameters
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag

MESH_STRETCH = 0.05     # x_n = (1 + a) X: the committed motion
INCREMENT_STRETCH = 0.02  # du = b x_n: the iterate


@pytest.mark.parametrize("interface", ["interlocked", "frictional"])
def test_uniform_stretch_gives_the_uniform_tension_as_the_mean(interface):
    """A homogeneous stretch (1 + a)(1 + b) of the boundary: every point of the bag has
    the same stretch, so T and sigma_bag are uniform and their means, min and max equal
    the truss law's value there (a mean over the current length divided by L0 is
    1 + a too high)."""
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0),
                         IntegratorSettings(polar=True))
    kw = (dict(friction_angle=0.0, slip_rotation="free", contact="penalty")
          if interface == "frictional" else {})
    scene = Soilbag(build_mesh("rounded", h=0.02, geometry_degree=2), law, p_init=1e4,
                    confinement_release=None, interface=interface, **kw)
    P, bag = scene.problem, scene.bag
    P.mesh.geometry.x[:, :2] *= 1.0 + MESH_STRETCH
    P.dw.sub(0).interpolate(lambda x: INCREMENT_STRETCH * x[:2])
    stretch = (1.0 + MESH_STRETCH) * (1.0 + INCREMENT_STRETCH)
    law_bag = BagParameters()
    T = law_bag.tension(stretch, 1.0, 0.0)
    sigma = law_bag.stress(stretch, 1.0, 0.0)
    st = bag.truss_state()
    assert st["L"] == pytest.approx(stretch * bag.L0, rel=1e-9)
    assert st["T"] == pytest.approx(T, rel=1e-9)
    assert st["sigma_bag"] == pytest.approx(sigma, rel=1e-9)
    assert st["sigma_bag_min"] == pytest.approx(sigma, rel=1e-9)
    assert st["sigma_bag_max"] == pytest.approx(sigma, rel=1e-9)
    assert st["T_over_T_limit"] == pytest.approx(T / law_bag.T_limit, rel=1e-9)
    assert np.isfinite(T) and T > 0.5 * law_bag.T_limit    # far from zero: a real check
