"""A finished problem is freed with its mesh (and the mesh's MPI communicators)."""

import gc
import weakref

from soilbag_fenicsx.material import HypoplasticLaw, IntegratorSettings
from soilbag_fenicsx.scenes.homogeneous_block import HomogeneousBlock


def test_a_solved_problem_releases_its_mesh():
    """Regression: the SNES callbacks were strong bound methods, an uncollectable cycle
    through PETSc; every problem stayed alive and the default test run died of MPICH's
    "Too many communicators" (exit code 15) after about 320 tests."""
    block = HomogeneousBlock(HypoplasticLaw(settings=IntegratorSettings(polar=False)), 0.6,
                             1e5)
    block.run(1e-3, 1)
    mesh = weakref.ref(block.problem.mesh)
    del block
    gc.collect()
    assert mesh() is None
