"""Newton's fallback for an increment whose full steps run out of iterations: the same
increment again with a backtracking line search (`law_snes.RETRY_LINE_SEARCH`), before the
step is cut back.

The frictionless thesis soilbag on the coarse 2 cm mesh with the defaults: at u2 = 2.1 mm
one quadrature point toggles between the tension cut-off apex and the law at every full
Newton step, whatever the step size (the residual alternates just above the tolerance),
and the run stopped there before the fallback. The test fails if the fallback is removed
(the run stops short) or never used (no increment needed it)."""

import pytest

from soilbag_fenicsx.fem.law_snes import RETRY_LINE_SEARCH
from soilbag_fenicsx.fem.stepping import StepLog
from soilbag_fenicsx.scene_file import resolve_scene
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag


def test_line_search_retry_carries_the_coarse_soilbag_past_an_apex_toggle():
    scene = resolve_scene({"geometry": {"h": 0.02}, "loading": {"u2_end": 0.003},
                           "output": {"checkpoint_every": 0, "fields_every": 0}})
    run = build_soilbag(scene)
    log = StepLog()
    hist, _ = run.scene.run(run.program, run.control, log=log)
    assert run.scene.finished and hist[-1].u2 == pytest.approx(0.003)
    retried = [r for r in log.rows if f"{RETRY_LINE_SEARCH} line search" in r["message"]]
    assert retried and any(r["converged"] for r in retried), [r["message"] for r in log.rows]
