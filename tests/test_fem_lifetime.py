"""A finished problem is freed with its mesh (and the mesh's MPI communicators), and on
several ranks at the same point on all of them."""

import gc
import weakref
from pathlib import Path

import pytest

from mpi_run import needs_mpirun, run_on_ranks
from soilbag_fenicsx.material import HypoplasticLaw, IntegratorSettings
from soilbag_fenicsx.scenes.homogeneous_block import HomogeneousBlock

HERE = Path(__file__).parent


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


@needs_mpirun
def test_two_scenes_run_one_after_the_other_on_two_ranks():
    """Regression: the first scene's objects, collected on one rank only (as the collector
    may do on any rank at any moment), left that rank in a collective destroy of its
    solver while the other went on into the second scene: both waited for ever (the
    random-void-ratio demo on 2 ranks hung so). `build_soilbag` now frees finished runs
    on every rank first; without it this script hangs until the timeout."""
    out = run_on_ranks([HERE / "mpi" / "two_scenes_one_process.py"], timeout=120)
    assert out["ranks"] == 2
    assert out["second"] == pytest.approx(out["first"], rel=1e-9)
