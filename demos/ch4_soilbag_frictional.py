"""The soilbag with a frictional soil-bag interface against the two thesis limits.

Thesis section 4.2 computes the frictionless and the interlocked interface only; its
conclusion (chapter 5) expects, with growing interface friction, a higher vertical
pressure at the same compression and a lower load capacity (sigma_limit reached earlier).
This study runs the FE soilbag (40 x 10 cm, r = 2 cm, quartz sand e0 = 0.60, polar
hypoplasticity, bag E = 533 MPa, t = 0.3 mm, sigma_limit = 70 MPa) with
`FrictionalBag` for each friction angle of ``--deltas`` (degrees, 90 = full stick) and,
for reference, with the frictionless (`UniformTensionBag`) and the interlocked bag
(`InterlockedBag` with its default multiplier rotation tie; with the penalty tie, the
stick limit of the frictional bag, the run fails in a factorization at 1 mm). All runs
use the penalty platens (the frictional bag needs the platen pressure as a field).

Writes into ``--out``: ``<case>/history.csv`` per run, ``<case>/interface.csv`` (the
points of the interface at sigma_limit or at the last converged increment: x1, x2 in m, relative tangential
displacement in m, friction stress in Pa, interface pressure in Pa, stick 0/1, bag
stress at the point in Pa),
``<case>/bag_stress.csv`` (the bag stress per boundary cell there: x1, x2 in m, sigma_bag
in Pa; not for the frictionless bag, whose tension is uniform), ``summary.csv`` (per case: u2 at sigma_limit, F_v, p_v,
sigma_bag there, and F_v, p_v at ``--u2-compare``; the last u2 reached and why a run
stopped; gathered from ``<case>/summary.json`` of every case in ``--out``, so cases can
be run by separate calls), ``table.md`` (the same cases as a Markdown table, see
`markdown_table`) and ``frictional_study.png``.

With ``--runs DIR [DIR ...]`` nothing is run: the table and the figure are made from the
results folders of `soilbag run` (one scene per folder, e.g. the thesis-resolution scene
with the friction angle changed; the case is named by the folder's resolved
``scene.toml``), the values along the bag from their ``interface_along_bag.csv``. Only
``table.md`` and ``frictional_study.png`` are written then.

Under ``mpirun -n N`` every case runs on the N ranks; the points along the bag are
gathered on rank 0, which alone writes the files (with ``--runs``, rank 0 alone works).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path

import numpy as np

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
from mpi4py import MPI
from petsc4py import PETSc

from soilbag_fenicsx.fem.parallel import free_finished_runs, gather_on_rank0
from soilbag_fenicsx.fem.stepping import StepSizeError
from soilbag_fenicsx.scene_file import load_scene, resolve_scene
from soilbag_fenicsx.scenes.soilbag import DEFAULT_CONFINEMENT_RELEASE, LIMIT_FRACTION
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag
from soilbag_fenicsx.soilbag_figures import angle
from soilbag_fenicsx.soilbag_report import first_limit_index, limit_u2, read_history

#: the scene defaults every case shares: the bag strength (Pa) and the soilbag height (m)
_DEFAULTS = resolve_scene({})
SIGMA_LIMIT = _DEFAULTS["bag"]["sigma_limit"]
H0 = _DEFAULTS["geometry"]["H0"]

SUMMARY = ("case", "u2_limit", "F_v_limit", "p_v_limit", "sigma_bag_limit", "u2_cmp",
           "F_v_cmp", "p_v_cmp", "sigma_bag_cmp", "u2_last", "stopped", "seconds")


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/ch4_soilbag_frictional"))
    ap.add_argument("--h", type=float, default=0.01, help="element size (m)")
    ap.add_argument("--u2", type=float, default=0.022, help="final platen displacement (m)")
    ap.add_argument("--u2-compare", type=float, default=0.005,
                    help="u2 (m) at which F_v and p_v are compared")
    ap.add_argument("--deltas", type=float, nargs="*", default=[0, 10, 20, 30, 40, 90])
    ap.add_argument("--references", nargs="*", default=["frictionless", "interlocked"])
    ap.add_argument("--p-init", type=float, default=1.0e4)
    ap.add_argument("--release", type=float, default=DEFAULT_CONFINEMENT_RELEASE,
                    help="platen travel (m) over which the start's confining pressure is "
                         "released (the same for every case)")
    ap.add_argument("--platen-penalty", type=float, default=_DEFAULTS["platens"]["penalty"],
                    help="normal penalty stiffness of the platens (Pa/m); 1e11 gets the "
                         "intermediate angles through sigma_limit at h = 0.5 cm "
                         "(docs/frictional_interface.md)")
    ap.add_argument("--runs", type=Path, nargs="+", metavar="DIR",
                    help="make the table and the figure from these `soilbag run` results "
                         "folders instead of running the cases")
    return ap.parse_args(argv)


def scene_sections(case, h, p_init, release, platen_penalty=_DEFAULTS["platens"]["penalty"]):
    """The scene-file sections of a case (`soilbag_fenicsx.scene_file`): the defaults
    with the element size, start pressure and its release, the penalty platens (of
    stiffness ``platen_penalty``, Pa/m) for every case, and the interface of the case
    ("frictionless", "interlocked" or "delta_<deg>")."""
    bag = ({"interface": case} if case in ("frictionless", "interlocked") else
           {"interface": "frictional", "friction_angle": float(case.split("_")[1])})
    return {"geometry": {"h": h}, "material": {"p_init": p_init}, "bag": bag,
            "platens": {"contact": "penalty", "penalty": platen_penalty},
            "loading": {"confinement_release": release},
            "output": {"fields_every": 0, "checkpoint_every": 0}}


def build_case(case, h, p_init, release, platen_penalty):
    """The built run of a case (`scenes.soilbag_build.build_soilbag`, as `soilbag run`)."""
    return build_soilbag(resolve_scene(scene_sections(case, h, p_init, release,
                                                      platen_penalty)))


def first_at(hist, pred):
    return next((st for st in hist if pred(st)), None)


def run_case(case, args, echo=print):
    out = args.out / case
    out.mkdir(parents=True, exist_ok=True)
    built = build_case(case, args.h, args.p_init, args.release, args.platen_penalty)
    scene = built.scene
    limit = LIMIT_FRACTION * scene.bag.material.sigma_limit
    state = {}

    truss = hasattr(scene.bag, "distribution")

    def keep_interface(lam, rec, contact):
        """The interface and the bag stress of each converged increment (before the mesh
        moves) until the first one at sigma_limit: after a run that stops, the state of a
        failed Newton attempt is not a result."""
        if "at_limit" not in state:
            state["interface"] = interface_rows(scene)
            state["bag_stress"] = bag_stress_rows(scene)
            if scene.bag.truss_state()["sigma_bag_max"] >= limit:
                state["at_limit"] = True

    if truss:
        scene.observe_before_commit(keep_interface)
    t0 = time.perf_counter()
    stopped = ""
    try:
        scene.run(args.u2, built.control, out_dir=out, echo=echo)
    except StepSizeError as err:
        stopped = str(err).split(":")[0]
    except PETSc.Error as err:       # a failed factorization
        stopped = f"PETSc error {err.ierr} after u2 = {scene.history[-1].u2:.6g}"
    hist = scene.history
    if scene.comm.rank == 0:
        write_csv(out / "interface.csv", INTERFACE_COLUMNS, state.get("interface", []))
        if truss:
            write_csv(out / "bag_stress.csv", ("x1", "x2", "sigma_bag"),
                      state.get("bag_stress", []))
    lim = limit_values({col: np.array([getattr(st, col) for st in hist]) for col in (
        "u2", "F_v", "p_v", "sigma_bag", "sigma_bag_max")})
    at_cmp = first_at(hist, lambda st: st.u2 >= args.u2_compare * (1 - 1e-9))
    cmp = [getattr(at_cmp, k) if at_cmp else math.nan for k in ("u2", "F_v", "p_v", "sigma_bag")]
    return dict(zip(SUMMARY, [case, *(lim[k] for k in SUMMARY[1:5]), *cmp, hist[-1].u2,
                              stopped or "no", time.perf_counter() - t0]))


INTERFACE_COLUMNS = ("x1", "x2", "g_T", "tau", "p_n", "stick", "sigma_bag")


def interface_rows(scene):
    """Points of the interface (frictional bag) or [] (the references), all ranks' on
    rank 0, [] elsewhere (collective)."""
    bag = scene.bag
    if not hasattr(bag, "interface_distribution"):
        return []
    return _rows_on_rank0(scene.comm, bag.interface_distribution())


def bag_stress_rows(scene):
    """(x1, x2, sigma_bag) per boundary cell of a truss bag, on the current mesh; all
    ranks' on rank 0, [] elsewhere (collective)."""
    return _rows_on_rank0(scene.comm, np.column_stack(scene.bag.distribution()))


def _rows_on_rank0(comm, rows):
    """Every rank's rows (a 2D array of its owned points) as one list on rank 0; [] on
    the others (collective)."""
    joined = gather_on_rank0(comm, rows)
    return [] if joined is None else joined.tolist()


def write_csv(path, columns, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        w.writerows(rows)


def figure(path, folders, h):
    """``path`` (frictional_study.png) of the cases ``folders`` ({case: folder}, element
    size ``h`` in m). Top: p_v, F_v and the largest bag stress (facet means) against u2
    for every case, and the bag stress along the bag at sigma_limit (at the last state
    where it is not reached). Bottom: u2 and F_v at sigma_limit against delta (the
    references as lines), and the slip and the friction stress along the bag at
    sigma_limit. Along the bag means against the polar angle about the soilbag's centre
    (0 = the middle of the right side, 90 degrees = top middle)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(21, 8.5))
    ax = axes.ravel()
    angles, at_limit = [], {}

    def along(i, x1, x2, value, case):
        theta = angle(np.column_stack([x1, x2]), H0) % 360.0
        order = np.argsort(theta)
        ax[i].plot(theta[order], value[order], ".-", ms=2, lw=0.8, label=case)

    for case, folder in folders.items():
        hist = read_history(folder / "history.csv")
        u = hist["u2"] * 100
        ax[0].plot(u, hist["p_v"] / 1e3, label=case)
        ax[1].plot(u, hist["F_v"] / 1e3, label=case)
        ax[2].plot(u, hist["sigma_bag_max"] / 1e6, label=case)
        row = limit_values(hist)
        reached = not np.isnan(row["u2_limit"])
        at_limit[case] = (row["u2_limit"] * 100, row["F_v_limit"] / 1e3)
        if case.startswith("delta_"):
            angles.append((float(case.split("_")[1]), case))
        points = interface_along_bag(folder, reached)
        if points is not None:
            along(3, points["x1"], points["x2"], points["sigma_bag"] / 1e6, case)
            if reached:
                along(6, points["x1"], points["x2"], points["g_T"] * 1e3, case)
                along(7, points["x1"], points["x2"], points["tau"] / 1e3, case)
        elif (folder / "bag_stress.csv").exists():
            x1, x2, value = np.loadtxt(folder / "bag_stress.csv", delimiter=",",
                                       skiprows=1, ndmin=2).T
            along(3, x1, x2, value / 1e6, f"{case} (facet means)")
    angles.sort()
    for i, label in ((4, "u2 at sigma_limit (cm)"), (5, "F_v at sigma_limit (kN/m)")):
        ax[i].plot([a for a, _ in angles], [at_limit[c][i - 4] for _, c in angles], "o-",
                   label="frictional")
        for ref, style in (("frictionless", "--"), ("interlocked", ":")):
            if ref in at_limit:
                ax[i].axhline(at_limit[ref][i - 4], color="k", ls=style, lw=1, label=ref)
        ax[i].set_xlabel("interface friction angle delta (degrees; 90 = full stick)")
        ax[i].set_ylabel(label)
        ax[i].legend(fontsize=8)
    for i, label in enumerate(("p_v (kPa)", "F_v (kN/m)", "largest sigma_bag (MPa)")):
        ax[i].set_xlabel("u2 (cm)")
        ax[i].set_ylabel(label)
    ax[2].axhline(SIGMA_LIMIT / 1e6, color="k", lw=0.5)
    ax[3].axhline(SIGMA_LIMIT / 1e6, color="k", lw=0.5)
    for i, label in ((3, "sigma_bag at sigma_limit, or at the end (MPa)"),
                     (6, "slip g_T at sigma_limit (mm)"),
                     (7, "friction stress tau at sigma_limit (kPa)")):
        ax[i].set_xlabel("along the bag: polar angle about the centre (degrees)")
        ax[i].set_ylabel(label)
        if ax[i].lines:
            ax[i].legend(fontsize=7)
    ax[0].legend(fontsize=8)
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(f"soilbag, frictional interface, h = {h * 100:g} cm")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def interface_along_bag(folder, reached):
    """The interface points of a case folder ({column: array}: x1, x2, g_T in m, tau,
    p_n, sigma_bag in Pa, stick) at sigma_limit, or at the last state if ``reached`` is
    False; from the demo's ``interface.csv`` (written at sigma_limit or at the last
    converged increment) or from the ``interface_along_bag.csv`` of a `soilbag run`
    folder (its state "sigma_limit, ..." or "end, ..."). None if the folder has no
    interface points there (the references)."""
    demo_rows, run_rows = folder / "interface.csv", folder / "interface_along_bag.csv"
    if demo_rows.exists():
        with demo_rows.open() as f:
            rows = list(csv.DictReader(f))
    elif run_rows.exists():
        state = "sigma_limit" if reached else "end"
        with run_rows.open() as f:
            rows = [r for r in csv.DictReader(f) if r["state"].startswith(state)]
    else:
        return None
    if not rows:
        return None
    return {k: np.array([float(r[k]) for r in rows]) for k in INTERFACE_COLUMNS}


def case_of_run(folder):
    """The case name of a `soilbag run` folder from its resolved scene.toml:
    "frictionless", "interlocked" or "delta_<deg>"; and its element size (m)."""
    path = folder / "scene.toml"
    if not path.exists():
        raise SystemExit(f"{folder}: no scene.toml (not a `soilbag run` results folder)")
    scene = load_scene(path)
    bag = scene["bag"]
    case = (f"delta_{bag['friction_angle']:g}" if bag["interface"] == "frictional"
            else bag["interface"])
    return case, scene["geometry"]["h"]


def gather(args):
    """The table and the figure of the `soilbag run` folders ``args.runs`` into
    ``args.out`` (one element size for all)."""
    folders, sizes = {}, set()
    for folder in args.runs:
        if not (folder / "history.csv").exists():
            raise SystemExit(f"{folder}: no history.csv")
        case, h = case_of_run(folder)
        if case in folders:
            raise SystemExit(f"{folder}: case {case} already given by {folders[case]}")
        folders[case] = folder
        sizes.add(h)
    if len(sizes) != 1:
        raise SystemExit(f"the runs have different element sizes: {sorted(sizes)}")
    folders = dict(sorted(folders.items()))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(markdown_table(folders))
    figure(args.out / "frictional_study.png", folders, sizes.pop())


def main(argv=None):
    args = parse(argv)
    if args.runs:
        if MPI.COMM_WORLD.rank == 0:    # files only: one rank
            gather(args)
        return
    rank0 = MPI.COMM_WORLD.rank == 0
    echo = (lambda m: print(m, flush=True)) if rank0 else None
    if rank0:
        args.out.mkdir(parents=True, exist_ok=True)
    cases = list(args.references) + [f"delta_{d:g}" for d in args.deltas]
    for case in cases:
        if rank0:
            print(f"== {case}", flush=True)
        row = run_case(case, args, echo=echo)
        if rank0:
            (args.out / case / "summary.json").write_text(json.dumps(row))
            print(row, flush=True)
    free_finished_runs()   # the runs above, on every rank before rank 0 alone writes
    if not rank0:
        return
    folders = {p.parent.name: p.parent for p in sorted(args.out.glob("*/summary.json"))}
    rows = [summary_of(args, c) for c in folders]
    write_csv(args.out / "summary.csv", SUMMARY, [[r[k] for k in SUMMARY] for r in rows])
    (args.out / "table.md").write_text(markdown_table(folders))
    figure(args.out / "frictional_study.png", folders, args.h)


#: u2 (m) at which the table gives p_v and F_v
TABLE_U2 = {"p_v": (0.001, 0.002, 0.005, 0.01, 0.015), "F_v": (0.005, 0.01)}


def markdown_table(folders):
    """The study as a Markdown table, one row per case of ``folders`` ({case: folder})
    from its history.csv: the last u2
    reached; p_v and F_v at the u2 of `TABLE_U2` (interpolated between increments); u2
    at sigma_limit and F_v, p_v there (`limit_values`); for a frictional bag the largest
    slip, the smallest interface pressure after the start, the stick fraction at the end
    and how far the node-to-node tie is off the boundary (`tie_gap_error`) at the first
    increment at sigma_limit, or at the end where it is not reached (a sigma_limit of a
    tie far off the boundary is not a result)."""
    cm = lambda u: f"{u * 100:g} cm"   # noqa: E731
    head = (["case", "last u2 (cm)"] + [f"p_v at {cm(u)} (kPa)" for u in TABLE_U2["p_v"]]
            + [f"F_v at {cm(u)} (kN/m)" for u in TABLE_U2["F_v"]]
            + ["u2 at σ_limit (cm)", "F_v there (kN/m)", "p_v there (kPa)",
               "max slip (mm)", "min p_n (kPa)", "stick fraction",
               "tie off by (mm), at σ_limit or the end"])
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for case, folder in folders.items():
        h = read_history(folder / "history.csv")
        u = h["u2"]

        def at(v, key, scale):
            return f"{np.interp(v, u, h[key]) / scale:.1f}" if u[-1] >= v * (1 - 1e-9) else "–"

        lim = limit_values(h)
        limit = ([f"{lim['u2_limit'] * 100:.3f}", f"{lim['F_v_limit'] / 1e3:.1f}",
                  f"{lim['p_v_limit'] / 1e3:.0f}"] if math.isfinite(lim["u2_limit"])
                 else ["not reached", "–", "–"])
        hit = first_limit_index(h["sigma_bag_max"], SIGMA_LIMIT)
        off = h.get("tie_gap_error", np.full(u.size, np.nan))[-1 if hit is None else hit]
        interface = ([f"{h['slip_max'].max() * 1e3:.2f}", f"{h['p_n_min'][1:].min() / 1e3:.0f}",
                      f"{h['stick_fraction'][-1]:.2f}",
                      f"{off * 1e3:.3f}" if math.isfinite(off) else "–"]
                     if np.isfinite(h.get("slip_max", [np.nan])).any() else ["–"] * 4)
        cells = ([case, f"{u[-1] * 100:.3f}"] + [at(v, "p_v", 1e3) for v in TABLE_U2["p_v"]]
                 + [at(v, "F_v", 1e3) for v in TABLE_U2["F_v"]] + limit + interface)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def limit_values(h):
    """u2 at sigma_limit of the history ``h`` (columns) by `limit_u2`, the definition of
    the run's summary and of `soilbag report` (within the first increment at it, the
    crossing extrapolated from the increment before), and F_v, p_v, sigma_bag
    interpolated there (NaN if the limit is not reached)."""
    u2 = limit_u2(h["u2"], h["sigma_bag_max"], SIGMA_LIMIT)
    values = {"u2_limit": math.nan if u2 is None else u2}
    for key, col in (("F_v_limit", "F_v"), ("p_v_limit", "p_v"),
                     ("sigma_bag_limit", "sigma_bag")):
        values[key] = math.nan if u2 is None else float(np.interp(u2, h["u2"], h[col]))
    return values


def summary_of(args, case):
    """The summary row of a case from its history.csv: u2 at sigma_limit and the values
    there (`limit_values`) and the values at u2_compare, linearly interpolated between
    increments (NaN if the run did not get there), plus why it stopped (summary.json)."""
    row = json.loads((args.out / case / "summary.json").read_text())
    h = read_history(args.out / case / "history.csv")
    row.update(limit_values(h))
    u = args.u2_compare
    for key, col in (("u2_cmp", "u2"), ("F_v_cmp", "F_v"), ("p_v_cmp", "p_v"),
                     ("sigma_bag_cmp", "sigma_bag")):
        row[key] = float(np.interp(u, h["u2"], h[col])) if h["u2"][-1] >= u else math.nan
    row["u2_last"] = float(h["u2"][-1])
    return row


if __name__ == "__main__":
    main()
