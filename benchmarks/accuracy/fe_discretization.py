"""FE discretization error of the frictionless soilbag against cost.

Element size h and element type (P2/P1 with 3-point quadrature, the default; P1/P1 with
1-point quadrature; P2/P1 with 6-point quadrature) for the thesis soilbag (40 x 10 cm,
r = 2 cm, polar quartz sand e0 = 0.60, p_init = 10 kPa, p_cut = 100 Pa), compressed to
u2 = 2 cm in steps of at most 0.5 mm (first step 0.5 mm, grow 1.5 after a cut-back;
values at the compared u2 are interpolated linearly between increments, an error of order
1e-3 on p_v at these spacings). With grow = 1 (truly fixed steps) a cut-back is never
undone and the runs at h = 4 and 2 cm failed (`docs/stability.md`). Errors, relative:

* p_v and sigma_bag: maximum over u2 = 0.5, 1.0, 1.5, 2.0 cm (sigma_bag only before
  yield, where it is not clipped at sigma_limit);
* u2 at sigma_limit: the displacement where the perimeter reaches the yield length.

References: the finest P2/P1 run, and the Richardson extrapolation of the three finest
P2/P1 runs (observed order, or order 2 when the differences are not monotone). The thesis
used h = 0.2 cm. The finest P2/P1 mesh affordable here is 1 cm: on the shared machine a
0.5 cm P2/P1 run had not finished after 5 min of CPU (15 min wall) and was stopped; the
cheaper P1/P1 element is also run at 0.5 cm.

Cost: CPU seconds of the run (the process, single-threaded Numba) and wall seconds. The
machine is shared (its load average is in run_info.txt), so wall time is inflated by
other jobs; the CPU time is the robust cost measure and is the one plotted.

    NUMBA_NUM_THREADS=1 python benchmarks/accuracy/fe_discretization.py [--quick] [--out DIR]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from soilbag_cases import (  # noqa: E402
    Case, StepControl, loglog_plot, relerr, richardson, run_case, run_info, start_study,
    study_parser, warm_up, write_csv)

ELEMENTS = {"P2/P1 q2": dict(u_degree=2, w_degree=1, quad_degree=2),
            "P1/P1 q1": dict(u_degree=1, w_degree=1, quad_degree=1),
            "P2/P1 q4": dict(u_degree=2, w_degree=1, quad_degree=4)}
REFERENCE_ELEMENT = "P2/P1 q2"
FULL = dict(sizes={"P2/P1 q2": (0.04, 0.02, 0.01), "P1/P1 q1": (0.04, 0.02, 0.01, 0.005),
                   "P2/P1 q4": (0.04, 0.02, 0.01)},
            u2_end=0.02, compare=(0.005, 0.01, 0.015, 0.02), step=5e-4)
QUICK = dict(sizes={"P2/P1 q2": (0.08, 0.04), "P1/P1 q1": (0.08,)},
             u2_end=0.002, compare=(0.001, 0.002), step=5e-4)
QUANTITIES = ("p_v", "sigma_bag", "u2_limit")


def quantities(res, compare):
    """p_v and sigma_bag (Pa) at the compared u2 (m), and u2 at sigma_limit (m)."""
    q = {f"{key}@{u2 * 100:g}cm": res.value_at(u2, key) for u2 in compare
         for key in ("p_v", "sigma_bag")}
    q["u2_limit"] = res.u2_at_sigma_limit()
    return q


def errors(q, ref, limit):
    """Relative errors of the quantities ``q`` against ``ref``: max over the compared u2
    for p_v and for sigma_bag below ``limit`` (Pa, the clipped yield stress)."""
    out = {}
    for key in ("p_v", "sigma_bag"):
        errs = [relerr(v, ref[k]) for k, v in q.items() if k.startswith(key + "@")
                and not (key == "sigma_bag" and ref[k] >= limit * (1 - 1e-9))]
        out[key] = max(errs) if errs and all(map(math.isfinite, errs)) else math.nan
    out["u2_limit"] = relerr(q["u2_limit"], ref["u2_limit"])
    return out


def main(argv=None) -> int:
    parser = study_parser(__doc__, "fe_discretization")
    args, argv, t_start, load_start = start_study(parser, argv)
    plan = QUICK if args.quick else FULL
    warm_up()
    control = StepControl(plan["step"], 1e-6, plan["step"])
    runs = []
    for element, sizes in plan["sizes"].items():
        for h in sizes:
            res = run_case(Case(f"{element} h={h}", h=h, u2_end=plan["u2_end"],
                                control=control, **ELEMENTS[element]))
            print(f"{element} h = {h * 100:g} cm: {res.cells} cells, {res.outcome} "
                  f"{res.message}, {res.increments} increments, {res.newton_iterations} it, "
                  f"{res.cpu:.1f} s CPU, {res.wall:.1f} s wall", flush=True)
            runs.append((element, h, res, quantities(res, plan["compare"])))

    limit = runs[0][2].case.bag.sigma_limit
    ref_runs = sorted((h, q) for e, h, _, q in runs if e == REFERENCE_ELEMENT)
    finest_h, finest = ref_runs[0]
    extrapolated, order = dict(finest), {}
    if len(ref_runs) >= 3:
        for key in finest:
            (_, fine), (_, mid), (_, coarse) = ref_runs[:3]
            extrapolated[key], order[key] = richardson(coarse[key], mid[key], fine[key])
    rows = []
    for element, h, res, q in runs:
        row = {"element": element, "h_cm": h * 100, "cells": res.cells, "outcome": res.outcome,
               "increments": res.increments, "newton_iterations": res.newton_iterations,
               "cpu_s": res.cpu, "wall_s": res.wall, **q}
        for name, ref in (("finest", finest), ("richardson", extrapolated)):
            for key, err in errors(q, ref, limit).items():
                row[f"err_{key}_vs_{name}"] = err
        rows.append(row)
    write_csv(args.out / "fe_discretization.csv", rows)
    write_csv(args.out / "references.csv",
              [{"reference": f"finest {REFERENCE_ELEMENT} h = {finest_h * 100:g} cm", **finest},
               {"reference": "richardson (3 finest P2/P1 q2)", **extrapolated},
               {"reference": "observed order", **order}])
    ref_name = ("Richardson extrapolation of the 3 finest P2/P1 q2 runs" if order
                else f"finest P2/P1 q2 run (h = {finest_h * 100:g} cm)")
    key_ref = "richardson" if order else "finest"
    loglog_plot(args.out / "error_vs_time.png", [r for r in rows if r["cpu_s"] > 0], "element",
                "cpu_s", [f"err_{k}_vs_{key_ref}" for k in QUANTITIES],
                f"Frictionless soilbag, FE discretization error vs CPU time (one point per h); "
                f"reference: {ref_name}; steps <= 0.5 mm",
                labels={f"err_{k}_vs_{key_ref}": f"relative error of {k}" for k in QUANTITIES})

    print(f"\nreference: {ref_name}")
    for r in rows:
        print(f"  {r['element']:9s} h = {r['h_cm']:4g} cm  CPU {r['cpu_s']:7.1f} s  " + "  ".join(
            f"{k} {r[f'err_{k}_vs_{key_ref}']:.2e}" for k in QUANTITIES))
    (args.out / "run_info.txt").write_text(
        run_info("benchmarks/accuracy/fe_discretization.py", argv, t_start, load_start))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
