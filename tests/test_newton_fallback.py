"""Newton's fallback for an increment whose full steps run out of iterations or stagnate:
the same increment again with a backtracking line search (`law_snes.RETRY_LINE_SEARCH`),
before the step is cut back.

The frictionless thesis soilbag on the coarse 2 cm mesh with the defaults: at u2 = 2.1 mm
one quadrature point toggles between the tension cut-off apex and the law at every full
Newton step, whatever the step size (the residual alternates just above the tolerance),
and the run stopped there before the fallback. The test fails if the fallback is removed
(the run stops short), never used (no increment needed it), or if the stagnation is not
detected (the full steps then run to snes_max_it before the retry)."""

import math
import re

import pytest

from soilbag_fenicsx.fem.law_snes import (DEFAULT_PETSC_OPTIONS, RETRY_LINE_SEARCH,
                                          STAGNATION_WINDOW, stagnating)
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
    # the two-cycle is cut short: the retry starts before snes_max_it full steps
    steps = [int(m.group(1)) for r in retried
             if (m := re.search(r"after (\d+) full steps, which stagnated", r["message"]))]
    assert steps and max(steps) < DEFAULT_PETSC_OPTIONS["snes_max_it"], retried
    assert min(steps) >= 2 * STAGNATION_WINDOW


def test_stagnation_is_a_two_cycle_or_a_plateau_not_slow_progress():
    def newton(rate, n, r0=1.0):
        return [r0 * rate ** k for k in range(n)]

    quadratic = [10.0 ** (-(2 ** k) + 1) for k in range(6)]
    assert not any(stagnating(quadratic[:k]) for k in range(1, 7))
    # linear convergence: stopped only when slower than a factor 0.9 over 4 iterations
    assert not any(stagnating(newton(0.97, k)) for k in range(1, 26))   # 0.97^4 = 0.885
    assert stagnating(newton(0.98, 9))                                    # 0.98^4 = 0.922
    two_cycle = [1.0, 0.1, 0.01] + [1.5e-6, 1.2e-6] * 10
    flags = [stagnating(two_cycle[:k]) for k in range(1, len(two_cycle) + 1)]
    # stopped as soon as two whole windows hold cycle values (3 residuals before it)
    assert flags.index(True) + 1 == 3 + 2 * STAGNATION_WINDOW
    # a residual that drops after a plateau is not stopped while it drops
    plateau_then_drop = [1.0] + [0.5] * 4 + [0.5 * 0.1 ** k for k in range(1, 5)]
    assert not stagnating(plateau_then_drop)
    assert not stagnating([math.inf] * 3)      # too short to tell
    # a Newton that wanders and then converges (a coarse soilbag as its bag yields, N/m)
    wandering = [444, 141, 218, 313, 107, 31.6, 807, 1170, 610, 1070, 1580, 1010, 192,
                 89.6, 156, 49.7, 13.1, 1.01, 0.0084]
    assert not any(stagnating(wandering[:k]) for k in range(1, len(wandering) + 1))
