"""Wall time and Newton iterations of the full frictionless soilbag run, 1 against 2 ranks.

Runs ``demos/ch4_soilbag_frictionless.py`` (tension cut-off 100 Pa, p_init = 10 kPa, the
demo's step control) to ``--u2`` under ``mpirun -n R`` for each R of ``--ranks``, one
after the other, and reads the run's history.csv and log.csv. Per run it reports

    wall       seconds of the whole process, split (key_results.json of the run) into
               setup     wall - load - figures: imports, mesh, spaces, forms, initial state
               load      from the equilibrium to the end of the load (the run's clock)
               output    of ``load``: the fields and history written, the bag stress
                         recorded, the checkpoints and the shear-band measurements
               figures   the figures after the run
    run        seconds of all attempted increments (the log), split into
               law       kernel + quadrature bookkeeping (``law_seconds``)
               residual  residual assembly, jacobian  Jacobian assembly
               rest      run - law - residual - jacobian: mostly the MUMPS factorization and
                         solves, plus SNES overhead
               wasted    the share of ``run`` spent in attempts that did not converge
    increments, attempts, failed, Newton iterations (all attempts), u2 at sigma_limit,
    for each combination of ``--max-it`` (the Newton iterations before a cut-back),
    ``--residual-tol`` (Newton's absolute tolerance relative to F_v; 0 = the floor
    1e-9 E t, the tolerance before it was relative), ``--du-max`` (largest step, m) and
    ``--du-first`` (first step, m).

The machine's other load is sampled over each run (busy cores besides ours, from
/proc/stat) so the noise is on record. Timings are for comparing the runs side by side.

Run: ``NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/soilbag_full.py --h 0.005 --ranks 1 2``
Output: ``--out`` (default results/benchmarks/soilbag_full/): summary.csv and one results
folder per run.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from fem_block import cpu_busy_seconds, git_state  # noqa: E402

import soilbag_fenicsx  # noqa: E402,F401  (MPI before dolfinx)
from soilbag_fenicsx.scene_file import SCHEMA  # noqa: E402
from soilbag_fenicsx.scenes.soilbag import DEFAULT_DU_MAX  # noqa: E402
from soilbag_fenicsx.soilbag_report import KEY_RESULTS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "demos" / "ch4_soilbag_frictionless.py"
SIGMA_LIMIT = 70.0e6
DEFAULT_DU_FIRST = SCHEMA["loading"]["du_first"][0]
#: the parts of the run's clock written between increments
OUTPUT_PARTS = ("fields and history", "bag record", "checkpoints", "band measures")


def _rows(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


def summarize(run_dir: Path, wall: float, ranks: int, other_load: float) -> dict:
    """The table row of one finished run (see the module docstring)."""
    log = _rows(run_dir / "log.csv")
    hist = _rows(run_dir / "history.csv")
    secs = {k: sum(float(r[f"{k}seconds"]) for r in log) for k in ("", "law_", "residual_",
                                                                      "jacobian_")}
    failed = [r for r in log if r["converged"] != "True"]
    limit = next((float(r["u2"]) for r in hist if float(r["sigma_bag"]) >= SIGMA_LIMIT * (1 - 1e-9)),
                 float("nan"))
    run = secs[""]
    clock = json.loads((run_dir / KEY_RESULTS).read_text())["seconds"]
    output = sum(clock.get(k, 0.0) for k in OUTPUT_PARTS)
    return dict(ranks=ranks, wall=round(wall, 1),
                setup=round(wall - clock["run"] - clock["figures"], 1),
                load=round(clock["run"], 1), output=round(output, 1),
                figures=round(clock["figures"], 1), run=round(run, 1),
                law=round(secs["law_"], 1), residual=round(secs["residual_"], 1),
                jacobian=round(secs["jacobian_"], 1),
                rest=round(run - secs["law_"] - secs["residual_"] - secs["jacobian_"], 1),
                wasted=round(sum(float(r["seconds"]) for r in failed) / run, 3),
                increments=len(hist) - 1, attempts=len(log), failed=len(failed),
                newton=sum(int(r["iterations"]) for r in log),
                u2_end=float(hist[-1]["u2"]), u2_sigma_limit=limit,
                other_busy_cores=round(other_load, 2))


def run_one(ranks: int, h: float, u2: float, solver: dict, out: Path) -> dict:
    """One demo run; ``solver``: snes_max_it, residual_tol, du_max, du_first."""
    mpirun = Path(sys.executable).parent / "mpirun"
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    run_dir = out / (f"h{h * 1000:g}mm_np{ranks}_maxit{solver['snes_max_it']}"
                     f"_rtol{solver['residual_tol']:g}_dumax{solver['du_max'] * 1000:g}mm"
                     f"_dufirst{solver['du_first'] * 1000:g}mm")
    cmd = [str(mpirun), "-n", str(ranks), sys.executable, str(DEMO), "--h", str(h),
           "--u2", str(u2), "--snes-max-it", str(solver["snes_max_it"]),
           "--residual-tol", str(solver["residual_tol"]), "--du-max", str(solver["du_max"]),
           "--du", str(solver["du_first"]), "--out", str(run_dir)]
    busy0, t0 = cpu_busy_seconds(), time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    busy = (cpu_busy_seconds() - busy0) / wall
    if proc.returncode != 0:
        raise RuntimeError(f"{ranks}-rank run failed:\n{proc.stderr[-3000:]}")
    return dict(summarize(run_dir, wall, ranks, max(busy - ranks, 0.0)), **solver)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.005, help="element size (m); thesis 0.002")
    ap.add_argument("--u2", type=float, default=0.02, help="final platen displacement (m)")
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--max-it", type=int, nargs="+", default=[25],
                    help="snes_max_it values")
    ap.add_argument("--residual-tol", type=float, nargs="+", default=[1e-6],
                    help="residual tolerances relative to F_v (0: the fixed floor)")
    ap.add_argument("--du-max", type=float, nargs="+", default=[DEFAULT_DU_MAX],
                    help="largest steps (m); every combination with --ranks is run")
    ap.add_argument("--du-first", type=float, nargs="+", default=[DEFAULT_DU_FIRST],
                    help="first steps (m)")
    ap.add_argument("--out", type=Path, default=ROOT / "results/benchmarks/soilbag_full")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    solvers = [dict(snes_max_it=m, residual_tol=t, du_max=d, du_first=f) for m, t, d, f in
               itertools.product(args.max_it, args.residual_tol, args.du_max, args.du_first)]
    rows = [run_one(r, args.h, args.u2, sv, args.out) for sv in solvers for r in args.ranks]
    with open(args.out / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[*rows[0], "commit"])
        w.writeheader()
        for r in rows:
            w.writerow(dict(r, commit=git_state()))
    for r in rows:
        print(", ".join(f"{k} {v}" for k, v in r.items()))
    if len(args.ranks) > 1:
        for sv in solvers:
            same = [r for r in rows if all(r[k] == v for k, v in sv.items())]
            a, b = same[0], same[-1]
            print(f"{sv}: speed-up {a['ranks']} -> {b['ranks']} ranks: "
                  f"{a['wall'] / b['wall']:.2f} (wall)")
    return rows


if __name__ == "__main__":
    main()
