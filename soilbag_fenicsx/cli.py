"""The soilbag command line: FE soilbag runs from scene files, their data check,
element tests of the material card, meshes and reports; see docs/cli.md.

    soilbag run [SCENE.toml] [--out DIR] [--np N] [--replace]   FE soilbag of a scene file
    soilbag run --restart DIR [--np N]          continue DIR from its last checkpoint
    soilbag check SCENE.toml                    the data check of a scene, without a run
    soilbag analytic [--out DIR]                chapter-4 analytical models
    soilbag element-test TEST --e0 --p0 --strain [--material SCENE.toml] [--out FILE.csv]
    soilbag mesh [--kind] [--h] --out FILE.msh  write a gmsh mesh, print statistics
    soilbag report DIR [--against DIR2]         DIR/report.md and report.html from a run's files
    soilbag plot DIR --field F --at U2          one contour plot of a run's fields
    soilbag warmup [SCENE.toml]                 compile kernels and forms once (a tiny run)

Exit codes (EXIT_CODES): 0 the command reached its end; 1 an internal error; 2 bad input
(one line naming the problem); 3 a run or element test that stopped short (its results
so far are kept); 128 + the signal number for a run stopped by SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
from soilbag_fenicsx import report_html
from soilbag_fenicsx.checkpoint import CheckpointError
from soilbag_fenicsx.run_folder import FolderError
from soilbag_fenicsx.scene_file import (SceneError, band_resolved, kind_of, load_scene,
                                        material_parameters, warnings, write_scene)

VERSIONS_FILE = "versions.txt"
OK, INTERNAL_ERROR, BAD_INPUT, STOPPED_SHORT = 0, 1, 2, 3
EXIT_CODES = {OK: "reached its end", INTERNAL_ERROR: "internal error",
              BAD_INPUT: "bad input", STOPPED_SHORT: "stopped short (results kept)"}

HISTORY_UNITS = {   # history.csv: column -> (unit, meaning); "1" = dimensionless
    "u2": ("m", "top platen displacement, downwards"),
    "F_v": ("N/m", "top platen force per metre depth"),
    "F_v_bottom": ("N/m", "bottom platen force per metre depth"),
    "p_v": ("Pa", "mean top contact pressure, F_v over the contact width"),
    "p_v_bottom": ("Pa", "mean bottom contact pressure"),
    "contact_top": ("m", "contact width on the top platen"),
    "contact_bottom": ("m", "contact width on the bottom platen"),
    "contact_tension": ("N/m", "largest tensile nodal contact reaction (zero if sound)"),
    "L": ("m", "bag length"),
    "dL_over_L0": ("1", "bag strain (L - L0)/L0"),
    "T": ("N/m", "bag tension (interlocked: its mean along the bag)"),
    "T_over_T_limit": ("1", "largest bag tension over its limit"),
    "sigma_bag": ("Pa", "bag stress, mean over the bag length"),
    "sigma_bag_min": ("Pa", "smallest bag stress"),
    "sigma_bag_max": ("Pa", "largest bag stress"),
    "dV_over_V0": ("1", "relative change of the sand area"),
    "u1": ("m", "top platen displacement, sideways"),
    "F_h": ("N/m", "horizontal force of the top platen on the bag, along u1"),
    "F_h_bottom": ("N/m", "horizontal force of the bottom platen on the bag"),
    "sliding_top": ("1", "share of the top contact length that slides"),
    "sliding_bottom": ("1", "share of the bottom contact length that slides"),
    "stage": ("1", "index of the load-program stage (from 0)"),
    "iterations": ("1", "Newton iterations of the increment"),
    "seconds": ("s", "wall time of the increment"),
    "slip_max": ("m", "frictional bag: largest committed slip since the start (NaN for the "
                 "others)"),
    "friction_max": ("Pa", "frictional bag: largest friction stress"),
    "p_n_min": ("Pa", "frictional bag: smallest soil-bag interface pressure"),
    "stick_fraction": ("1", "frictional bag: fraction of the interface points in stick"),
    "mobilisation_max": ("1", "frictional bag: largest friction stress over its limit, over the points pressed onto the soil (p_n > 0)"),
    "blend_fraction": ("1", "frictional bag: fraction of the interface points blended "
                       "(cycling between stick and slip: friction 0.9-1 times the limit)"),
    "tie_gap_error": ("m", "frictional bag: largest distance of a bag node from the soil's "
                      "boundary (searched along it) less the gap of the node-to-node tie"),
    "sigma_bag_point_max": ("Pa", "frictional bag: largest bag stress at a point of the "
                            "truss, its nodal points or at delta = 0 its Gauss points "
                            "(sigma_bag_max is the largest facet mean)"),
}
LOG_UNITS = {   # log.csv: one row per attempted increment
    "lambda0": ("m", "platen travel (u2 of a compression) at the start of the attempt"),
    "d_lambda": ("m", "attempted increment of the platen travel"),
    "converged": ("bool", "whether Newton converged"),
    "iterations": ("1", "Newton iterations"),
    "residual_first": ("N/m", "first residual norm"),
    "residual_last": ("N/m", "last residual norm"),
    "seconds": ("s", "wall time of the attempt"),
    "law_seconds": ("s", "of which in the material law"),
    "residual_seconds": ("s", "of which in residual assembly"),
    "jacobian_seconds": ("s", "of which in Jacobian assembly"),
    "passes": ("1", "solves of the increment over the couplings' active sets (the "
               "frictional bag's stick/slip set)"),
    "points_below_e_d_far": ("1", "quadrature points evaluated below e_d beyond 10 p_cut"),
    "message": ("text", "solver outcome"),
}
class CliError(Exception):
    """A user error outside the scene file (missing file, bad value)."""


class RunStopped(Exception):
    """The FE solution failed before the end of the run (e.g. no initial equilibrium);
    ``history`` holds the increments done."""

    def __init__(self, message: str, history: list):
        super().__init__(message)
        self.history = history


def one_line(text: str, limit: int = 300) -> str:
    """``text`` on one line (whitespace collapsed), cut to ``limit`` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ---------------------------------------------------------------------------------------
# run
# ---------------------------------------------------------------------------------------

def versions() -> dict[str, str]:
    """Versions of the interpreter, the main packages and the git commit (if any)."""
    from importlib import metadata

    info = {"python": platform.python_version(), "platform": platform.platform(),
            "soilbag_fenicsx": soilbag_fenicsx.__version__}
    for pkg in ("fenics-dolfinx", "dolfinx-solver-real", "numba", "numpy", "scipy",
                "mpi4py", "petsc4py", "gmsh"):
        try:
            info[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    try:
        import dolfinx

        info["dolfinx"] = dolfinx.__version__
    except Exception:  # noqa: BLE001
        info["dolfinx"] = "unavailable"
    repo = Path(__file__).resolve().parents[1]
    try:
        commit = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"],
                                capture_output=True, text=True, timeout=10)
        if commit.returncode == 0:
            info["git_commit"] = commit.stdout.strip()
            dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain"],
                                   capture_output=True, text=True, timeout=10)
            info["git_dirty"] = "yes" if dirty.stdout.strip() else "no"
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def _run_target(args):
    """(resolved scene, output directory) of ``soilbag run``: from the scene file, or
    from DIR/scene.toml for ``--restart DIR`` (checked against its checkpoint)."""
    from soilbag_fenicsx import checkpoint

    if args.restart is None:
        out = args.out or Path("results") / (Path(args.scene).stem if args.scene else "default")
        return load_scene(args.scene), Path(out)
    if args.scene is not None:
        raise CliError("give a scene file or --restart DIR, not both (a restart runs "
                       "DIR/scene.toml)")
    out = Path(args.restart)
    if args.out is not None and Path(args.out).resolve() != out.resolve():
        raise CliError(f"--out {args.out}: a restart continues in its directory {out}")
    if not out.is_dir():
        raise CliError(f"--restart: not a directory: {out}")
    scene = load_scene(out / "scene.toml")
    checkpoint.check_scene(checkpoint.read_meta(out), scene, out)
    return scene, out


def _die_with_parent(launcher: int):
    """``preexec_fn`` of mpirun: SIGTERM when the launcher ``launcher`` dies (Linux
    PR_SET_PDEATHSIG); mpirun passes it on to the ranks."""
    import ctypes
    import signal

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != launcher:   # the launcher died before the prctl
        os.kill(os.getpid(), signal.SIGTERM)


LAUNCHER_PID = "SOILBAG_LAUNCHER_PID"   # set by `_relaunch` for the ranks it starts
LAUNCHER_GRACE = 20.0   # s a rank waits for its graceful stop once the launcher is gone


_watchdog = None   # the rank's watchdog process, kept so it is not collected while it runs


def _watch_launcher(pid: int, poll: float = 0.5) -> None:
    """In a rank started by the ``--np`` launcher ``pid``: start the watchdog process
    (`launcher_watchdog`) that, once the launcher is gone, requests the graceful stop
    (SIGTERM to this rank) and kills the rank if it has not ended LAUNCHER_GRACE s later.
    mpirun also gets SIGTERM when the launcher dies (`_die_with_parent`); the watchdog
    makes the end of the ranks independent of how the MPI launcher passes that on and of
    what the rank is doing. In its own session, so that signals to this rank's process
    group do not reach it."""
    from soilbag_fenicsx import launcher_watchdog

    global _watchdog
    _watchdog = subprocess.Popen([sys.executable, "-S", launcher_watchdog.__file__, str(pid),
                      str(os.getpid()), str(LAUNCHER_GRACE), str(poll)],
                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, start_new_session=True)


def _relaunch(args, out: Path) -> int:
    """Run this command again under ``mpirun -n args.np``, in its own process group so
    that only the forwarded SIGINT/SIGTERM reach it; on Linux mpirun (and so the ranks)
    get SIGTERM if this launcher dies."""
    import functools
    import signal

    mpirun = Path(sys.executable).parent / "mpirun"
    if not mpirun.exists():
        raise CliError(f"mpirun not found next to the interpreter: {mpirun}")
    cmd = [str(mpirun), "-n", str(args.np), sys.executable, "-m", "soilbag_fenicsx.cli", "run"]
    if args.restart is not None:
        cmd += ["--restart", str(out)]
    else:
        cmd += ["--out", str(out)] + ([str(args.scene)] if args.scene else [])
    env = dict(os.environ)
    env.setdefault("NUMBA_NUM_THREADS", "1")
    env[LAUNCHER_PID] = str(os.getpid())
    print(" ".join(cmd), flush=True)
    linux = sys.platform.startswith("linux")
    child = subprocess.Popen(cmd, env=env, start_new_session=True,
                             preexec_fn=functools.partial(_die_with_parent, os.getpid())
                             if linux else None)
    forward = {s: signal.signal(s, lambda signum, _f: child.send_signal(signum))
               for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return child.wait()
    finally:
        for s, handler in forward.items():
            signal.signal(s, handler)


def _comm():
    from mpi4py import MPI

    return MPI.COMM_WORLD


def _mpi_size() -> int:
    return _comm().size


def _mpi_rank() -> int:
    return _comm().rank


def _say(message: str, code: int) -> int:
    """Print the one-line ``message`` on rank 0's stderr; return ``code``."""
    if _mpi_rank() == 0:
        print(f"soilbag run: {one_line(message)}", file=sys.stderr, flush=True)
    return code


def _prepare_folder(out: Path, replace: bool, restart: bool):
    """`run_folder.prepare` on rank 0 (the lock, or None on the other ranks); its error
    is raised as CliError on every rank."""
    from soilbag_fenicsx import run_folder

    comm = _comm()
    lock = error = None
    if comm.rank == 0:
        try:
            lock = run_folder.prepare(out, replace=replace, restart=restart)
        except FolderError as err:
            error = str(err)
    error = comm.bcast(error, root=0)
    if error:
        raise CliError(error)
    return lock


def cmd_run(args) -> int:
    from soilbag_fenicsx import checkpoint, run_folder
    from soilbag_fenicsx.checkpoint import RunInterrupted

    if args.np < 1:
        raise CliError(f"--np must be >= 1, got {args.np}")
    scene, out = _run_target(args)
    restart = args.restart is not None
    if kind_of(scene) != "soilbag":
        return _run_kind(scene, out, args)
    if args.np > 1 and _mpi_size() == 1:
        run_folder.prepare(out, replace=args.replace, restart=restart).release()
        return _relaunch(args, out)
    if os.environ.get(LAUNCHER_PID) and _mpi_size() > 1:
        _watch_launcher(int(os.environ[LAUNCHER_PID]))
    lock = _prepare_folder(out, args.replace, restart)
    rank0 = _mpi_rank() == 0
    console = run_folder.ConsoleLog(out / run_folder.CONSOLE_LOG, append=restart) if rank0 \
        else contextlib.nullcontext()
    try:
        with console as log:
            if rank0:
                for w in warnings(scene):
                    print(f"warning: {w}", flush=True)
            try:
                fe = run_scene(scene, out, source=args.scene, restart=restart)
            except RunInterrupted as err:
                return _say(str(err), 128 + err.signum)
            except RunStopped as err:
                if rank0:
                    _stopped_summary(out, scene, err)
                more = f"; continue with: soilbag run --restart {out}" \
                    if (out / checkpoint.FILE).is_file() else ""
                return _say(f"stopped at u2 = {_u2_cm(err.history)} {_goal(scene)}: "
                            f"{one_line(err)}; "
                            f"the results so far are in {out}{more}", STOPPED_SHORT)
            except (SceneError, CliError, CheckpointError) as err:
                return _say(f"error: {err}", BAD_INPUT)
            except Exception as err:  # noqa: BLE001
                if rank0:
                    log.traceback()
                code = _say(f"internal error ({type(err).__name__}: {err}); traceback in "
                            f"{out / run_folder.CONSOLE_LOG}, history.csv and the last "
                            "checkpoint are kept", INTERNAL_ERROR)
                if _mpi_size() > 1:   # the other ranks would wait forever
                    _comm().Abort(code)
                return code
            hist = fe.history
            if rank0:
                _finish(out, scene, hist)
            if not fe.finished:
                reason = (out / "summary.txt").read_text().splitlines()[0] if rank0 else ""
                return _say(f"stopped short at u2 = {_u2_cm(hist)} {_goal(scene)} "
                            f"({reason}); history, checkpoint and summary are in {out}",
                            STOPPED_SHORT)
            return OK
    finally:
        if lock is not None:
            lock.release()


def _run_kind(scene: dict, out: Path, args) -> int:
    """``soilbag run`` of a scene kind other than the soilbag (`scenes.kinds`): the
    resolved scene.toml, versions.txt, history.csv (one row per state as it is done)
    with its units, summary.txt, history.png and the kind's own files in ``out``, on one
    rank, without checkpoints. SIGINT/SIGTERM end the run after the current state, with
    everything so far written."""
    from soilbag_fenicsx import checkpoint
    from soilbag_fenicsx.fem.output import HistoryWriter
    from soilbag_fenicsx.run_folder import write_units
    from soilbag_fenicsx.scenes.kinds import KINDS, Interrupted, history_figure
    from mpi4py import MPI

    kind_name = kind_of(scene)
    kind = KINDS[kind_name]
    if args.restart is not None or args.np > 1:
        raise CliError(f"a {kind_name} scene runs on one rank and without restart (--np, "
                       "--restart are for soilbag scenes)")
    lock = _prepare_folder(out, args.replace, False)
    source = Path(args.scene).name if args.scene else "defaults"
    rows = []
    try:
        write_scene(out / "scene.toml", scene,
                    header=f"resolved scene (source: {args.scene or 'defaults'})")
        info = versions()
        (out / VERSIONS_FILE).write_text("".join(f"{k} = {v}\n" for k, v in info.items()))
        history = HistoryWriter(out / "history.csv", kind.columns, MPI.COMM_SELF)
        write_units(out / "history.csv", kind.units)

        def record(row: dict) -> None:
            history.write(row)
            rows.append(tuple(row[c] for c in kind.columns))

        t0 = time.perf_counter()
        signum = 0
        with checkpoint.StopRequest(print) as stop:
            try:
                reason = kind.run(scene, out, record, stop=stop, echo=print)
            except Interrupted as err:
                reason, signum = str(err), err.signum
        history_figure(out / "history.png", kind_name, kind.columns, rows, kind.units,
                       f"{kind_name}: {source}" + ("" if reason is None else " (stopped short)"))
        summary = [f"{kind_name}: " + (reason or "reached the end of the scene"),
                   f"{len(rows)} states, wall time {time.perf_counter() - t0:.0f} s"]
        if rows:
            summary.append("last state: " + ", ".join(
                f"{k} = {v:.6g}" for k, v in zip(kind.columns, rows[-1])))
        (out / "summary.txt").write_text("\n".join(summary) + "\n")
        print("\n".join(summary), flush=True)
    finally:
        if lock is not None:
            lock.release()
    if signum:
        return _say(f"{one_line(reason)}; the results so far are in {out} (a {kind_name} "
                    "run does not restart: run it again)", 128 + signum)
    if reason is not None:
        return _say(f"stopped short: {one_line(reason)}; the results so far are in {out}",
                    STOPPED_SHORT)
    return OK


def _goal(scene: dict) -> str:
    """What the run was to reach, after "u2 = <cm>" in a stop message."""
    stages = scene["loading"].get("stages")
    if stages is None:
        return f"of {scene['loading']['u2_end'] * 100:.3f} cm"
    return f"cm, in a load program of {len(stages)} stages"


def _u2_cm(history) -> str:
    return f"{history[-1].u2 * 100:.3f}" if history else "0"


def _result_warnings(scene: dict, hist: list) -> list[str]:
    """`warnings` of the scene and those of the run's history: a bag strain beyond
    bag.rupture_strain."""
    out = warnings(scene)
    limit = scene["bag"]["rupture_strain"]
    over = [st for st in hist if st.dL_over_L0 > limit]
    if over:
        out.append(f"bag: the bag strain dL/L0 exceeds bag.rupture_strain = {limit:.3g} "
                   f"from u2 = {over[0].u2 * 100:.3f} cm (largest "
                   f"{max(st.dL_over_L0 for st in hist):.3g})")
    return out


def _finish(out: Path, scene: dict, hist: list) -> None:
    """Add the plausibility warnings to summary.txt and key_results.json (rank 0)."""
    from soilbag_fenicsx.soilbag_report import KEY_RESULTS

    found = _result_warnings(scene, hist)
    if found:
        with (out / "summary.txt").open("a") as f:
            f.writelines(f"warning: {w}\n" for w in found)
        for w in found[len(warnings(scene)):]:
            print(f"warning: {w}", flush=True)
    key_path = out / KEY_RESULTS
    if key_path.is_file():
        key = json.loads(key_path.read_text())
        key.update(warnings=found, band_resolved=band_resolved(scene))
        key_path.write_text(json.dumps(key, indent=1) + "\n")


def _stopped_summary(out: Path, scene: dict, err: RunStopped) -> None:
    """summary.txt of a run whose FE solution failed (rank 0)."""
    lines = [f"run: stopped at u2 = {_u2_cm(err.history)} cm after "
             f"{max(len(err.history) - 1, 0)} increments: {one_line(err)}"]
    lines += [f"warning: {w}" for w in _result_warnings(scene, err.history)]
    (out / "summary.txt").write_text("\n".join(lines) + "\n")


def run_scene(scene: dict, out: Path, source=None, restart=False):
    """Run the FE soilbag of a resolved scene into ``out`` (collective under MPI).

    Writes scene.toml and versions.txt (a restart keeps scene.toml and appends to
    versions.txt) and the units of history.csv and log.csv (history.units.csv,
    log.units.csv), then the results of `soilbag_fenicsx.soilbag_report.run_and_report`,
    with a checkpoint every ``output.checkpoint_every`` increments. ``restart``:
    continue from out/checkpoint.npz. SIGINT/SIGTERM stop the run after the current
    increment with `RunInterrupted`; a failed FE solution (a RuntimeError, e.g. no initial
    equilibrium, a compress-to-force stage short of its force) raises `RunStopped`.
    Returns the `Soilbag` (its ``history``, and ``finished``: whether the whole load
    program was done)."""
    from soilbag_fenicsx import checkpoint
    from soilbag_fenicsx.fem.parallel import free_finished_runs
    from soilbag_fenicsx.run_folder import write_units
    from soilbag_fenicsx.scenes.soilbag_build import (bag_and_control, build_mesh_of,
                                                      build_soilbag)
    from soilbag_fenicsx.soilbag_report import run_and_report

    free_finished_runs()   # an earlier run of this process, before the collectives below
    comm = _comm()
    rank0 = comm.rank == 0
    g, ld = scene["geometry"], scene["loading"]
    # the bag and sand parameters are built (and validated) before anything is written
    material_parameters(scene)
    bag_and_control(scene)
    if rank0:
        out.mkdir(parents=True, exist_ok=True)
        if not restart:
            write_scene(out / "scene.toml", scene,
                        header=f"resolved scene (source: {source or 'defaults'})")
        info = versions()
        info["mpi_ranks"] = str(comm.size)
        text = "".join(f"{k} = {v}\n" for k, v in info.items())
        path = out / VERSIONS_FILE
        if restart:
            text = (path.read_text() if path.is_file() else "") + "\n# restart\n" + text
        path.write_text(text)
        write_units(out / "history.csv", HISTORY_UNITS)
        write_units(out / "log.csv", LOG_UNITS)
    comm.barrier()
    sm = build_mesh_of(scene, comm)
    stats = sm.statistics()
    echo = print if rank0 else None
    if rank0:
        print(f"mesh: {stats['cells']} cells ({g['kind']}), h = {g['h'] * 100:.2f} cm, "
              f"L0 = {sm.L0 * 100:.2f} cm, ranks = {comm.size}", flush=True)
    built = build_soilbag(scene, comm, mesh=sm)
    fe, control = built.scene, built.control
    every = scene["output"]["checkpoint_every"]
    with checkpoint.StopRequest(echo) as stop:
        resume = log = None
        if restart:
            resume, log, ckpt = checkpoint.load(out, fe, scene, stop=stop, every=every)
            if rank0:
                print(f"restart from {out / checkpoint.FILE}: u2 = "
                      f"{fe.history[-1].u2 * 100:.3f} cm, stage {resume.stage + 1}, "
                      f"{len(fe.history) - 1} increments done", flush=True)
        else:
            ckpt = checkpoint.Checkpointer(fe, out, scene, every=every, stop=stop)
        try:
            run_and_report(fe, built.program, control, out,
                           fields_every=scene["output"]["fields_every"], echo=echo,
                           checkpoint=ckpt, resume=resume, log=log)
            return fe
        except (RuntimeError, KeyboardInterrupt) as err:
            u2 = fe.history[-1].u2 if fe.history else 0.0
            if stop.signum:   # a signal ended the solve (e.g. a second one, at once)
                raise checkpoint.RunInterrupted(stop.signum, u2, out) from err
            if isinstance(err, KeyboardInterrupt):
                raise
            raise RunStopped(str(err), fe.history) from err   # the FE solution failed


# ---------------------------------------------------------------------------------------
# the other commands
# ---------------------------------------------------------------------------------------

def cmd_analytic(args) -> int:
    from soilbag_fenicsx import analytic_report

    argv = [] if args.out is None else ["--out", str(args.out)]
    return int(analytic_report.main(argv) or 0)


def cmd_check(args) -> int:
    scene = load_scene(args.scene)
    m = scene["material"]
    ei, _, ed = material_parameters(scene).limit_void_ratios(-3.0 * m["p_init"])
    print(f"{args.scene}: valid; material {m['preset']}, e0 = {m['e0']!r} in [e_d, e_i] = "
          f"[{ed:.4f}, {ei:.4f}] at p_init = {m['p_init']!r} Pa")
    for w in warnings(scene):
        print(f"warning: {w}")
    return OK


def _write_table(path: Path, cols, data) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        w.writerows([[repr(float(v)) for v in row] for row in data])


def cmd_element_test(args) -> int:
    from soilbag_fenicsx import element_test
    from soilbag_fenicsx.scenes import kinds
    from soilbag_fenicsx.run_folder import write_units

    params = material_parameters(load_scene(args.material))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    try:
        rec = element_test.run(args.test, args.e0, args.p0, args.strain, steps=args.steps,
                               params=params, polar=args.polar)
        stopped = None
    except ValueError as err:
        raise CliError(str(err)) from None
    except element_test.ElementTestError as err:
        rec, stopped = err.record, err
    cols, data = rec.as_table()
    if args.out is not None:
        _write_table(args.out, cols, data)
        write_units(args.out, kinds.ELEMENT_TEST_UNITS)
        print(f"wrote {args.out} ({len(data)} rows)")
    last = dict(zip(cols, data[-1]))
    print(" ".join(f"{k} = {v:.6g}" for k, v in last.items()))
    if stopped is not None:
        print(f"soilbag element-test: stopped at strain {last['strain']:.6g} of "
              f"{args.strain!r}: {one_line(stopped)}", file=sys.stderr)
        return STOPPED_SHORT
    return OK


def cmd_mesh(args) -> int:
    from soilbag_fenicsx.mesh_soilbag import write_msh

    args.out.parent.mkdir(parents=True, exist_ok=True)
    try:
        geo, stats = write_msh(args.out, kind=args.kind, h=args.h)
    except ValueError as err:
        raise CliError(str(err)) from None
    info = {"file": str(args.out), "kind": geo.kind, "h": geo.h, "B0": geo.B0,
            "H0": geo.H0, "r": geo.r, "L0": geo.L0, "A0": geo.A0, **stats}
    print(json.dumps(info))
    return 0


def _run_directory(directory: Path) -> Path:
    """``directory`` if it is a soilbag run directory (has history.csv), else CliError."""
    directory = Path(directory)
    if not directory.is_dir():
        raise CliError(f"not a directory: {directory}")
    if not (directory / "history.csv").is_file():
        raise CliError(f"{directory} has no history.csv (not a soilbag run directory?)")
    return directory


def _history(directory: Path) -> dict:
    from soilbag_fenicsx.soilbag_report import read_history

    try:
        return read_history(directory / "history.csv")
    except (ValueError, KeyError) as err:
        raise CliError(f"{directory / 'history.csv'}: {err}") from None


def build_report(directory: Path, against: Path | None = None) -> Path:
    """Write ``directory/report.md`` from the files of a run: summary, the key results
    next to the thesis values, the scene, the last history row, the figures; and
    ``directory/report.html``, the same as one self-contained page (`report_html`).
    ``against``: a frictionless run directory to compare p_v with (interlocked run).
    Returns the path of report.md."""
    from soilbag_fenicsx.soilbag_report import KEY_RESULTS, thesis_table

    directory = _run_directory(directory)
    hist = _history(directory)
    other = _history(_run_directory(against)) if against is not None else None
    n = hist["u2"].size
    scene = load_scene(directory / "scene.toml") if (directory / "scene.toml").is_file() \
        else load_scene(None)
    key_path = directory / KEY_RESULTS
    key = json.loads(key_path.read_text()) if key_path.is_file() else None
    lines = [f"# Soilbag run report: {directory.name}", ""]
    summary = directory / "summary.txt"
    if summary.is_file():
        lines += ["## Summary", ""] + [f"    {s}" for s in summary.read_text().splitlines()]
        lines.append("")
    interface = scene["bag"]["interface"]
    lines += ["## Key results against the thesis", "",
              "Thesis values (section 4.2) are for comparison, not targets; 'not reached' "
              "means the run ended first." + ("" if key else f" ({KEY_RESULTS} missing: "
                                              "the field-based rows are not available.)"),
              ""]
    lines += thesis_table(hist, key, scene["bag"]["sigma_limit"], interface, other)
    lines.append("")
    if key and key.get("warnings"):
        lines += ["## Plausibility warnings", ""] + [f"* {w}" for w in key["warnings"]]
        lines.append("")
    if (directory / "scene.toml").is_file():
        lines += ["## Scene", "", "```toml", (directory / "scene.toml").read_text().rstrip(),
                  "```", ""]
    lines += [f"## Last history row ({n - 1} increments after the equilibration, "
              "[history.csv](history.csv))", "", "| quantity | value |", "|---|---|"]
    lines += [f"| {k} | {v[-1]:.6g} |" for k, v in hist.items()]
    lines.append("")
    figures = sorted(directory.glob("*.png"))
    if figures:
        lines += ["## Figures", ""]
        for fig in figures:
            lines += [f"![{fig.stem}]({fig.name})", ""]
    others = [p.name for p in (directory / VERSIONS_FILE, directory / "log.csv", key_path)
              if p.is_file()]
    if others:
        lines += ["## Files", ""] + [f"* [{name}]({name})" for name in others] + [""]
    out = directory / "report.md"
    out.write_text("\n".join(lines))
    report_html.write(out)
    return out


def cmd_report(args) -> int:
    out = build_report(args.dir, args.against)
    print(f"wrote {out} and {out.with_suffix('.html')}")
    return 0


def cmd_plot(args) -> int:
    from soilbag_fenicsx import pictures
    from soilbag_fenicsx.results import PVD, FieldSeries
    from soilbag_fenicsx.soilbag_figures import THESIS_FIGURES, title

    directory = _run_directory(args.dir)
    if not (directory / PVD).is_file():
        raise CliError(f"{directory} has no {PVD} (run with output.fields_every > 0)")
    series = FieldSeries(directory)
    i = series.at(args.at)
    u2 = series.frames[i].u2
    interface = load_scene(directory / "scene.toml")["bag"]["interface"] \
        if (directory / "scene.toml").is_file() else load_scene(None)["bag"]["interface"]
    out = args.out or directory / f"plot_{args.field}_u2_{u2 * 100:.2f}cm.png"
    pictures.contour_figure(out, [(series.mesh(i), f"u2 = {u2 * 100:.2f} cm")], args.field,
                            title(interface, pictures.FIELDS[args.field][0],
                                  THESIS_FIGURES[interface]["fields"].get(args.field)))
    print(f"wrote {out} (frame {i + 1} of {len(series)}: u2 = {u2 * 100:.3f} cm, nearest to "
          f"{args.at * 100:.3f} cm)")
    return OK


#: The tiny run of `soilbag warmup`: element size and platen travel (m). The forms do not
#: depend on the element size nor the kernels on the state, so 1 mm on a 4 cm mesh
#: compiles what a run of the same scene compiles.
WARMUP_H, WARMUP_U2 = 0.04, 1.0e-3


def cmd_warmup(args) -> int:
    """Compile the Numba kernels into their on-disk cache and the FFCx forms and field
    expressions of a scene (default: the frictionless thesis soilbag) by running it on a
    4 cm mesh over 1 mm, history and fields written to a temporary folder; a later run of
    that scene then starts without compiling (README: what the first run costs). Prints
    the seconds and the two caches as one JSON line."""
    import tempfile

    import numba
    from dolfinx import jit

    from soilbag_fenicsx.scenes.soilbag_build import build_soilbag

    if _mpi_size() > 1:     # the caches are per machine: one process fills them
        raise CliError("warmup runs on one rank (no mpirun)")
    scene = load_scene(args.scene)
    if kind_of(scene) != "soilbag":
        raise CliError(f"warmup is for soilbag scenes (this is a {kind_of(scene)} scene)")
    scene["geometry"]["h"] = max(scene["geometry"]["h"], WARMUP_H)
    t0 = time.perf_counter()
    run = build_soilbag(scene, _comm())
    with tempfile.TemporaryDirectory(prefix="soilbag-warmup-") as tmp:
        # the first WARMUP_U2 of a compression, whatever the scene's load program
        run.scene.run(min(scene["loading"]["u2_end"], WARMUP_U2), run.control, out_dir=tmp,
                      fields_every=1, echo=print if args.verbose else None)
    print(json.dumps({"scene": str(args.scene or "defaults"),
                      "seconds": round(time.perf_counter() - t0, 1),
                      "numba_cache": str(numba.config.CACHE_DIR),
                      "ffcx_cache": str(jit.get_options()["cache_dir"])}))
    return OK


# ---------------------------------------------------------------------------------------
# parser and entry point
# ---------------------------------------------------------------------------------------

def parser() -> argparse.ArgumentParser:
    from soilbag_fenicsx.element_test import TESTS
    from soilbag_fenicsx.mesh_soilbag import KINDS
    from soilbag_fenicsx.pictures import FIELDS

    ap = argparse.ArgumentParser(
        prog="soilbag", description=__doc__.split("\n\n")[0].replace("\n", " "),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Exit codes: " + "; ".join(f"{c} {m}" for c, m in EXIT_CODES.items())
        + "; 128 + N stopped by signal N. See docs/cli.md for the scene file keys.")
    ap.add_argument("--version", action="version",
                    version=f"soilbag {soilbag_fenicsx.__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND",
                            help="soilbag COMMAND --help shows the options of a command")

    p = sub.add_parser("run", help="run the FE soilbag described by a scene file")
    p.add_argument("scene", nargs="?", type=Path, default=None,
                   help="scene file (TOML); default: the frictionless thesis soilbag")
    p.add_argument("--out", type=Path, default=None,
                   help="results folder, new or empty (default results/<scene name>)")
    p.add_argument("--replace", "--force", action="store_true",
                   help="clear a results folder that holds an earlier run, then run")
    p.add_argument("--np", type=int, default=1,
                   help="number of MPI ranks (re-launches itself under mpirun)")
    p.add_argument("--restart", type=Path, default=None, metavar="DIR",
                   help="continue the run in DIR from its last checkpoint (DIR/scene.toml)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("check", help="validate a scene file and print its plausibility "
                                     "warnings, without running it")
    p.add_argument("scene", type=Path, help="scene file (TOML)")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("analytic", help="chapter-4 analytical soilbag models")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default results/ch4_analytical)")
    p.set_defaults(func=cmd_analytic)

    p = sub.add_parser("element-test", help="homogeneous element test of a material card")
    p.add_argument("test", choices=TESTS, help="the test: " + ", ".join(TESTS))
    p.add_argument("--e0", type=float, required=True, help="initial void ratio")
    p.add_argument("--p0", type=float, required=True,
                   help="initial isotropic pressure and confining stress (Pa, > 0)")
    p.add_argument("--strain", type=float, required=True,
                   help="total loading strain (compression positive; gamma for simple "
                        "shear)")
    p.add_argument("--steps", type=int, default=200, help="number of equal strain steps")
    p.add_argument("--polar", action="store_true", help="micro-polar law")
    p.add_argument("--material", type=Path, default=None, metavar="SCENE.toml",
                   help="take the [material] card (preset and constants) of this scene "
                        "file; default: the thesis quartz sand")
    p.add_argument("--out", type=Path, default=None,
                   help="CSV file of every step (units in FILE.units.csv)")
    p.set_defaults(func=cmd_element_test)

    p = sub.add_parser("mesh", help="write the soilbag section as a gmsh .msh file")
    p.add_argument("--kind", choices=KINDS, default="rounded", help="cross-section shape")
    p.add_argument("--h", type=float, default=0.005, help="element size (m)")
    p.add_argument("--out", type=Path, required=True, help=".msh file to write")
    p.set_defaults(func=cmd_mesh)

    p = sub.add_parser("report", help="write DIR/report.md and DIR/report.html (one "
                                      "self-contained page) from a run directory")
    p.add_argument("dir", type=Path, help="results folder of a run")
    p.add_argument("--against", type=Path, default=None, metavar="DIR2",
                   help="frictionless run directory: compare p_v with it (interlocked run)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("plot", help="draw one contour plot from the fields of a run")
    p.add_argument("dir", type=Path, help="results folder of a run (with fields.pvd)")
    p.add_argument("--field", choices=FIELDS, default="e",
                   help="the field: " + ", ".join(FIELDS))
    p.add_argument("--at", type=float, required=True, metavar="U2",
                   help="platen displacement u2 (m): the frame nearest to it is drawn")
    p.add_argument("--out", type=Path, default=None,
                   help="PNG file (default DIR/plot_<field>_u2_<u2>cm.png)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("warmup", help="compile the Numba kernels and the FFCx forms of a "
                                      "scene once, by a tiny run (4 cm mesh, 1 mm)")
    p.add_argument("scene", nargs="?", type=Path, default=None,
                   help="scene file (TOML) whose forms to compile; default: the "
                        "frictionless thesis soilbag")
    p.add_argument("--verbose", action="store_true",
                   help="print the progress of the tiny run")
    p.set_defaults(func=cmd_warmup)
    return ap


_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _attach_negative_values(argv: list[str]) -> list[str]:
    """``--opt -1e5`` as ``--opt=-1e5``: argparse takes "-1e5" for an option."""
    out: list[str] = []
    for arg in argv:
        if out and _NEGATIVE_NUMBER.match(arg) and out[-1].startswith("--") \
                and "=" not in out[-1]:
            out[-1] = f"{out[-1]}={arg}"
        else:
            out.append(arg)
    return out


def main(argv=None) -> int:
    ap = parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = ap.parse_args(_attach_negative_values(argv))
    except SystemExit as exc:   # --help, --version (0) or a usage error (2, printed)
        return int(exc.code or 0)
    if args.command is None:
        ap.print_help(sys.stderr)
        return BAD_INPUT
    try:
        return args.func(args)
    except (SceneError, CliError, CheckpointError, FolderError, OSError) as err:
        if _mpi_rank() == 0:
            print(f"soilbag {args.command}: error: {one_line(err)}", file=sys.stderr)
        return BAD_INPUT
    except Exception:
        if _mpi_size() > 1:   # one rank failing would leave the others waiting forever
            import traceback

            traceback.print_exc()
            sys.stderr.flush()
            _comm().Abort(INTERNAL_ERROR)
        raise


if __name__ == "__main__":
    sys.exit(main())
