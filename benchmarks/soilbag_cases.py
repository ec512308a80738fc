"""Shared helpers of the soilbag accuracy and stability studies.

One soilbag run (`run_case`) with its outcome, cost and physical results,
read-outs of the history (values at a platen displacement, u2 at sigma_limit), Richardson
extrapolation, CSV and log-log plot writers and the run information. Units are SI: u2 in
m, forces per metre depth in N/m, pressures and stresses in Pa, times in s.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import os
import platform
import sys
import time
import traceback
from pathlib import Path

import numpy as np

import soilbag_fenicsx  # noqa: F401  (before dolfinx)
from soilbag_fenicsx.fem.stepping import StepControl, StepSizeError
from soilbag_fenicsx.material import QUARTZ_SAND, HypoplasticLaw
from soilbag_fenicsx.material.truss import BagParameters
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag, step_control

from provenance import git_head

#: the step control of the soilbag demos: first and largest step 0.5 mm, min 1 um
DEFAULT_CONTROL = step_control()


@dataclasses.dataclass
class Case:
    """One soilbag run (the frictionless thesis soilbag unless changed).

    h             element size (m); B0, H0, r: bag width, height, corner radius (m)
    e0, p_init    initial void ratio and isotropic pressure (Pa, held by confinement)
    p_cut         tension cut-off of the law (Pa); d50 grain size (m, None: quartz sand)
    bag           BagParameters; bag_coupling "lagrange" or "penalty"
    interface     "frictionless" or "interlocked"; rotation_penalty of the interlocked
                  rotation tie (N/m, None: the scene default 100 E t)
    u_degree, w_degree, quad_degree, geometry_degree
                  displacement and rotation degrees, quadrature degree, cell geometry
                  degree (the studies in docs/accuracy.md ran with 1)
    u2_end        platen displacement to reach (m); control: StepControl of u2 (m)
    """

    name: str
    h: float = 0.02
    B0: float = 0.40
    H0: float = 0.10
    r: float = 0.02
    e0: float = 0.60
    p_init: float = 1.0e4
    p_cut: float = 100.0
    d50: float | None = None
    bag: BagParameters = dataclasses.field(default_factory=BagParameters)
    bag_coupling: str = "lagrange"
    interface: str = "frictionless"
    rotation_penalty: float | None = None
    u_degree: int = 2
    geometry_degree: int = 2
    w_degree: int = 1
    quad_degree: int = 2
    u2_end: float = 0.02
    control: StepControl = dataclasses.field(
        default_factory=lambda: dataclasses.replace(DEFAULT_CONTROL))

    def scene(self) -> Soilbag:
        params = dataclasses.replace(QUARTZ_SAND, p_cut=self.p_cut,
                                     **({} if self.d50 is None else {"d50": self.d50}))
        sm = build_mesh("rounded", B0=self.B0, H0=self.H0, r=self.r, h=self.h,
                        geometry_degree=self.geometry_degree)
        return Soilbag(sm, HypoplasticLaw(params), e0=self.e0, p_init=self.p_init,
                       bag=self.bag, bag_coupling=self.bag_coupling, interface=self.interface,
                       rotation_penalty=self.rotation_penalty, u_degree=self.u_degree,
                       w_degree=self.w_degree, quad_degree=self.quad_degree)


@dataclasses.dataclass
class Result:
    """Outcome of `run_case`: the history (list of SoilbagState), the step log rows, the
    wall and CPU seconds of the run (scene set-up excluded), the yield length of the
    uniform (frictionless) bag (m; nan for the interlocked bag) and the outcome."""

    case: Case
    history: list
    rows: list
    wall: float
    cpu: float
    L_yield: float
    cells: int
    outcome: str        # "converged", "cut back" (converged after cut-backs), "failed" or
                        # "rejected" (invalid input, nothing run)
    message: str        # failure message ("" if none)

    @property
    def u2_reached(self) -> float:
        return self.history[-1].u2 if self.history else math.nan

    @property
    def newton_iterations(self) -> int:
        return sum(r["iterations"] for r in self.rows)

    @property
    def increments(self) -> int:
        return sum(1 for r in self.rows if r["converged"])

    @property
    def cutbacks(self) -> int:
        return sum(1 for r in self.rows if not r["converged"])

    def value_at(self, u2, key):
        """History value ``key`` at the platen displacement u2 (m), linear between the
        two bracketing increments (exact if an increment ends there); nan beyond the run."""
        u = np.array([s.u2 for s in self.history])
        if not u.size or u2 > u[-1] * (1 + 1e-9) or u2 < u[0]:
            return math.nan
        return float(np.interp(u2, u, [getattr(s, key) for s in self.history]))

    def u2_at_sigma_limit(self):
        """u2 (m) at which the bag perimeter reaches the yield length L_free (1 +
        sigma_limit / E), linear in L between the bracketing increments (L is continuous
        through yield, sigma_bag is clipped); nan if not reached. Interlocked bag (no
        uniform yield length): the first increment end where the largest bag stress
        reaches sigma_limit (resolution: the load step)."""
        if math.isnan(self.L_yield):
            limit = self.case.bag.sigma_limit * (1 - 1e-9)
            return next((s.u2 for s in self.history if s.sigma_bag_max >= limit), math.nan)
        L = np.array([s.L for s in self.history])
        u = np.array([s.u2 for s in self.history])
        above = np.nonzero(L >= self.L_yield)[0]
        if not above.size or above[0] == 0:
            return math.nan
        k = above[0]
        return float(u[k - 1] + (self.L_yield - L[k - 1]) / (L[k] - L[k - 1]) * (u[k] - u[k - 1]))

    def all_finite(self) -> bool:
        """Every recorded force, tension, length, bag stress and volume change is finite."""
        return all(math.isfinite(getattr(s, k)) for s in self.history
                   for k in ("F_v", "F_v_bottom", "T", "L", "sigma_bag", "dV_over_V0"))


def run_case(case: Case) -> Result:
    """Build and run ``case``. A ValueError of the set-up ends it as "rejected", a
    StepSizeError or any other exception of the run as "failed", each with its message;
    the converged increments so far are kept."""
    try:
        scene = case.scene()
    except ValueError as err:
        return Result(case, [], [], 0.0, 0.0, math.nan, 0, "rejected", str(err))
    cells = scene.sm.mesh.topology.index_map(2).size_global
    L_yield = (scene.bag.L_free * (1.0 + case.bag.sigma_limit / case.bag.E)
               if case.interface == "frictionless" else math.nan)
    message = ""
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        _, log = scene.run(case.u2_end, case.control)
        rows = log.rows
    except StepSizeError as err:
        rows, message = err.history.rows, str(err)
    except Exception as err:  # noqa: BLE001  (reported in the table, never hidden)
        rows = []
        message = f"{type(err).__name__}: {err}"
        traceback.print_exc()
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    if message:
        outcome = "failed"
    else:
        outcome = "cut back" if any(not r["converged"] for r in rows) else "converged"
    return Result(case, list(scene.history), rows, wall, cpu, L_yield, cells, outcome,
                  message)


def warm_up() -> None:
    """Compile the kernel and the forms once (a 2 mm run on a 4 cm mesh), so that the
    first timed run does not pay the JIT."""
    run_case(Case("warm-up", h=0.04, u2_end=0.002))


def richardson(q_coarse, q_mid, q_fine, ratio=2.0):
    """Richardson extrapolation of three values on meshes refined by ``ratio``: returns
    (extrapolated value, observed order). If the differences do not shrink monotonically
    the observed order is undefined: order 2 (the P2 rate) is assumed and returned as nan
    order so that the caller can say so."""
    d1, d2 = q_mid - q_coarse, q_fine - q_mid
    if d1 != 0 and d2 / d1 > 0 and abs(d2) < abs(d1):
        p = math.log(abs(d1 / d2)) / math.log(ratio)
        return q_fine + d2 / (ratio ** p - 1), p
    return q_fine + d2 / (ratio ** 2 - 1), math.nan


def relerr(value, ref):
    return abs(value / ref - 1.0) if ref and math.isfinite(ref) else math.nan


def write_csv(file: Path, rows: list[dict]) -> None:
    columns = list(dict.fromkeys(k for r in rows for k in r))
    with open(file, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def loglog_plot(file: Path, rows, curve_key, x_key, y_keys, title, labels=None) -> None:
    """One panel per error column in ``y_keys``, one curve per value of ``curve_key``,
    error against ``x_key`` (log-log); non-finite or zero errors are left out."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(y_keys), figsize=(4.6 * len(y_keys), 4.2), squeeze=False)
    curves = list(dict.fromkeys(r[curve_key] for r in rows))
    for ax, y in zip(axes[0], y_keys):
        for i, c in enumerate(curves):
            pts = sorted((r[x_key], r[y]) for r in rows if r[curve_key] == c
                         and math.isfinite(r[y]) and r[y] > 0)
            if pts:
                ax.loglog(*zip(*pts), "o-", color=f"C{i}", ms=4, label=str(c))
        ax.set_xlabel(x_key.replace("_", " "))
        ax.set_ylabel((labels or {}).get(y, y))
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(file, dpi=120)
    plt.close(fig)


def study_parser(doc: str, name: str, quick_help: str = "tiny version for the smoke test"):
    """Parser with the options of every study: --out (results/benchmarks/<name>), --quick."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(f"results/benchmarks/{name}"))
    parser.add_argument("--quick", action="store_true", help=quick_help)
    return parser


def start_study(parser, argv):
    """Parse ``argv`` (None: the command line) and create the output folder; returns
    (args, argv as a list, start time, load average at the start) for `run_info`."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    return args, argv, time.perf_counter(), os.getloadavg()[0]


def run_info(script: str, argv, t_start: float, load_start) -> str:
    """Command, date, git HEAD, versions, wall time and the load average (1 min) at the
    start and the end: the machine is shared, so absolute times are indicative only."""
    head = git_head()
    return (f"command: python {script} {' '.join(argv)}\n"
            f"date: {time.strftime('%Y-%m-%d %H:%M:%S')}\ngit HEAD: {head}\n"
            f"python {platform.python_version()} on {platform.machine()}, "
            f"{len(os.sched_getaffinity(0))} cores, NUMBA_NUM_THREADS="
            f"{os.environ.get('NUMBA_NUM_THREADS', 'unset')}\n"
            f"load average (1 min) at start / end: {load_start:.1f} / {os.getloadavg()[0]:.1f}\n"
            f"wall time: {time.perf_counter() - t_start:.0f} s\n")

