"""The geometry of a chain of quadratic facets (`soilbag_fenicsx.fem.boundary_geometry`)
against a rounded rectangle known in closed form: the section of the soilbag, B0 = 0.45,
H0 = 0.1, r = 0.02 m, cut into facets of graded length (along each piece of the boundary
the lengths cycle through 1, 1.2, 1.44, 1.73 times the shortest, so no two neighbours are
alike), their end points and midpoints on the exact curve."""

import math

import numpy as np
import pytest

from soilbag_fenicsx.fem.boundary_geometry import FacetChain, height, height_splines

B0, H0, R = 0.45, 0.10, 0.02
C1 = B0 / 2 - R


def _pieces():
    """The boundary counter-clockwise as (point(u), length) pieces, u in [0, 1]."""
    def line(p, q):
        p, q = np.array(p), np.array(q)
        return (lambda u: p + np.multiply.outer(u, q - p)), float(np.linalg.norm(q - p))

    def arc(c, a0):
        def at(u):
            a = a0 + 0.5 * math.pi * np.asarray(u)
            return np.stack([c[0] + R * np.cos(a), c[1] + R * np.sin(a)], axis=-1)
        return at, 0.5 * math.pi * R

    return [line((-C1, 0), (C1, 0)), arc((C1, R), -0.5 * math.pi),
            line((B0 / 2, R), (B0 / 2, H0 - R)), arc((C1, H0 - R), 0.0),
            line((C1, H0), (-C1, H0)), arc((-C1, H0 - R), 0.5 * math.pi),
            line((-B0 / 2, H0 - R), (-B0 / 2, R)), arc((-C1, R), math.pi)]


def _facets(h, grading=1.2):
    """Facets of about size h, graded along each piece, listed counter-clockwise, with
    the counter-clockwise tangent (the UFL tangent of the outward normal)."""
    a, b, m = [], [], []
    for at, length in _pieces():
        n = max(2, round(length / h))
        w = grading ** (np.arange(n) % 4)
        u = np.concatenate([[0.0], np.cumsum(w) / w.sum()])
        a.append(at(u[:-1])), b.append(at(u[1:])), m.append(at(0.5 * (u[:-1] + u[1:])))
    a, b, m = (np.vstack(v) for v in (a, b, m))
    return a, b, m, b - a


def _dense(ds=2e-5):
    """The exact boundary, counter-clockwise, at spacing ds (m)."""
    out = []
    for at, length in _pieces():
        out.append(at(np.arange(0.0, 1.0, ds / length)))
    return np.vstack(out)


def _exact_height(dense, p, n, s):
    """Height of the exact boundary over the tangent line at p (outward normal n) at s
    (m) along it, on the branch through p where the boundary turns by less than 60
    degrees."""
    t0 = np.array([-n[1], n[0]])
    i0 = int(np.argmin(np.linalg.norm(dense - p, axis=1)))
    idx = (i0 + np.arange(-3000, 3001)) % len(dense)
    q = dense[idx] - p
    along, up = q @ t0, -(q @ n)
    grows = np.diff(along) > 0
    lo = hi = 3000
    while lo > 0 and grows[lo - 1]:
        lo -= 1
    while hi < len(grows) and grows[hi]:
        hi += 1
    return np.interp(s, along[lo:hi + 1], up[lo:hi + 1], left=np.nan, right=np.nan)


def _points(a, b, m):
    """The facets' end points and midpoints with their outward normals (exact)."""
    x = np.vstack([a, b, m])
    f = np.tile(np.arange(len(a)), 3)
    centre = np.column_stack([np.clip(x[:, 0], -C1, C1), np.clip(x[:, 1], R, H0 - R)])
    n = x - centre
    norm = np.linalg.norm(n, axis=1)
    flat = norm < 1e-12
    n[~flat] /= norm[~flat, None]
    return x, n, f


SLIPS = np.array([-15e-3, -10e-3, -5e-3, -1e-3, 1e-3, 5e-3, 10e-3, 15e-3])


@pytest.mark.parametrize("h", [0.01, 0.005, 0.002])
def test_the_height_spline_follows_the_boundary_past_the_ends_of_the_arcs(h):
    """Every facet point's spline against the exact height of the boundary over its
    tangent, at slips up to 15 mm (three quarters of the corner radius): within
    0.2 (h_max / r)^2 of s^2 / 2r (the scale of the height on the arcs; second order in
    the largest facet h_max: measured 0.050, 0.016, 0.0014 of it at h = 1, 0.5, 0.2 cm).
    The circle of the point's own curvature (0 on the flats, 1/r on the arcs, the tie of
    the model before) misses by the whole scale near the ends of the arcs, where the
    boundary under a sliding node turns from an arc into a flat or back."""
    a, b, m, tangent = _facets(h)
    h_max = np.max(np.linalg.norm(b - a, axis=1))
    chain = FacetChain(a, b, m, tangent)
    x, n, f = _points(a, b, m)
    splines = height_splines(chain, x, n, f, reach=0.03)
    dense = _dense()
    exact = np.array([_exact_height(dense, x[i], n[i], SLIPS) for i in range(len(x))])
    assert np.all(np.isfinite(exact[:, [3, 4]]))
    scale = SLIPS**2 / (2 * R)
    ours = np.column_stack([height(*splines, s) for s in SLIPS])
    err = np.nanmax(np.abs(ours - exact), axis=0) / scale
    d = x - np.column_stack([np.clip(x[:, 0], -C1, C1), np.clip(x[:, 1], R, H0 - R)])
    kappa = np.where(np.abs(np.linalg.norm(d, axis=1) - R) < 1e-9, 1.0 / R, 0.0)
    assert np.sum(kappa > 0) > 20
    circle = np.nanmax(np.abs(0.5 * kappa[:, None] * SLIPS**2 - exact), axis=0) / scale
    print(f"h_max {h_max:.4f} m: largest error / (s^2 / 2r)",
          np.array2string(err, precision=4), "circle", np.array2string(circle, precision=3))
    assert np.max(err) < 0.2 * (h_max / R)**2
    assert np.min(circle) > 0.5


def test_the_chain_orients_its_facets_by_the_tangent_and_stops_at_an_open_end():
    """Facets given clockwise with a counter-clockwise tangent give the same splines;
    a chain cut open after the bottom flat ends there: beyond it the height goes on
    straight (the last slope), not around the corner."""
    a, b, m, tangent = _facets(0.01)
    x, n, f = _points(a, b, m)
    ref = height_splines(FacetChain(a, b, m, tangent), x, n, f, reach=0.03)
    got = height_splines(FacetChain(b, a, m, tangent), x, n, f, reach=0.03)
    for s in SLIPS:
        assert np.allclose(height(*got, s), height(*ref, s), atol=1e-12)
    flat = np.flatnonzero(np.isclose(a[:, 1], 0.0) & np.isclose(b[:, 1], 0.0))
    keep = flat                                        # the bottom flat alone
    chain = FacetChain(a[keep], b[keep], m[keep], tangent[keep])
    xo, no, fo = _points(a[keep], b[keep], m[keep])
    no[:] = [0.0, -1.0]
    splines = height_splines(chain, xo, no, fo, reach=0.03)
    assert all(np.allclose(height(*splines, s), 0.0, atol=1e-15) for s in SLIPS)


def test_signed_distance_from_the_chain():
    """Points put at known distances off the exact boundary along its normal (outside
    positive), on the flats, the arcs and at the ends of the arcs: their distance from
    the chain of quadratic facets, to within how far the facets stand off the arcs."""
    a, b, m, tangent = _facets(0.01)
    chain = FacetChain(a, b, m, tangent)
    dense = _dense(1e-3)
    rng = np.random.default_rng(3)
    pick = rng.choice(len(dense), 300, replace=False)
    p = dense[pick]
    centre = np.column_stack([np.clip(p[:, 0], -C1, C1), np.clip(p[:, 1], R, H0 - R)])
    n = p - centre
    flat = np.linalg.norm(n, axis=1) < 1e-12
    n[flat] = np.where(np.isclose(p[flat, 1], 0.0)[:, None], [0.0, -1.0],
                       np.where(np.isclose(p[flat, 1], H0)[:, None], [0.0, 1.0],
                                np.sign(p[flat, 0])[:, None] * np.array([1.0, 0.0])))
    n /= np.linalg.norm(n, axis=1)[:, None]
    off = rng.uniform(-2e-3, 2e-3, len(p))
    got = chain.signed_distance(p + off[:, None] * n)
    # how far the quadratic facets themselves stand off the exact curve
    xi = np.linspace(0.0, 1.0, 101)
    xs, _ = chain._curve(np.repeat(np.arange(len(a)), xi.size), np.tile(xi, len(a)))
    cs = np.column_stack([np.clip(xs[:, 0], -C1, C1), np.clip(xs[:, 1], R, H0 - R)])
    on_arcs = np.abs(np.abs(xs[:, 0]) - C1) > 1e-9
    facets_off = np.max(np.abs(np.linalg.norm(xs - cs, axis=1)[on_arcs & (np.abs(
        xs[:, 1] - 0.5 * H0) > 0.5 * H0 - R)] - R))
    print(f"largest error {np.max(np.abs(got - off)):.2e} m, facets off the arcs by "
          f"{facets_off:.2e} m")
    assert facets_off < 1e-5
    assert np.max(np.abs(got - off)) < 1.5 * facets_off + 1e-12
