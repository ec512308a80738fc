"""Newton solver variants of the frictionless soilbag side by side in one process.

Each variant is the same run to ``--u2`` at element size ``--h``: the default scene of
`soilbag_fenicsx.scene_file` (the frictionless thesis soilbag, P2/P1 on curved cells,
tension cut-off 100 Pa, p_init = 10 kPa, first and largest step 0.5 mm), built by
`scenes.soilbag_build.build_soilbag` like ``soilbag run``, changed in one respect:

    bound_solver   how the platen bounds are solved (`fem.problem.BOUND_SOLVERS`):
                   active_set (the default), vinewtonrsls, vinewtonssls
    ordering       MUMPS ICNTL(7), the fill-reducing ordering (0 AMD, 5 METIS, 7 auto)
    linear         the linear solve of a Newton iteration (`LINEAR_SOLVERS`): MUMPS (the
                   default) or GMRES with a field-split preconditioner

A variant is written ``solver``, ``solver:ordering`` (e.g. ``active_set:5``) or
``solver+linear`` (e.g. ``active_set+fs_schur``). The variants run one after the other,
``--rounds`` times in alternation (A B A B), after a warm-up run that compiles the kernel
and the forms, with one BLAS thread. Per run it reports the wall time and the CPU time of
the process (robust against waiting for a core on a shared machine) with its split
(`CpuSplit`: law, assembly, linear solve), the PETSc log events of the run (count and wall
seconds: MatLUFactorSym is the MUMPS analysis, MatLUFactorNum the numeric factorization,
linear = PCSetUp + KSPSolve; with a field split these also count the LU of GAMG's coarse
grid and of the small splits), the Krylov iterations (total, per linear solve and the most
in one solve; 1 per solve for MUMPS), the law and assembly seconds of the step log, and
the results: increments, Newton iterations, F_v at 1 and 2 cm (N/m), u2 at sigma_limit
(m, `soilbag_cases.Result.u2_at_sigma_limit`), the largest tensile contact reaction (N/m)
and the u2 reached (m; ``stopped``: why a run ended early). Ratios are against the first
variant of the same round. The busy cores of the machine besides this process are
sampled over each run.

Under ``mpirun -n R`` the scene is distributed and the CPU seconds are those of the
slowest rank, part by part; the wall time includes the waiting of the ranks for each
other.

Run: ``NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/newton_solver.py --h 0.005
--variants active_set vinewtonrsls --rounds 2`` (``.venv/bin/mpirun -n 2`` in front for
2 ranks)
Output: ``--out`` (default results/benchmarks/newton_solver/): runs_np<R>.csv, and per
run history_<variant>_round<i>_np<R>.csv (u2 in m, F_v in N/m of every increment).
"""

from __future__ import annotations

import argparse
import csv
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
from soilbag_fenicsx.fem.parallel import free_finished_runs  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402
from soilbag_cases import Result, scene_at, warm_up, yield_length  # noqa: E402

from soilbag_fenicsx.fem.law_snes import QuadratureLawProblem  # noqa: E402
from soilbag_fenicsx.fem.stepping import StepLog, StepSizeError  # noqa: E402
from soilbag_fenicsx.scene_file import resolve_scene  # noqa: E402
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EVENTS = ("MatLUFactorSym", "MatLUFactorNum", "PCSetUp", "KSPSolve")


#: GMRES of the field-split variants: right preconditioned, so that the tolerance is on
#: the true residual; a relative 1e-8 keeps Newton's convergence that of the exact solve
#: (0.2 cm soilbag systems needed up to 220 iterations, hence the restart and the limit)
GMRES = {"ksp_type": "gmres", "ksp_gmres_restart": 100, "ksp_rtol": 1.0e-8,
         "ksp_max_it": 400, "ksp_pc_side": "right", "ksp_norm_type": "unpreconditioned"}
#: GAMG with the near-null space of the rigid motions (`fem.field_split`), one SOR sweep
#: as smoother: in trials on single soilbag Newton systems (h = 0.5 and 0.2 cm) SOR took
#: 0.5-0.7x the GMRES iterations of the default Chebyshev/Jacobi smoother
GAMG = {"pc_type": "gamg", "pc_gamg_threshold": 0.0, "pc_gamg_agg_nsmooths": 1,
        "mg_levels_ksp_type": "richardson", "mg_levels_pc_type": "sor"}


def _split(i: int, options: dict) -> dict:
    return {f"fieldsplit_{i}_{k}": v for k, v in options.items()}


#: linear solvers of a variant ``solver+linear``: (`CosseratProblem.field_split`, PETSc
#: options). fs_schur: W = (u, omega) by GAMG, the bag's (T, L) by the Schur complement
#: of the lower block factorization, preconditioned by LU of its "selfp" approximation
#: A11 - A10 diag(A00)^-1 A01 (2 x 2; the lower factorization needs one GAMG cycle per
#: application, full two for the same iterations); fs_schur_lu: the same with MUMPS on W
#: (the Krylov cost alone); fs_split3: block Gauss-Seidel over u (GAMG, block size 2),
#: omega (ILU(0)) and (T, L) (LU).
LINEAR_SOLVERS = {
    "fs_schur": ("coupled", {
        **GMRES, "pc_type": "fieldsplit", "pc_fieldsplit_type": "schur",
        "pc_fieldsplit_schur_fact_type": "lower",
        "pc_fieldsplit_schur_precondition": "selfp",
        **_split(0, {"ksp_type": "preonly", **GAMG}),
        **_split(1, {"ksp_type": "preonly", "pc_type": "lu"})}),
    "fs_schur_lu": ("coupled", {
        **GMRES, "pc_type": "fieldsplit", "pc_fieldsplit_type": "schur",
        "pc_fieldsplit_schur_fact_type": "lower",
        "pc_fieldsplit_schur_precondition": "selfp",
        **_split(0, {"ksp_type": "preonly", "pc_type": "lu",
                     "pc_factor_mat_solver_type": "mumps", "mat_mumps_icntl_7": 0}),
        **_split(1, {"ksp_type": "preonly", "pc_type": "lu"})}),
    "fs_split3": ("separate", {
        **GMRES, "pc_type": "fieldsplit", "pc_fieldsplit_type": "multiplicative",
        **_split(0, {"ksp_type": "preonly", **GAMG, "pc_gamg_threshold": 0.01}),
        **_split(1, {"ksp_type": "preonly", "pc_type": "ilu"}),
        **_split(2, {"ksp_type": "preonly", "pc_type": "lu"})}),
}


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
        self.reset()

    def reset(self):
        self.law = self.assembly = self.linear = 0.0
        self.krylov, self.krylov_max, self.solves = 0, 0, 0
        self._after_jacobian = None

    def count_krylov(self, snes):
        """The Krylov iterations of the linear solve that followed the last Jacobian."""
        its = snes.getKSP().getIterationNumber()
        self.krylov += its
        self.krylov_max = max(self.krylov_max, its)
        self.solves += 1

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
                    split.count_krylov(args[0])
                callback(problem, *args, **kwargs)
                split.assembly += time.thread_time() - t - (split.law - law)
                if callback is jacobian:
                    split._after_jacobian = time.thread_time()
            return call

        def solve_increment(problem, *args, **kwargs):
            try:
                return solve(problem, *args, **kwargs)
            finally:
                if split._after_jacobian is not None:    # a failed last linear solve
                    split.count_krylov(problem.snes_objects[0])
                split._after_jacobian = None

        cls._evaluate_law = _evaluate_law
        cls._residual, cls._jacobian = timed(residual), timed(jacobian)
        cls.solve_increment = solve_increment


SPLIT = CpuSplit()


def _collect() -> None:
    """Free the finished run on every rank at the same point
    (`fem.parallel.free_finished_runs`), then start the next one on all ranks together."""
    free_finished_runs()
    MPI.COMM_WORLD.barrier()


def run_variant(variant: str, h: float, u2: float, ksp_rtol: float | None) -> dict:
    """One run of ``variant`` (see the module docstring); returns its table row and the
    history (u2 in m, F_v in N/m per increment). A run whose step fell below the minimum
    gives the row of its converged increments (``stopped``: the message)."""
    solver, _, linear = variant.partition("+")
    solver, _, ordering = solver.partition(":")
    layout, options = LINEAR_SOLVERS[linear] if linear else (None, {})
    if linear and ksp_rtol is not None:
        options = dict(options, ksp_rtol=ksp_rtol)
    if ordering:
        options = dict(options, mat_mumps_icntl_7=int(ordering))
    scene = resolve_scene(scene_at(h, u2))
    built = build_soilbag(scene, petsc_options=options or None)
    fe = built.scene
    P = fe.problem
    P.bound_solver = solver
    if layout:
        P.field_split = layout
    comm = fe.comm
    SPLIT.reset()
    comm.barrier()
    e0, busy0, t0, c0 = _events(), cpu_busy_seconds(), time.perf_counter(), time.process_time()
    log, stopped = StepLog(), ""
    try:
        fe.run(built.program, built.control, log=log)
    except StepSizeError as err:
        stopped = str(err)
    comm.barrier()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    busy = (cpu_busy_seconds() - busy0) / wall
    # under MPI: the CPU seconds of the slowest rank, part by part
    cpu, law, assembly, linear = (comm.allreduce(v, op=MPI.MAX) for v in
                                  (cpu, SPLIT.law, SPLIT.assembly, SPLIT.linear))
    krylov, solves = SPLIT.krylov, SPLIT.solves
    e1 = _events()
    ev = {k: (e1[k]["count"] - e0[k]["count"], e1[k]["time"] - e0[k]["time"]) for k in EVENTS}
    db = PETSc.Options()    # the kept sub-solver options must not reach the next variant
    for key in [k for k in db.getAll() if k.startswith(f"{P.prefix}fieldsplit_")]:
        db.delValue(key)
    res = Result(scene, list(fe.history), log.rows, L_yield=yield_length(scene, fe))
    rows = log.rows
    history = [(st.u2, st.F_v) for st in res.history]
    del built, fe, P
    _collect()
    return history, dict(
        variant=variant, ranks=comm.size, wall=round(wall, 2), cpu=round(cpu, 2),
        cpu_law=round(law, 2), cpu_assembly=round(assembly, 2), cpu_linear=round(linear, 2),
        linear=round(ev["PCSetUp"][1] + ev["KSPSolve"][1], 2),
        analysis_count=ev["MatLUFactorSym"][0], analysis=round(ev["MatLUFactorSym"][1], 2),
        numeric_count=ev["MatLUFactorNum"][0], numeric=round(ev["MatLUFactorNum"][1], 2),
        krylov=krylov, krylov_per_solve=round(krylov / solves, 1) if solves else math.nan,
        krylov_max=SPLIT.krylov_max,
        law=round(sum(r["law_seconds"] for r in rows), 2),
        assembly=round(sum(r["residual_seconds"] + r["jacobian_seconds"] for r in rows), 2),
        increments=res.increments, attempts=len(rows), newton=res.newton_iterations,
        F_v_1cm=res.value_at(0.01, "F_v"), F_v_2cm=res.value_at(0.02, "F_v"),
        u2_sigma_limit=res.u2_at_sigma_limit(),
        contact_tension=max(s.contact_tension for s in res.history),
        u2_reached=res.u2_reached, stopped=stopped,
        other_busy_cores=round(max(busy - comm.size, 0.0), 2))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.01, help="element size (m)")
    ap.add_argument("--u2", type=float, default=0.02, help="final platen displacement (m)")
    ap.add_argument("--variants", nargs="+", default=["active_set", "vinewtonrsls"])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--ksp-rtol", type=float, default=None,
                    help="GMRES relative tolerance of the field-split variants (default: "
                         "that of GMRES)")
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
            history, row = run_variant(v, args.h, args.u2, args.ksp_rtol)
            row = dict(row, round=rnd, h=args.h)
            first = first or row
            for k in ("cpu", "cpu_linear", "cpu_law", "wall", "linear", "numeric"):
                row[f"{k}_ratio"] = round(row[k] / first[k], 3) if first[k] else math.nan
            rows.append(row)
            if MPI.COMM_WORLD.rank == 0:
                with open(args.out / f"history_{v}_round{rnd}_np{MPI.COMM_WORLD.size}.csv",
                          "w", newline="") as f:
                    csv.writer(f).writerows([("u2", "F_v"), *history])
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
