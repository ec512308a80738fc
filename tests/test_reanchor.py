"""Re-anchoring a sliding bag (`fem.reanchor`): the crossing of a target's normal line
with a chain of quadratic facets, and the quantities read there."""

import numpy as np

from soilbag_fenicsx.fem.reanchor import basis, crossings, interpolate


def _circle(R, n, shift=0.0):
    """n quadratic facets on a circle of radius R (m), rotated by ``shift`` (rad): the
    points (n, 3, 2) in the order ends, midpoint, and their angles (n, 3)."""
    th = np.linspace(0.0, 2.0 * np.pi, n + 1)
    angles = np.stack([th[:-1], th[1:], 0.5 * (th[:-1] + th[1:])], axis=1) + shift
    return np.stack([R * np.cos(angles), R * np.sin(angles)], axis=-1), angles - shift


def test_the_basis_is_the_quadratic_lagrange_basis_of_the_facet_points():
    N = basis(np.array([-1.0, 1.0, 0.0, 0.3]))
    assert np.allclose(N[:3], np.eye(3))
    assert np.allclose(N.sum(axis=1), 1.0)
    assert np.allclose(N[3] @ np.array([-1.0, 1.0, 0.0]), 0.3)      # reproduces xi


def test_a_bag_slid_along_a_straight_chain_is_found_exactly():
    """A straight chain slid along itself by 1.3 facets with a quadratic field on it: the
    crossing of each soil point's normal is the point of the bag over it, and the field
    read there is the field of that bag material (exact: quadratic on each facet)."""
    ends = np.linspace(0.0, 0.1, 11)
    a, b = ends[:-1], ends[1:]
    x = np.stack([a, b, 0.5 * (a + b)], axis=1)                       # (10, 3)
    s = 0.013
    curve = np.stack([x + s, np.full_like(x, 2e-6)], axis=-1)         # 2 um above
    field = (x - 0.04) ** 2                                           # of the material
    targets = np.column_stack([x.ravel(), np.zeros(x.size)])
    normals = np.tile([0.0, 1.0], (x.size, 1))
    f, xi, d = crossings(curve, targets, normals, reach=0.05)
    inside = (targets[:, 0] >= s) & (targets[:, 0] <= 0.1)
    assert np.all(f[inside] >= 0) and np.all(f[~inside] < 0)
    material = targets[inside, 0] - s
    assert np.allclose(interpolate(curve, f[inside], xi[inside])[:, 0],
                       targets[inside, 0], atol=1e-15)
    assert np.allclose(interpolate(field[..., None], f[inside], xi[inside])[:, 0],
                       (material - 0.04) ** 2, atol=1e-15)
    assert np.allclose(d[inside], 2e-6, atol=1e-15)


def test_a_bag_rotated_on_a_circle_is_found_to_the_interpolation_error():
    """A circular chain (40 facets, R = 0.1 m) rotated by 0.23 rad (1.5 facets): every
    soil point finds the bag point over it, the material angle read there is the soil
    point's angle less the rotation to the error of the quadratic facets, the normal
    line's crossing on the far side of the circle is not taken."""
    R, n, alpha = 0.1, 40, 0.23
    curve, angles = _circle(R, n, alpha)
    soil, _ = _circle(R, n)
    targets = soil.reshape(-1, 2)
    f, xi, d = crossings(curve, targets, targets / R, reach=0.05)
    assert np.all(f >= 0)
    got = interpolate(angles[..., None], f, xi)[:, 0]
    want = np.arctan2(targets[:, 1], targets[:, 0]) - alpha
    error = np.abs(np.angle(np.exp(1j * (got - want))))
    assert error.max() < 1e-4 and error.max() > 0.0      # measured 1.0e-5 rad
    assert d.max() < 1e-6                                # on the polygon of arcs, not 2R
    # with every facet within reach, the far side's crossing (2R away) is not taken
    f_all, xi_all, _ = crossings(curve, targets, targets / R, reach=1.0)
    assert np.array_equal(f_all, f) and np.allclose(xi_all, xi)
    # no facet with a point within the reach (the nearest is 0.55 mm away): none found
    f_short, _, _ = crossings(curve, targets, targets / R, reach=1e-4)
    assert np.all(f_short < 0)
