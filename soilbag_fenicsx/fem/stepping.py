"""Load stepping with automatic cut-back and growth, and a per-increment log."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


class StepSizeError(RuntimeError):
    """The step fell below the minimum; ``history`` keeps every converged increment."""

    def __init__(self, message, history):
        super().__init__(message)
        self.history = history


@dataclass
class StepControl:
    """Step-size rules for a load parameter lambda.

    d_lambda      first step
    d_min, d_max  smallest step before giving up, largest step
    cut           factor on failure (SNES divergence or a failed material point)
    grow          factor after an easy step: at most ``easy_iterations`` Newton
                  iterations in each pass over the couplings' active sets, and at most
                  ``easy_passes`` passes (a frictional bag solves an increment again after
                  each change of its stick/slip set; the sum of the passes' iterations
                  kept every step at the size of its last cut-back, measured 7.8 um steps
                  of 7-10 iterations in 2-4 passes at h = 0.5 cm)
    steady_increments  the step grows also after this many converged increments in a
                  row at one step that were not easy (0: only after easy ones): where
                  every increment takes more passes than ``easy_passes`` (a slip front
                  that crosses points at every step) the step otherwise stays at the
                  size of its last cut-back to the end of the run
    limit_step    the longest step with which an increment may first reach a limit state
                  that the run locates (the soilbag: the bag at sigma_limit); a longer
                  one is retried with half its step (0: not located, any step)
    """

    d_lambda: float
    d_min: float
    d_max: float
    cut: float = 0.5
    grow: float = 1.5
    easy_iterations: int = 4
    easy_passes: int = 2
    steady_increments: int = 0
    limit_step: float = 0.0

    def __post_init__(self):
        if not 0 < self.d_min <= self.d_lambda <= self.d_max:
            raise ValueError(f"need 0 < d_min <= d_lambda <= d_max, got {self.d_min}, "
                             f"{self.d_lambda}, {self.d_max}")
        if not 0 < self.cut < 1:
            raise ValueError(f"cut must lie in (0, 1), got {self.cut}")
        if self.grow < 1:
            raise ValueError(f"grow must be >= 1, got {self.grow}")
        if not self.limit_step >= 0:
            raise ValueError(f"limit_step must be >= 0, got {self.limit_step}")
        if self.steady_increments < 0:
            raise ValueError(f"steady_increments must be >= 0, got "
                             f"{self.steady_increments}")


@dataclass
class StepLog:
    """One line per attempted increment."""

    rows: list = field(default_factory=list)
    echo: object = None       # callable(str) for progress output, e.g. print on rank 0
    echo_failures: object = None   # callable(str): one line per failed attempt only

    def add(self, lam0, dlam, rec):
        row = dict(lambda0=lam0, d_lambda=dlam, converged=rec.converged,
                   iterations=rec.iterations, residual_first=_first(rec.residuals),
                   residual_last=_last(rec.residuals), seconds=rec.seconds,
                   law_seconds=rec.timers["law"], residual_seconds=rec.timers["residual"],
                   jacobian_seconds=rec.timers["jacobian"],
                   passes=len(rec.pass_iterations),
                   points_below_e_d_far=rec.points_below_e_d_far, message=rec.message)
        self.rows.append(row)
        if self.echo_failures is not None and not rec.converged:
            self.echo_failures(f"  {lam0:.6g} + {dlam:.3g} failed after {rec.iterations} it "
                               f"({rec.message[:120]}): cut back")
        if self.echo is not None:
            norms = " ".join(f"{r:.2e}" for r in rec.residuals)
            self.echo(f"  lambda {lam0:.6g} + {dlam:.3g}: {rec.message}, {rec.iterations} it "
                      f"[{norms}] {rec.seconds:.2f} s")


def _first(r):
    return r[0] if r else math.nan


def _last(r):
    return r[-1] if r else math.nan


@dataclass
class StepperState:
    """Where `run_steps` stands after a converged increment (enough to continue it).

    lam         load parameter reached
    d_lambda    step that the next increment tries first
    prev_dlam   step of the last converged increment, whose increment (still in
                ``problem.dw``) scaled by d_lambda / prev_dlam is the next Newton guess;
                None: the next increment starts from ``predictor`` (or zero)
    stage       index of the stage of a multi-stage run (`load_program`) in progress,
    stage_start load parameter at which that stage started
    steady      converged increments in a row at the step d_lambda that did not grow it
                (`StepControl.steady_increments`)
    """

    lam: float
    d_lambda: float
    prev_dlam: float | None = None
    stage: int = 0
    stage_start: float = 0.0
    steady: int = 0


def _same_lambda(a, b):
    """Two load parameters that round-off alone separates."""
    return abs(a - b) <= 1e-12 * max(1.0, abs(b))


def run_steps(problem, lam_end, control: StepControl, on_commit=None, log: StepLog | None = None,
              lam_start=0.0, before_commit=None, predictor=None,
              state: StepperState | None = None, event=None, kinks=()):
    """Advance ``problem`` (a CosseratProblem or anything with solve_increment / commit)
    from lam_start to lam_end. ``before_commit(lam, record)`` runs on the converged
    increment while the mesh is still x_n (e.g. reactions from the residual),
    ``on_commit(lam, record)`` after the commit (history output, checkpoints).
    ``predictor(lam0, dlam)`` gives the first Newton guess of an increment when there is
    no previous increment to extrapolate (the start, and after a cut-back); otherwise the
    guess is the last increment scaled to the step, and ``solve_increment`` is told so
    (``extrapolated``: couplings may then extrapolate their own unknowns alike).
    ``kinks``: load parameters at which the loading changes its rate (e.g. the end of a
    ramped load); an increment that starts at one starts from ``predictor`` too, since
    the last increment followed the rate before it. Steps are not shortened to end at a
    kink: on a coarse mesh an increment ending at the confinement's release made the run
    collapse where one across it went on (docs/soilbag.md, "The increment after the
    release").
    ``state``: a `StepperState` to continue from (a restart; lam_start is then ignored);
    it is updated in place before each ``on_commit``, so a checkpoint written there can
    continue the run exactly. ``event``: an object whose ``retry_step(lam0, dlam)`` is
    asked about each converged increment, before ``before_commit``: None accepts it, a
    shorter step retries lam0 with that step (e.g. an increment that went past a target
    force); after a commit, its ``reached`` ends the run early. Returns the log."""
    log = log or StepLog()
    if state is None:
        state = StepperState(lam_start, control.d_lambda)
    lam, dlam = state.lam, state.d_lambda
    prev = None if state.prev_dlam is None else (problem.dw.x.array.copy(), state.prev_dlam)
    while lam < lam_end and not _same_lambda(lam, lam_end):
        dlam = min(dlam, lam_end - lam)
        extrapolate = prev is not None and not any(_same_lambda(lam, k) for k in kinks)
        if extrapolate:
            guess = prev[0] * (dlam / prev[1])
        else:
            guess = predictor(lam, dlam) if predictor is not None else None
        rec = problem.solve_increment(lam, dlam, guess, extrapolated=extrapolate)
        log.add(lam, dlam, rec)
        if not rec.converged:
            dlam *= control.cut
            state.steady = 0
            if dlam < control.d_min:
                raise StepSizeError(
                    f"step size {dlam:.3g} below the minimum {control.d_min:.3g} at lambda = "
                    f"{lam:.6g}: {rec.message}", log)
            prev = None
            continue
        if event is not None and (retry := event.retry_step(lam, dlam)) is not None:
            log.rows[-1]["message"] = f"converged, beyond the target: retried with {retry:.3g}"
            dlam = retry
            continue
        if before_commit is not None:
            before_commit(lam + dlam, rec)
        problem.commit()
        prev = (problem.dw.x.array.copy(), dlam)
        lam += dlam
        easy = (max(rec.pass_iterations) <= control.easy_iterations
                and len(rec.pass_iterations) <= control.easy_passes)
        state.steady = 0 if easy else state.steady + 1
        if easy or 0 < control.steady_increments <= state.steady:
            dlam = min(dlam * control.grow, control.d_max)
            state.steady = 0
        state.lam, state.d_lambda, state.prev_dlam = lam, dlam, prev[1]
        if on_commit is not None:
            on_commit(lam, rec)
        if event is not None and event.reached:
            break
    return log
