"""Load-step error of the frictionless soilbag against cost.

The default scene of `soilbag_fenicsx.scene_file` (the frictionless thesis soilbag,
40 x 10 cm, r = 2 cm, P2/P1 on curved cells, quartz sand e0 = 0.60, p_init = 10 kPa
released over the first mm, p_cut = 100 Pa, Newton's tolerance 1e-6 F_v) on one mesh
(h = 2 cm), compressed to u2 = 2 cm with different step controls, one curve per knob:

* fixed steps (grow = 1): d = 4, 2, 1, 0.5, 0.25 mm;
* first step d_lambda = 0.1, 0.5, 2 mm with the largest step d_max = 2 mm, grow = 1.5;
* largest step d_max = 1, 2, 4, 8 mm with d_lambda = min(0.5 mm, d_max), grow = 1.5.

Every run is a scene built by `scenes.soilbag_build.build_soilbag`, the path of
``soilbag run``: the first and largest step are the scene's ``loading.du_first`` and
``loading.du_max`` (cut-backs down to 1 um, grow 1.5). The fixed steps are not
expressible in a scene (grow = 1), so those runs build the same scene and run it with
their own `StepControl`.

Reference: steps of at most 0.5 mm on the same mesh (first step 0.5 mm, grow 1.5: the
scene default of the full study); its own error is estimated by the difference to
steps of at most 1 mm, printed and written to reference.csv. Smaller steps are no better
reference: on this mesh the path, not the step, sets the forces (docs/accuracy.md), and
on the defaults before the flats became contact candidates runs with steps of at most
0.125 and 0.25 mm stopped at u2 = 1.3 and 1.7 cm (a point at the tension cut-off apex
denser than e_d, `docs/stability.md`). A
run that fails keeps its row (outcome, message, u2 reached, errors over the states it
reached) but is left out of the plot.

Errors, relative: p_v and F_v as the maximum over the states of the run with u2 >= 2 mm
against the reference interpolated linearly at the same u2 (the reference states are at
most 0.5 mm apart: an interpolation error of about 1e-3 on p_v); sigma_bag the same
before yield; u2 at sigma_limit, where the bag perimeter reaches its yield length
(`soilbag_cases.Result.u2_at_sigma_limit`).
Cost: CPU seconds of the run (plotted) and wall seconds, on a shared machine.

    NUMBA_NUM_THREADS=1 python benchmarks/accuracy/step_control.py [--quick] [--h H] [--out DIR]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from soilbag_cases import (  # noqa: E402
    loglog_plot, relerr, run_info, run_scene, scene_at, start_study, study_parser, warm_up,
    write_csv)

from soilbag_fenicsx.fem.stepping import StepControl  # noqa: E402

FULL = dict(h=0.02, u2_end=0.02, ref_step=5e-4, fixed=(4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4),
            first=(1e-4, 5e-4, 2e-3), largest=(1e-3, 2e-3, 4e-3, 8e-3), u2_min=0.002)
QUICK = dict(h=0.08, u2_end=0.002, ref_step=2.5e-4, fixed=(1e-3, 5e-4), first=(1e-4, 1e-3),
             largest=(), u2_min=5e-4)
QUANTITIES = ("p_v", "F_v", "sigma_bag", "u2_limit")


def _mm(d):
    return f"{d * 1e3:g} mm"


def controls(plan):
    """(knob, setting label, ``[loading]`` keys of the scene, StepControl overriding the
    scene's or None) of the study (steps in m)."""
    out = [("fixed step (grow = 1)", _mm(d), {}, StepControl(d, 1e-6, d, grow=1.0))
           for d in plan["fixed"]]
    out += [("first step (d_max = 2 mm)", _mm(d), {"du_first": d, "du_max": 2e-3}, None)
            for d in plan["first"]]
    out += [("largest step (first 0.5 mm)", _mm(d), {"du_first": min(5e-4, d), "du_max": d},
             None) for d in plan["largest"]]
    return out


def errors(res, ref, u2_min):
    """Relative errors of run ``res`` against the reference run ``ref`` (see the module
    docstring); nan if the run has no state in the compared range."""
    limit = res.scene["bag"]["sigma_limit"]
    out = {}
    states = [s for s in res.history if s.u2 >= u2_min]
    for key in ("p_v", "F_v", "sigma_bag"):
        errs = [relerr(getattr(s, key), ref.value_at(s.u2, key)) for s in states
                if not (key == "sigma_bag" and s.sigma_bag >= limit * (1 - 1e-9))]
        errs = [e for e in errs if math.isfinite(e)]
        out[key] = max(errs) if errs else math.nan
    out["u2_limit"] = relerr(res.u2_at_sigma_limit(), ref.u2_at_sigma_limit())
    return out


def main(argv=None) -> int:
    parser = study_parser(__doc__, "step_control")
    parser.add_argument("--h", type=float, help="element size (m; default 0.02, quick 0.08)")
    args, argv, t_start, load_start = start_study(parser, argv)
    plan = dict(QUICK if args.quick else FULL)
    if args.h:
        plan["h"] = args.h
    warm_up()

    def run(label, loading, control=None):
        res = run_scene(scene_at(plan["h"], plan["u2_end"], **loading), control)
        print(f"{label}: {res.outcome} {res.message}, {res.increments} increments, "
              f"{res.cutbacks} cut-backs, {res.newton_iterations} it, {res.cpu:.1f} s CPU, "
              f"{res.wall:.1f} s wall", flush=True)
        return res

    d = plan["ref_step"]
    ref = run(f"reference {_mm(d)}", {"du_first": d, "du_max": d})
    half = run(f"check {_mm(2 * d)}", {"du_first": 2 * d, "du_max": 2 * d})
    ref_check = {f"err_{k}": v for k, v in errors(half, ref, plan["u2_min"]).items()}
    rows = []
    for knob, setting, loading, control in controls(plan):
        res = run(f"{knob} {setting}", loading, control)
        rows.append({"knob": knob, "setting": setting, "d_lambda": res.control.d_lambda,
                     "d_max": res.control.d_max, "grow": res.control.grow,
                     "outcome": res.outcome,
                     "message": res.message, "u2_reached": res.u2_reached,
                     "increments": res.increments, "cutbacks": res.cutbacks,
                     "newton_iterations": res.newton_iterations, "cpu_s": res.cpu,
                     "wall_s": res.wall, "u2_limit": res.u2_at_sigma_limit(),
                     **{f"err_{k}": v for k, v in errors(res, ref, plan["u2_min"]).items()}})
    write_csv(args.out / "step_control.csv", rows)
    write_csv(args.out / "reference.csv",
              [{"reference": f"steps <= {d * 1e3:g} mm, h = {plan['h'] * 100:g} cm",
                "increments": ref.increments, "cpu_s": ref.cpu,
                "u2_limit": ref.u2_at_sigma_limit(),
                **{f"check_{2 * d * 1e3:g}mm_{k}": v for k, v in ref_check.items()}}])
    loglog_plot(args.out / "error_vs_time.png", [r for r in rows if r["outcome"] != "failed"],
                "knob", "cpu_s",
                [f"err_{k}" for k in QUANTITIES],
                f"Frictionless soilbag h = {plan['h'] * 100:g} cm, load-step error vs CPU time;"
                f" reference: steps <= {d * 1e3:g} mm (failed runs left out)",
                labels={f"err_{k}": f"relative error of {k}" for k in QUANTITIES})
    print(f"\nreference: steps <= {d * 1e3:g} mm; its check against {2 * d * 1e3:g} mm: "
          + ", ".join(f"{k} {v:.1e}" for k, v in ref_check.items()))
    for r in rows:
        print(f"  {r['knob']:28s} {r['setting']:7s} {r['outcome']:9s} CPU {r['cpu_s']:6.1f} s  "
              + "  ".join(
            f"{k} {r[f'err_{k}']:.2e}" for k in QUANTITIES))
    (args.out / "run_info.txt").write_text(
        run_info("benchmarks/accuracy/step_control.py", argv, t_start, load_start))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
