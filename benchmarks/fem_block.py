"""FE cost benchmark: plane-strain biaxial compression of a polar hypoplastic block.

The homogeneous block scene (`soilbag_fenicsx.scenes.homogeneous_block`) with the
micro-polar hypoplastic law (rk23 point integrator, the package default), e0 = 0.60,
isotropic p0 = 100 kPa, follower pressure on the free side, compressed to 2 % axial strain
in increments of 0.2 % (10 nominal increments), on a triangle mesh of about 50,000
unknowns (P2 displacement + P1 rotation: nx = ny = 74 gives 50,027).

Step control: StepControl(0.002, 2e-6, 0.002, grow=2): after a cut-back the step grows
back to 0.2 %. (The scene's default control has grow = 1 and, because the first
increment is cut to 0.025 % on this mesh, would then need 80 increments: ``--grow 1``.)

Per attempted increment it records the Newton iterations and splits the wall time into
    law       kernel + quadrature bookkeeping (the package's ``law_seconds``), split into
              kernel    the call ``law.update`` (timed through a wrapper law),
              evaluate  the Expression evaluation of the strains (``rule.evaluate``),
              write     the writes into the quadrature Functions (``rule.write``; both
                        timed through wrappers on the rule instance),
              sync      the rest, mostly the wait in the allreduce of the ok flag;
    residual  residual assembly, jacobian  Jacobian assembly;
    rest      seconds - law - residual - jacobian, split with the PETSc log into
              linear    PCSetUp (MUMPS LU factorization, every Newton iteration) + KSPSolve
                        (triangular solves), and the remaining SNES overhead.
Package code is not modified. The issue target "kernel plus quadrature bookkeeping no
more than the linear solve time per iteration" is checked as law <= linear, summed over
the converged increments (failed attempts are reported apart). The law is evaluated
iterations + 1 times per increment, so the per-evaluation ratio is reported as well.

After the run a small profiling pass calls the pieces of one law evaluation directly at
the final state (``rule.evaluate(problem._kin_expr)``, the raw Numba kernel, the
plane-strain wrapper, each ``rule.write``, the scatter) to locate the hotspots.

Modes
-----
worker (default)  one run on the ranks of MPI.COMM_WORLD (use it under mpirun); rank 0
                  prints a table and a ``RESULT {json}`` line and writes the files.
--ranks 1 2       driver: launches ``mpirun -n 1`` and ``mpirun -n 2`` workers one after
                  another (``--repeat`` times each, interleaved), keeps the faster run of
                  each configuration, prints the tables and the speed-up, writes the
                  files, and reports how many cores other processes kept busy (noise).
--quick           tiny mesh (nx = ny = 6), for smoke runs (a few seconds).

Run: ``NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/fem_block.py --ranks 1 2``
(the driver sets NUMBA_NUM_THREADS = OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = 1 for the
workers, so 1 rank uses one core). Output: ``--out`` (default results/benchmarks/fem_block/):
increments.csv, summary.csv, results.json.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import soilbag_fenicsx  # noqa: F401  (loads MPI before dolfinx)
from soilbag_fenicsx.material import HypoplasticLaw, IntegratorSettings
from soilbag_fenicsx.material.integrators import SCHEDULE_LEN, update_points
from soilbag_fenicsx.material.point_update import PLANE_STRAIN_INDEX

E0, P0, STRAIN, STEPS, NX = 0.60, 100e3, 0.02, 10, 74
DEFAULT_OUT = Path("results/benchmarks/fem_block")
PETSC_EVENTS = ("KSPSolve", "PCSetUp", "MatLUFactorSym", "MatLUFactorNum", "MatSolve",
                "SNESLineSearch")


def unknowns(nx: int, ny: int) -> int:
    """Global unknowns of P2 (2 components) + P1 on an nx x ny triangle mesh."""
    return 2 * (2 * nx + 1) * (2 * ny + 1) + (nx + 1) * (ny + 1)


# ----- instrumentation (script-side wrappers; package code untouched) ---------------------
class TimedLaw:
    """Delegates to ``law``; accumulates the wall time of ``integrate`` (the kernel call)."""

    def __init__(self, law):
        self.law = law
        self.seconds = 0.0
        self.calls = 0
        self.log = []    # per call: (seconds, mean sub-steps, max sub-steps, ok)

    def __getattr__(self, name):
        return getattr(self.law, name)

    def integrate(self, *args, **kwargs):
        t0 = time.perf_counter()
        res = self.law.integrate(*args, **kwargs)
        dt = time.perf_counter() - t0
        self.seconds += dt
        self.calls += 1
        self.log.append((dt, float(res.substeps.mean()), int(res.substeps.max()), res.ok))
        return res


def time_rule_methods(rule, acc: dict) -> None:
    """Wrap ``rule.evaluate`` and ``rule.write`` of this instance with timers."""
    for name in ("evaluate", "write"):
        fn = getattr(rule, name)

        def timed(*args, _fn=fn, _name=name, **kwargs):
            t0 = time.perf_counter()
            try:
                return _fn(*args, **kwargs)
            finally:
                acc[_name] += time.perf_counter() - t0

        setattr(rule, name, timed)


def petsc_times(PETSc) -> dict:
    return {ev: PETSc.Log.Event(ev).getPerfInfo()["time"] for ev in PETSC_EVENTS}


# ----- worker ------------------------------------------------------------------------------
def profile_law_parts(problem, law, repeat: int = 5) -> dict:
    """Best-of-``repeat`` seconds of the parts of one law evaluation at the current state
    (the last converged increment), called directly."""
    from soilbag_fenicsx.material.point_update import update as update7

    rule, comm = problem.rule, problem.mesh.comm
    kin = rule.evaluate(problem._kin_expr)
    dE = np.ascontiguousarray(kin[:, :6])
    dW = np.ascontiguousarray(kin[:, 6])
    S, e = problem.S_n, problem.e_n
    res = law.update(S, e, dE, dW, tangent=True)
    C36 = res.C.reshape(rule.size, 36)
    n = S.shape[0]
    D = np.zeros((n, 7))
    D[:, PLANE_STRAIN_INDEX] = dE
    p, st = law.params.packed(), law.settings.packed()
    bufs = dict(S_out=np.empty_like(S), e_out=np.empty(n), C=np.empty((n, 6, 6)),
                cw=np.empty((n, 6)), status=np.empty(n, np.int64), nsub=np.empty(n, np.int64),
                below_e_d=np.empty(n, np.int8),
                sched=np.zeros((n, SCHEDULE_LEN), np.float32))
    f = problem.C_q
    bs = f.function_space.dofmap.bs

    def raw_kernel():
        update_points(S, e, D, dW, p, st, True, bufs["S_out"], bufs["e_out"], bufs["C"],
                      bufs["cw"], bufs["status"], bufs["nsub"], bufs["below_e_d"],
                      bufs["sched"], False, PLANE_STRAIN_INDEX)

    def set_only():   # the fancy-indexed assignment of rule.write, without the scatter
        f.x.array.reshape(-1, bs)[rule._dofs(f)] = C36

    idx = PLANE_STRAIN_INDEX

    def pad_increment():   # update_plane_strain: dE (n, 6) -> D (n, 7)
        D7 = np.zeros((n, 7))
        D7[:, idx] = dE

    parts = {
        "evaluate_strains": lambda: rule.evaluate(problem._kin_expr),
        "kernel_raw_update_points": raw_kernel,
        "kernel_update7_wrapper": lambda: update7(S, e, D, dW, law.params, law.settings, True),
        "kernel_plane_strain_law": lambda: law.update(S, e, dE, dW, tangent=True),
        "wrapper_pad_increment": pad_increment,
        "write_S": lambda: rule.write(problem.S_q, res.S),
        "write_C": lambda: rule.write(problem.C_q, C36),
        "write_C_spin": lambda: rule.write(problem.Cw_q, res.C_spin),
        "write_C_index_only": lambda: rule._dofs(f),
        "write_C_set_no_scatter": set_only,
        "write_C_scatter_only": f.x.scatter_forward,
        "allreduce_ok": lambda: comm.allreduce(res.ok),
    }
    out = {}
    for name, fn in parts.items():
        best = np.inf
        for _ in range(repeat):
            comm.Barrier()
            t0 = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - t0)
        out[name] = best
    # leave the quadrature fields as the solver had them
    rule.write(problem.S_q, problem.material_points.trial["stress"])
    out["points"] = int(n)
    out["mean_substeps"] = float(res.substeps.mean())
    return out


def run_worker(nx: int, ny: int, steps: int, strain: float, grow: float, profile: bool,
               verbose: bool, scheme: str = "rk23"):
    from mpi4py import MPI
    from petsc4py import PETSc

    from soilbag_fenicsx.fem.stepping import StepControl
    from soilbag_fenicsx.scenes.homogeneous_block import HomogeneousBlock

    comm = MPI.COMM_WORLD
    PETSc.Log.begin()
    t_start = time.perf_counter()
    base = HypoplasticLaw(settings=IntegratorSettings(polar=True, scheme=scheme))
    # load / JIT the Numba kernel outside the timed run
    base.update(np.tile([-P0, -P0, -P0, 0, 0, 0, 0.0], (4, 1)), np.full(4, E0),
                np.full((4, 6), -1e-5), np.zeros(4), tangent=True)
    law = TimedLaw(base)
    block = HomogeneousBlock(law, E0, P0, nx=nx, ny=ny, sides="pressure", large=True,
                             comm=comm)
    problem = block.problem
    parts = dict(evaluate=0.0, write=0.0)
    time_rule_methods(problem.rule, parts)
    problem.prepare(0.0, strain / steps)   # form compilation outside the timed increments
    t_setup = time.perf_counter() - t_start

    snaps = []   # per attempted increment: cumulative counters right after solve_increment

    def echo(msg):
        snaps.append(dict(kernel=law.seconds, kernel_calls=law.calls, **parts,
                          **petsc_times(PETSc)))
        if verbose and comm.rank == 0:
            print(msg, flush=True)

    zero = dict(kernel=0.0, kernel_calls=0, evaluate=0.0, write=0.0,
                **{k: 0.0 for k in PETSC_EVENTS})
    snaps_prev = [zero]
    comm.Barrier()
    t0 = time.perf_counter()
    step = strain / steps
    control = StepControl(step, step * 1e-3, step, grow=grow)   # grow = 1: scene default
    hist, log = block.run(strain, steps, control=control, echo=echo)
    comm.Barrier()
    t_run = time.perf_counter() - t0
    snaps_prev += snaps[:-1]

    rows = []
    for i, (r, a, b) in enumerate(zip(log.rows, snaps, snaps_prev)):
        d = {k: a[k] - b[k] for k in a}
        row = dict(increment=i, lambda0=r["lambda0"], d_lambda=r["d_lambda"],
                   converged=r["converged"], message=r["message"], iterations=r["iterations"],
                   law_evaluations=d["kernel_calls"], residual_first=r["residual_first"],
                   residual_last=r["residual_last"], seconds=r["seconds"],
                   law=r["law_seconds"], residual=r["residual_seconds"],
                   jacobian=r["jacobian_seconds"],
                   kernel=d["kernel"], evaluate=d["evaluate"], write=d["write"])
        row["rest"] = row["seconds"] - row["law"] - row["residual"] - row["jacobian"]
        row["bookkeeping"] = row["law"] - row["kernel"]
        # what is left of law after kernel, strain evaluation and writes: mostly the wait in
        # the allreduce of the ok flag for the slowest rank
        row["sync_other"] = row["bookkeeping"] - row["evaluate"] - row["write"]
        for ev in PETSC_EVENTS:
            row[ev] = d[ev]
        # PCSetUp (the MUMPS factorization) is logged outside KSPSolve (the triangular solves)
        row["linear"] = d["PCSetUp"] + d["KSPSolve"]
        row["snes_other"] = row["rest"] - row["linear"]
        calls = law.log[b["kernel_calls"]:a["kernel_calls"]]
        row["kernel_call_seconds"] = [c[0] for c in calls]
        row["kernel_call_mean_substeps"] = [c[1] for c in calls]
        row["kernel_call_max_substeps"] = [c[2] for c in calls]
        rows.append(row)

    prof = profile_law_parts(problem, base) if profile else None
    gathered = comm.gather(dict(rows=rows, profile=prof, points=problem.rule.size,
                                cells=int(problem.rule.cells.size)), root=0)
    if comm.rank != 0:
        return None
    ndofs = problem.W.dofmap.index_map.size_global * problem.W.dofmap.index_map_bs
    return dict(ranks=comm.size, nx=nx, ny=ny, grow=grow, scheme=scheme, unknowns=int(ndofs),
                unknowns_formula=unknowns(nx, ny),
                quadrature_points=int(sum(g["points"] for g in gathered)),
                points_per_rank=[g["points"] for g in gathered],
                steps=steps, strain=strain, setup_seconds=t_setup, run_seconds=t_run,
                F_v=float(hist.F_v[-1]), mean_S22=float(hist.S[-1][1]),
                per_rank=gathered)


# ----- summaries ---------------------------------------------------------------------------
TOTALS = ("seconds", "law", "kernel", "bookkeeping", "evaluate", "write", "sync_other",
          "residual", "jacobian", "rest", "linear", "snes_other", *PETSC_EVENTS)


def short(message: str, n: int = 90) -> str:
    """First line of a failure message, at most n characters."""
    m = " ".join(message.split())
    return m if len(m) <= n else m[: n - 3] + "..."


def mean_over_ranks(result: dict) -> list[dict]:
    """Per attempted increment, each float field averaged over the ranks (lists: rank 0)."""
    ranks = result["per_rank"]
    out = []
    for i, row in enumerate(ranks[0]["rows"]):
        avg = dict(row)
        for k, v in row.items():
            if isinstance(v, float):
                avg[k] = float(np.mean([r["rows"][i][k] for r in ranks]))
        out.append(avg)
    return out


def summarize(result: dict) -> dict:
    """Totals over the converged increments, per Newton iteration; failed attempts apart."""
    rows = mean_over_ranks(result)
    conv = [r for r in rows if r["converged"]]
    failed = [r for r in rows if not r["converged"]]
    its = sum(r["iterations"] for r in conv)
    evals = sum(r["law_evaluations"] for r in conv)
    tot = {k: sum(r[k] for r in conv) for k in TOTALS}
    per_it = {k: v / its for k, v in tot.items()}
    calls = [t for r in conv for t in r["kernel_call_seconds"]]
    subs = [m for r in conv for m in r["kernel_call_mean_substeps"]]
    n_rank0 = result["points_per_rank"][0]

    def conv_sum(pr, key):
        return sum(r[key] for r in pr["rows"] if r["converged"])

    return dict(
        ranks=result["ranks"], nx=result["nx"], unknowns=result["unknowns"],
        quadrature_points=result["quadrature_points"], grow=result["grow"],
        attempted_increments=len(rows), converged_increments=len(conv),
        failed_attempts=len(failed), failed_seconds=sum(r["seconds"] for r in failed),
        failed_law_seconds=sum(r["law"] for r in failed),
        failure_messages=sorted({short(r["message"]) for r in failed}),
        newton_iterations=its, iterations_per_increment=[r["iterations"] for r in conv],
        law_evaluations=evals,
        run_seconds=result["run_seconds"], setup_seconds=result["setup_seconds"],
        converged_seconds=tot["seconds"],
        totals=tot, per_iteration=per_it,
        law_per_evaluation=tot["law"] / evals, kernel_per_evaluation=tot["kernel"] / evals,
        kernel_call_median_seconds=float(np.median(calls)),
        kernel_us_per_point_median=float(np.median(calls)) / n_rank0 * 1e6,
        kernel_mean_substeps=float(np.mean(subs)),
        kernel_us_per_point_substep=float(np.sum(calls) / np.sum(subs)) / n_rank0 * 1e6,
        linear_per_solve=tot["linear"] / its,
        ratio_law_to_linear=tot["law"] / tot["linear"],
        ratio_law_to_rest=tot["law"] / tot["rest"],
        ratio_law_evaluation_to_linear_solve=(tot["law"] / evals) / (tot["linear"] / its),
        ratio_kernel_to_linear=tot["kernel"] / tot["linear"],
        bookkeeping_share_of_law=tot["bookkeeping"] / tot["law"],
        target_met=bool(tot["law"] <= tot["linear"]),
        law_seconds_per_rank=[conv_sum(pr, "law") for pr in result["per_rank"]],
        kernel_seconds_per_rank=[conv_sum(pr, "kernel") for pr in result["per_rank"]],
        points_per_rank=result["points_per_rank"], F_v=result["F_v"],
    )


def print_increments(result: dict) -> None:
    rows = mean_over_ranks(result)
    ms = 1e3
    print(f"\n{result['ranks']} rank(s), nx = ny = {result['nx']}, {result['unknowns']} unknowns,"
          f" {result['quadrature_points']} quadrature points; ms per Newton iteration"
          " (mean over ranks); lin = LU factorization + solve, other = rest of SNES")
    print(f"{'inc':>3s} {'strain':>7s} {'it':>2s} {'ev':>2s} {'r0':>8s} {'r_last':>8s} "
          f"{'s/inc':>5s} {'law':>5s} {'kern':>5s} {'bookk':>5s} {'resid':>5s} {'jac':>5s} "
          f"{'lin':>5s} {'other':>5s} {'law/lin':>7s}")
    for r in rows:
        head = (f"{r['increment']:3d} {r['lambda0'] + r['d_lambda']:7.5f} "
                f"{r['iterations']:2d} {r['law_evaluations']:2d}")
        if not r["converged"]:
            print(f"{head} failed in {r['seconds']:.2f} s (law {r['law']:.2f} s): "
                  f"{short(r['message'])}; step cut")
            continue
        it = r["iterations"]
        print(f"{head} {r['residual_first']:8.2e} {r['residual_last']:8.2e} "
              f"{r['seconds']:5.2f} " + " ".join(
                  f"{r[k] / it * ms:5.0f}" for k in ("law", "kernel", "bookkeeping", "residual",
                                                      "jacobian", "linear", "snes_other"))
              + f" {r['law'] / r['linear']:7.2f}")


def print_summary(summaries: list[dict]) -> None:
    ms = 1e3
    print("\nsummary over the converged increments, ms per Newton iteration (mean over ranks)")
    print(f"{'ranks':>5s} {'incs':>4s} {'its':>4s} {'run s':>6s} {'law':>5s} {'kern':>5s} "
          f"{'bookk':>5s} {'resid':>5s} {'jac':>5s} {'LUfac':>5s} {'LUsol':>5s} {'other':>5s} "
          f"{'law/lin':>7s} {'law/rest':>8s} {'target':>6s}")
    for s in summaries:
        p = s["per_iteration"]
        print(f"{s['ranks']:5d} {s['converged_increments']:4d} {s['newton_iterations']:4d} "
              f"{s['run_seconds']:6.2f} " + " ".join(
                  f"{p[k] * ms:5.0f}" for k in ("law", "kernel", "bookkeeping", "residual",
                                                "jacobian", "PCSetUp", "KSPSolve",
                                                "snes_other"))
              + f" {s['ratio_law_to_linear']:7.2f} {s['ratio_law_to_rest']:8.2f} "
              f"{'met' if s['target_met'] else 'MISSED':>6s}")
        if s["failed_attempts"]:
            print(f"      + {s['failed_attempts']} failed attempt(s), {s['failed_seconds']:.2f} s "
                  f"(law {s['failed_law_seconds']:.2f} s): {'; '.join(s['failure_messages'])}")
        print(f"      law per evaluation {s['law_per_evaluation'] * ms:.0f} ms "
              f"({s['law_evaluations']} evaluations), linear per solve "
              f"{s['linear_per_solve'] * ms:.0f} ms: ratio "
              f"{s['ratio_law_evaluation_to_linear_solve']:.2f}")
        print(f"      bookkeeping per iteration: strain Expression {p['evaluate'] * ms:.1f} ms, "
              f"quadrature writes {p['write'] * ms:.1f} ms, allreduce wait + rest "
              f"{p['sync_other'] * ms:.1f} ms; kernel {s['kernel_mean_substeps']:.2f} sub-steps "
              f"per point, {s['kernel_us_per_point_substep']:.2f} us per point and sub-step; "
              "law s per rank " + ", ".join(f"{t:.2f}" for t in s["law_seconds_per_rank"]))


def print_profile(result: dict) -> None:
    profs = [pr["profile"] for pr in result["per_rank"] if pr["profile"]]
    if not profs:
        return
    print(f"\nparts of one law evaluation at the final state, {result['ranks']} rank(s), "
          "best of 5, ms (per rank)")
    for k in profs[0]:
        vals = "  ".join(f"{p[k] * 1e3:9.2f}" if k not in ("points", "mean_substeps")
                         else f"{p[k]:9.4g}" for p in profs)
        print(f"  {k:28s} {vals}")


def write_outputs(out: Path, results: list[dict], summaries: list[dict], extra=None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with (out / "increments.csv").open("w", newline="") as f:
        w = None
        for res in results:
            for r in mean_over_ranks(res):
                r = {k: v for k, v in r.items() if not isinstance(v, list)}
                r = dict(ranks=res["ranks"], nx=res["nx"], unknowns=res["unknowns"], **r)
                if w is None:
                    w = csv.DictWriter(f, fieldnames=list(r))
                    w.writeheader()
                w.writerow(r)
    with (out / "summary.csv").open("w", newline="") as f:
        flat = []
        for s in summaries:
            row = {k: v for k, v in s.items() if not isinstance(v, (list, dict))}
            row.update({f"per_iteration_{k}": v for k, v in s["per_iteration"].items()})
            flat.append(row)
        w = csv.DictWriter(f, fieldnames=list(flat[0]))
        w.writeheader()
        w.writerows(flat)
    with (out / "results.json").open("w") as f:
        json.dump(dict(summaries=summaries, runs=results, **(extra or {})), f, indent=1)
    print(f"wrote {out}/increments.csv, summary.csv, results.json")


# ----- driver ------------------------------------------------------------------------------
def cpu_busy_seconds() -> float:
    """Busy CPU seconds of the whole machine since boot (all cores), from /proc/stat."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
    except OSError:
        return float("nan")
    tick = os.sysconf("SC_CLK_TCK")
    return (sum(v[:8]) - v[3] - v[4]) / tick    # all but idle and iowait


def git_state() -> str:
    """HEAD commit of the working tree, with '+dirty' if package files are modified."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                              text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "../soilbag_fenicsx"],
                               cwd=here, capture_output=True, text=True).stdout.strip()
    except OSError:
        return "unknown"
    return head + ("+dirty" if dirty else "")


def wait_idle(max_wait: float, threshold: float = 0.3, window: float = 3.0) -> float:
    """Wait (at most max_wait s) until the machine's busy cores over ``window`` s drop
    below ``threshold``; returns the last measured busy cores."""
    t_end = time.perf_counter() + max_wait
    while True:
        b0 = cpu_busy_seconds()
        time.sleep(window)
        busy = (cpu_busy_seconds() - b0) / window
        if busy < threshold or time.perf_counter() >= t_end:
            return busy


def run_driver(args, ranks_list):
    mpirun = Path(sys.executable).parent / "mpirun"
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    cmd_tail = [sys.executable, str(Path(__file__).resolve()), "--nx", str(args.nx),
                "--ny", str(args.ny), "--steps", str(args.steps), "--strain", str(args.strain),
                "--grow", str(args.grow), "--scheme", args.scheme, "--no-write"]
    if not args.profile:
        cmd_tail.append("--no-profile")
    runs = {n: [] for n in ranks_list}
    for rep in range(args.repeat):
        for n in ranks_list:   # interleaved, so slow phases of the machine hit both
            if args.wait_idle > 0:
                wait_idle(args.wait_idle)
            t0, busy0, own0 = time.perf_counter(), cpu_busy_seconds(), os.times()
            out = subprocess.run([str(mpirun), "-n", str(n), *cmd_tail], capture_output=True,
                                 text=True, env=env, timeout=1800)
            wall = time.perf_counter() - t0
            own1 = os.times()
            own = (own1.children_user + own1.children_system
                   - own0.children_user - own0.children_system)
            # cores kept busy by other processes during this run (noise indicator)
            foreign = (cpu_busy_seconds() - busy0 - own) / wall
            if out.returncode != 0:
                sys.stderr.write(out.stdout[-3000:] + out.stderr[-5000:])
                raise SystemExit(f"mpirun -n {n} failed ({out.returncode})")
            line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT ")][-1]
            res = json.loads(line[len("RESULT "):])
            res["process_seconds"] = wall
            res["foreign_busy_cores"] = foreign
            runs[n].append(res)
            print(f"repeat {rep + 1}: mpirun -n {n}: run {res['run_seconds']:.2f} s, "
                  f"process {wall:.1f} s, other processes kept {foreign:.2f} of "
                  f"{os.cpu_count()} cores busy", flush=True)
    best = [min(runs[n], key=lambda r: r["run_seconds"]) for n in ranks_list]
    summaries = [summarize(r) for r in best]
    for r in best:
        print_increments(r)
    print_summary(summaries)
    noise = {n: [r["run_seconds"] for r in runs[n]] for n in ranks_list}
    foreign = {n: [r["foreign_busy_cores"] for r in runs[n]] for n in ranks_list}
    print("\nrun seconds of every repeat (noise):",
          ", ".join(f"{n} rank(s) {['%.2f' % t for t in v]}" for n, v in noise.items()),
          "; foreign busy cores:",
          ", ".join(f"{n} rank(s) {['%.2f' % t for t in v]}" for n, v in foreign.items()))
    extra = dict(repeat_run_seconds={str(n): v for n, v in noise.items()},
                 repeat_foreign_busy_cores={str(n): v for n, v in foreign.items()},
                 command=" ".join([Path(sys.executable).name, *sys.argv]),
                 git=git_state())
    if 1 in ranks_list and len(ranks_list) > 1:
        t1 = summaries[ranks_list.index(1)]
        speed = {}
        for s in summaries:
            if s["ranks"] == 1:
                continue
            speed[str(s["ranks"])] = dict(
                run=t1["run_seconds"] / s["run_seconds"],
                converged=t1["converged_seconds"] / s["converged_seconds"],
                **{k: t1["per_iteration"][k] / s["per_iteration"][k]
                   for k in ("law", "kernel", "bookkeeping", "residual", "jacobian", "linear",
                             "PCSetUp", "KSPSolve", "snes_other")})
            print(f"speed-up 1 -> {s['ranks']} ranks: wall {t1['run_seconds']:.2f} s -> "
                  f"{s['run_seconds']:.2f} s = {speed[str(s['ranks'])]['run']:.2f}x; per part "
                  + ", ".join(f"{k} {v:.2f}x" for k, v in speed[str(s['ranks'])].items()
                              if k not in ("run", "converged")))
        extra["speedup"] = speed
    for r in best:
        print_profile(r)
    write_outputs(args.out, best, summaries, extra)
    return summaries


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", type=int, default=None, help=f"cells per side (default {NX})")
    ap.add_argument("--ny", type=int, default=None)
    ap.add_argument("--steps", type=int, default=STEPS)
    ap.add_argument("--strain", type=float, default=STRAIN)
    ap.add_argument("--grow", type=float, default=2.0,
                    help="step growth after an easy increment, back up to strain/steps after "
                         "a cut-back (1 = the scene's default control: no regrowth)")
    ap.add_argument("--scheme", default="rk23", choices=("rk23", "theta"),
                    help="point integrator of the law (default rk23, the package default)")
    ap.add_argument("--quick", action="store_true", help="tiny mesh (nx = ny = 6)")
    ap.add_argument("--ranks", type=int, nargs="+", default=None,
                    help="driver mode: run under mpirun -n <each> and collect")
    ap.add_argument("--repeat", type=int, default=2, help="driver: runs per configuration")
    ap.add_argument("--wait-idle", type=float, default=60.0,
                    help="driver: before each run wait up to this many seconds for the "
                         "other processes to leave the machine idle (0: do not wait)")
    ap.add_argument("--no-profile", dest="profile", action="store_false")
    ap.add_argument("--no-write", dest="write", action="store_false")
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = ap.parse_args(argv)
    nx_default = 6 if args.quick else NX
    args.nx = args.nx or nx_default
    args.ny = args.ny or args.nx
    if args.ranks:
        return run_driver(args, args.ranks)
    res = run_worker(args.nx, args.ny, args.steps, args.strain, args.grow, args.profile,
                     args.verbose, args.scheme)
    if res is None:
        return None
    print_increments(res)
    summaries = [summarize(res)]
    print_summary(summaries)
    print_profile(res)
    if args.write:
        write_outputs(args.out, [res], summaries)
    print("RESULT " + json.dumps(res), flush=True)
    return summaries


if __name__ == "__main__":
    main()
