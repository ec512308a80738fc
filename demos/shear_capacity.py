"""Beyond the thesis: the horizontal load capacity of a compressed soilbag.

The thesis ends with vertical compression; a soilbag in a wall or foundation also carries
horizontal load. Here the interlocked soilbag of thesis section 4.2.3 is compressed to a
vertical force F_v, and then, with F_v held, the top platen is moved sideways by u1
(`soilbag_fenicsx.fem.load_program`). For each held F_v and each platen-bag interface
(Coulomb friction of angle delta_p, or rough) the run gives the peak horizontal force
F_h and its failure mode (`soilbag_fenicsx.shear_report`): sliding at the platens
(F_h = tan(delta_p) F_v, the rigid-plastic bound), the bag at its strength, or failure
through the fill.

Outputs in ``--out`` (default results/shear_capacity): one `soilbag run` folder per case
(history, fields, pictures of e and of the deviatoric strain rate, summary), and
capacity.csv, capacity_envelope.png (peak F_h against F_v, with the sliding bounds) and
Fh_u1.png (the F_h-u1 curves of all cases). A run that stops before its u1 (the step
below the minimum) gives its peak so far, marked as stopped; a case whose folder has a
summary.txt is read, not run again.

Run:  python demos/shear_capacity.py [--h 0.01] [--fv 25e3 50e3 100e3 200e3]
                                     [--u1 0.03] [--angles 30 60] [--no-rough] [--out DIR]
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

from mpi4py import MPI

from soilbag_fenicsx.cli import RunStopped, run_scene
from soilbag_fenicsx.fem.parallel import free_finished_runs
from soilbag_fenicsx.scene_file import load_scene, resolve_scene
from soilbag_fenicsx.shear_report import capacity

BASE = Path(__file__).resolve().parents[1] / "scenes" / "shear_interlocked.toml"


def case_scene(F_v: float, friction: str, angle: float, h: float, u1: float) -> dict:
    """The scene of one case: scenes/shear_interlocked.toml with the held force F_v (N/m),
    the platen friction, the mesh size h and the shear travel u1 (m)."""
    scene = load_scene(BASE)
    scene["geometry"]["h"] = h
    scene["platens"]["friction"] = friction
    scene["platens"]["friction_angle"] = angle if friction == "coulomb" else 0.0
    scene["loading"]["stages"] = [{"F_v": F_v},
                                  {"F_v": F_v, "u1": u1, "du_first": 1.0e-4}]
    return resolve_scene(scene)


def run_case(out: Path, scene: dict) -> dict:
    """Run one case into ``out`` (or read it if it finished before) and return its
    capacity row (collective: rank 0 decides whether to run and reads the results folder,
    which it alone writes; every rank gets its row or its error)."""
    comm = MPI.COMM_WORLD
    done = out / "summary.txt"
    if not comm.bcast(done.is_file() if comm.rank == 0 else None, root=0):
        try:
            run_scene(scene, out)
        except RunStopped as err:       # the history so far is kept and used
            if comm.rank == 0:
                print(f"{out.name}: {err}", flush=True)
    row = error = None
    if comm.rank == 0:
        try:
            row = capacity_row(out, scene)
        except RuntimeError as err:
            error = str(err)
    row, error = comm.bcast((row, error), root=0)
    if error is not None:
        raise RuntimeError(error)
    return row


def capacity_row(out: Path, scene: dict) -> dict:
    """The capacity row of the finished or stopped run in ``out`` (its history.csv and
    summary.txt); RuntimeError if it stopped before its shear stage."""
    done = out / "summary.txt"
    with (out / "history.csv").open(newline="") as f:
        hist = list(csv.DictReader(f))
    cap = capacity(hist, scene["bag"]["sigma_limit"])
    if cap is None:
        raise RuntimeError(f"{out}: the run stopped before its shear stage (see "
                           f"{out / 'console.log'})")
    run_line = done.read_text().splitlines()[0] if done.is_file() else "run: stopped"
    return dict(F_v_target=scene["loading"]["stages"][0]["F_v"], F_v=cap.F_v, F_h=cap.F_h,
                ratio=cap.ratio, u1=cap.u1, mode=cap.mode, u1_end=float(hist[-1]["u1"]),
                completed=run_line.startswith("run: completed"))


def figures(out: Path, rows: list[dict], cases: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    marks = {"sliding at the platens": "o", "bag at its strength": "s",
             "through the fill": "^", "not reached": "x"}
    colors = iter("bgrmck")
    fv = max(r["F_v"] for r in rows) / 1e3
    for kind in dict.fromkeys(r["platens"] for r in rows):
        sel = sorted((r for r in rows if r["platens"] == kind), key=lambda r: r["F_v"])
        color = next(colors)
        rough = kind == "rough"
        label = "rough platens" if rough else f"delta_p = {sel[0]['angle']:g} deg"
        ax.plot([r["F_v"] / 1e3 for r in sel], [r["F_h"] / 1e3 for r in sel], color + "-",
                label=label)
        for r in sel:     # hollow: the run stopped before its u1 (a peak so far)
            ax.plot(r["F_v"] / 1e3, r["F_h"] / 1e3, color + marks[r["mode"]], ms=7,
                    mfc=color if r["completed"] else "none")
        if not rough:
            ax.plot([0, fv], [0, fv * math.tan(math.radians(sel[0]["angle"]))], color + ":",
                    lw=1, label=f"F_h = tan({sel[0]['angle']:g} deg) F_v")
    for mode, m in marks.items():
        ax.plot([], [], "k" + m, ls="none", label=mode)
    ax.plot([], [], "ko", mfc="none", ls="none", label="run stopped (peak so far)")
    ax.set(xlabel="held F_v (kN/m)", ylabel="peak F_h (kN/m)",
           title="Interlocked soilbag: horizontal capacity")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "capacity_envelope.png", dpi=130)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for name, folder in cases.items():
        with (folder / "history.csv").open(newline="") as f:
            hist = [r for r in csv.DictReader(f) if int(r["stage"]) > 0]
        ax.plot([float(r["u1"]) * 100 for r in hist], [float(r["F_h"]) / 1e3 for r in hist],
                label=name)
    ax.set(xlabel="u1 (cm)", ylabel="F_h (kN/m)", title="F_h against the shear travel")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "Fh_u1.png", dpi=130)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.01, help="element size (m)")
    ap.add_argument("--fv", type=float, nargs="+", default=[25e3, 50e3, 100e3, 200e3],
                    help="held vertical forces (N/m)")
    ap.add_argument("--u1", type=float, default=0.03, help="shear travel (m)")
    ap.add_argument("--angles", type=float, nargs="*", default=[30.0, 60.0],
                    help="Coulomb friction angles of the platens (degrees)")
    ap.add_argument("--no-rough", action="store_true", help="leave out rough platens")
    ap.add_argument("--out", type=Path, default=Path("results/shear_capacity"))
    args = ap.parse_args(argv)
    rows, cases = [], {}
    platens = [("coulomb", a) for a in args.angles] + ([] if args.no_rough
                                                      else [("rough", 0.0)])
    for friction, angle in platens:
        for F_v in args.fv:
            kind = f"coulomb{angle:g}" if friction == "coulomb" else friction
            name = f"{kind}_Fv{F_v / 1e3:g}k"
            folder = args.out / name
            row = run_case(folder, case_scene(F_v, friction, angle, args.h, args.u1))
            rows.append(dict(case=name, platens=kind, angle=angle, **row))
            cases[name] = folder
    free_finished_runs()   # the runs above, on every rank before rank 0 alone draws
    if MPI.COMM_WORLD.rank == 0:
        with (args.out / "capacity.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        figures(args.out, rows, cases)
        for r in rows:
            end = ("reached u1" if r["completed"]
                   else f"stopped at u1 = {r['u1_end'] * 100:.2f} cm")
            print(f"{r['case']}: F_v = {r['F_v'] / 1e3:.1f} kN/m, peak F_h = "
                  f"{r['F_h'] / 1e3:.2f} kN/m (F_h/F_v = {r['ratio']:.3f}) at u1 = "
                  f"{r['u1'] * 100:.2f} cm: {r['mode']}; {end}")
    return rows


if __name__ == "__main__":
    main()
