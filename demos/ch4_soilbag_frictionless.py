"""Thesis sections 4.2.1 and 4.2.3: the FE soilbag, FE against analytical.

``--interface frictionless`` (default, section 4.2.1) or ``interlocked`` (section 4.2.3;
see ``demos/ch4_soilbag_interlocked.py``).

Runs the FE soilbag (40 x 10 cm, r = 2 cm, quartz sand e0 = 0.60, micro-polar
hypoplasticity, bag E = 533 MPa, t = 0.3 mm, sigma_limit = 70 MPa) between rigid
frictionless platens and writes into ``--out``:

* history.csv (every increment, flushed: a killed run keeps what it had), log.csv,
* fields.pvd with fields/ (ParaView, pyvista) and fields.bp (ParaView): u, omega, e,
  stresses, strain-rate measures, unless --fields 0,
* fig4_14_bag.png (dL/L0 and sigma_bag vs u2, Fig. 4.14), fig4_15_pv_volume.png
  (p_v and dV/V0 vs u2, Fig. 4.15) with the Matsuoka-Liu and semicircle (A) models,
  deformed_e.png (deformed section coloured by the void ratio, cf. Fig. 4.16c/4.20) and
  fields_<field>.png (contour plots at the thesis u2 states) from the fields,
* summary.txt: u2 at which sigma_limit is first reached (or the last u2), against the
  thesis value 1.9 cm.

Progress is printed per increment. A run that stops (step below the minimum) keeps its
history and figures up to the last converged increment and says why.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
from soilbag_fenicsx.scene_file import SCHEMA, resolve_scene
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag
from soilbag_fenicsx.soilbag_report import run_and_report


def default(key):
    """The scene-file default of ``section.name``: the demo and `soilbag run` share them."""
    section, name = key.split(".")
    return SCHEMA[section][name][0]


def parse(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/ch4_soilbag_frictionless"))
    ap.add_argument("--h", type=float, default=default("geometry.h"),
                    help="element size (m); thesis 0.002")
    ap.add_argument("--u2", type=float, default=default("loading.u2_end"),
                    help="final platen displacement (m)")
    ap.add_argument("--du", type=float, default=default("loading.du_first"),
                    help="first increment (m)")
    ap.add_argument("--du-max", type=float, default=default("loading.du_max"),
                    help="largest increment (m); the load-step error grows with it "
                         "(docs/accuracy.md)")
    ap.add_argument("--p-init", type=float, default=default("material.p_init"),
                    help="initial isotropic pressure (Pa)")
    ap.add_argument("--release", type=float, default=default("loading.confinement_release"),
                    help="platen displacement (m) over which the initial confinement is "
                         "ramped to zero")
    ap.add_argument("--keep-confinement", action="store_true",
                    help="keep the initial confinement on the bag for the whole run (a "
                         "comparison only: it loads the bag)")
    ap.add_argument("--e0", type=float, default=default("material.e0"),
                    help="initial void ratio")
    ap.add_argument("--p-min", type=float, default=default("material.p_min"),
                    help="stiffness floor of f_s (Pa); 0 = the thesis law as written")
    ap.add_argument("--p-cut", type=float, default=default("material.p_cut"),
                    help="tension cut-off of the soil (Pa, apex -p_cut 1); 0 = off")
    ap.add_argument("--non-polar", action="store_true", help="non-polar law (Eq. 2.44)")
    ap.add_argument("--coupling", choices=("lagrange", "penalty"),
                    default=default("bag.coupling"),
                    help="frictionless bag: Lagrange multiplier or lagged penalty")
    ap.add_argument("--interface", choices=("frictionless", "interlocked"),
                    default=default("bag.interface"), help="soil-bag interface")
    ap.add_argument("--rotation-tie", choices=("penalty", "lagrange"),
                    default=default("bag.rotation_tie"),
                    help="interlocked bag: tie of the Cosserat rotation to the bag rotation "
                         "by a Lagrange multiplier on the bag facets (default) or a penalty "
                         "(docs/soilbag.md)")
    ap.add_argument("--constant-section", action="store_true",
                    help="keep the bag thickness t0 (default: incompressible update "
                         "t = t0 / stretch, under which the yielded bag softens in force)")
    ap.add_argument("--geometry-degree", type=int, choices=(1, 2),
                    default=default("geometry.degree"),
                    help="degree of the cells' geometry: 2 (curved, the mesh follows the P2 "
                         "displacement exactly) or 1 (straight; loses volume every increment)")
    ap.add_argument("--fields", type=int, default=default("output.fields_every"),
                    help="write fields every N increments (0 = never)")
    ap.add_argument("--snes-max-it", type=int, default=25,
                    help="Newton iterations before an increment is cut back (BENCHMARKS.md)")
    ap.add_argument("--residual-tol", type=float, default=default("loading.residual_tolerance"),
                    help="Newton's absolute residual tolerance relative to the platen force")
    return ap.parse_args(argv)


def scene_of(args) -> dict:
    """The resolved scene (scene-file sections) of the command-line options."""
    return resolve_scene({
        "geometry": {"h": args.h, "degree": args.geometry_degree},
        "material": {"e0": args.e0, "p_init": args.p_init, "p_min": args.p_min,
                     "p_cut": args.p_cut, "polar": not args.non_polar},
        "bag": {"update_section": not args.constant_section, "interface": args.interface,
                "coupling": args.coupling, "rotation_tie": args.rotation_tie},
        "loading": {"u2_end": args.u2, "du_first": args.du, "du_max": args.du_max,
                    "residual_tolerance": args.residual_tol,
                    "confinement_release": args.release,
                    "keep_confinement": args.keep_confinement},
        "output": {"fields_every": args.fields},
    })


def main(argv=None):
    args = parse(argv)
    scene = scene_of(args)
    run = build_soilbag(scene, petsc_options={"snes_max_it": args.snes_max_it})
    sm = run.mesh
    echo = print if sm.comm.rank == 0 else None
    stats = sm.statistics()          # collective: every rank calls it
    if echo:
        echo(f"mesh: {stats['cells']} cells, h = {args.h * 100:.2f} cm, L0 = "
             f"{sm.L0 * 100:.2f} cm, ranks = {sm.comm.size}")
    return run_and_report(run.scene, run.program, run.control, args.out,
                          fields_every=run.fields_every, echo=echo)


if __name__ == "__main__":
    main(sys.argv[1:])
