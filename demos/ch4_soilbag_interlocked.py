"""Thesis section 4.2.3: the soilbag with an interlocked soil-bag interface.

The same run and outputs as ``ch4_soilbag_frictionless.py`` (see its docstring), with the
bag sharing the soil's boundary nodes (tension varying along the bag) and the Cosserat
rotation tied to the bag rotation; the figure bag_stress_along_circumference.png shows
sigma_bag along the bag (cf. thesis Fig. 4.28; highest at mid-length in the thesis).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from ch4_soilbag_frictionless import main as _main  # noqa: E402


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if not any(a.startswith("--out") for a in argv):
        argv += ["--out", "results/ch4_soilbag_interlocked"]
    return _main(["--interface", "interlocked", *argv])


if __name__ == "__main__":
    main()
