"""The ``soilbag`` command line (issue 9); see docs/cli.md.

    soilbag run [SCENE.toml] [--out DIR] [--np N]   FE soilbag from a scene file
    soilbag run --restart DIR [--np N]              continue DIR from its last checkpoint
    soilbag analytic [--out DIR]                    chapter-4 analytical models
    soilbag element-test TEST --e0 --p0 --strain [--steps] [--polar] [--out FILE.csv]
    soilbag mesh [--kind] [--h] --out FILE.msh      write a gmsh mesh, print statistics
    soilbag report DIR [--against DIR2]             DIR/report.md from a run's files

Errors in the input (scene file, missing files, bad values, a checkpoint that does not
fit) print one line to stderr and exit with code 2. A run stopped by SIGINT/SIGTERM exits
with 128 + the signal number after saying how to restart it.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
from soilbag_fenicsx.checkpoint import CheckpointError
from soilbag_fenicsx.scene_file import SceneError, load_scene, write_scene

VERSIONS_FILE = "versions.txt"


class CliError(Exception):
    """A user error outside the scene file (missing file, bad value)."""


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


def _mpi_size() -> int:
    from mpi4py import MPI

    return MPI.COMM_WORLD.size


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


def _relaunch(args, out: Path) -> int:
    """Run this command again under ``mpirun -n args.np``; SIGINT and SIGTERM are passed
    on to mpirun, which passes them to the ranks."""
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
    print(" ".join(cmd), flush=True)
    child = subprocess.Popen(cmd, env=env)
    forward = {s: signal.signal(s, lambda signum, _f: child.send_signal(signum))
               for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return child.wait()
    finally:
        for s, handler in forward.items():
            signal.signal(s, handler)


def cmd_run(args) -> int:
    from soilbag_fenicsx.checkpoint import RunInterrupted

    if args.np < 1:
        raise CliError(f"--np must be >= 1, got {args.np}")
    scene, out = _run_target(args)
    if args.np > 1 and _mpi_size() == 1:
        return _relaunch(args, out)
    try:
        run_scene(scene, out, source=args.scene, restart=args.restart is not None)
    except RunInterrupted as err:
        if _mpi_rank() == 0:
            print(f"soilbag run: {err}", file=sys.stderr, flush=True)
        return 128 + err.signum
    return 0


def _mpi_rank() -> int:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank


def run_scene(scene: dict, out: Path, source=None, restart=False):
    """Run the FE soilbag of a resolved scene into ``out`` (collective under MPI).

    Writes scene.toml and versions.txt (a restart keeps scene.toml and appends to
    versions.txt), then the results of `soilbag_fenicsx.soilbag_report.run_and_report`,
    with a checkpoint every ``output.checkpoint_every`` increments. ``restart``:
    continue from out/checkpoint.npz. SIGINT/SIGTERM stop the run after the current
    increment with `RunInterrupted`; an exception keeps the history and the last
    checkpoint and says how to restart. Returns the history."""
    from mpi4py import MPI

    from soilbag_fenicsx import checkpoint
    from soilbag_fenicsx.material import QUARTZ_SAND, HypoplasticLaw, IntegratorSettings
    from soilbag_fenicsx.material.truss import BagParameters
    from soilbag_fenicsx.mesh_soilbag import build_mesh
    from soilbag_fenicsx.scenes.soilbag import Soilbag, step_control
    from soilbag_fenicsx.soilbag_report import run_and_report

    comm = MPI.COMM_WORLD
    rank0 = comm.rank == 0
    g, m, b, ld = scene["geometry"], scene["material"], scene["bag"], scene["loading"]
    # the bag and sand parameters are built (and validated) before anything is written
    try:
        bag = BagParameters(E=b["E"], t=b["t"], sigma_limit=b["sigma_limit"],
                            update_section=b["update_section"])
        params = dataclasses.replace(QUARTZ_SAND, p_min=m["p_min"], p_cut=m["p_cut"],
                                     d50=m["d50"])
        control = step_control(ld["du_first"], ld["du_max"])
    except ValueError as err:
        raise SceneError(str(err)) from None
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
    comm.barrier()
    if g["kind"] == "stadium":
        sm = build_mesh("stadium", B0_star=g["B0"] - g["H0"], H0=g["H0"], h=g["h"],
                        geometry_degree=g["degree"])
    else:
        sm = build_mesh("rounded", B0=g["B0"], H0=g["H0"], r=g["r"], h=g["h"],
                        geometry_degree=g["degree"])
    stats = sm.statistics()
    echo = print if rank0 else None
    if rank0:
        print(f"mesh: {stats['cells']} cells ({g['kind']}), h = {g['h'] * 100:.2f} cm, "
              f"L0 = {sm.L0 * 100:.2f} cm, ranks = {comm.size}", flush=True)
    law = HypoplasticLaw(params, IntegratorSettings(polar=m["polar"]))
    e0 = m["e0"]
    if m["e0_std"] > 0:   # random per cell, thesis section 4.2.4
        from soilbag_fenicsx.fem.random_field import RandomVoidRatio
        from soilbag_fenicsx.material.random_void_ratio import BetaVoidRatio

        e0 = RandomVoidRatio(BetaVoidRatio.from_parameters(e0, m["e0_std"], params),
                             m["e0_seed"])
    interlocked = b["interface"] == "interlocked"
    fe = Soilbag(sm, law, e0=e0, p_init=m["p_init"], bag=bag,
                 interface=b["interface"], bag_coupling=b["coupling"],
                 rotation_tie=b["rotation_tie"] if interlocked else None,
                 residual_tolerance=ld["residual_tolerance"])
    every = scene["output"]["checkpoint_every"]
    with checkpoint.StopRequest(echo) as stop:
        resume = log = None
        if restart:
            resume, log, ckpt = checkpoint.load(out, fe, scene, stop=stop, every=every)
            if rank0:
                print(f"restart from {out / checkpoint.FILE}: u2 = {resume.lam * 100:.3f} cm, "
                      f"{len(fe.history) - 1} increments done", flush=True)
        else:
            ckpt = checkpoint.Checkpointer(fe, out, scene, every=every, stop=stop)
        try:
            return run_and_report(fe, ld["u2_end"], control, out,
                                  fields_every=scene["output"]["fields_every"], echo=echo,
                                  checkpoint=ckpt, resume=resume, log=log)
        except checkpoint.RunInterrupted:
            raise
        except Exception:
            if rank0 and (out / checkpoint.FILE).is_file():
                print(f"soilbag run: the run failed; history.csv and the last checkpoint "
                      f"are kept: soilbag run --restart {out}", file=sys.stderr, flush=True)
            raise


# ---------------------------------------------------------------------------------------
# the other commands
# ---------------------------------------------------------------------------------------

def cmd_analytic(args) -> int:
    from soilbag_fenicsx import analytic_report

    argv = [] if args.out is None else ["--out", str(args.out)]
    return int(analytic_report.main(argv) or 0)


def cmd_element_test(args) -> int:
    from soilbag_fenicsx import element_test

    try:
        rec = element_test.run(args.test, args.e0, args.p0, args.strain, steps=args.steps,
                               polar=args.polar)
    except ValueError as err:
        raise CliError(str(err)) from None
    cols, data = rec.as_table()
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with args.out.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(cols)
            w.writerows([[repr(float(v)) for v in row] for row in data])
        print(f"wrote {args.out} ({len(data)} rows)")
    last = dict(zip(cols, data[-1]))
    print(" ".join(f"{k} = {v:.6g}" for k, v in last.items()))
    return 0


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
    next to the thesis values, the scene, the last history row, the figures. ``against``:
    a frictionless run directory to compare p_v with (interlocked run). Returns the path."""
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
    return out


def cmd_report(args) -> int:
    out = build_report(args.dir, args.against)
    print(f"wrote {out}")
    return 0


# ---------------------------------------------------------------------------------------
# parser and entry point
# ---------------------------------------------------------------------------------------

def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="soilbag", description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="See docs/cli.md for the scene file keys.")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("run", help="run the FE soilbag described by a scene file")
    p.add_argument("scene", nargs="?", type=Path, default=None,
                   help="scene file (TOML); default: the frictionless thesis soilbag")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default results/<scene name>)")
    p.add_argument("--np", type=int, default=1, help="MPI ranks (re-launches under mpirun)")
    p.add_argument("--restart", type=Path, default=None, metavar="DIR",
                   help="continue the run in DIR from its last checkpoint (DIR/scene.toml)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("analytic", help="chapter-4 analytical soilbag models")
    p.add_argument("--out", type=Path, default=None)
    p.set_defaults(func=cmd_analytic)

    from soilbag_fenicsx.element_test import TESTS

    p = sub.add_parser("element-test", help="homogeneous element test on the kernel")
    p.add_argument("test", choices=TESTS)
    p.add_argument("--e0", type=float, required=True, help="initial void ratio")
    p.add_argument("--p0", type=float, required=True, help="initial pressure (Pa)")
    p.add_argument("--strain", type=float, required=True, help="total loading strain")
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--polar", action="store_true", help="micro-polar law")
    p.add_argument("--out", type=Path, default=None, help="CSV file")
    p.set_defaults(func=cmd_element_test)

    from soilbag_fenicsx.mesh_soilbag import KINDS

    p = sub.add_parser("mesh", help="write the soilbag section as a gmsh .msh file")
    p.add_argument("--kind", choices=KINDS, default="rounded")
    p.add_argument("--h", type=float, default=0.005, help="element size (m)")
    p.add_argument("--out", type=Path, required=True, help=".msh file")
    p.set_defaults(func=cmd_mesh)

    p = sub.add_parser("report", help="write DIR/report.md from a run directory")
    p.add_argument("dir", type=Path)
    p.add_argument("--against", type=Path, default=None, metavar="DIR2",
                   help="frictionless run directory: compare p_v with it (interlocked run)")
    p.set_defaults(func=cmd_report)
    return ap


def main(argv=None) -> int:
    ap = parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:   # --help (0) or a usage error (2, message printed)
        return int(exc.code or 0)
    if args.command is None:
        ap.print_help()
        return 0
    try:
        return args.func(args)
    except (SceneError, CliError, CheckpointError, FileNotFoundError) as err:
        print(f"soilbag {args.command}: error: {err}", file=sys.stderr)
        return 2
    except Exception:
        if _mpi_size() > 1:   # one rank failing would leave the others waiting forever
            import traceback

            from mpi4py import MPI

            traceback.print_exc()
            sys.stderr.flush()
            MPI.COMM_WORLD.Abort(1)
        raise


if __name__ == "__main__":
    sys.exit(main())
