"""Rate evaluations against accuracy of the point integrators on the soilbag's own increments.

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/integrator_work_precision.py \
        --h 0.002 --u2 0.008 --points 400

Asks whether another point integrator (explicit or implicit) would make the kernel
cheaper. It runs the default frictionless soilbag (scene defaults,
`soilbag_cases.run_scene`) at ``--h`` to ``--u2`` (m) and records the law's inputs
(stress S, void ratio e, plane-strain increment) of ``--calls`` evaluations spread over
the run (those with the tangent that were given the increment's kept sub-step schedule:
the bulk of a run's kernel time). Of ``--points`` points drawn from them (mean pressure
above 1 kPa, away from the tension cut-off) it integrates the rate equations (Eq.
2.34-2.35, spin left out: it does not enter the integration of the rates)

* with the kernel's rk23 (`point_update.update`, stress only) at each ``--tol``: its
  accepted sub-steps n and 1 + 3 n rate evaluations (FSAL; rejected sub-steps not
  counted, so this is a lower bound of its cost);
* with scipy's RK23, RK45 (Dormand-Prince 5(4)) and DOP853 at each ``--tol``, under the
  kernel's error norm (couple stresses divided by d50) as an absolute control at the
  point's stress scale max(||S||, 100 Pa): rate evaluations as scipy counts them (its
  first-step selection included);

* with ``--steps`` equal steps of three implicit Runge-Kutta methods (backward Euler, the
  trapezoidal rule, the L-stable SDIRK of order 2), each stage solved by Newton with the
  rate's closed-form Jacobian: rate evaluations, each with that Jacobian (the cost of a
  stage of the kernel with the tangent, which evaluates it too);

and measures the error of each end stress against DOP853 at rtol 1e-13, relative to the
stress scale, in the same norm (median, 95th percentile, largest over the points). It also
prints, per recorded evaluation, the spectral radius of the rate's Jacobian dR/dS over the
whole increment (tau in [0, 1]) at the start state against the sub-steps the run took
there (the correlation of their logarithms): sub-step counts set by the stiffness of the
rate equations over an increment, not by the order of the method, are what a higher-order
explicit pair cannot reduce.

Output: the table on stdout and ``--out`` (default
results/benchmarks/integrator_work_precision.csv).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from soilbag_cases import run_scene, scene_at

from soilbag_fenicsx.material.hypoplastic import JAC_COLS, objective_rate
from soilbag_fenicsx.material.point_update import PLANE_STRAIN_INDEX, update

#: mean pressure (Pa) above which a recorded point is used (away from the cut-off apex)
P_MIN = 1.0e3
#: stress scale floor of the error norm (Pa), the kernel's default atol
SCALE_FLOOR = 100.0
#: scipy's smallest relative tolerance: the control of the explicit pairs is the absolute one
NO_RTOL = 100.0 * np.finfo(float).eps


@dataclasses.dataclass
class Recorded:
    """Inputs of the recorded law evaluations, stacked: S (n, 7), e (n,), D (n, 7), the
    sub-steps the run took (n,), the index of the evaluation of each point (n,)."""

    S: np.ndarray
    e: np.ndarray
    D: np.ndarray
    substeps: np.ndarray
    call: np.ndarray
    law: object


def record(h: float, u2: float, calls: int) -> Recorded:
    """Run the soilbag and keep ``calls`` of its evaluations with the tangent that were
    given the increment's kept schedule."""
    seen = []
    law_of = {}

    def configure(fe):
        law = fe.problem.law
        law_of["law"] = law
        plain = type(law).update

        def recording(S, e, dE, dW, tangent=True, schedule=None):
            result = plain(law, S, e, dE, dW, tangent, schedule)
            if tangent and schedule is not None:
                seen.append((np.array(S), np.array(e), np.array(dE), result.substeps.copy()))
            return result

        object.__setattr__(law, "update", recording)    # the law is a frozen dataclass

    res = run_scene(scene_at(h, u2), configure=configure)
    if not seen:
        raise SystemExit(f"the run recorded no evaluation ({res.outcome}: {res.message})")
    pick = np.unique(np.linspace(0, len(seen) - 1, calls).round().astype(int))
    parts = [seen[i] for i in pick]
    D = [np.zeros((len(dE), 7)) for _, _, dE, _ in parts]
    for Dk, (_, _, dE, _) in zip(D, parts):
        Dk[:, PLANE_STRAIN_INDEX] = dE
    return Recorded(np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
                    np.concatenate(D), np.concatenate([p[3] for p in parts]),
                    np.concatenate([np.full(len(p[0]), k) for k, p in enumerate(parts)]),
                    law_of["law"])


class RateEquations:
    """dS/dtau = R(S, e(tau), D) of one point over its increment, e(tau) by Eq. 2.70;
    counts its evaluations."""

    def __init__(self, law, e0: float, D: np.ndarray):
        self.p, self.polar = law.params.packed(), law.settings.polar
        self.e0, self.D, self.ev = e0, D, D[:3].sum()
        self.jac = np.zeros((7, JAC_COLS))
        self.work = np.zeros((16, 8))
        self.evaluations = 0

    def __call__(self, tau, y, want_jac=False):
        self.evaluations += 1
        out = np.zeros(7)
        e = (1.0 + self.e0) * np.exp(tau * self.ev) - 1.0
        status = objective_rate(np.ascontiguousarray(y), e, self.D, self.p, self.polar, out,
                                self.jac, want_jac, self.work)
        if status != 0:
            raise FloatingPointError(f"rate evaluation failed (status {status})")
        return out

    def stiffness(self, y) -> float:
        """Spectral radius of dR/dS at y over the whole increment (dimensionless)."""
        self(0.0, y, want_jac=True)
        return float(np.max(np.abs(np.linalg.eigvals(self.jac[:, :7]))))


def weights(law) -> np.ndarray:
    """The kernel's error norm: couple stresses divided by d50."""
    d50 = law.params.d50
    return np.r_[1.0, 1.0, 1.0, 1.0, 1.0, 1.0 / d50, 1.0 / d50]


def relative_errors(S_end, ref, w):
    scale = np.maximum(np.linalg.norm(ref * w, axis=1), SCALE_FLOOR)
    return np.linalg.norm((S_end - ref) * w, axis=1) / scale


def scipy_end(law, S0, e0, D, method, tol, w, rtol=NO_RTOL):
    """End stress and rate evaluations of scipy's ``method`` at absolute tolerance ``tol``
    times the point's stress scale in the kernel's norm (RMS over the 7 components), with
    the relative tolerance ``rtol`` besides."""
    f = RateEquations(law, e0, D)
    scale = max(np.linalg.norm(S0 * w), SCALE_FLOOR)
    atol = tol * scale / w / np.sqrt(7.0)
    sol = solve_ivp(f, (0.0, 1.0), S0, method=method, rtol=rtol, atol=atol)
    if not sol.success:
        raise FloatingPointError(sol.message)
    return sol.y[:, -1], f.evaluations


#: implicit Runge-Kutta methods with lower-triangular Butcher tables (A, b, c): backward
#: Euler, the trapezoidal rule (its first stage explicit) and the L-stable 2-stage SDIRK of
#: order 2 (Alexander 1977, gamma = 1 - 1/sqrt 2; stiffly accurate)
_G = 1.0 - 0.5 * np.sqrt(2.0)
DIRK = {
    "backward Euler": (np.array([[1.0]]), np.array([1.0]), np.array([1.0])),
    "trapezoidal": (np.array([[0.0, 0.0], [0.5, 0.5]]), np.array([0.5, 0.5]),
                    np.array([0.0, 1.0])),
    "SDIRK2": (np.array([[_G, 0.0], [1.0 - _G, _G]]), np.array([1.0 - _G, _G]),
               np.array([_G, 1.0])),
}
#: Newton tolerance of the implicit stages, relative to the stress scale, and its iterations
DIRK_NEWTON_TOL = 1.0e-10
DIRK_NEWTON_ITERATIONS = 30


def _dirk_step(f, y, t, h, tableau, w, scale):
    """One step of the DIRK ``tableau`` from (t, y); None if a rate evaluation fails (an
    inadmissible Newton iterate) or a stage's Newton does not converge."""
    A, b, c = tableau
    k = np.zeros((len(b), 7))
    try:
        for i in range(len(b)):
            base = y + h * (A[i, :i] @ k[:i])
            if A[i, i] == 0.0:
                k[i] = f(t + c[i] * h, base)
                continue
            k[i] = k[i - 1] if i > 0 else f(t, y)
            for _ in range(DIRK_NEWTON_ITERATIONS):
                r = k[i] - f(t + c[i] * h, base + h * A[i, i] * k[i], want_jac=True)
                dk = np.linalg.solve(np.eye(7) - h * A[i, i] * f.jac[:, :7], -r)
                k[i] += dk
                if np.linalg.norm(h * A[i, i] * dk * w) <= DIRK_NEWTON_TOL * scale:
                    break
            else:
                return None
    except FloatingPointError:
        return None
    return y + h * (b @ k)


def dirk_end(law, S0, e0, D, method, steps, w):
    """End stress, rate evaluations (each with its Jacobian dR/dS, which Newton needs and
    the consistent tangent would reuse) and the number of halved steps of ``steps`` equal
    steps of the implicit ``method`` of DIRK, each stage solved by Newton to
    DIRK_NEWTON_TOL; a step whose Newton fails is done as two halves (recursively)."""
    f = RateEquations(law, e0, D)
    scale = max(np.linalg.norm(S0 * w), SCALE_FLOOR)
    halved = 0

    def advance(y, t, h):
        nonlocal halved
        y_new = _dirk_step(f, y, t, h, DIRK[method], w, scale)
        if y_new is not None:
            return y_new
        if h < 1.0e-4:
            raise FloatingPointError(f"{method}: no step converged down to h = {h:g}")
        halved += 1
        return advance(advance(y, t, 0.5 * h), t + 0.5 * h, 0.5 * h)

    y = np.array(S0, dtype=float)
    for n in range(steps):
        y = advance(y, n / steps, 1.0 / steps)
    return y, f.evaluations, halved


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.002, help="element size (m)")
    ap.add_argument("--u2", type=float, default=0.008, help="platen travel of the run (m)")
    ap.add_argument("--calls", type=int, default=8, help="evaluations recorded")
    ap.add_argument("--points", type=int, default=400, help="points integrated")
    ap.add_argument("--tol", type=float, nargs="+", default=[1e-3, 3e-4, 1e-4, 3e-5, 1e-5])
    ap.add_argument("--steps", type=int, nargs="+", default=[1, 2, 4],
                    help="equal steps of the implicit methods")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path,
                    default=Path("results/benchmarks/integrator_work_precision.csv"))
    args = ap.parse_args(argv)

    rec = record(args.h, args.u2, args.calls)
    law = rec.law
    w = weights(law)
    rng = np.random.default_rng(args.seed)
    print("evaluation  points  FE sub-steps (mean)  stiffness rho (median, p90, max)  "
          "corr(log rho, log sub-steps)")
    for k in range(int(rec.call.max()) + 1):
        idx = np.flatnonzero((rec.call == k) & (-rec.S[:, :3].sum(1) / 3.0 > P_MIN)
                             & (rec.substeps > 0))
        idx = rng.choice(idx, size=min(2000, idx.size), replace=False)
        rho = np.array([RateEquations(law, rec.e[i], rec.D[i]).stiffness(rec.S[i]) for i in idx])
        n = rec.substeps[idx]
        corr = np.corrcoef(np.log(rho), np.log(n))[0, 1]
        print(f"{k:10d}  {idx.size:6d}  {n.mean():19.2f}  {np.median(rho):8.1f} "
              f"{np.percentile(rho, 90):6.1f} {rho.max():7.1f}  {corr:28.2f}")

    usable = np.flatnonzero((-rec.S[:, :3].sum(1) / 3.0 > P_MIN) & (rec.substeps > 0))
    pick = rng.choice(usable, size=min(args.points, usable.size), replace=False)
    S0, e0, D = rec.S[pick], rec.e[pick], rec.D[pick]
    ref = np.array([scipy_end(law, S0[j], e0[j], D[j], "DOP853", 1e-12, w, rtol=1e-13)[0]
                    for j in range(len(pick))])
    rows = []
    for tol in args.tol:
        settings = dataclasses.replace(law.settings, tol=tol)
        r = update(S0, e0, D, 0.0, params=law.params, settings=settings, tangent=False)
        rows.append(("kernel rk23", f"tol {tol:.0e}", np.mean(1 + 3 * r.substeps),
                     relative_errors(r.S, ref, w)))
    for method in ("RK23", "RK45", "DOP853"):
        for tol in args.tol:
            ends = [scipy_end(law, S0[j], e0[j], D[j], method, tol, w) for j in range(len(pick))]
            rows.append((method, f"tol {tol:.0e}", np.mean([n for _, n in ends]),
                         relative_errors(np.array([y for y, _ in ends]), ref, w)))
    for method in DIRK:
        for steps in args.steps:
            ends = [dirk_end(law, S0[j], e0[j], D[j], method, steps, w)
                    for j in range(len(pick))]
            halved = sum(1 for _, _, k in ends if k)
            rows.append((method, f"{steps} steps" + (f" ({halved} pts halved)" if halved else ""),
                         np.mean([n for _, n, _ in ends]),
                         relative_errors(np.array([y for y, _, _ in ends]), ref, w)))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["method", "setting", "rate_evaluations", "error_median", "error_p95",
                      "error_max"])
        print(f"\n{len(pick)} points; error of the end stress against DOP853 at rtol 1e-13")
        print("method          setting                evaluations  error: median     p95      max")
        for method, setting, evals, err in rows:
            q = (np.median(err), np.percentile(err, 95), err.max())
            out.writerow([method, setting, round(evals, 2), *(f"{v:.3e}" for v in q)])
            print(f"{method:15s} {setting:22s} {evals:11.1f}  {q[0]:13.2e} {q[1]:8.2e} "
                  f"{q[2]:8.2e}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
