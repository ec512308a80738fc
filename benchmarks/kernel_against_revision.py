"""Kernel throughput of the working tree against a git revision, side by side in one run.

The material package of the revision (``git archive REV soilbag_fenicsx/material``) and
that of the working tree are copied into a temporary folder under package names of their
own and both compiled in this process, without the on-disk cache: code loaded from
Numba's cache ran 12-15 % faster than the same source compiled in the process (measured
with the tree against its own HEAD), so a cached tree against a compiled revision would
not be a fair comparison. Both kernels then update the states of `kernel_throughput` (rk23, polar and
non-polar, with and without the tangent) in turn, each configuration repeated and the best
kept, so that the load of a shared machine falls on both alike. It also checks that the
two give the same status, and reports the largest stress difference relative to the
point's stress (zero for bitwise the same), the points whose sub-step count differs
("moved"), the largest difference of their tangents relative to each block's size, and the
tree's mean sub-steps per point (``--norm``: the size of the increments).

Run: ``NUMBA_NUM_THREADS=1 python benchmarks/kernel_against_revision.py --rev HEAD``.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import io
import itertools
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

from kernel_throughput import make_points
from soilbag_fenicsx.material import QUARTZ_SAND

ROOT = Path(__file__).resolve().parents[1]
#: row and column blocks of the 7 x 7 tangent compared (stress / couple stress rows;
#: normal, shear and curvature columns)
ROW_BLOCKS = (slice(0, 5), slice(5, 7))
COL_BLOCKS = (slice(0, 3), slice(3, 5), slice(5, 7))


def _uncached_package(sources: Path, into: Path, name: str):
    """The material package in ``sources`` imported as package ``name`` (no disk cache)."""
    package = into / name
    package.mkdir()
    for source in sources.glob("*.py"):
        (package / source.name).write_text(source.read_text().replace("cache=True",
                                                                      "cache=False"))
    if str(into) not in sys.path:
        sys.path.insert(0, str(into))
    return importlib.import_module(name)


def revision_material(rev: str, into: Path):
    """The material package of ``rev`` imported as a package of its own (no disk cache)."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "soilbag_fenicsx/material"],
                         check=True, capture_output=True).stdout
    tarfile.open(fileobj=io.BytesIO(tar)).extractall(into / "archive", filter="data")
    return _uncached_package(into / "archive" / "soilbag_fenicsx" / "material", into,
                             "revision_material")


def tree_material(into: Path):
    """The working tree's material package, imported like `revision_material`."""
    return _uncached_package(ROOT / "soilbag_fenicsx" / "material", into, "tree_material")


def largest_tangent_difference(a, b) -> float:
    """Largest |C_a - C_b| of a block over the size of that block of C_b, over all points."""
    worst = 0.0
    for r, c in itertools.product(ROW_BLOCKS, COL_BLOCKS):
        ref = np.abs(b.C[:, r, c]).max(axis=(1, 2))
        diff = np.abs(a.C[:, r, c] - b.C[:, r, c]).max(axis=(1, 2))
        used = ref > 0.0
        if used.any():
            worst = max(worst, float((diff[used] / ref[used]).max()))
    return worst


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rev", default="HEAD", help="git revision to compare with")
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=6)
    ap.add_argument("--norm", type=float, default=1e-4,
                    help="norm of the increments (`kernel_throughput.make_points`)")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        old = revision_material(args.rev, Path(tmp))
        new = tree_material(Path(tmp))
        old_params = old.HypoplasticParameters(**dataclasses.asdict(QUARTZ_SAND))
        new_params = new.HypoplasticParameters(**dataclasses.asdict(QUARTZ_SAND))
        kernels = {"tree": (new.update, new_params, new.IntegratorSettings),
                   args.rev: (old.update, old_params, old.IntegratorSettings)}
        configs = list(itertools.product((False, True), (False, True)))
        data = {polar: make_points(args.points, polar, norm=args.norm)
                for polar in (False, True)}
        best = {}
        for name, (fn, params, settings) in kernels.items():     # compile and warm
            for polar, tangent in configs:
                S, e, D = data[polar]
                fn(S[:8], e[:8], D[:8], 0.0, params, settings(polar=polar), tangent)
        for _ in range(args.repeat):
            for (polar, tangent), (name, (fn, params, settings)) in itertools.product(
                    configs, kernels.items()):
                S, e, D = data[polar]
                t0 = time.perf_counter()
                res = fn(S, e, D, 0.0, params, settings(polar=polar), tangent)
                elapsed = time.perf_counter() - t0
                assert res.ok
                best[name, polar, tangent] = min(best.get((name, polar, tangent), np.inf),
                                                 elapsed)
        print(f"{'polar':5s} {'tangent':7s} {'tree /s':>9s} {args.rev + ' /s':>12s} "
              f"{'time ratio':>10s} {'tangent diff':>12s} {'stress diff':>11s} {'moved':>5s} "
              f"{'sub-steps':>9s}")
        for polar, tangent in configs:
            S, e, D = data[polar]
            a = new.update(S, e, D, 0.0, new_params, new.IntegratorSettings(polar=polar),
                           tangent)
            b = old.update(S, e, D, 0.0, old_params, old.IntegratorSettings(polar=polar),
                           tangent)
            assert np.array_equal(a.status, b.status), "status"
            stress = float((np.linalg.norm(a.S - b.S, axis=1)
                            / np.linalg.norm(b.S, axis=1)).max())
            moved = int(np.count_nonzero(a.substeps != b.substeps))
            steps = float(a.substeps.mean())
            diff = f"{largest_tangent_difference(a, b):12.1e}" if tangent else f"{'':12s}"
            new_t, old_t = best["tree", polar, tangent], best[args.rev, polar, tangent]
            print(f"{str(polar):5s} {str(tangent):7s} {args.points / new_t:9.3g} "
                  f"{args.points / old_t:12.3g} {new_t / old_t:10.2f} {diff} "
                  f"{stress:11.1e} {moved:5d} {steps:9.2f}")


if __name__ == "__main__":
    main()
