"""Stability of the FE soilbag on stiff and extreme cases, on the scene defaults.

Each case changes one thing of the default scene (`soilbag_fenicsx.scene_file`: the
frictionless thesis soilbag, P2/P1 on curved cells, polar quartz sand e0 = 0.60,
p_init = 10 kPa released over the first mm, p_cut = 100 Pa, steps of at most 0.5 mm,
Newton's tolerance 1e-6 F_v) on the coarse mesh h = 2 cm, and is compressed to
u2 = 2.2 cm (beyond the thesis sigma_limit at 1.9 cm) unless the case says otherwise.
Every case is a scene (the sections of a scene file) built and run by
`soilbag_cases.run_scene` (`scenes.soilbag_build.build_soilbag`, the path of `soilbag run`), so a row can be repeated
with a scene file. Per case: the outcome (converged; cut back = converged after cut-backs;
failed, with the message; rejected = the scene refused the input, with its one line),
increments, cut-backs, Newton iterations (and the largest per increment), increments
that needed Newton's line-search retry, u2 reached, u2 at sigma_limit, F_v at u2 = 1 cm,
dV/V0 at the end, and whether every recorded value is finite.

    NUMBA_NUM_THREADS=1 python benchmarks/stability/extreme_cases.py [--quick] [--out DIR]
        [--only NAME ...]
"""

from __future__ import annotations

import copy
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from soilbag_cases import run_info, run_scene, start_study, study_parser, write_csv  # noqa: E402

from soilbag_fenicsx.fem.law_snes import RETRY_LINE_SEARCH  # noqa: E402
from soilbag_fenicsx.scene_file import defaults  # noqa: E402
from soilbag_fenicsx.soilbag_report import history_limit_u2  # noqa: E402

U2_END = 0.022
U2_FORCE = 0.01


def cases(h=0.02, u2_end=U2_END) -> list[tuple[str, dict]]:
    """(name, scene sections changed against the default) of every case, the first the
    baseline."""
    bag = defaults()["bag"]
    E, t, s = bag["E"], bag["t"], bag["sigma_limit"]
    return [
        ("baseline", {}),
        ("bag E x100", {"bag": {"E": 100 * E}}),
        ("bag E /100", {"bag": {"E": E / 100}}),
        ("bag t x10", {"bag": {"t": 10 * t}}),
        ("bag t /10", {"bag": {"t": t / 10}}),
        ("sigma_limit x1000", {"bag": {"sigma_limit": 1000 * s, "rupture_strain": 1e3}}),
        ("e0 = 0.52 (near e_d0 = 0.51)", {"material": {"e0": 0.52}}),
        ("e0 = 1.10 (near e_i0 = 1.20)", {"material": {"e0": 1.10}}),
        ("p_init = 0.1 kPa", {"material": {"p_init": 1e2}}),
        ("p_init = 0.1 kPa, p_cut = 10 Pa", {"material": {"p_init": 1e2, "p_cut": 10.0}}),
        ("p_init = 1 kPa", {"material": {"p_init": 1e3}}),
        ("first step 5 mm, max 1 cm", {"loading": {"du_first": 5e-3, "du_max": 1e-2}}),
        ("one step of u2_end", {"loading": {"du_first": u2_end, "du_max": u2_end}}),
        ("penalty bag coupling", {"bag": {"coupling": "penalty"}}),
        ("penalty platen contact", {"platens": {"contact": "penalty"}}),
        ("interlocked, multiplier rotation tie", {"bag": {"interface": "interlocked"}}),
        ("interlocked, penalty rotation tie",
         {"bag": {"interface": "interlocked", "rotation_tie": "penalty"}}),
        ("frictional bag, delta = 20", {"bag": {"interface": "frictional",
                                                "friction_angle": 20.0},
                                        "platens": {"contact": "penalty"}}),
        ("d50 = 5 mm", {"material": {"d50": 5e-3}}),
        ("d50 = 0.05 mm", {"material": {"d50": 5e-5}}),
        ("B0/H0 = 1 (10 x 10 cm)", {"geometry": {"B0": 0.10}}),
        ("B0/H0 = 5 (50 x 10 cm)", {"geometry": {"B0": 0.50}}),
        (f"u2 = {2 * u2_end * 100:g} cm (far beyond sigma_limit)",
         {"loading": {"u2_end": 2 * u2_end}}),
    ]


def scene_of(changes: dict, h: float, u2_end: float) -> dict:
    """The scene dict of a case: the coarse mesh, u2_end, no output files, then the
    case's changes (a case may set its own u2_end)."""
    data = {"geometry": {"h": h}, "loading": {"u2_end": u2_end},
            "output": {"fields_every": 0, "checkpoint_every": 0}}
    for section, keys in changes.items():
        data.setdefault(section, {}).update(copy.deepcopy(keys))
    return data


def row(name: str, res) -> dict:
    """The table row of case ``name`` from its `soilbag_cases.Result`."""
    out = {"case": name, "outcome": res.outcome, "message": res.message,
           "increments": 0, "cutbacks": 0, "newton_iterations": 0, "max_iterations": 0,
           "line_search_retries": 0, "u2_end_cm": res.scene["loading"]["u2_end"] * 100,
           "u2_reached_cm": math.nan, "u2_sigma_limit_cm": math.nan,
           f"F_v_at_{U2_FORCE * 100:g}cm_kN_per_m": math.nan, "dV_over_V0_end": math.nan,
           "all_finite": True, "cpu_s": res.cpu, "wall_s": res.wall}
    hist = res.history
    if res.outcome == "rejected" or not hist:
        return out
    done = [r for r in res.rows if r["converged"]]
    out.update(increments=len(done), cutbacks=len(res.rows) - len(done),
               newton_iterations=sum(r["iterations"] for r in res.rows),
               max_iterations=max((r["iterations"] for r in done), default=0),
               line_search_retries=sum(f"{RETRY_LINE_SEARCH} line search" in r["message"]
                                       for r in res.rows))
    u2 = np.array([st.u2 for st in hist])
    out["u2_reached_cm"] = u2[-1] * 100
    limit = history_limit_u2(hist, res.scene["bag"]["sigma_limit"])
    out["u2_sigma_limit_cm"] = math.nan if limit is None else limit * 100
    if u2[-1] >= U2_FORCE * (1 - 1e-9):
        out[f"F_v_at_{U2_FORCE * 100:g}cm_kN_per_m"] = float(
            np.interp(U2_FORCE, u2, [st.F_v for st in hist])) / 1e3
    out["dV_over_V0_end"] = hist[-1].dV_over_V0
    out["all_finite"] = all(math.isfinite(getattr(st, k)) for st in hist
                            for k in ("F_v", "F_v_bottom", "T", "L", "sigma_bag", "dV_over_V0"))
    return out


def main(argv=None) -> int:
    parser = study_parser(__doc__, "stability",
                          "tiny version for the smoke test (h = 8 cm, u2 = 2 mm)")
    parser.add_argument("--only", nargs="*", help="run only the cases whose names start so")
    args, argv, t_start, load_start = start_study(parser, argv)
    h, u2_end = (0.08, 0.002) if args.quick else (0.02, U2_END)
    todo = cases(h, u2_end)
    if args.only:
        todo = [c for c in todo if any(c[0].startswith(p) for p in args.only)]
    rows = []
    for name, changes in todo:
        r = row(name, run_scene(scene_of(changes, h, u2_end)))
        rows.append(r)
        print(f"{r['case']:38s} {r['outcome']:9s} {r['increments']:4d} inc {r['cutbacks']:3d} "
              f"cuts {r['newton_iterations']:5d} it  u2 {r['u2_reached_cm']:.3f} cm  limit at "
              f"{r['u2_sigma_limit_cm']:.3f} cm  {r['cpu_s']:.1f} s CPU  {r['message'][:100]}",
              flush=True)
        write_csv(args.out / "stability.csv", rows)       # kept if a later case crashes
    (args.out / "run_info.txt").write_text(
        run_info("benchmarks/stability/extreme_cases.py", argv, t_start, load_start))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
