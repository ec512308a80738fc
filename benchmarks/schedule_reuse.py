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

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/schedule_reuse.py --layer-tol 1e-7 1e-5

instead runs the chapter-3 shear layer (1D column, e0 = 0.6, d50 = 1 mm, 100 kPa, steps
h0/1000 to u1B/h0 = 1.4) with `thesis_law` at each tolerance, adaptive and kept: Newton
iterations, wall time, phi_m and the band thickness at the end.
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


def shear_layer(tol: float, kept: bool) -> dict:
    """The chapter-3 base case of the layer at law tolerance ``tol``."""
    import time

    from soilbag_fenicsx.fem.stepping import StepControl
    from soilbag_fenicsx.scenes.shear_layer import ShearColumn, thesis_law

    column = ShearColumn(thesis_law(1e-3, tol=tol), 0.6, 1e5, h0=0.04, element_size=1.25e-3)
    column.problem.material_points.reuse_schedule = kept
    t0 = time.perf_counter()
    column.run(0.056, StepControl(4e-5, 0.04e-7, 4e-5))
    h = column.history.arrays()
    return {"layer_tol": tol, "schedule_kept": kept, "iterations": int(h["iterations"].sum()),
            "increments": len(h["u1B"]) - 1, "wall": round(time.perf_counter() - t0, 2),
            "phi_m_end": float(h["phi_m"][-1]), "band_thickness": float(h["band_thickness"][-1])}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, nargs="+", default=[0.01], help="element sizes (m)")
    ap.add_argument("--tol", type=float, nargs="+", default=[1e-4],
                    help="law tolerances (discretization.law_tolerance)")
    ap.add_argument("--u2", type=float, default=0.02, help="final platen displacement (m)")
    ap.add_argument("--layer-tol", type=float, nargs="+", default=None,
                    help="run the shear layer at these law tolerances instead")
    args = ap.parse_args(argv)
    if args.layer_tol:
        for tol in args.layer_tol:
            for kept in (False, True):
                print(json.dumps(shear_layer(tol, kept)), flush=True)
        return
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
