"""What a tangent without the d33 direction could save: an upper bound, measured.

The forward-mode tangent of the rk23 update carries 8 directions (the 7 components of D
and the spin dW) through 3 chain-rule products per accepted sub-step
(`integrators._chain`). In the plane-strain FE layer d33 = 0 and the d33 column of the
tangent is dropped (`point_update.update_plane_strain`), so one direction of 8 is carried
for nothing; the S33 row is still needed (S33 enters the rates of the other components).
This script times, on the points of `kernel_throughput.make_points` (polar, norm 1e-4),
the update with and without the tangent and the chain products alone (3 per sub-step,
the measured mean sub-steps), interleaved and best of ``--repeat``. The saving of the
d33 direction is at most 1/8 of the chain share (the other per-direction loops are
smaller still).

Run: ``NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/tangent_directions.py``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from kernel_throughput import make_points  # noqa: E402

from soilbag_fenicsx.material import IntegratorSettings, update  # noqa: E402
from soilbag_fenicsx.material.integrators import JAC_COLS, NDIR, NS, _chain  # noqa: E402


@numba.njit
def _chains(n, per_point, J, Y, out):
    acc = 0.0
    for _ in range(n * per_point):
        _chain(J, Y, 0.3, 1.0, out)
        acc += out[0, 0]
    return acc


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    n = args.points
    S, e, D = make_points(n, True)
    st = IntegratorSettings(polar=True)
    rng = np.random.default_rng(1)
    J, Y = rng.normal(size=(NS, JAC_COLS)), rng.normal(size=(NS, NDIR))
    out = np.empty((NS, NDIR))
    res = update(S, e, D, 0.0, settings=st, tangent=True)      # compile, and the sub-steps
    per_point = 3
    _chains(1, per_point, J, Y, out)
    best = {}
    for _ in range(args.repeat):
        for k in ("stress only", "with tangent", "chain products"):
            t0 = time.perf_counter()
            if k == "chain products":
                _chains(n, per_point, J, Y, out)
            else:
                update(S, e, D, 0.0, settings=st, tangent=k == "with tangent")
            best[k] = min(best.get(k, np.inf), time.perf_counter() - t0)
    sub = float(res.substeps.mean())
    chain = best["chain products"] * sub / best["with tangent"]
    for k, v in best.items():
        print(f"{k}: {v / n * 1e6:.3f} us per point")
    print(f"sub-steps per point {sub:.3f}; chain products {chain:.1%} of the update with "
          f"the tangent; the d33 direction at most {chain / NDIR:.1%}")


if __name__ == "__main__":
    main()
