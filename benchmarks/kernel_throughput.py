"""Kernel throughput: hypoplastic point updates per second on one core.

Increments of norm 1e-4 (random directions, curvature scaled by 1/d50, zero d33) from a
dense state (e = 0.60) at an isotropic 100 kPa, non-polar and polar, with and without
the consistent tangent, both schemes. Configurations are timed interleaved, each repeated
and the best kept, because the machine is shared and noisy; the ratios are the robust
figures. Run single-threaded: ``NUMBA_NUM_THREADS=1 python benchmarks/kernel_throughput.py``.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import time
from pathlib import Path

import numpy as np

from soilbag_fenicsx.material import QUARTZ_SAND, IntegratorSettings, update


def make_points(n: int, polar: bool, seed: int = 0, norm: float = 1e-4):
    """n states and increments of the benchmark: increments of norm ``norm`` (1e-4 takes
    about one sub-step; 1e-3 several, as the soilbag's increments do)."""
    rng = np.random.default_rng(seed)
    S = np.tile([-100e3, -100e3, -100e3, 0, 0, 0, 0.0], (n, 1))
    D = rng.normal(size=(n, 7))
    D[:, 2] = 0.0
    if not polar:
        D[:, 5:] = 0.0
        D[:, 4] = D[:, 3]
    scale = np.r_[1, 1, 1, 1, 1, QUARTZ_SAND.d50, QUARTZ_SAND.d50]
    D *= norm / np.linalg.norm(D * scale, axis=1)[:, None]
    D[:, 5:] /= QUARTZ_SAND.d50 if polar else 1.0
    return S, np.full(n, 0.60), D


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path("results/benchmarks/kernel_throughput.csv"))
    args = ap.parse_args(argv)

    configs = list(itertools.product(("rk23", "theta"), (False, True), (False, True)))
    data = {polar: make_points(args.points, polar) for polar in (False, True)}
    for scheme, polar, tangent in configs:   # compile and warm
        S, e, D = data[polar]
        update(S[:8], e[:8], D[:8], 0.0, settings=IntegratorSettings(scheme=scheme, polar=polar),
               tangent=tangent)
    best = {c: np.inf for c in configs}
    substeps = {}
    for _ in range(args.repeat):
        for c in configs:
            scheme, polar, tangent = c
            S, e, D = data[polar]
            st = IntegratorSettings(scheme=scheme, polar=polar)
            t0 = time.perf_counter()
            res = update(S, e, D, 0.0, settings=st, tangent=tangent)
            best[c] = min(best[c], time.perf_counter() - t0)
            assert res.ok, res.failures()[:3]
            substeps[c] = float(res.substeps.mean())
    rows = []
    ref = best[("rk23", False, False)]
    print(f"{'scheme':6s} {'polar':5s} {'tangent':7s} {'updates/s':>11s} {'ratio':>6s} {'substeps':>8s}")
    for c in configs:
        rate = args.points / best[c]
        rows.append(dict(scheme=c[0], polar=c[1], tangent=c[2], updates_per_s=round(rate),
                         time_ratio_to_rk23_nonpolar_notangent=best[c] / ref,
                         mean_substeps=substeps[c]))
        print(f"{c[0]:6s} {str(c[1]):5s} {str(c[2]):7s} {rate:11.3g} {best[c] / ref:6.2f} "
              f"{substeps[c]:8.2f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {args.out}")
    return rows


if __name__ == "__main__":
    main()
