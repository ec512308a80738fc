"""Thesis section 4.2.4: the soilbag with a random (β-distributed) initial void ratio.

Thesis case: mean e_m = 0.6 and "a standard deviation of 1.3 %", read as d = 1.3 % of
e_m = 0.0078 (see `soilbag_fenicsx.material.random_void_ratio` for why), bounds
a = e_d0 = 0.51, b = e_i0 = 1.20; one independent value per cell (Fig. 4.39), seeded.

Runs the frictionless and the interlocked soilbag (the scenes of
``ch4_soilbag_frictionless.py``), each with the homogeneous e0 = e_m and with the random
field, and writes into ``--out``:

* fig4_38_distribution.png: density f(e) and cumulative F(e) (Eq. 4.42, 4.45) with the
  histogram of the drawn cell values;
* fig4_39_initial_e.png: the initial random field;
* fig4_40_e_frictionless.png, fig4_41_dev_rate_frictionless.png (and fig4_42/4_43 for the
  interlocked interface): void ratio e and the deviatoric strain rate ||d^d|| per unit
  platen displacement (1/m), homogeneous (left) against random (right), at the requested
  u2 (thesis 0.2, 0.5 and 1.9 cm) that were reached, and at the last converged state;
  the default ``--u2 0.006`` keeps the run short (minutes at h = 1 cm): the frictionless
  runs stop before it anyway, ``--u2 0.019`` runs the interlocked ones until they stop;
* localization.png, localization.csv: the localization measure A50 against u2 (below);
* history_<interface>_<case>.csv, summary.txt.

Localization measure: A50 = the smallest fraction of the soil area that carries half of
the integral of ||d^d|| over the soil in the current increment (cells sorted by rate).
Uniform deformation gives 0.5, a deformation concentrated in thin bands a small value.
The onset of localization is the first u2 at which A50 falls below ``--a50-onset``
(default 0.25: half of the deformation in a quarter of the soil).

``--realizations N`` (beyond the thesis) runs N more seeds of the frictionless random
case as an ensemble on sub-communicators (`soilbag_fenicsx.ensemble`): under
``mpirun -n P`` the P ranks form groups of ``--group-size`` ranks, each group running its
share of the seeds (``--group-size 1``: P serial realizations at a time, each the same bit
for bit as a run on its own), and writes realizations.csv and realizations.png: the u2 at which sigma_limit is reached, or, where it
is not, the u2 at which the run stopped, and p_v, F_v and A50 at the fixed ``--u2-fixed``
(interpolated linearly in the history).

Runs that stop (step below the minimum) keep what they reached; summary.txt says where.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
import ufl
from dolfinx import fem

from soilbag_fenicsx.ensemble import CaseFailure, run_ensemble
from soilbag_fenicsx.fem.output import cell_averages, strain_rate_measures
from soilbag_fenicsx.fem.parallel import free_finished_runs
from soilbag_fenicsx.fem.stepping import StepSizeError
from soilbag_fenicsx.material import QUARTZ_SAND
from soilbag_fenicsx.material.random_void_ratio import BetaVoidRatio
from soilbag_fenicsx.scene_file import resolve_scene
from soilbag_fenicsx.scenes.soilbag import HISTORY_COLUMNS
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag
from soilbag_fenicsx.pictures import contour_figure, problem_grid
from soilbag_fenicsx.soilbag_report import history_limit_u2

FIGURES = {"frictionless": ("fig4_40", "fig4_41"), "interlocked": ("fig4_42", "fig4_43")}


def parse(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/ch4_random_void_ratio"))
    ap.add_argument("--h", type=float, default=0.01, help="element size (m); thesis 0.002")
    ap.add_argument("--u2", type=float, default=0.006,
                    help="final platen displacement (m); the thesis figures go to 0.019")
    ap.add_argument("--snapshots", type=float, nargs="*", default=[0.002, 0.005, 0.019],
                    help="u2 (m) of the contour plots (thesis 0.2, 0.5, 1.9 cm)")
    ap.add_argument("--every", type=float, default=5e-4,
                    help="u2 interval (m) of the localization measure")
    ap.add_argument("--du", type=float, default=5e-4, help="first increment (m)")
    ap.add_argument("--p-init", type=float, default=1e4, help="initial isotropic pressure (Pa)")
    ap.add_argument("--p-cut", type=float, default=100.0,
                    help="tension cut-off of the soil (Pa, apex -p_cut 1); 0 = off")
    ap.add_argument("--e-m", type=float, default=0.6, help="mean void ratio e_m")
    ap.add_argument("--rel-std", type=float, default=0.013,
                    help="standard deviation as a fraction of e_m (thesis 1.3 %%)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--interfaces", nargs="*", default=["frictionless", "interlocked"],
                    choices=["frictionless", "interlocked"])
    ap.add_argument("--a50-onset", type=float, default=0.25)
    ap.add_argument("--realizations", type=int, default=4,
                    help="extra seeds of the frictionless random case (0: none)")
    ap.add_argument("--group-size", type=int, default=1,
                    help="MPI ranks per realization (a divisor of the ranks of mpirun)")
    ap.add_argument("--u2-fixed", type=float, default=0.003,
                    help="u2 (m) at which the realizations are compared")
    args = ap.parse_args(argv)
    if args.realizations > 0 and "frictionless" not in args.interfaces:
        ap.error("--realizations compares with the frictionless runs: keep 'frictionless' "
                 "in --interfaces or pass --realizations 0")
    return args


def distribution(args) -> BetaVoidRatio:
    return BetaVoidRatio.from_relative_std(args.e_m, args.rel_std, QUARTZ_SAND)


def cell_areas(problem) -> np.ndarray:
    """Current areas (m^2) of the owned cells."""
    V = fem.functionspace(problem.mesh, ("DG", 0))
    vec = fem.assemble_vector(fem.form(ufl.TestFunction(V) * ufl.dx))
    return vec.array[V.dofmap.list[problem.rule.cells, 0]].copy()


def a50(problem) -> float:
    """Localization measure A50 of the last increment (module docstring; all ranks)."""
    rec = problem.last_increment
    if rec is None:
        return math.nan
    _, dev, _ = strain_rate_measures(rec, 1.0)
    rate = cell_averages(problem.rule, dev)[:, 0]
    area = cell_areas(problem)
    comm = problem.mesh.comm
    rate = np.concatenate(comm.allgather(rate))
    area = np.concatenate(comm.allgather(area))
    order = np.argsort(rate)[::-1]
    work = np.cumsum(rate[order] * area[order])
    k = int(np.searchsorted(work, 0.5 * work[-1]))
    return float(area[order][: k + 1].sum() / area.sum())


def scene_sections(args, interface, seed=None) -> dict:
    """The scene-file sections of a run (`soilbag_fenicsx.scene_file`): the defaults with
    the demo's element size, start pressure, cut-off, first step and interface, and for a
    ``seed`` the random initial void ratio of mean e_m and d = rel_std e_m."""
    material = {"p_init": args.p_init, "p_cut": args.p_cut, "e0": args.e_m}
    if seed is not None:
        material.update(e0_std=args.rel_std * args.e_m, e0_seed=seed)
    return {"geometry": {"h": args.h}, "material": material, "bag": {"interface": interface},
            "loading": {"du_first": args.du},
            "output": {"fields_every": 0, "checkpoint_every": 0}}


def run_case(args, interface, seed=None, echo=None, comm=None):
    """One soilbag run (homogeneous, or random with ``seed``) in chunks of ``--every`` on
    ``comm`` (default: all ranks), built through the scene spec as `soilbag run` builds
    it; returns the history, the A50 rows, the gathered snapshots (rank 0) and how the run
    ended."""
    built = build_soilbag(resolve_scene(scene_sections(args, interface, seed)), comm=comm)
    scene = built.scene
    P = scene.problem
    snaps = {"initial": problem_grid(P, {"e": P.e_n})}
    targets = sorted({round(float(t), 9) for t in
                      np.arange(args.every, args.u2 + 1e-12, args.every)}
                     | {round(s, 9) for s in args.snapshots if s <= args.u2})
    rows, stop, t0 = [], "reached the final displacement", time.perf_counter()
    control = built.control
    for target in targets:
        try:
            scene.run(target, control)
        except StepSizeError as err:
            stop = f"stopped at u2 = {scene.history[-1].u2 * 100:.3f} cm ({err})"
            break
        st = scene.history[-1]
        rows.append(dict(u2=st.u2, A50=a50(P), p_v=st.p_v, F_v=st.F_v,
                         sigma_bag_max=st.sigma_bag_max))
        if echo:
            echo(f"  {interface}: u2 = {st.u2 * 100:.2f} cm, A50 = {rows[-1]['A50']:.3f}, "
                 f"F_v = {st.F_v / 1e3:.1f} kN/m, {time.perf_counter() - t0:.0f} s")
        if any(math.isclose(target, s) for s in args.snapshots):
            snaps[target] = _snapshot(scene)
    if scene.history[-1].u2 > 0:
        snaps["last"] = _snapshot(scene)
    return dict(history=scene.history, rows=rows, snaps=snaps, stop=stop,
                seconds=time.perf_counter() - t0, sigma_limit=scene.bag.material.sigma_limit,
                release=scene.confinement_release or 0.0)


def _snapshot(scene):
    P = scene.problem
    _, dev, _ = strain_rate_measures(P.last_increment, 1.0)
    u2 = scene.history[-1].u2
    d_lambda = u2 - scene.history[-2].u2
    return {"u2": u2, "grid": problem_grid(P, {"e": P.e_n, "ddev_rate": dev / d_lambda})}


def onset(rows, threshold, after=0.0):
    """First u2 (m) beyond ``after`` at which A50 falls below threshold, linear between
    the sampled u2 (the first sample beyond ``after`` if it is already below), or None.

    ``after`` is the end of the start pressure's release (`Soilbag.confinement_release`
    of the run, 0 when the confinement is kept): within it A50 dips and recovers without
    a band (h = 1 cm: 0.23 at u2 = 1 mm, the end of the release, then 0.37 at 1.5 mm), so
    a threshold crossing there is no onset of localization."""
    rows = [r for r in rows if r["u2"] > after]
    for k, r in enumerate(rows):
        if r["A50"] < threshold:
            if k == 0:
                return r["u2"]
            q = rows[k - 1]
            return q["u2"] + (q["A50"] - threshold) / (q["A50"] - r["A50"]) * (r["u2"] - q["u2"])
    return None


def at_u2(rows, key, u2):
    """Linear interpolation of ``key`` of a list of dicts with "u2" at u2 (m; NaN beyond
    the last row)."""
    x = np.array([r["u2"] for r in rows])
    y = np.array([r[key] for r in rows], dtype=float)
    return float(np.interp(u2, x, y)) if x.size and u2 <= x.max() + 1e-12 else math.nan


# --- figures ----------------------------------------------------------------------------

def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_distribution(path, dist, drawn):
    plt = _plt()
    e = np.linspace(dist.e_m - 6 * dist.d, dist.e_m + 6 * dist.d, 400)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(e, dist.pdf(e), "k-", label="f(e), Eq. 4.42")
    ax[0].hist(drawn, bins=30, density=True, alpha=0.4, label=f"{drawn.size} cells")
    ax[0].set(xlabel="e", ylabel="f(e)", title="(a) density")
    ax[1].plot(e, dist.cdf(e), "k-", label="F(e), Eq. 4.45")
    ax[1].plot(np.sort(drawn), (np.arange(drawn.size) + 0.5) / drawn.size, "r:",
               label="drawn cells")
    ax[1].set(xlabel="e", ylabel="F(e)", title="(b) cumulative")
    p, q = dist.pq
    for a in ax:
        a.grid(alpha=0.3)
        a.legend()
    fig.suptitle(f"β-distribution (cf. Fig. 4.38): e_m = {dist.e_m}, d = {dist.d:.4f}, "
                 f"a = {dist.a}, b = {dist.b}, p = {p:.1f}, q = {q:.1f}")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def figure_initial(path, grid):
    """The initial void ratio (pyvista contour on the curved cells)."""
    e = grid.cell_data["e"]
    contour_figure(path, [(grid, "initial")], "e",
                   f"initial random void ratio (cf. Fig. 4.39): {e.min():.4f} - {e.max():.4f}")


def figure_pairs(path, runs, field, title):
    """Rows: the requested u2 reached by either run, and the last converged state;
    columns: homogeneous, random; one colour range (``field`` "e": its range,
    "ddev_rate": the 1st to 99th percentile)."""
    keys = sorted({k for r in runs.values() for k in r["snaps"]
                   if k not in ("initial", "last")}) + ["last"]
    frames = []
    for key in keys:
        for case in ("homogeneous", "random"):
            snap = runs[case]["snaps"].get(key)
            if snap is None:
                frames.append((None, f"{case}: not reached (stopped at u2 = "
                                     f"{runs[case]['history'][-1].u2 * 100:.2f} cm)"))
                continue
            which = "last converged, " if key == "last" else ""
            frames.append((snap["grid"], f"{case}, {which}u2 = {snap['u2'] * 100:.2f} cm"))
    vals = np.concatenate([g.cell_data[field] for g, _ in frames if g is not None])
    clim = tuple(np.percentile(vals, [1, 99]) if field == "ddev_rate"
                 else (vals.min(), vals.max()))
    contour_figure(path, frames, field, title, width=700, panel_height=260, columns=2,
                   clim=clim)


def figure_localization(path, results, threshold):
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    styles = {"homogeneous": "-", "random": "--"}
    for (interface, case), res in results.items():
        u2 = [r["u2"] * 100 for r in res["rows"]]
        ls = styles[case]
        c = "C0" if interface == "frictionless" else "C3"
        ax[0].plot(u2, [r["A50"] for r in res["rows"]], ls, color=c, marker="o", ms=3,
                   label=f"{interface}, {case}")
        ax[1].plot([s.u2 * 100 for s in res["history"]],
                   [s.F_v / 1e3 for s in res["history"]], ls, color=c,
                   label=f"{interface}, {case}")
    ax[0].axhline(threshold, color="k", lw=0.8, ls=":", label="onset threshold")
    ax[0].set(xlabel="u2 (cm)", ylabel="A50 (area fraction carrying half of ∫||d^d||)",
              title="(a) localization measure")
    ax[1].set(xlabel="u2 (cm)", ylabel="F_v (kN/m)", title="(b) platen force")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def write_history(path, history):
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(HISTORY_COLUMNS)
        for st in history:
            w.writerow([getattr(st, c) for c in HISTORY_COLUMNS])


# --- realizations -------------------------------------------------------------------------

def realization_summary(args, res) -> dict:
    """What the realization table records for one run (SI units)."""
    u2_lim = history_limit_u2(res["history"], res["sigma_limit"])
    hist = [st.__dict__ for st in res["history"]]
    return dict(seed=args.seed, u2_limit=u2_lim if u2_lim is not None else math.nan,
                u2_final=res["history"][-1].u2,
                p_v_fixed=at_u2(hist, "p_v", args.u2_fixed),
                F_v_fixed=at_u2(hist, "F_v", args.u2_fixed),
                A50_fixed=at_u2(res["rows"], "A50", args.u2_fixed),
                onset=onset(res["rows"], args.a50_onset, res["release"]) or math.nan,
                seconds=res["seconds"])


def run_realizations(args, comm):
    """``args.realizations`` seeds after ``args.seed`` as an ensemble on groups of
    ``args.group_size`` ranks of ``comm`` (collective); their `realization_summary` rows
    on rank 0 of ``comm`` (None elsewhere), failed seeds left out. The first rank of each
    group prints its seeds as they finish."""
    echo = lambda s: print(s, flush=True)  # noqa: E731  (called on the group leaders)
    seeds = [args.seed + 1 + k for k in range(args.realizations)]

    def one(seed, group):
        mine = argparse.Namespace(**{**vars(args), "seed": seed, "snapshots": []})
        res = run_case(mine, "frictionless", seed, comm=group)
        return realization_summary(mine, res)

    def report(i, res):
        if isinstance(res, CaseFailure):
            echo(f"realization seed {seeds[i]} failed: {res.error}")
        else:
            echo(f"realization seed {seeds[i]}: u2_final = {res['u2_final'] * 100:.2f} cm, "
                 f"p_v({args.u2_fixed * 100:.1f} cm) = {res['p_v_fixed'] / 1e3:.1f} kPa")

    values = run_ensemble(seeds, one, comm, args.group_size, on_result=report)
    if values is None:
        return None
    return [v for v in values if not isinstance(v, CaseFailure)]


def write_realizations(out, rows, first, homogeneous, args):
    """realizations.csv (the random runs: ``first`` and ``rows``) and realizations.png,
    with the ``homogeneous`` run's values as red lines."""
    rows = [first] + rows
    keys = list(first)
    with (out / "realizations.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    plt = _plt()
    fig, ax = plt.subplots(1, 4, figsize=(16, 3.8))
    for a, key, scale, label in ((ax[0], "u2_final", 100, "u2 where the run stopped (cm)"),
                                 (ax[1], "p_v_fixed", 1e-3,
                                  f"p_v at u2 = {args.u2_fixed * 100:.1f} cm (kPa)"),
                                 (ax[2], "A50_fixed", 1,
                                  f"A50 at u2 = {args.u2_fixed * 100:.1f} cm"),
                                 (ax[3], "onset", 100,
                                  f"onset u2 (cm), A50 < {args.a50_onset}")):
        vals = np.array([r[key] for r in rows], dtype=float) * scale
        a.hist(vals[np.isfinite(vals)], bins=max(3, len(rows) // 2), color="C0", alpha=0.7)
        if math.isfinite(homogeneous[key]):
            a.axvline(homogeneous[key] * scale, color="r", ls="--", label="homogeneous")
            a.legend(fontsize=8)
        a.set(xlabel=label, ylabel="realizations")
        a.grid(alpha=0.3)
    fig.suptitle(f"{len(rows)} realizations of the random frictionless soilbag "
                 f"(h = {args.h * 100:.1f} cm); sigma_limit reached in "
                 f"{sum(math.isfinite(r['u2_limit']) for r in rows)}")
    fig.tight_layout()
    fig.savefig(out / "realizations.png", dpi=130)
    plt.close(fig)
    return rows


# --- main ---------------------------------------------------------------------------------

def main(argv=None):
    args = parse(sys.argv[1:] if argv is None else argv)
    dist = distribution(args)
    from mpi4py import MPI

    rank0 = MPI.COMM_WORLD.rank == 0
    echo = (lambda s: print(s, flush=True)) if rank0 else None
    out = args.out
    if rank0:
        out.mkdir(parents=True, exist_ok=True)
    results = {}
    for interface in args.interfaces:
        for case, seed in (("homogeneous", None), ("random", args.seed)):
            if echo:
                echo(f"{interface}, {case}:")
            results[interface, case] = res = run_case(args, interface, seed, echo)
            if rank0:   # written at once: a later run that is killed leaves this one
                write_history(out / f"history_{interface}_{case}.csv", res["history"])
    extra = run_realizations(args, MPI.COMM_WORLD) if args.realizations > 0 else None
    free_finished_runs()   # the runs above, on every rank before rank 0 alone draws
    if not rank0:
        return results
    first = results[args.interfaces[0], "random"]
    drawn = first["snaps"]["initial"].cell_data["e"]
    figure_distribution(out / "fig4_38_distribution.png", dist, drawn)
    figure_initial(out / "fig4_39_initial_e.png", first["snaps"]["initial"])
    for interface in args.interfaces:
        runs = {c: results[interface, c] for c in ("homogeneous", "random")}
        fe, fd = FIGURES[interface]
        figure_pairs(out / f"{fe}_e_{interface}.png", runs, "e",
                     f"{interface}: void ratio, homogeneous vs random (cf. Fig. "
                     f"{fe[3:].replace('_', '.')})")
        figure_pairs(out / f"{fd}_dev_rate_{interface}.png", runs, "ddev_rate",
                     f"{interface}: deviatoric strain rate per unit u2 (cf. Fig. "
                     f"{fd[3:].replace('_', '.')})")
    figure_localization(out / "localization.png", results, args.a50_onset)
    with (out / "localization.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["interface", "case", "u2", "A50", "p_v", "F_v", "sigma_bag_max"])
        for (interface, case), res in results.items():
            for r in res["rows"]:
                w.writerow([interface, case, r["u2"], r["A50"], r["p_v"], r["F_v"],
                            r["sigma_bag_max"]])
    lines = [f"random initial void ratio: e_m = {dist.e_m}, d = {dist.d:.4f} "
             f"({args.rel_std:.1%} of e_m), a = {dist.a}, b = {dist.b}, seed {args.seed}; "
             f"cells: {drawn.size}, drawn e0 from {drawn.min():.4f} to {drawn.max():.4f} "
             f"(thesis 0.5812 - 0.6205)",
             f"onset of localization: first u2 after the start pressure's release with A50 < "
             f"{args.a50_onset}"]
    for (interface, case), res in results.items():
        on = onset(res["rows"], args.a50_onset, res["release"])
        u2_lim = history_limit_u2(res["history"], res["sigma_limit"])
        a2, a5 = (at_u2(res["rows"], "A50", u) for u in (0.002, 0.005))
        lines.append(
            f"{interface:12s} {case:11s}: {res['stop']}; last u2 = "
            f"{res['history'][-1].u2 * 100:.2f} cm, {res['seconds']:.0f} s; onset "
            + (f"{on * 100:.2f} cm" if on is not None else "not reached")
            + f"; A50(0.2 cm) = {a2:.3f}, A50(0.5 cm) = {a5:.3f}; sigma_limit "
            + (f"at {u2_lim * 100:.2f} cm" if u2_lim is not None else "not reached"))
    if args.realizations > 0:
        homogeneous = realization_summary(args, results["frictionless", "homogeneous"])
        random1 = realization_summary(args, results["frictionless", "random"])
        rows = write_realizations(out, extra, random1, homogeneous, args)
        for key, scale, unit in (("u2_final", 100, "cm"), ("p_v_fixed", 1e-3, "kPa"),
                                 ("F_v_fixed", 1e-3, "kN/m"), ("A50_fixed", 1, ""),
                                 ("onset", 100, "cm")):
            v = np.array([r[key] for r in rows], dtype=float) * scale
            v = v[np.isfinite(v)]
            head = f"realizations ({len(rows)}, frictionless): {key}"
            lines.append(f"{head}: no finite values (not reached)" if not v.size else
                         f"{head} mean {v.mean():.4g} {unit}, std "
                         f"{v.std(ddof=1) if v.size > 1 else 0:.3g}, min {v.min():.4g}, "
                         f"max {v.max():.4g} ({v.size} finite); homogeneous "
                         f"{homogeneous[key] * scale:.4g}")
    (out / "summary.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines), flush=True)
    return results


if __name__ == "__main__":
    main()
