"""Newton with the kernel's sub-step schedule kept within an increment, against without.

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/schedule_reuse.py \
        --h 0.01 0.005 --tol 1e-3 1e-4 --u2 0.02

For each element size h (m) and law tolerance: the default frictionless soilbag (scene
defaults, `soilbag_cases.run_scene`) compressed to --u2 (m), once with every Newton
iterate adapting its rk23 sub-steps afresh (`MaterialPoints.reuse_schedule` False, the
behaviour before the schedule was kept) and once with the schedule of the increment's
first iterate kept while it meets the tolerance (the default), one after the other in
this process, after a warm-up run that compiles. Prints one JSON line per run: Newton
iterations, converged increments, cut-backs, wall time (s), u2 reached, F_v at 0.5, 1
and 2 cm (N/m, nan beyond the run), u2 at sigma_limit (m); then per case the ratios
adaptive/kept of wall time and iterations and the relative differences of the results.
"""

from __future__ import annotations

import argparse
import json
import math

from soilbag_cases import run_scene, scene_at, warm_up

from soilbag_fenicsx.scenes.soilbag import Soilbag


def adaptive_every_iterate(fe: Soilbag) -> None:
    fe.problem.material_points.reuse_schedule = False


def summary(res, kept: bool, h: float, tol: float) -> dict:
    return {"h": h, "tol": tol, "schedule_kept": kept, "outcome": res.outcome,
            "iterations": res.newton_iterations, "increments": res.increments,
            "cutbacks": res.cutbacks, "wall": round(res.wall, 2),
            "u2_reached": res.u2_reached,
            **{f"F_v_{cm}cm": res.value_at(cm / 100, "F_v") for cm in (0.5, 1, 2)},
            "u2_sigma_limit": res.u2_at_sigma_limit()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, nargs="+", default=[0.01], help="element sizes (m)")
    ap.add_argument("--tol", type=float, nargs="+", default=[1e-4],
                    help="law tolerances (discretization.law_tolerance)")
    ap.add_argument("--u2", type=float, default=0.02, help="final platen displacement (m)")
    args = ap.parse_args(argv)
    warm_up()
    for h in args.h:
        for tol in args.tol:
            data = scene_at(h, args.u2)
            data["discretization"] = {"law_tolerance": tol}
            off = summary(run_scene(data, configure=adaptive_every_iterate), False, h, tol)
            print(json.dumps(off), flush=True)
            on = summary(run_scene(data), True, h, tol)
            print(json.dumps(on), flush=True)
            diffs = {k: abs(on[k] / off[k] - 1) for k in on
                     if k.startswith(("F_v", "u2_sigma")) and not math.isnan(on[k] + off[k])}
            print(json.dumps({"h": h, "tol": tol,
                              "wall_ratio": round(off["wall"] / on["wall"], 2),
                              "iteration_ratio": round(off["iterations"] / on["iterations"], 2),
                              "relative_differences": diffs}), flush=True)


if __name__ == "__main__":
    main()
