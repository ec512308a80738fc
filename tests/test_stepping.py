"""Load stepping: when a step grows (`fem.stepping.run_steps`), on a stand-in problem."""

from types import SimpleNamespace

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

    def solve_increment(self, lam0, dlam, guess=None, extrapolated=False):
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


def test_a_steady_run_of_hard_increments_grows_the_step():
    """Increments of three passes are not easy: the step stays where it is, unless
    ``steady_increments`` of them in a row grow it (then the count starts again)."""
    kept = PassesProblem([2, 1, 1])
    run_steps(kept, 0.1, StepControl(0.01, 1e-6, 0.1))
    assert kept.steps[:6] == pytest.approx([0.01] * 6)
    steady = PassesProblem([2, 1, 1])
    run_steps(steady, 0.1, StepControl(0.01, 1e-6, 0.1, steady_increments=3))
    assert steady.steps[:7] == pytest.approx([0.01, 0.01, 0.01, 0.015, 0.015, 0.015,
                                              0.0225])


class FailingProblem(PassesProblem):
    """Fails the increments whose number is in ``fail`` (counting attempts from 0)."""

    def __init__(self, pass_iterations, fail):
        super().__init__(pass_iterations)
        self.fail = set(fail)

    def solve_increment(self, lam0, dlam, guess=None, extrapolated=False):
        rec = super().solve_increment(lam0, dlam, guess)
        if len(self.steps) - 1 in self.fail:
            rec.converged = False
        return rec


def test_a_cut_back_starts_the_steady_count_again():
    """Two hard increments, a failure (cut back), then three more before the step grows:
    the count of the steady run is of converged increments in a row at one step."""
    problem = FailingProblem([2, 1, 1], fail=[2])
    run_steps(problem, 0.1, StepControl(0.01, 1e-6, 0.1, steady_increments=3))
    assert problem.steps[:8] == pytest.approx([0.01, 0.01, 0.01, 0.005, 0.005, 0.005,
                                               0.0075, 0.0075])


def test_steady_increments_cannot_be_negative():
    with pytest.raises(ValueError, match="steady_increments"):
        StepControl(0.01, 1e-6, 0.1, steady_increments=-1)


class LinearStressScene:
    """A stand-in soilbag for `_LimitLocator`: the bag stress grows as k lambda up to its
    limit (capped there, as the ideally plastic bag); ``history`` holds the committed
    states."""

    def __init__(self, problem, lam_limit, sigma_limit=70e6):
        self.k = sigma_limit / lam_limit
        self.sigma_limit = sigma_limit
        self.history = [SimpleNamespace(lam=0.0, sigma_bag_max=0.0)]
        self.bag = SimpleNamespace(material=SimpleNamespace(sigma_limit=sigma_limit),
                                   iterate_stress_max=lambda: self.stress(problem.iterate))

    def stress(self, lam):
        return min(self.k * lam, self.sigma_limit)

    def commit(self, lam, rec):
        self.history.append(SimpleNamespace(lam=lam, sigma_bag_max=self.stress(lam)))


class IterateProblem(PassesProblem):
    """Converges every increment in one pass of two iterations; ``iterate`` is the load
    parameter of its last solve."""

    def __init__(self):
        super().__init__([2])
        self.iterate = 0.0

    def solve_increment(self, lam0, dlam, guess=None, extrapolated=False):
        self.iterate = lam0 + dlam
        return super().solve_increment(lam0, dlam, guess, extrapolated)


@pytest.mark.parametrize("limit_step", [0.0, 0.01])
def test_the_first_increment_at_sigma_limit_is_located(limit_step):
    """The stress reaches sigma_limit at lambda = 1/3 while the steps grow from 0.1 (0.1,
    0.15, 0.225: the third crosses it). With ``limit_step`` the crossing increment is
    retried with half steps until it is at most that long, so the first state at the
    limit is within it of the crossing; without it, within 0.225."""
    from soilbag_fenicsx.scenes.soilbag import LIMIT_FRACTION, _LimitLocator

    problem = IterateProblem()
    scene = LinearStressScene(problem, 1.0 / 3.0)
    control = StepControl(0.1, 1e-6, 0.25, limit_step=limit_step)
    event = _LimitLocator(scene, limit_step) if limit_step else None
    run_steps(problem, 0.6, control, on_commit=scene.commit, event=event)
    at = next(i for i, st in enumerate(scene.history)
              if st.sigma_bag_max >= LIMIT_FRACTION * scene.sigma_limit)
    before, first = scene.history[at - 1].lam, scene.history[at].lam
    crossing = LIMIT_FRACTION / 3.0
    assert before < crossing <= first
    if limit_step:
        assert first - before <= limit_step * (1 + 1e-9)
        assert max(problem.steps) == pytest.approx(0.225)   # the steps before it grew
    else:
        assert first - before == pytest.approx(0.225)


class GuessProblem(PassesProblem):
    """Records the guess and the ``extrapolated`` flag of every increment; its increment
    is the step itself (a linear response)."""

    def __init__(self):
        super().__init__([2])
        self.guesses = []

    def solve_increment(self, lam0, dlam, guess=None, extrapolated=False):
        self.guesses.append((lam0, None if guess is None else float(guess[0]), extrapolated))
        self.dw.x.array[:] = dlam
        return super().solve_increment(lam0, dlam, guess, extrapolated)


def test_an_increment_at_a_kink_starts_from_the_predictor():
    """The last increment is extrapolated, except at a kink of the loading: there (and
    only there) the increment starts from ``predictor``, and is not told it was
    extrapolated."""
    problem = GuessProblem()
    run_steps(problem, 0.04, StepControl(0.01, 1e-6, 0.01), kinks=(0.02,),
              predictor=lambda lam0, dlam: np.array([-1.0]))
    lam0 = [g[0] for g in problem.guesses]
    assert lam0 == pytest.approx([0.0, 0.01, 0.02, 0.03])
    assert [g[1] for g in problem.guesses] == pytest.approx([-1.0, 0.01, -1.0, 0.01])
    assert [g[2] for g in problem.guesses] == [False, True, False, True]
