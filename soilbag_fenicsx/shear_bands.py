"""Shear-band inclination and thickness from a cell field of the void ratio (no FE here).

Dilatant shear bands show up as strips of raised void ratio. The estimates use the cell
means e_c and the cell gradients g_c of the (L2-projected, P1) void ratio:

* inclination: the gradient of e is normal to a band. Over the cells with the largest
  |g| (the band flanks, top ``flank_fraction``), the angle of the band to the horizontal is
  theta = atan(|g1| / |g2|) (folded to [0, 90] degrees, both band families of a zig-zag
  pattern count alike); the estimate is the |g|^2-weighted median.
* thickness: with e_bg the median e (the soil outside the bands) and e_pk the 99.5th
  percentile (the band cores), a band with linear flanks of slope |g| is
  t = (e_pk - e_bg) / |g|_flank wide at mid-height of its profile
  (the full width at half the excess, for a triangular profile), with |g|_flank the median
  |g| over the cells whose e lies between e_bg and e_pk.

Both are estimates of a pattern, stated with their definitions; they need a mesh that
resolves the band (several elements across it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BandEstimate:
    inclination_deg: float     # angle of the bands to the horizontal (platens)
    thickness: float           # m
    e_background: float
    e_peak: float
    cells_used: int


def _weighted_median(values, weights):
    order = np.argsort(values)
    v, w = values[order], weights[order]
    c = np.cumsum(w)
    return float(v[np.searchsorted(c, 0.5 * c[-1])])


def estimate(e_cells, grad_cells, flank_fraction=0.1) -> BandEstimate:
    """e_cells (n,), grad_cells (n, 2) in 1/m; returns a `BandEstimate`."""
    e = np.asarray(e_cells, dtype=float)
    g = np.asarray(grad_cells, dtype=float)
    if e.ndim != 1 or g.shape != (e.size, 2):
        raise ValueError(f"e_cells must be (n,) and grad_cells (n, 2), got {e.shape}, {g.shape}")
    if not 0 < flank_fraction <= 1:
        raise ValueError(f"flank_fraction must lie in (0, 1], got {flank_fraction}")
    gn = np.hypot(g[:, 0], g[:, 1])
    k = max(1, int(flank_fraction * e.size))
    top = np.argsort(gn)[-k:]
    theta = np.degrees(np.arctan2(np.abs(g[top, 0]), np.abs(g[top, 1])))
    inclination = _weighted_median(theta, gn[top] ** 2)
    e_bg = float(np.median(e))
    e_pk = float(np.percentile(e, 99.5))
    flank = (e > e_bg) & (e < e_pk)
    slope = float(np.median(gn[flank])) if flank.any() else float("nan")
    thickness = (e_pk - e_bg) / slope if slope > 0 else float("nan")
    return BandEstimate(inclination, thickness, e_bg, e_pk, int(k))
