"""The shear-band measure at every increment of a window of the soilbag run.

`soilbag run` measures the bands once per state of interest (the first increment at or
beyond u2 = 0.2, 0.5, 1.9 cm and at sigma_limit, `soilbag_report.BandProbe`), on the
deviatoric strain rate of that one increment. This script runs the default scene (the
frictionless thesis soilbag, `scene_file` defaults) with the element size ``--h`` to
``--u2`` and applies the same measure (`shear_bands.measure`, through
`BandProbe.measure`) after every increment whose u2 lies in ``--window``, so that one can
see how much the reported band depends on which increment it is taken from.

Run: ``NUMBA_NUM_THREADS=1 .venv/bin/mpirun -n 2 .venv/bin/python
benchmarks/band_per_increment.py --h 0.002 --u2 0.008 --window 0.003 0.008``
Output: one line per measured increment (u2, its step, F_v, resolved or why not, inclination,
thickness in mm and in d50, element sizes), and ``--out`` (default
results/benchmarks/band_per_increment.csv) with the same columns.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
from mpi4py import MPI

from soilbag_fenicsx.scene_file import resolve_scene
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag
from soilbag_fenicsx.soilbag_report import BandProbe

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = ("u2_cm", "step_mm", "F_v_kN_per_m", "resolved", "inclination_deg", "thickness_mm",
           "thickness_d50", "element_sizes", "segments", "reason")


def row(u2, step, F_v, bands, d50):
    """One output row of a `ShearBands` result (m in; cm, mm, d50 and element sizes
    out; blank where it is not resolved)."""
    ok = bands.resolved

    def value(x, fmt):
        return format(x, fmt) if ok else ""

    return {"u2_cm": f"{u2 * 100:.4f}", "step_mm": f"{step * 1e3:.4f}",
            "F_v_kN_per_m": f"{F_v / 1e3:.3f}", "resolved": ok,
            "inclination_deg": value(bands.inclination_deg, ".1f"),
            "thickness_mm": value(bands.thickness * 1e3, ".2f"),
            "thickness_d50": value(bands.thickness / d50, ".1f"),
            "element_sizes": value(bands.thickness / bands.element_size, ".1f"),
            "segments": sum(seg.resolved for seg in bands.segments), "reason": bands.reason}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.002, help="element size (m)")
    ap.add_argument("--u2", type=float, default=0.008, help="final platen displacement (m)")
    ap.add_argument("--window", type=float, nargs=2, default=(0.003, 0.008),
                    metavar=("FROM", "TO"), help="u2 range (m) of the measured increments")
    ap.add_argument("--out", type=Path,
                    default=ROOT / "results/benchmarks/band_per_increment.csv")
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    scene = resolve_scene({"geometry": {"h": args.h}, "loading": {"u2_end": args.u2}})
    built = build_soilbag(scene, comm)
    fe = built.scene
    d50 = scene["material"]["d50"]
    probe = BandProbe(fe)
    rows = []

    def each_increment(stepper, log):
        u2, F_v = fe.history[-1].u2, fe.history[-1].F_v
        if args.window[0] - 1e-12 <= u2 <= args.window[1] + 1e-12:
            step = log.rows[-1]["d_lambda"]
            probe.measure(f"u2 = {u2 * 100:.4f} cm", step)
            if comm.rank == 0:
                bands = probe.states[-1][2]
                rows.append(row(u2, step, F_v, bands, d50))
                print(f"u2 = {u2 * 100:.4f} cm (step {step * 1e3:.3f} mm, F_v = "
                      f"{F_v / 1e3:.3f} kN/m): "
                      f"{bands.describe(d50)}", flush=True)

    fe.run(built.program, built.control, checkpoint=each_increment)
    if comm.rank == 0:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with args.out.open("w", newline="") as f:
            w = csv.DictWriter(f, COLUMNS)
            w.writeheader()
            w.writerows(rows)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
