"""FE error of the fluid-filled stadium against the exact semicircle model.

The stadium bag (B0* = 30 cm, H0 = 10 cm) filled with the incompressible, inviscid fill
of `soilbag_fenicsx.fem.fluid` (regularizing shear modulus G = 10 kPa), bag without
cross-section update and pretensioned at p_init = 100 Pa, as in
`tests/test_fluid_stadium.py`, compressed to u2 = 3 mm (the fill gets fragile beyond
3-5 mm, see `docs/soilbag.md`; at h = 2 cm Newton fails at 3.2 mm). A run that fails is
compared at its last converged state, and the row says so. Reference: the exact
semicircle model with K = 1 (`soilbag_fenicsx.analytical.semicircle`, Eq. 4.33-4.39). Errors at the end, relative:
bag tension T, perimeter change dL/L0, fill pressure, platen pressure p_v; and the volume
change dV/V0 itself (the exact value is 0). Cost: CPU seconds (plotted) and wall seconds.

Unlike the other soilbag studies this one builds `Soilbag` directly, not through a scene
(`scenes.soilbag_build.build_soilbag`): a scene file has the hypoplastic material card
only, so neither the fill (a linear elastic law with `fem.fluid.IncompressibleFill`) nor
the pretensioned start (``initial="pretensioned"``) can be written in one. Its own
settings are therefore not the scene defaults: straight cells (`build_mesh` with
geometry_degree 1; a scene has curved cells), steps of 0.1 mm first and at most 2 mm
(cut-backs down to 1 um, grow 1.5; a scene: 0.5 mm), P2/P1 with 3-point quadrature.

    NUMBA_NUM_THREADS=1 python benchmarks/accuracy/fluid_stadium.py [--quick] [--out DIR]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from soilbag_cases import loglog_plot, run_info, start_study, study_parser, write_csv  # noqa: E402

from soilbag_fenicsx import analytical  # noqa: E402
from soilbag_fenicsx.fem.fluid import IncompressibleFill  # noqa: E402
from soilbag_fenicsx.fem.stepping import StepControl, StepSizeError  # noqa: E402
from soilbag_fenicsx.material import LinearCosseratElastic  # noqa: E402
from soilbag_fenicsx.material.truss import BagParameters  # noqa: E402
from soilbag_fenicsx.mesh_soilbag import build_mesh  # noqa: E402
from soilbag_fenicsx.scenes.soilbag import Soilbag  # noqa: E402

B0_STAR, H0, G = 0.30, 0.10, 1.0e4
FULL = dict(sizes=(0.02, 0.01, 0.005), u2_end=0.003)
QUICK = dict(sizes=(0.02,), u2_end=0.003)
ERRORS = ("err_T", "err_dL", "err_p_fill", "err_p_v", "dV_over_V0")


def run(h, u2_end) -> dict:
    """One stadium run at element size h (m) to u2_end (m): errors and cost."""
    sm = build_mesh("stadium", B0_star=B0_STAR, H0=H0, h=h)
    law = LinearCosseratElastic(lam=0.0, G=G, Gc=G, B=G * 1e-6, micropolar=False)
    scene = Soilbag(sm, law, p_init=100.0, initial="pretensioned",
                    bag=BagParameters(update_section=False))
    fill = IncompressibleFill(scene.problem)
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        _, log = scene.run(u2_end, StepControl(1e-4, 1e-6, 2e-3))
        rows, message = log.rows, ""
    except StepSizeError as err:        # errors at the last converged state, and said so
        rows, message = err.history.rows, str(err)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    s = scene.history[-1]
    ref = analytical.semicircle(s.u2, B0_STAR, H0, K=1.0)
    return {"h_cm": h * 100, "cells": sm.mesh.topology.index_map(2).size_global,
            "u2_mm": s.u2 * 1e3, "increments": len(scene.history) - 1,
            "newton_iterations": sum(r["iterations"] for r in rows), "cpu_s": cpu,
            "wall_s": wall, "failed": message, "model": "P2 fill, exact semicircle K = 1",
            "T": s.T, "T_ref": ref.T, "err_T": abs(s.T / ref.T - 1),
            "err_dL": abs(s.dL_over_L0 / ref.dL_over_L0 - 1),
            "err_p_fill": abs(fill.p_n / ref.p_v - 1), "err_p_v": abs(s.p_v / ref.p_v - 1),
            "dV_over_V0": abs(s.dV_over_V0)}


def main(argv=None) -> int:
    parser = study_parser(__doc__, "fluid_stadium")
    args, argv, t_start, load_start = start_study(parser, argv)
    plan = QUICK if args.quick else FULL
    run(plan["sizes"][0], 2e-4)                 # warm-up: forms and kernels compiled once
    rows = []
    for h in plan["sizes"]:
        rows.append(run(h, plan["u2_end"]))
        r = rows[-1]
        print(f"h = {h * 100:g} cm, u2 = {r['u2_mm']:.3f} mm: " + ", ".join(
            f"{k} {r[k]:.2e}" for k in ERRORS) + f", {r['cpu_s']:.1f} s CPU, "
            f"{r['wall_s']:.1f} s wall {r['failed']}", flush=True)
    write_csv(args.out / "fluid_stadium.csv", rows)
    loglog_plot(args.out / "error_vs_time.png", rows, "model", "cpu_s", list(ERRORS),
                f"Fluid-filled stadium at u2 = {plan['u2_end'] * 1e3:g} mm, FE error vs CPU "
                f"time (one point per h); reference: exact semicircle model, K = 1",
                labels={"dV_over_V0": "|dV/V0| (exact 0)"})
    (args.out / "run_info.txt").write_text(
        run_info("benchmarks/accuracy/fluid_stadium.py", argv, t_start, load_start))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
