"""Thesis section 4.1: the analytical soilbag models, table of 4.1.1 and Figs. 4.2-4.10.

A thin wrapper of `soilbag_fenicsx.analytic_report` (also ``soilbag analytic``), which
documents the files written. Usage: ``python demos/ch4_analytical.py [--out DIR]``.
"""

from soilbag_fenicsx.analytic_report import main

if __name__ == "__main__":
    raise SystemExit(main())
