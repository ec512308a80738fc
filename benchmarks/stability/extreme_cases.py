"""Stability of the frictionless soilbag on stiff and extreme cases.

Each case changes one thing of the thesis soilbag on a coarse mesh (h = 2 cm, P2/P1,
polar quartz sand e0 = 0.60, p_init = 10 kPa, p_cut = 100 Pa, step control of the demos:
first 0.5 mm, min 1 um, max 2 mm) and is compressed to u2 = 2.2 cm (beyond the thesis
sigma_limit at 1.9 cm) unless the case says otherwise. The interlocked cases sweep the
penalty of the rotation tie over four decades (the scene default is 100 E t). Per case: the outcome (converged,
cut back = converged after cut-backs, failed with the message, rejected = invalid input
refused by the scene), increments, cut-backs,
Newton iterations, u2 reached, u2 at sigma_limit, F_v at u2 = 1 cm (N/m), dV/V0 at the
end, and whether every recorded value is finite.

    NUMBA_NUM_THREADS=1 python benchmarks/stability/extreme_cases.py [--quick] [--out DIR]
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from soilbag_cases import (  # noqa: E402
    BagParameters, Case, DEFAULT_CONTROL, StepControl, run_case, run_info, start_study,
    study_parser, warm_up, write_csv)

U2_END = 0.022
U2_FORCE = 0.01
THESIS_BAG = BagParameters()


def bag(**changes) -> BagParameters:
    return dataclasses.replace(THESIS_BAG, **changes)


def cases(h=0.02, u2_end=U2_END) -> list[Case]:
    """The table of cases (one change each against the first, "baseline")."""
    E, t, s = THESIS_BAG.E, THESIS_BAG.t, THESIS_BAG.sigma_limit
    base = dict(h=h, u2_end=u2_end)
    return [
        Case("baseline", **base),
        Case("bag E x100", bag=bag(E=100 * E), **base),
        Case("bag E /100", bag=bag(E=E / 100), **base),
        Case("bag t x10", bag=bag(t=10 * t), **base),
        Case("bag t /10", bag=bag(t=t / 10), **base),
        Case("sigma_limit x1000", bag=bag(sigma_limit=1000 * s), **base),
        Case("e0 = 0.52 (near e_d0 = 0.51)", e0=0.52, **base),
        Case("e0 = 1.10 (near e_i0 = 1.20)", e0=1.10, **base),
        Case("p_init = 0.1 kPa", p_init=1e2, **base),
        Case("p_init = 0.1 kPa, p_cut = 10 Pa", p_init=1e2, p_cut=10.0, **base),
        Case("p_init = 1 kPa", p_init=1e3, **base),
        Case("first step 5 mm, max 1 cm", control=StepControl(5e-3, 1e-6, 1e-2), **base),
        Case("one step of u2_end", control=StepControl(u2_end, 1e-6, u2_end), **base),
        Case("penalty bag coupling", bag_coupling="penalty", **base),
        *[Case(f"interlocked, rotation penalty {k:g} E t", interface="interlocked",
               rotation_penalty=k * E * t, **base) for k in (1.0, 1e2, 1e4)],
        Case("d50 = 5 mm", d50=5e-3, **base),
        Case("d50 = 0.05 mm", d50=5e-5, **base),
        Case("B0/H0 = 1 (10 x 10 cm)", B0=0.10, **base),
        Case("B0/H0 = 5 (50 x 10 cm)", B0=0.50, **base),
        Case(f"u2 = {2 * u2_end * 100:g} cm (far beyond sigma_limit)", h=h, u2_end=2 * u2_end),
    ]


def row(res) -> dict:
    c = res.case
    return {"case": c.name, "outcome": res.outcome, "message": res.message,
            "increments": res.increments, "cutbacks": res.cutbacks,
            "newton_iterations": res.newton_iterations,
            "max_iterations": max((r["iterations"] for r in res.rows if r["converged"]),
                                  default=0),
            "u2_end_cm": c.u2_end * 100, "u2_reached_cm": res.u2_reached * 100,
            "u2_sigma_limit_cm": res.u2_at_sigma_limit() * 100,
            f"F_v_at_{U2_FORCE * 100:g}cm_kN_per_m": res.value_at(U2_FORCE, "F_v") / 1e3,
            "dV_over_V0_end": res.history[-1].dV_over_V0 if res.history else math.nan,
            "all_finite": res.all_finite(), "cells": res.cells, "cpu_s": res.cpu,
            "wall_s": res.wall}


def main(argv=None) -> int:
    parser = study_parser(__doc__, "stability",
                          "tiny version for the smoke test (h = 8 cm, u2 = 2 mm)")
    parser.add_argument("--only", nargs="*", help="run only the cases whose names start so")
    args, argv, t_start, load_start = start_study(parser, argv)
    warm_up()
    todo = cases(0.08, 0.002) if args.quick else cases()
    if args.only:
        todo = [c for c in todo if any(c.name.startswith(p) for p in args.only)]
    rows = []
    for case in todo:
        r = row(run_case(case))
        rows.append(r)
        print(f"{r['case']:38s} {r['outcome']:9s} {r['increments']:4d} inc {r['cutbacks']:3d} cuts "
              f"{r['newton_iterations']:5d} it  u2 {r['u2_reached_cm']:.3f} cm  limit at "
              f"{r['u2_sigma_limit_cm']:.3f} cm  F_v(1 cm) "
              f"{r[f'F_v_at_{U2_FORCE * 100:g}cm_kN_per_m']:.1f} kN/m  finite {r['all_finite']}"
              f"  {r['cpu_s']:.1f} s CPU {r['message']}", flush=True)
        write_csv(args.out / "stability.csv", rows)       # kept if a later case crashes
    (args.out / "run_info.txt").write_text(
        run_info("benchmarks/stability/extreme_cases.py", argv, t_start, load_start)
        + f"default step control: {DEFAULT_CONTROL}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
