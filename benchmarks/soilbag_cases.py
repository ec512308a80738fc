"""Shared helpers of the soilbag accuracy and stability studies.

A soilbag run of a study is a scene (the sections of a scene file that it changes
against the defaults of `soilbag_fenicsx.scene_file`) built by
`scenes.soilbag_build.build_soilbag`, the path of ``soilbag run``, so a study runs on the
same defaults as the command line. `run_scene` runs one and returns its outcome, cost and
read-outs of the history (`Result`: values at a platen displacement, u2 at sigma_limit);
further Richardson extrapolation, relative errors, CSV and log-log plot writers, the
option parser and the run information. Units are SI: u2 in m, forces per metre depth in
N/m, pressures and stresses in Pa, times in s.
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
from soilbag_fenicsx.scene_file import resolve_scene
from soilbag_fenicsx.scenes.soilbag import Soilbag
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag

from provenance import git_head


def scene_at(h: float, u2_end: float, **loading) -> dict:
    """Scene sections of the default soilbag (the frictionless thesis soilbag) at element
    size ``h`` (m), compressed to ``u2_end`` (m); ``loading`` adds keys of ``[loading]``
    (e.g. du_first, du_max in m)."""
    return {"geometry": {"h": h}, "loading": {"u2_end": u2_end, **loading}}


def yield_length(scene: dict, fe: Soilbag) -> float:
    """Perimeter (m) at which the uniform bag of a resolved frictionless scene yields,
    L_free (1 + sigma_limit / E); nan for the interlocked and frictional bags (no uniform
    bag stress)."""
    bag = scene["bag"]
    if bag["interface"] != "frictionless":
        return math.nan
    return fe.bag.L_free * (1.0 + bag["sigma_limit"] / bag["E"])


@dataclasses.dataclass
class Result:
    """One soilbag run: its resolved scene (a rejected run: the sections as given), the
    history (list of SoilbagState), the step log rows, the step control it ran with, the
    wall and CPU seconds of the run (scene set-up excluded), the yield length of the
    uniform bag (m, `yield_length`) and the outcome."""

    scene: dict
    history: list
    rows: list
    control: StepControl | None = None
    wall: float = 0.0
    cpu: float = 0.0
    L_yield: float = math.nan
    outcome: str = ""   # "converged", "cut back" (converged after cut-backs), "failed" or
                        # "rejected" (the scene or the set-up refused the input, nothing run)
    message: str = ""   # failure message ("" if none)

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
        through yield, sigma_bag is clipped); nan if not reached or if the bag has no
        uniform yield length (interlocked, frictional)."""
        L = np.array([s.L for s in self.history])
        u = np.array([s.u2 for s in self.history])
        above = np.nonzero(L >= self.L_yield)[0]
        if not above.size or above[0] == 0:
            return math.nan
        k = above[0]
        return float(u[k - 1] + (self.L_yield - L[k - 1]) / (L[k] - L[k - 1]) * (u[k] - u[k - 1]))


def run_scene(data: dict, control: StepControl | None = None, configure=None) -> Result:
    """Resolve the scene sections ``data`` (`resolve_scene`), build them (`build_soilbag`)
    and run the scene's load program with ``control`` (None: the scene's own, from
    loading.du_first and du_max); ``configure(soilbag)``, if given, is called on the built
    `Soilbag` before the run (a benchmark's variant). A SceneError or another ValueError of the set-up ends
    the run as "rejected", a StepSizeError or any other exception of the run as "failed",
    each with its message; the converged increments so far are kept."""
    try:
        scene = resolve_scene(data)
        built = build_soilbag(scene)
    except ValueError as err:       # SceneError is a ValueError
        return Result(data, [], [], control, outcome="rejected", message=str(err))
    control = control or built.control
    fe = built.scene
    if configure is not None:
        configure(fe)
    message = ""
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        _, log = fe.run(built.program, control)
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
    return Result(scene, list(fe.history), rows, control, wall, cpu,
                  yield_length(scene, fe), outcome, message)


def warm_up() -> None:
    """Compile the kernel and the forms once (a 2 mm run on a 4 cm mesh), so that the
    first timed run does not pay the JIT."""
    run_scene(scene_at(0.04, 0.002))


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

