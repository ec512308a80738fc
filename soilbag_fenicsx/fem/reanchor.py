"""Re-anchoring a sliding bag onto the soil points it lies over (pure numpy).

A bag tied node to node carries its slip as a relative displacement G from its starting
soil node; after a slip of several facets the bag piece of a facet lies over other
facets. Re-anchoring re-describes the same bag on the soil points it now lies over: for
each target point x_j (a soil boundary point, unit normal n_j) it finds the bag point
whose position crosses the normal line through x_j, on the facet of the bag curve nearest
to x_j, as a facet index and the facet coordinate xi in [-1, 1]; quantities carried by
the bag material (its reference coordinates, its elastic slip, ...) are then read there
with the facet's quadratic basis (`interpolate`).

Facet values are (n_facets, 3, ...) in the order of the points of a DG2 facet cell: the
two ends (xi = -1, +1) and the midpoint (xi = 0).
"""

from __future__ import annotations

import numpy as np

#: targets searched at a time (memory: targets x facets floats per array)
CHUNK = 256


def basis(xi):
    """The quadratic basis at facet coordinates ``xi`` (n,): (n, 3), ends then midpoint."""
    xi = np.asarray(xi, dtype=float)
    return np.stack([0.5 * xi * (xi - 1.0), 0.5 * xi * (xi + 1.0), 1.0 - xi * xi], axis=-1)


def interpolate(values, facet, xi):
    """``values`` (n_facets, 3, ...) at the facet coordinates ``xi`` of facets ``facet``."""
    N = basis(xi)
    v = values[facet]
    return np.einsum("na,na...->n...", N, v)


def crossings(curve, targets, normals, reach):
    """For each target point (m, 2) with unit normal (m, 2): (facet, xi, distance) of the
    point of the quadratic ``curve`` (n_facets, 3, 2; m) that crosses the target's
    normal line, nearest to the target among the facets with a point within ``reach``
    (m) of it. A target without a crossing gets facet -1."""
    curve = np.asarray(curve, dtype=float)
    c0 = curve[:, 2]
    c1 = 0.5 * (curve[:, 1] - curve[:, 0])
    c2 = 0.5 * (curve[:, 0] + curve[:, 1]) - curve[:, 2]
    m = len(targets)
    facet = np.full(m, -1, dtype=np.int64)
    xi_out = np.zeros(m)
    dist_out = np.full(m, np.inf)
    for lo in range(0, m, CHUNK):
        x = targets[lo:lo + CHUNK]
        t = np.column_stack([-normals[lo:lo + CHUNK, 1], normals[lo:lo + CHUNK, 0]])
        near = np.min(np.linalg.norm(curve[None, :, :, :] - x[:, None, None, :], axis=-1),
                      axis=-1) <= reach                                   # (k, n)
        A = t @ c2.T
        B = t @ c1.T
        C = t @ c0.T - np.sum(x * t, axis=1)[:, None]
        roots = []
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = B * B - 4.0 * A * C
            sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
            small = np.abs(A) <= 1e-12 * (np.abs(B) + np.abs(C) + 1e-300)
            linear = np.where(small, -C / B, np.nan)
            # the stable pair of roots of a quadratic
            q = -0.5 * (B + np.copysign(sq, B))
            roots = [linear, np.where(small, np.nan, q / A), np.where(small, np.nan, C / q)]
        best_d = np.full(x.shape[0], np.inf)
        best_f = np.full(x.shape[0], -1, dtype=np.int64)
        best_xi = np.zeros(x.shape[0])
        for r in roots:
            ok = near & np.isfinite(r) & (np.abs(r) <= 1.0 + 1e-9)
            r = np.clip(np.where(ok, r, 0.0), -1.0, 1.0)
            p = (c0[None] + c1[None] * r[..., None] + c2[None] * (r * r)[..., None])
            d = np.where(ok, np.linalg.norm(p - x[:, None, :], axis=-1), np.inf)
            j = np.argmin(d, axis=1)
            dj = d[np.arange(len(j)), j]
            better = dj < best_d
            best_d[better] = dj[better]
            best_f[better] = j[better]
            best_xi[better] = r[np.arange(len(j)), j][better]
        facet[lo:lo + CHUNK] = best_f
        xi_out[lo:lo + CHUNK] = best_xi
        dist_out[lo:lo + CHUNK] = best_d
    return facet, xi_out, dist_out
