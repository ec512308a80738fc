#!/usr/bin/env python
"""gmsh script: the soilbag cross-section of thesis section 4.2 (Fig. 4.12) as a .msh file.

    python geometry/soilbag.py --kind rounded --h 0.002 --out soilbag.msh
    python geometry/soilbag.py --kind stadium --B0-star 0.30 --h 0.005 --out stadium.msh

The gmsh-building functions live in the package, ``soilbag_fenicsx.mesh_soilbag``
(``rounded_rectangle``, ``stadium``, ``gmsh_session``, ``write_msh``), so that the FE
code can import them without path tricks; this script is the command-line front end and
re-exports them, so ``from soilbag import rounded_rectangle`` works with
``geometry/`` on ``sys.path``. Units are metres; the section is centred on ``x1 = 0``
with the bottom at ``x2 = 0``. Physical groups and sizes: ``docs/geometry.md``.
"""

from __future__ import annotations

import argparse
import json
import sys

import soilbag_fenicsx  # noqa: F401  (package convention: loads MPI before any dolfinx)
from soilbag_fenicsx.mesh_soilbag import (  # noqa: F401  (re-exported)
    KINDS,
    Platens,
    SoilbagGeometry,
    gmsh_session,
    gmsh_statistics,
    rounded_rectangle,
    stadium,
    write_msh,
)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description="Write the soilbag cross-section (thesis Fig. 4.12) as a gmsh .msh file.")
    p.add_argument("--kind", choices=KINDS, default="rounded",
                   help="rounded: B0 x H0 rectangle with corner radius r; stadium: "
                        "flat part B0* with semicircular ends of diameter H0")
    p.add_argument("--B0", type=float, default=0.40, help="total width, rounded (m)")
    p.add_argument("--H0", type=float, default=0.10, help="height (m)")
    p.add_argument("--r", type=float, default=0.02, help="corner radius, rounded (m)")
    p.add_argument("--B0-star", dest="B0_star", type=float, default=0.30,
                   help="length of the flat part, stadium (m); total width B0* + H0")
    p.add_argument("--h", type=float, default=0.002, help="element size (m); thesis 0.002")
    p.add_argument("--h-boundary", dest="h_boundary", type=float, default=None,
                   help="element size at the curved boundary (m); default: h")
    p.add_argument("--quad", action="store_true", help="quadrilateral cells")
    p.add_argument("--no-bag-group", dest="bag_group", action="store_false",
                   help="omit the overlapping whole-boundary group 'bag' (10); use for "
                        "files read by dolfinx.io.gmsh.read_from_msh")
    p.add_argument("--out", default="soilbag.msh", help="output .msh file")
    p.add_argument("--verbose", action="store_true", help="gmsh terminal output")
    a = p.parse_args(argv)

    common = dict(h=a.h, h_boundary=a.h_boundary, quad=a.quad, H0=a.H0)
    if a.kind == "rounded":
        kw = dict(B0=a.B0, r=a.r, **common)
    else:
        kw = dict(B0_star=a.B0_star, **common)
    try:
        geo, stats = write_msh(a.out, a.kind, verbose=a.verbose, bag_group=a.bag_group, **kw)
    except ValueError as e:
        p.error(str(e))
    info = {"out": a.out, "kind": geo.kind, "B0": geo.B0, "H0": geo.H0, "r": geo.r,
            "L0": geo.L0, "A0": geo.A0, "h": geo.h, "h_boundary": geo.h_boundary,
            "quad": geo.quad, **stats,
            "platens": {"bottom_x2": geo.platens.bottom_x2, "top_x2": geo.platens.top_x2,
                        "half_width": geo.platens.half_width}}
    print(json.dumps(info))
    return 0


if __name__ == "__main__":
    sys.exit(main())
