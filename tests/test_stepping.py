"""Load stepping: when a step grows (`fem.stepping.run_steps`), on a stand-in problem."""

import numpy as np
import pytest

from soilbag_fenicsx.fem.law_snes import IncrementRecord
from soilbag_fenicsx.fem.stepping import StepControl, run_steps


class PassesProblem:
    """Converges every increment with the given Newton iterations per pass."""

    def __init__(self, pass_iterations):
        self.pass_iterations = list(pass_iterations)
        self.dw = type("F", (), {"x": type("X", (), {"array": np.zeros(1)})()})()
        self.steps = []

    def solve_increment(self, lam0, dlam, guess=None):
        self.steps.append(dlam)
        return IncrementRecord(True, sum(self.pass_iterations), [1.0, 0.0], 2, "converged",
                               0.0, dict(law=0.0, residual=0.0, jacobian=0.0),
                               pass_iterations=list(self.pass_iterations))

    def commit(self):
        pass


@pytest.mark.parametrize("passes, grows", [([3], True), ([5], False), ([3, 2], True),
                                           ([3, 5], False), ([2, 1, 1], False)])
def test_a_step_grows_when_each_pass_is_easy(passes, grows):
    """Easy = at most ``easy_iterations`` (4) Newton iterations in every pass over the
    active sets, whatever their sum, and at most ``easy_passes`` (2) passes: two easy
    passes (5 iterations in all) grow the step; one hard pass among easy ones, or a
    third pass, does not."""
    problem = PassesProblem(passes)
    log = run_steps(problem, 1.0, StepControl(0.01, 1e-6, 0.1))
    assert problem.steps[1] == pytest.approx(0.015 if grows else 0.01)
    assert log.rows[0]["passes"] == len(passes)


def test_one_pass_is_the_default_record():
    rec = IncrementRecord(True, 6, [], 2, "converged", 0.0, {})
    assert rec.pass_iterations == [6]
