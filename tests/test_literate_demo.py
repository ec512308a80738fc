"""The literate demo builds the frictionless soilbag from its parts; it must be the
same run as the scene that composes them (`scenes.soilbag.Soilbag`), to every digit."""

import dataclasses
import runpy
from pathlib import Path

from soilbag_fenicsx.material import QUARTZ_SAND, HypoplasticLaw, IntegratorSettings
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag, step_control

DEMO = Path(__file__).resolve().parents[1] / "demos" / "literate_soilbag.py"


def test_literate_demo_is_the_soilbag_scene():
    demo = runpy.run_path(str(DEMO))
    law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0),
                         IntegratorSettings(polar=True))
    sm = build_mesh("rounded", B0=0.40, H0=0.10, r=0.02, h=0.02, geometry_degree=2)
    hist, _ = Soilbag(sm, law, p_init=1.0e4).run(0.002, step_control())
    got = [(u2, F_v, T) for u2, F_v, _, T in demo["rows"]]
    assert got == [(st.u2, st.F_v, st.T) for st in hist[1:]]
    assert len(got) >= 4 and got[-1][0] == 0.002     # 0.5 mm steps, none cut back
