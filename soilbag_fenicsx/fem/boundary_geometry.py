"""Geometry of a chain of quadratic facets (the P2 geometry of the bag's facets): the
height of the chain over the tangent line at a point, as a quadratic spline, and the
signed distance of points from the chain.

A bag node that slides by s along the tangent of its soil node stands off the boundary by
the height f(s) of the boundary over that tangent line (m, > 0 where the boundary bends
away from the tangent, towards the inside of a convex soil). This module tabulates f for
every point of the chain from the geometry alone, so that the coupling can use it as a
fixed function of s (no search at run time):

    f(s) = sum_k J+_k <s - S+_k>^2 / 2 + sum_k J-_k <-s - S-_k>^2 / 2,   <x> = max(x, 0),

a quadratic spline on each side of the point (+ along the tangent t0, - against it), C1,
with knots S_k at the facet ends and midpoints met along the chain (their tangential
coordinate) and curvature jumps J_k (1/m). On each piece between two knots the curvature
is the change of the slope f' = tan(angle of the boundary to t0) from the one knot to the
next over their distance, so f' is exact at the knots and linear between them (f to
O(h^2 f''')).
The walk along the chain stops at ``reach`` (m, along t0), where the boundary turns by
more than `MAX_TURN` against t0 (the height over the tangent line stops being a function
of s there) or at the end of an open chain; beyond the last knot f goes on straight.
Knots whose jump is below ``1e-6`` times the largest curvature of the chain are dropped
(the flats).

`FacetChain.signed_distance` measures what such a fixed function leaves out: the distance
of points (the bag nodes) from the chain of the current boundary, found by a search over
all facets, against which the gap of the tie can be checked. Pure numpy: the coupling
gathers the facets and calls these.
"""

from __future__ import annotations

import math

import numpy as np

#: the largest turn of the boundary against the point's tangent the walk follows (rad)
MAX_TURN = math.radians(60.0)
#: rounding of the facet end coordinates that identifies shared vertices (m)
VERTEX_ROUNDING = 1e-9


def _key(x):
    """A point (m) as a hashable key, rounded to `VERTEX_ROUNDING`."""
    return tuple(np.round(np.asarray(x) / VERTEX_ROUNDING).astype(np.int64))


class FacetChain:
    """Quadratic facets (end points a, b and midpoint m, (n, 2) each, m) joined at their
    shared end points into a chain oriented along ``tangent`` (n, 2: a tangent of each
    facet, any length, its sign chooses the direction)."""

    def __init__(self, a, b, m, tangent):
        a, b, m = (np.asarray(v, dtype=float).copy() for v in (a, b, m))
        flip = np.sum((b - a) * np.asarray(tangent), axis=1) < 0.0
        a[flip], b[flip] = b[flip].copy(), a[flip].copy()
        self.a, self.b, self.m = a, b, m
        every = np.arange(len(a))
        self.t_a = self._curve(every, np.zeros(len(a)))[1]
        self.t_b = self._curve(every, np.ones(len(a)))[1]
        starts = {_key(x): i for i, x in enumerate(a)}
        ends = {_key(x): i for i, x in enumerate(b)}
        self.next = np.array([starts.get(_key(x), -1) for x in b])
        self.prev = np.array([ends.get(_key(x), -1) for x in a])
        self._by_midpoint = {_key(x): i for i, x in enumerate(m)}
        kappa = np.abs(np.sum((self.t_b - self.t_a)
                              * np.column_stack([-self.t_a[:, 1], self.t_a[:, 0]]), axis=1))
        self.largest_curvature = float(np.max(kappa / np.linalg.norm(b - a, axis=1),
                                              initial=0.0))

    def facets_of(self, midpoints):
        """Indices in the chain of the facets with these ``midpoints`` (n, 2, m)."""
        return np.array([self._by_midpoint[_key(x)] for x in midpoints], dtype=np.int64)

    def _knot(self, f, at_midpoint, forward):
        """The knots of facets ``f`` (n,) met walking along the chain (``forward`` along
        its orientation, or against it): the midpoint (``at_midpoint``) or the end the
        walk leaves the facet by, the chain's unit tangent there in the walk's direction
        (at an end the mean of the two facets' end tangents), and the facet the walk
        goes on to (-1 at the end of an open chain)."""
        unit = (lambda v: v / np.linalg.norm(v, axis=1)[:, None])
        if forward:
            f_next, end, t_end = self.next[f], self.b[f], self.t_b[f]
            t_other = self.t_a[np.maximum(f_next, 0)]
        else:
            f_next, end, t_end = self.prev[f], self.a[f], -self.t_a[f]
            t_other = -self.t_b[np.maximum(f_next, 0)]
        t_other = np.where((f_next >= 0)[:, None], t_other, t_end)
        sign = 1.0 if forward else -1.0
        mid = at_midpoint[:, None]
        x = np.where(mid, self.m[f], end)
        t = np.where(mid, unit(sign * (self.b[f] - self.a[f])), unit(t_end + t_other))
        return x, t, f_next

    def sides(self, p, t0, nu, facets, forward, reach, max_knots=None):
        """(knots S, jumps J), (n, K) padded with zero jumps, of the height splines of
        points ``p`` (n, 2) on ``facets`` (n,) along their tangents ``t0`` (forward) or
        against them, ``nu`` the unit normals towards the inside: all points walk the
        chain's knots together, each from its own facet's midpoint, until its walk stops
        (module docstring). At most ``max_knots`` knots a point (beyond the last of them
        the spline goes straight on: its reach is shorter)."""
        n = len(p)
        d0 = t0 if forward else -t0
        f = np.asarray(facets, dtype=np.int64).copy()
        start = f.copy()
        at_midpoint = np.ones(n, dtype=bool)
        walking = np.ones(n, dtype=bool)
        s_prev, slope_prev, c_prev = np.zeros(n), np.zeros(n), np.zeros(n)
        S, J = [], []
        behind = 1e-12 * max(reach, 1.0)
        while walking.any():
            x, t, f_next = self._knot(f, at_midpoint, forward)
            s = np.sum((x - p) * d0, axis=1)
            along = np.sum(t * d0, axis=1)
            ahead = walking & (s > behind)           # not the point itself, or behind it
            stop = ahead & ((along < math.cos(MAX_TURN)) | (s_prev >= reach))
            walking &= ~stop
            take = ahead & ~stop
            with np.errstate(divide="ignore", invalid="ignore"):
                slope = np.sum(t * nu, axis=1) / along
                c = (slope - slope_prev) / (s - s_prev)
            S.append(np.where(take, s_prev, np.nan))
            J.append(np.where(take, c - c_prev, np.nan))
            s_prev = np.where(take, s, s_prev)
            slope_prev = np.where(take, slope, slope_prev)
            c_prev = np.where(take, c, c_prev)
            leaving = ~at_midpoint
            walking &= ~(leaving & ((f_next < 0) | (f_next == start)))
            f = np.where(leaving & (f_next >= 0), f_next, f)
            at_midpoint = ~at_midpoint
        # straight on beyond the last knot (for a point with any knot)
        S, J = np.column_stack(S + [s_prev]), np.column_stack(J + [-c_prev])
        J[~np.any(np.isfinite(J[:, :-1]), axis=1), -1] = np.nan
        keep = np.isfinite(J) & (np.abs(np.nan_to_num(J)) > 1e-6 * self.largest_curvature)
        order = np.argsort(~keep, axis=1, kind="stable")     # the kept knots first
        S = np.take_along_axis(np.where(keep, S, 0.0), order, axis=1)
        J = np.take_along_axis(np.where(keep, J, 0.0), order, axis=1)
        count = keep.sum(axis=1)
        K = max(1, int(count.max(initial=0)))
        if max_knots is not None and K > max_knots:
            over = count > max_knots
            J[over, max_knots - 1] = -np.sum(J[over, :max_knots - 1], axis=1)
            K = max_knots
        return S[:, :K], J[:, :K]

    def _curve(self, f, xi):
        """Points and unit tangents of facets ``f`` at parameters ``xi`` (same shape)."""
        a, b, m = self.a[f], self.b[f], self.m[f]
        x = ((1 - xi) * (1 - 2 * xi))[:, None] * a + (xi * (2 * xi - 1))[:, None] * b \
            + (4 * xi * (1 - xi))[:, None] * m
        t = (4 * xi - 3)[:, None] * a + (4 * xi - 1)[:, None] * b + (4 - 8 * xi)[:, None] * m
        return x, t / np.linalg.norm(t, axis=1)[:, None]

    def signed_distance(self, points, samples=16, iterations=4):
        """Distance (m) of ``points`` (n, 2) from the chain, > 0 on the side the chain's
        normal n = (t2, -t1) points to (outside for a chain oriented as the UFL tangent of
        an outward normal): the nearest of ``samples`` points per facet, then Newton
        iterations of the projection onto that facet and its neighbours (parameter
        clipped to the facet)."""
        from scipy.spatial import cKDTree

        points = np.asarray(points, dtype=float)
        n_f = len(self.a)
        xi = (np.arange(samples) + 0.5) / samples
        sx, _ = self._curve(np.repeat(np.arange(n_f), samples), np.tile(xi, n_f))
        _, nearest = cKDTree(sx).query(points)
        f0 = nearest // samples
        best = np.full(len(points), np.inf)
        out = np.zeros(len(points))
        for f in (f0, self.prev[f0], self.next[f0]):
            ok = f >= 0
            f = np.where(ok, f, f0)
            u = (nearest % samples + 0.5) / samples * (f == f0) + 0.5 * (f != f0)
            for _ in range(iterations):
                x, t = self._curve(f, u)
                d = np.linalg.norm(self.b[f] - self.a[f], axis=1)
                u = np.clip(u + np.sum((points - x) * t, axis=1) / d, 0.0, 1.0)
            x, t = self._curve(f, u)
            r = points - x
            dist = np.linalg.norm(r, axis=1)
            closer = ok & (dist < best)
            best[closer] = dist[closer]
            out[closer] = (r[:, 0] * t[:, 1] - r[:, 1] * t[:, 0])[closer]
        return out


def height_splines(chain, points, normals, facets, reach, max_knots=None):
    """Height splines of ``points`` (n, 2, m) with outward unit ``normals`` (n, 2) on the
    chain's ``facets`` (n,) (module docstring): arrays S+, J+, S-, J- (n, K) padded with
    zero jumps, K the most knots of a side (at least 1; at most ``max_knots``, where a
    side's walk then stops short of ``reach``)."""
    points, normals = np.asarray(points, dtype=float), np.asarray(normals, dtype=float)
    t0 = np.column_stack([-normals[:, 1], normals[:, 0]])
    out = [chain.sides(points, t0, -normals, facets, forward, reach, max_knots)
           for forward in (True, False)]
    K = max(S.shape[1] for S, _ in out)
    return tuple(np.pad(a, ((0, 0), (0, K - a.shape[1]))) for side in out for a in side)


def height(S_plus, J_plus, S_minus, J_minus, s):
    """f(s) of the splines (m; ``s`` (n,) or scalar, m): the numpy form of the coupling's
    UFL expression, for checks."""
    s = np.asarray(s, dtype=float)[..., None]
    up = np.maximum(s - S_plus, 0.0)
    down = np.maximum(-s - S_minus, 0.0)
    return 0.5 * np.sum(J_plus * up**2 + J_minus * down**2, axis=-1)
