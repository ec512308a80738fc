"""Newton solver variants of the frictionless soilbag side by side in one process.

Each variant is the same run to ``--u2`` at element size ``--h``: the default scene of
`soilbag_fenicsx.scene_file` (the frictionless thesis soilbag, P2/P1 on curved cells,
tension cut-off 100 Pa, p_init = 10 kPa, first and largest step 0.5 mm), built by
`scenes.soilbag_build.build_soilbag` like ``soilbag run``, changed in one respect:

    bound_solver   how the platen bounds are solved (`fem.problem.BOUND_SOLVERS`):
                   active_set (the default), vinewtonrsls, vinewtonssls
    ordering       MUMPS ICNTL(7), the fill-reducing ordering (0 AMD, 5 METIS, 7 auto)

A variant is written ``solver`` or ``solver:ordering`` (e.g. ``active_set:5``). The
variants run one after the other, ``--rounds`` times in alternation (A B A B), after a
warm-up run that compiles the kernel and the forms, with one BLAS thread. Per run it
reports the wall time and the CPU time of the process (robust against waiting for a
core on a shared machine) with its split (`CpuSplit`: law, assembly, linear solve),
the PETSc log events of the run (count and wall seconds:
MatLUFactorSym is the MUMPS analysis, MatLUFactorNum the numeric factorization, linear =
PCSetUp + KSPSolve), the law and assembly seconds of the step log, and the results: increments, Newton iterations, F_v at
1 and 2 cm (N/m), u2 at sigma_limit (m, `soilbag_cases.Result.u2_at_sigma_limit`) and the
largest tensile contact reaction (N/m). Ratios are against the first variant of the same
round. The busy cores of the machine besides this process are sampled over each run.

Under ``mpirun -n R`` the scene is distributed and the CPU seconds are those of the
slowest rank, part by part; the wall time includes the waiting of the ranks for each
other.

Run: ``NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/newton_solver.py --h 0.005
--variants active_set vinewtonrsls --rounds 2`` (``.venv/bin/mpirun -n 2`` in front for
2 ranks)
Output: ``--out`` (default results/benchmarks/newton_solver/): runs_np<R>.csv.
"""

from __future__ import annotations

import argparse
import csv
import gc
import math
import os
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):   # one thread per process, as
    os.environ.setdefault(_var, "1")                        # the MPI runs (before numpy)
sys.path.insert(0, str(Path(__file__).parent))
import soilbag_fenicsx  # noqa: E402,F401  (MPI before dolfinx)
from fem_block import cpu_busy_seconds, git_state  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402
from soilbag_cases import Result, scene_at, warm_up, yield_length  # noqa: E402

from soilbag_fenicsx.fem.law_snes import QuadratureLawProblem  # noqa: E402
from soilbag_fenicsx.scene_file import resolve_scene  # noqa: E402
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EVENTS = ("MatLUFactorSym", "MatLUFactorNum", "PCSetUp", "KSPSolve")


def _events() -> dict:
    return {e: PETSc.Log.Event(e).getPerfInfo() for e in EVENTS}


class CpuSplit:
    """Thread CPU seconds (`time.thread_time`, not inflated by waiting for a core) of
    the law evaluations, of the assembly (residual and Jacobian callbacks without their
    law evaluations) and of the linear solve (from the end of a Jacobian callback to the
    next residual callback: MUMPS factorization and solve, plus the small SNES work
    there, for vinewtonrsls also the reduced matrix), by wrapping the callbacks of
    `QuadratureLawProblem` (installed before the problems are built)."""

    def __init__(self):
        self.law = self.assembly = self.linear = 0.0
        self._after_jacobian = None

    def reset(self):
        self.law = self.assembly = self.linear = 0.0
        self._after_jacobian = None

    def install(self):
        cls, split = QuadratureLawProblem, self
        evaluate, residual, jacobian, solve = (cls._evaluate_law, cls._residual,
                                               cls._jacobian, cls.solve_increment)

        def _evaluate_law(problem, x, tangent):
            t = time.thread_time()
            ok = evaluate(problem, x, tangent)
            split.law += time.thread_time() - t
            return ok

        def timed(callback):
            def call(problem, *args, **kwargs):
                t, law = time.thread_time(), split.law
                if split._after_jacobian is not None:
                    split.linear += t - split._after_jacobian
                    split._after_jacobian = None
                callback(problem, *args, **kwargs)
                split.assembly += time.thread_time() - t - (split.law - law)
                if callback is jacobian:
                    split._after_jacobian = time.thread_time()
            return call

        def solve_increment(problem, *args, **kwargs):
            try:
                return solve(problem, *args, **kwargs)
            finally:
                split._after_jacobian = None

        cls._evaluate_law = _evaluate_law
        cls._residual, cls._jacobian = timed(residual), timed(jacobian)
        cls.solve_increment = solve_increment


SPLIT = CpuSplit()


def _collect() -> None:
    """Free the unreferenced objects of a finished run on every rank at the same point:
    their PETSc objects are destroyed collectively, and a garbage collection at a
    different moment on each rank (inside the next run's collectives) deadlocked 2-rank
    runs."""
    gc.collect()
    MPI.COMM_WORLD.barrier()


def run_variant(variant: str, h: float, u2: float) -> dict:
    """One run of ``variant`` (see the module docstring); returns its table row."""
    solver, _, ordering = variant.partition(":")
    scene = resolve_scene(scene_at(h, u2))
    built = build_soilbag(scene, petsc_options={"mat_mumps_icntl_7": int(ordering)}
                          if ordering else None)
    fe = built.scene
    P = fe.problem
    P.bound_solver = solver
    comm = fe.comm
    SPLIT.reset()
    comm.barrier()
    e0, busy0, t0, c0 = _events(), cpu_busy_seconds(), time.perf_counter(), time.process_time()
    _, log = fe.run(built.program, built.control)
    comm.barrier()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    busy = (cpu_busy_seconds() - busy0) / wall
    # under MPI: the CPU seconds of the slowest rank, part by part
    cpu, law, assembly, linear = (comm.allreduce(v, op=MPI.MAX) for v in
                                  (cpu, SPLIT.law, SPLIT.assembly, SPLIT.linear))
    e1 = _events()
    ev = {k: (e1[k]["count"] - e0[k]["count"], e1[k]["time"] - e0[k]["time"]) for k in EVENTS}
    res = Result(scene, list(fe.history), log.rows, L_yield=yield_length(scene, fe))
    rows = log.rows
    del built, fe, P
    _collect()
    return dict(
        variant=variant, ranks=comm.size, wall=round(wall, 2), cpu=round(cpu, 2),
        cpu_law=round(law, 2), cpu_assembly=round(assembly, 2), cpu_linear=round(linear, 2),
        linear=round(ev["PCSetUp"][1] + ev["KSPSolve"][1], 2),
        analysis_count=ev["MatLUFactorSym"][0], analysis=round(ev["MatLUFactorSym"][1], 2),
        numeric_count=ev["MatLUFactorNum"][0], numeric=round(ev["MatLUFactorNum"][1], 2),
        law=round(sum(r["law_seconds"] for r in rows), 2),
        assembly=round(sum(r["residual_seconds"] + r["jacobian_seconds"] for r in rows), 2),
        increments=res.increments, attempts=len(rows), newton=res.newton_iterations,
        F_v_1cm=res.value_at(0.01, "F_v"), F_v_2cm=res.value_at(0.02, "F_v"),
        u2_sigma_limit=res.u2_at_sigma_limit(),
        contact_tension=max(s.contact_tension for s in res.history),
        other_busy_cores=round(max(busy - comm.size, 0.0), 2))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.01, help="element size (m)")
    ap.add_argument("--u2", type=float, default=0.02, help="final platen displacement (m)")
    ap.add_argument("--variants", nargs="+", default=["active_set", "vinewtonrsls"])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "results/benchmarks/newton_solver")
    args = ap.parse_args(argv)
    if MPI.COMM_WORLD.rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
    PETSc.Log.begin()
    SPLIT.install()
    warm_up()
    _collect()
    rows = []
    for rnd in range(args.rounds):
        first = None
        for v in args.variants:
            row = dict(run_variant(v, args.h, args.u2), round=rnd, h=args.h)
            first = first or row
            for k in ("cpu", "cpu_linear", "cpu_law", "wall", "linear", "numeric"):
                row[f"{k}_ratio"] = round(row[k] / first[k], 3) if first[k] else math.nan
            rows.append(row)
            if MPI.COMM_WORLD.rank == 0:
                print(", ".join(f"{k} {v}" for k, v in row.items()), flush=True)
    if MPI.COMM_WORLD.rank == 0:
        with open(args.out / f"runs_np{MPI.COMM_WORLD.size}.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=[*rows[0], "commit"])
            w.writeheader()
            for r in rows:
                w.writerow(dict(r, commit=git_state()))
    return rows


if __name__ == "__main__":
    main()
