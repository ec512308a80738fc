"""The Newton systems solved by GMRES with a field-split preconditioner (`fem.field_split`)
instead of MUMPS: the same increments and forces."""

import dataclasses

import pytest

from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.material import QUARTZ_SAND, HypoplasticLaw
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag

#: W by GAMG, the bag's (T, L) by the Schur complement (lower factorization)
SCHUR = {"ksp_type": "gmres", "ksp_rtol": 1e-10, "ksp_max_it": 300, "ksp_pc_side": "right",
         "pc_type": "fieldsplit", "pc_fieldsplit_type": "schur",
         "pc_fieldsplit_schur_fact_type": "lower",
         "pc_fieldsplit_schur_precondition": "selfp",
         "fieldsplit_0_ksp_type": "preonly", "fieldsplit_0_pc_type": "gamg",
         "fieldsplit_1_ksp_type": "preonly", "fieldsplit_1_pc_type": "lu"}


def _scene(petsc_options=None):
    sm = build_mesh("rounded", h=0.02)
    return Soilbag(sm, HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0)),
                   p_init=1e4, petsc_options=petsc_options)


@pytest.mark.parametrize("layout", ["coupled", "separate"])
def test_field_split_gives_the_increments_of_mumps(layout):
    out = []
    for options in (None, SCHUR if layout == "coupled" else dict(
            SCHUR, pc_fieldsplit_type="multiplicative", fieldsplit_1_pc_type="ilu",
            fieldsplit_2_ksp_type="preonly", fieldsplit_2_pc_type="lu")):
        scene = _scene(options)
        scene.problem.field_split = layout
        hist, log = scene.run(1e-3, StepControl(5e-4, 1e-6, 5e-4))
        out.append(([r["iterations"] for r in log.rows], hist[-1]))
    (its_lu, lu), (its_fs, fs) = out
    assert its_fs == its_lu
    for key in ("F_v", "T", "contact_top"):
        assert getattr(fs, key) == pytest.approx(getattr(lu, key), rel=1e-7), key


def test_field_split_needs_the_full_system():
    scene = _scene(SCHUR)
    scene.problem.bound_solver = "vinewtonrsls"
    with pytest.raises(ValueError, match="full system"):
        scene.run(5e-4, StepControl(5e-4, 1e-6, 5e-4))
