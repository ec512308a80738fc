"""Error against run time of the FE soilbag down to the thesis resolution.

The thesis soilbag (40 x 10 cm, r = 2 cm, quartz sand e0 = 0.60; every other key at the
default of `soilbag_fenicsx.scene_file`) with the frictionless and the interlocked bag,
compressed to u2 = 2 cm. Every run is one `soilbag run` command on a scene file written
into its folder (``<out>/<name>/scene.toml``), so a run of this study is a run a user can
repeat. Three error sources are separated:

* **mesh and element**: P2/P1 (the default, 3-point quadrature) at h = 2, 1, 0.5, 0.25 and
  0.2 cm (the thesis resolution), and the cheaper P1/P1 with 1-point quadrature at
  h = 1, 0.5, 0.25, 0.2 cm (interlocked: down to 0.25 cm);
* **load step**: the largest increment du_max = 1, 0.5 (default), 0.25 mm at h = 0.25 cm;
* **law tolerance**: the relative tolerance of the point integrator 1e-3, 1e-4 (default),
  1e-5 at h = 0.25 cm.

**References, independent of every compared point.** Frictionless: a run at h = 0.125 cm
(P2/P1, 1 rank, ``reference_frictionless``; 58,940 cells), finer than every compared
mesh; its own error is estimated from the Richardson extrapolation of h = 0.5, 0.25,
0.125 cm (observed order, or order 2 where the differences are not monotone).
Interlocked (no 0.125 cm run: it costs 2.5 times the frictionless one and did not fit the
machine time of the study): the Richardson extrapolation, order 2 assumed, of the P2/P1
runs at h = 0.5 and 0.25 cm, which are then not compared (so only 2 and 1 cm and the
P1/P1 runs are); its own error is known only as the size of its correction. Both
go to ``reference.csv``.

Quantities (from each run's history.csv and key_results.json):

* p_v and F_v at u2 = 0.5, 1, 1.5, 2 cm (linear between increments, at most 0.5 mm
  apart); their errors are the maximum over these u2 (interlocked: 0.5 and 1 cm, as the
  runs on meshes of 0.5 cm and finer stop soon after the first yield of the bag);
* u2 at sigma_limit (`soilbag_report.limit_u2`) and dV/V0 there;
* the shear-band inclination and thickness at sigma_limit (`soilbag_fenicsx.shear_bands`),
  or why they are not resolved.

The design error of a run is the largest of its p_v, F_v and u2-at-sigma_limit errors.
For target errors of 5, 2, 1 and 0.5 % the table names the cheapest run that meets it,
with its CPU and wall time on 1 rank and, where measured, its wall time on 2 ranks (the
P2/P1 frictionless runs at h = 0.5, 0.25 and 0.2 cm repeated on 2 ranks). Times are those
of the whole command (mesh, JIT cache load, run and report): the CPU time of all its
processes (from `resource.getrusage` of the children; the cost measure, robust to other
jobs on a shared machine) and the wall time, with the machine's load average at its start
and end.

A finished run (its summary.txt exists) is not run again, so the study can be stopped
and resumed; ``--only NAME ...`` runs a subset.

    NUMBA_NUM_THREADS=1 python benchmarks/accuracy/thesis_resolution.py [--quick] [--out DIR]
        [--only NAME ...] [--report-only]
"""

from __future__ import annotations

import csv
import json
import math
import os
import resource
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from soilbag_cases import relerr, richardson, run_info, start_study, study_parser, write_csv  # noqa: E402

from soilbag_fenicsx.scene_file import dumps_scene, resolve_scene  # noqa: E402
from soilbag_fenicsx.soilbag_report import limit_u2  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SOILBAG = Path(sys.executable).with_name("soilbag")
ELEMENTS = {"P2/P1": {}, "P1/P1": {"u_degree": 1, "quadrature_degree": 1}}
TARGETS = (0.05, 0.02, 0.01, 0.005)
FULL = dict(
    interfaces=("frictionless", "interlocked"),
    sizes={"frictionless": {"P2/P1": (0.02, 0.01, 0.005, 0.0025, 0.002),
                            "P1/P1": (0.01, 0.005, 0.0025, 0.002)},
           # the interlocked run costs 2.5 times the frictionless one: 0.2 cm did not fit
           "interlocked": {"P2/P1": (0.02, 0.01, 0.005, 0.0025),
                           "P1/P1": (0.01, 0.005, 0.0025)}},
    reference_runs=("frictionless",), reference_h=0.00125, reference_ranks=1,
    extrapolated={"interlocked": (0.005, 0.0025)}, knob_h=0.0025,
    du_max=(1e-3, 2.5e-4), law_tolerance=(1e-3, 1e-5), two_ranks=(0.005, 0.0025, 0.002),
    u2_end=0.02,
    # the interlocked runs on meshes of 0.5 cm and finer stop soon after the first yield
    # of the bag (u2 = 1.33 cm), so they are compared up to 1 cm
    compare={"frictionless": (0.005, 0.01, 0.015, 0.02), "interlocked": (0.005, 0.01)})
QUICK = dict(
    interfaces=("frictionless",),
    sizes={"frictionless": {"P2/P1": (0.08, 0.04), "P1/P1": (0.04,)}},
    reference_runs=("frictionless",), reference_h=0.02, reference_ranks=1, extrapolated={},
    knob_h=0.04, du_max=(1e-3,), law_tolerance=(1e-3,),
    two_ranks=(), u2_end=0.002, compare={"frictionless": (0.001, 0.002)})
STUDY_OUTPUT = {"fields_every": 0, "checkpoint_every": 0}


@dataclass
class Run:
    """One command of the study: ``name`` (its folder), the scene keys it sets beyond the
    defaults, its rank count, and its place (``knob``: "reference", "element",
    "load step", "law tolerance"; ``setting``: the value of that knob)."""

    name: str
    interface: str
    knob: str
    setting: str
    h: float
    scene: dict = field(default_factory=dict)
    ranks: int = 1


def _scene(plan, interface, h, discretization=None, loading=None, output=STUDY_OUTPUT):
    return {"geometry": {"h": h}, "bag": {"interface": interface},
            "discretization": dict(discretization or {}),
            "loading": {"u2_end": plan["u2_end"], **(loading or {})}, "output": dict(output)}


def all_compared(plan) -> tuple:
    """Every u2 (m) compared for some interface, in order."""
    return tuple(sorted({u for us in plan["compare"].values() for u in us}))


def plan_runs(plan) -> list[Run]:
    """The runs of the study, references first."""
    runs = []
    for itf in plan["interfaces"]:
        h_ref = plan["reference_h"]
        if itf in plan["reference_runs"]:
            # the reference keeps the default checkpoints: it is the one long run
            runs.append(Run(f"reference_{itf}", itf, "reference", "P2/P1", h_ref,
                            _scene(plan, itf, h_ref, output={"fields_every": 0}),
                            plan["reference_ranks"]))
        for element, sizes in plan["sizes"][itf].items():
            for h in sizes:
                runs.append(Run(f"{itf}_{element.replace('/', '')}_h{h * 1e3:g}mm", itf,
                                "element", element, h,
                                _scene(plan, itf, h, ELEMENTS[element])))
        if itf != plan["interfaces"][0]:
            continue
        h = plan["knob_h"]
        for du in plan["du_max"]:
            runs.append(Run(f"{itf}_du{du * 1e3:g}mm", itf, "load step", f"{du * 1e3:g} mm",
                            h, _scene(plan, itf, h, loading={"du_max": du})))
        for tol in plan["law_tolerance"]:
            runs.append(Run(f"{itf}_tol{tol:g}", itf, "law tolerance", f"{tol:g}", h,
                            _scene(plan, itf, h, {"law_tolerance": tol})))
        for h2 in plan["two_ranks"]:
            runs.append(Run(f"{itf}_P2P1_h{h2 * 1e3:g}mm_np2", itf, "element", "P2/P1", h2,
                            _scene(plan, itf, h2), ranks=2))
    return runs


def finished(folder: Path) -> bool:
    return (folder / "summary.txt").is_file()


def execute(run: Run, out: Path) -> None:
    """Run ``run`` with `soilbag run` into ``out/run.name`` (replacing an unfinished
    earlier attempt) and write its wall time, the CPU time of the command and all its
    processes (all ranks) and the load averages to timing.json there."""
    folder = out / run.name
    scene_file = out / f"{run.name}.toml"
    scene_file.write_text(dumps_scene(resolve_scene(run.scene),
                                      header=f"{run.name}: {run.knob} {run.setting}"))
    cmd = [str(SOILBAG), "run", str(scene_file), "--out", str(folder), "--replace"]
    if run.ranks > 1:
        cmd += ["--np", str(run.ranks)]
    load0 = os.getloadavg()[0]
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    print(f"{run.name}: exit {proc.returncode}, {wall:.0f} s", flush=True)
    if not folder.is_dir():
        raise RuntimeError(f"{run.name} wrote no results: {proc.stderr.strip()[-500:]}")
    (folder / "timing.json").write_text(json.dumps(
        {"command": " ".join(cmd), "exit": proc.returncode, "wall_s": wall, "cpu_s": cpu,
         "load_start": load0, "load_end": os.getloadavg()[0]}, indent=1))


def read_history(folder: Path) -> dict:
    with open(folder / "history.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0]} if rows else {}


def _interp(x, xs, ys):
    if not xs or x > xs[-1] * (1 + 1e-9) or not math.isfinite(x):
        return math.nan
    import numpy as np

    return float(np.interp(x, xs, ys))


def quantities(folder: Path, compare, sigma_limit) -> dict:
    """The compared quantities of one finished run folder (SI units; nan where the run
    did not get there) with its band at sigma_limit, wall time and outcome."""
    hist = read_history(folder)
    u2 = hist.get("u2", [])
    q = {}
    for u in compare:
        q[f"p_v@{u * 100:g}cm"] = _interp(u, u2, hist.get("p_v", []))
        q[f"F_v@{u * 100:g}cm"] = _interp(u, u2, hist.get("F_v", []))
    lim = limit_u2(u2, hist.get("sigma_bag_max", []), sigma_limit) if u2 else None
    q["u2_limit"] = math.nan if lim is None else lim
    q["dV_limit"] = _interp(q["u2_limit"], u2, hist.get("dV_over_V0", []))
    band = {}
    key = folder / "key_results.json"
    if key.is_file():
        states = [b for b in json.loads(key.read_text())["bands"] if b["label"] == "sigma_limit"]
        band = states[0] if states else {}
    q["band_inclination_deg"] = band.get("inclination_deg") or math.nan
    q["band_thickness_mm"] = (band.get("thickness") or math.nan) * 1e3
    q["band"] = ("resolved" if band.get("resolved") else band.get("reason", "not measured"))
    timing = folder / "timing.json"
    t = json.loads(timing.read_text()) if timing.is_file() else {}
    q["wall_s"] = t.get("wall_s", math.nan)
    q["cpu_s"] = t.get("cpu_s", math.nan)
    q["load"] = max(t.get("load_start", math.nan), t.get("load_end", math.nan))
    q["run_s"] = sum(hist.get("seconds", []))
    summary = (folder / "summary.txt").read_text().splitlines()
    q["outcome"] = summary[0].removeprefix("run: ") if summary else "no summary"
    q["u2_reached"] = u2[-1] if u2 else 0.0
    return q


def errors(q, ref, compare) -> dict:
    """Relative errors of ``q`` against ``ref``: p_v and F_v as the maximum over the
    compared u2, u2 and dV/V0 at sigma_limit, and the design error (the largest of the
    p_v, F_v and u2 errors)."""
    out = {}
    for key in ("p_v", "F_v"):
        errs = [relerr(q[f"{key}@{u * 100:g}cm"], ref[f"{key}@{u * 100:g}cm"])
                for u in compare]
        out[f"err_{key}"] = max(errs) if all(map(math.isfinite, errs)) else math.nan
    out["err_u2_limit"] = relerr(q["u2_limit"], ref["u2_limit"])
    out["err_dV_limit"] = relerr(q["dV_limit"], ref["dV_limit"])
    design = [out["err_p_v"], out["err_F_v"]]
    if math.isfinite(ref["u2_limit"]):
        design.append(out["err_u2_limit"])
    out["err_design"] = max(design) if all(map(math.isfinite, design)) else math.nan
    return out


def _mm(h):
    return round(h * 1e5)      # an exact key for a mesh size (units of 0.01 mm)


def extrapolated_reference(rows, interface, sizes, compare) -> dict:
    """The reference of ``interface`` without a reference run: the Richardson
    extrapolation (order 2 assumed, the rate of P2/P1) of the 1-rank P2/P1 runs at the two
    ``sizes`` (m, coarse and fine), which are then marked ``in_reference`` and left out of
    the comparison; the compared runs are coarser than both or of another element."""
    by_h = {_mm(r["h"]): r for r in rows if r["interface"] == interface
            and r["knob"] == "element" and r["setting"] == "P2/P1" and r["ranks"] == 1}
    coarse, fine = by_h.get(_mm(sizes[0])), by_h.get(_mm(sizes[1]))
    ratio = sizes[0] / sizes[1]
    keys = [f"{k}@{u * 100:g}cm" for u in compare for k in ("p_v", "F_v")]
    ref = {"name": f"extrapolated_{interface}", "interface": interface, "knob": "reference",
           "setting": f"Richardson of P2/P1 h = {sizes[0] * 100:g}, {sizes[1] * 100:g} cm",
           "h": 0.0, "ranks": 1, "band": "not measured", "outcome": "reached (extrapolated)",
           "band_inclination_deg": math.nan, "band_thickness_mm": math.nan,
           "wall_s": math.nan, "cpu_s": math.nan, "load": math.nan, "run_s": math.nan,
           "u2_reached": math.nan}
    for key in keys + ["u2_limit", "dV_limit"]:
        ref[key] = (math.nan if coarse is None or fine is None else
                    fine[key] + (fine[key] - coarse[key]) / (ratio ** 2 - 1))
    for r in (coarse, fine):
        if r is not None:
            r["in_reference"] = True
    return ref


def reference_error(rows, interface, compare) -> list[dict]:
    """The estimated error of the reference of ``interface``: Richardson extrapolation of
    the 1-rank P2/P1 runs at 4 and 2 times the reference size and the reference."""
    ref = next(r for r in rows if r["interface"] == interface and r["knob"] == "reference")
    if ref["h"] == 0.0:       # an extrapolation: its correction is all that is known
        used = [r for r in rows if r["interface"] == interface and r.get("in_reference")]
        fine = min(used, key=lambda r: r["h"]) if used else None
        return [{"interface": interface, "quantity": key, "reference": ref[key],
                 "extrapolated": ref[key], "order": 2.0,
                 "own_error": math.nan if fine is None else relerr(fine[key], ref[key])}
                for key in [k for k in ref if "@" in k] + ["u2_limit", "dV_limit"]]
    by_h = {_mm(r["h"]): r for r in rows if r["interface"] == interface
            and r["knob"] == "element" and r["setting"] == "P2/P1" and r["ranks"] == 1}
    coarse, mid = by_h.get(_mm(4 * ref["h"])), by_h.get(_mm(2 * ref["h"]))
    out = []
    keys = [f"{k}@{u * 100:g}cm" for u in compare for k in ("p_v", "F_v")]
    for key in keys + ["u2_limit", "dV_limit"]:
        ext, order = (math.nan, math.nan) if coarse is None or mid is None else \
            richardson(coarse[key], mid[key], ref[key])
        out.append({"interface": interface, "quantity": key, "reference": ref[key],
                    "extrapolated": ext, "order": order, "own_error": relerr(ref[key], ext)})
    return out


def cheapest(rows, interface, target) -> tuple[dict | None, dict | None]:
    """The 1-rank run of ``interface`` with the smallest CPU time whose design error is
    at most ``target``, and its 2-rank repeat (if measured)."""
    ok = [r for r in rows if r["interface"] == interface and r["ranks"] == 1
          and r["knob"] != "reference" and not r.get("in_reference")
          and r["err_design"] <= target]
    if not ok:
        return None, None
    best = min(ok, key=lambda r: r["cpu_s"])
    twin = [r for r in rows if r["ranks"] == 2 and r["knob"] == best["knob"]
            and r["setting"] == best["setting"] and _mm(r["h"]) == _mm(best["h"])
            and r["interface"] == interface]
    return best, (twin[0] if twin else None)


def pareto_plot(file: Path, rows, interfaces) -> None:
    """Design error against CPU time, one panel per interface, one curve per element
    and knob (the 2-rank repeats as open markers), the targets as dotted lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(interfaces), figsize=(5.4 * len(interfaces), 4.4),
                             squeeze=False)
    for ax, itf in zip(axes[0], interfaces):
        rows_itf = [r for r in rows if r["interface"] == itf and r["knob"] != "reference"
                    and not r.get("in_reference")]
        groups = dict.fromkeys((r["knob"], r["setting"] if r["knob"] == "element" else "",
                                r["ranks"]) for r in rows_itf)
        for i, (knob, setting, ranks) in enumerate(groups):
            pts = sorted((r["cpu_s"], r["err_design"], r) for r in rows_itf
                         if r["knob"] == knob and r["ranks"] == ranks
                         and (knob != "element" or r["setting"] == setting)
                         and math.isfinite(r["err_design"]) and r["err_design"] > 0)
            if not pts:
                continue
            label = (f"{setting} (h)" if knob == "element" else f"{knob} (h = "
                     f"{pts[0][2]['h'] * 100:g} cm)") + (f", {ranks} ranks" if ranks > 1 else "")
            ax.loglog([p[0] for p in pts], [p[1] for p in pts],
                      "o-" if knob == "element" else "s--", color=f"C{i}", ms=5,
                      mfc="none" if ranks > 1 else f"C{i}", label=label)
            for wall, err, r in pts:
                tag = (f"{r['h'] * 100:g}" if knob == "element" else r["setting"])
                ax.annotate(tag, (wall, err), fontsize=6, xytext=(3, 3),
                            textcoords="offset points")
        for t in TARGETS:
            ax.axhline(t, color="0.6", lw=0.7, ls=":")
        ax.set_xlabel("CPU time of the command, all ranks (s)")
        ax.set_ylabel("design error: max of p_v, F_v, u2 at σ_limit")
        ax.set_title(f"{itf} soilbag", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(file, dpi=120)
    plt.close(fig)


def _pct(x):
    return "n/a" if not math.isfinite(x) else f"{100 * x:.2g} %"


def report(rows, ref_rows, interfaces) -> str:
    """The markdown tables of the study."""
    lines = ["| interface | knob | setting | h (cm) | ranks | CPU (s) | wall (s) | load | "
             "err p_v | err F_v | err u2(σ_limit) | err ΔV/V0 | u2(σ_limit) (cm) | "
             "band at σ_limit |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        band = (f"{r['band_inclination_deg']:.0f}°, {r['band_thickness_mm']:.1f} mm"
                if r["band"] == "resolved" else f"not resolved: {r['band']}")
        if not r["outcome"].startswith(("reached", "completed")):
            band += f"; {r['outcome'][:100]}"
        if r.get("in_reference"):
            band += "; part of the extrapolated reference, not compared"
        lines.append(
            f"| {r['interface']} | {r['knob']} | {r['setting']} | {r['h'] * 100:g} | "
            f"{r['ranks']} | {r['cpu_s']:.0f} | {r['wall_s']:.0f} | {r['load']:.1f} | "
            f"{_pct(r['err_p_v'])} | "
            f"{_pct(r['err_F_v'])} | {_pct(r['err_u2_limit'])} | {_pct(r['err_dV_limit'])} | "
            f"{r['u2_limit'] * 100:.3f} | {band} |")
    lines += ["", "| interface | quantity | reference | extrapolated | order | own error |",
              "|---|---|---:|---:|---:|---:|"]
    for r in ref_rows:
        lines.append(f"| {r['interface']} | {r['quantity']} | {r['reference']:.6g} | "
                     f"{r['extrapolated']:.6g} | {r['order']:.2f} | {_pct(r['own_error'])} |")
    lines += ["", "| interface | target | cheapest run | design error | CPU 1 rank (s) | "
              "wall 1 rank (s) | wall 2 ranks (s) |", "|---|---:|---|---:|---:|---:|---:|"]
    for itf in interfaces:
        for t in TARGETS:
            best, twin = cheapest(rows, itf, t)
            if best is None:
                lines.append(f"| {itf} | {_pct(t)} | none of the runs | | | | |")
                continue
            lines.append(f"| {itf} | {_pct(t)} | {best['name']} | {_pct(best['err_design'])} | "
                         f"{best['cpu_s']:.0f} | {best['wall_s']:.0f} | "
                         f"{'not run' if twin is None else format(twin['wall_s'], '.0f')} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = study_parser(__doc__, "thesis_resolution")
    parser.add_argument("--only", nargs="+", default=None, help="run only these names")
    parser.add_argument("--report-only", action="store_true",
                        help="run nothing; tabulate the finished runs")
    args, argv, t_start, load_start = start_study(parser, argv)
    plan = QUICK if args.quick else FULL
    runs = plan_runs(plan)
    if not args.report_only:
        for run in runs:
            if (args.only is None or run.name in args.only) and not finished(args.out / run.name):
                execute(run, args.out)
    sigma_limit = resolve_scene({})["bag"]["sigma_limit"]
    rows = []
    for run in runs:
        folder = args.out / run.name
        if finished(folder):
            rows.append({"name": run.name, "interface": run.interface, "knob": run.knob,
                         "setting": run.setting, "h": run.h, "ranks": run.ranks,
                         **quantities(folder, all_compared(plan), sigma_limit)})
    for itf, sizes in plan["extrapolated"].items():
        rows.append(extrapolated_reference(rows, itf, sizes, all_compared(plan)))
    refs = {r["interface"]: r for r in rows if r["knob"] == "reference"}
    rows = [r for r in rows if r["interface"] in refs]
    for r in rows:
        r.update(errors(r, refs[r["interface"]], plan["compare"][r["interface"]]))
    interfaces = [i for i in plan["interfaces"] if i in refs]
    ref_rows = [row for itf in interfaces
                for row in reference_error(rows, itf, plan["compare"][itf])]
    write_csv(args.out / "runs.csv", rows)
    write_csv(args.out / "reference.csv", ref_rows)
    tables = report(rows, ref_rows, interfaces)
    (args.out / "tables.md").write_text(tables)
    if rows:
        pareto_plot(args.out / "error_vs_cpu_time.png", rows, interfaces)
    (args.out / "run_info.txt").write_text(run_info(__file__, argv, t_start, load_start))
    print(tables)
    missing = [r.name for r in runs if not finished(args.out / r.name)]
    if missing:
        print(f"not finished: {', '.join(missing)}", file=sys.stderr)
    return 0 if not missing else 1


if __name__ == "__main__":
    sys.exit(main())
