"""Interlocked soilbag: the rotation tie by a Lagrange multiplier against the penalty.

Runs the interlocked soilbag of ``demos/ch4_soilbag_interlocked.py`` (quartz sand e0 =
0.60, p_init = 10 kPa, p_cut = 100 Pa, default bag; the demo's step control, or fixed
steps ``--du``) once per tie and prints a markdown table at u2_end: F_v, mean and max
sigma_bag, the tie mismatch of the last increment and its largest nodal value over the
run (`InterlockedBag.tie_mismatch`), the increments (failed attempts), the Newton
iterations and the wall time.

    python benchmarks/rotation_tie.py --h 0.01 --u2 0.005 --du 2.5e-4 --penalty-factors 1 10
"""

from __future__ import annotations

import argparse
import time

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.material.truss import BagParameters
from soilbag_fenicsx.scene_file import resolve_scene
from soilbag_fenicsx.scenes.soilbag import step_control
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag


def run(h, u2, tie, factor=1.0, du=None):
    """One run, built through the scene spec (straight cells, the scene defaults
    otherwise); returns the table row (SI units)."""
    bag = BagParameters()
    sections = {"geometry": {"h": h, "degree": 1},
                "bag": {"interface": "interlocked", "rotation_tie": tie,
                        "rotation_penalty": factor * 1e2 * bag.E * bag.t},
                "loading": {"u2_end": u2},
                "output": {"fields_every": 0, "checkpoint_every": 0}}
    scene = build_soilbag(resolve_scene(sections)).scene
    nodal = []
    t0 = time.perf_counter()
    control = step_control() if du is None else StepControl(du, 1e-6, du, grow=1.0)
    hist, log = scene.run(u2, control, checkpoint=lambda state, log: nodal.append(
        scene.bag.state()["tie_mismatch_nodal"]))
    seconds = time.perf_counter() - t0
    st, b = hist[-1], scene.bag.state()
    return dict(tie=tie if tie == "lagrange" else f"penalty {factor:g} k0", u2=st.u2,
                F_v=st.F_v, sigma_bag=st.sigma_bag, sigma_bag_max=st.sigma_bag_max,
                nodal=b["tie_mismatch_nodal"], nodal_max=max(nodal),
                rms=b["tie_mismatch_rms"], increments=len(hist) - 1,
                failed=sum(r["message"] != "converged" for r in log.rows),
                iterations=sum(r["iterations"] for r in log.rows), seconds=seconds)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.01)
    ap.add_argument("--u2", type=float, default=0.005)
    ap.add_argument("--penalty-factors", type=float, nargs="+", default=[1.0, 10.0],
                    help="penalty runs with k = factor * 100 E t")
    ap.add_argument("--du", type=float, default=None,
                    help="fixed step (m); default the demo's step control")
    args = ap.parse_args(argv)
    rows = [run(args.h, args.u2, "lagrange", du=args.du)]
    rows += [run(args.h, args.u2, "penalty", f, args.du) for f in args.penalty_factors]
    print(f"h = {args.h * 100:g} cm, u2 = {rows[0]['u2'] * 1e3:g} mm, k0 = 100 E t\n")
    print("| tie | F_v (kN/m) | sigma_bag mean / max (MPa) | nodal mismatch last / max "
          "(rad) | rms mismatch (rad) | increments (failed), Newton its | wall (s) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['tie']} | {r['F_v'] / 1e3:.4f} | {r['sigma_bag'] / 1e6:.4f} / "
              f"{r['sigma_bag_max'] / 1e6:.4f} | {r['nodal']:.1e} / {r['nodal_max']:.1e} | "
              f"{r['rms']:.1e} | {r['increments']} ({r['failed']}), {r['iterations']} | "
              f"{r['seconds']:.0f} |")
    return rows


if __name__ == "__main__":
    main()
