"""Shear-band measure on synthetic cell fields with a known band and with the traps of
real soilbag fields: a background trend, loosened corner wedges, thin wedges along the
platens, graded cells, band crossings, no band, a band too narrow for its cells.

The body is the soilbag section, a 40 x 10 cm rectangle with 2 cm corner radii. Cells
are the triangles of a Delaunay triangulation of a jittered grid (with a graded x
spacing for the graded layout), their values the field at the centroid plus noise. A
band of thickness w (m) has a Gaussian excess across its centreline of full width w at
half its height, so w is the known thickness."""

import math

import numpy as np
import pytest
from scipy.spatial import Delaunay

from soilbag_fenicsx.shear_bands import element_sizes, half_excess_width, measure

B, H, R = 0.40, 0.10, 0.02
EXCESS = 1.0          # band excess over the background (field units)


def inside_distance(p):
    """Distance (m) of points inside the rounded rectangle to its boundary (< 0 out)."""
    q = np.abs(p - [0.0, H / 2]) - [B / 2 - R, H / 2 - R]
    outside = np.hypot(np.maximum(q[:, 0], 0), np.maximum(q[:, 1], 0))
    return R - outside - np.minimum(np.maximum(q[:, 0], q[:, 1]), 0.0)


def layout(spacing, graded=False, seed=0):
    """Cells (centroids (n, 2), areas (n,), boundary distances (n,)) of the section.
    Graded: the x spacing grows linearly from spacing/2 (left) to 3 spacing/2 (right)."""
    rng = np.random.default_rng(seed)
    xi = np.arange(-1.0, 1.0 + 1e-9, 2 * spacing / B)
    x = B / 2 * (((2 + xi) ** 2 - 1) / 4 - 1) if graded else B / 2 * xi
    y = np.arange(0.0, H + 1e-9, spacing)
    X, Y = np.meshgrid(x, y)
    dx = np.gradient(x)[None, :] * np.ones_like(X)
    P = np.column_stack([(X + rng.uniform(-0.3, 0.3, X.shape) * dx).ravel(),
                         (Y + rng.uniform(-0.3, 0.3, X.shape) * spacing).ravel()])
    t = np.linspace(0, 1, 4 * int((B + H) / spacing))
    rim = np.column_stack([np.interp(t, [0, .25, .5, .75, 1], [-B, B, B, -B, -B]) / 2,
                           np.interp(t, [0, .25, .5, .75, 1], [0, 0, H, H, 0])])
    c = np.clip(rim, [-B / 2 + R, R], [B / 2 - R, H - R])       # project on the boundary
    d = rim - c
    nd = np.hypot(d[:, 0], d[:, 1])
    rim = np.where(nd[:, None] > R, c + d / np.maximum(nd, 1e-12)[:, None] * R, rim)
    P = np.vstack([P[inside_distance(P) > 0.3 * spacing], rim])
    tri = Delaunay(P)
    v = P[tri.simplices]
    cen = v.mean(axis=1)
    e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    keep = (inside_distance(cen) > 0) & (area > 0)
    return cen[keep], area[keep], inside_distance(cen[keep])


def band_excess(p, lines, width):
    """Gaussian ridges of full width ``width`` at half height along straight lines
    (x at the bottom, x at the top of the section); the largest where they cross."""
    g = np.zeros(len(p))
    for xb, xt in lines:
        u = np.array([xt - xb, H]) / math.hypot(xt - xb, H)
        d = (p - [xb, 0.0]) @ np.array([-u[1], u[0]])
        g = np.maximum(g, np.exp(-4 * math.log(2) * (d / width) ** 2))
    return EXCESS * g


def line(x_mid, angle, family=1):
    """(x bottom, x top) of a band through (x_mid, H/2) at ``angle`` (deg) to the
    platens, rising to the right (family 1) or to the left (family -1)."""
    half = family * H / math.tan(math.radians(angle)) / 2
    return (x_mid - half, x_mid + half)


def trend(p):
    """Background rising by 2 EXCESS across the length."""
    return 0.2 + 2 * EXCESS * (p[:, 0] / B + 0.5)


def corner_wedges(p):
    """Loosened corner wedges: radial sectors (+-15 deg about the corner bisector) from
    3 cm inside each corner arc centre out to the boundary, 3 EXCESS at the boundary."""
    out = np.zeros(len(p))
    for sx in (-1, 1):
        for sy in (-1, 1):
            centre = np.array([sx * (B / 2 - R), H / 2 + sy * (H / 2 - R)])
            axis = np.array([sx, sy]) / math.sqrt(2)
            apex = centre - 0.03 * axis
            r = p - apex
            rn = np.hypot(r[:, 0], r[:, 1])
            cosang = (r @ axis) / np.maximum(rn, 1e-12)
            sector = cosang > math.cos(math.radians(15))
            out = np.maximum(out, np.where(sector, 3 * EXCESS * np.clip(rn / (0.03 + R), 0, 1),
                                           0.0))
    return out


def platen_wedges(p):
    """Thin loosened wedges along both platens: 3 EXCESS at the platen, down to zero at
    6 mm from it at mid-length and at the platen ends."""
    depth = 0.006 * (1 - np.abs(p[:, 0]) / (B / 2))
    d = np.minimum(p[:, 1], H - p[:, 1])
    return 3 * EXCESS * np.clip(1 - d / np.maximum(depth, 1e-9), 0, 1)


def field(p, rng, lines=(), width=0.0, traps=(), noise=0.03):
    f = 0.2 + band_excess(p, lines, width) if lines else np.full(len(p), 0.2)
    for trap in traps:
        f = f + trap(p)
    return f + noise * EXCESS * rng.standard_normal(len(p))


UNSTRUCTURED = layout(0.002)
GRADED = layout(0.002, graded=True, seed=1)

# (name, layout, band lines, width m, traps, known inclination deg)
CASES = [
    ("trend, 53 deg", UNSTRUCTURED, [line(0.03, 53)], 0.012, [trend], 53.0),
    ("corner wedges, 45 deg, other family", UNSTRUCTURED, [line(-0.05, 45, -1)], 0.011,
     [corner_wedges], 45.0),
    ("platen wedges, 60 deg", UNSTRUCTURED, [line(0.0, 60)], 0.010, [platen_wedges], 60.0),
    ("graded cells and trend, 35 deg", GRADED, [line(0.02, 35, -1)], 0.014, [trend], 35.0),
    ("zig-zag crossings, 53 deg, all traps", UNSTRUCTURED,
     [line(-0.11, 53), line(-0.11, 53, -1), line(0.04, 53), line(0.04, 53, -1)], 0.012,
     [trend, corner_wedges, platen_wedges], 53.0),
    ("graded zig-zag, 60 deg", GRADED,
     [line(-0.06, 60), line(0.06, 60, -1)], 0.010, [corner_wedges, platen_wedges], 60.0),
]


@pytest.mark.parametrize("name, cells, lines, width, traps, angle", CASES,
                         ids=[c[0] for c in CASES])
def test_measures_the_known_band(name, cells, lines, width, traps, angle):
    p, a, bd = cells
    rng = np.random.default_rng(7)
    res = measure(p, a, field(p, rng, lines, width, traps), bd)
    assert res.resolved, res.reason
    assert abs(res.inclination_deg - angle) < 2.0
    assert res.thickness == pytest.approx(width, rel=0.2)
    assert res.boundary_layer >= width          # the boundary layer is left out


def test_every_segment_of_a_zigzag_is_found_and_folded():
    """Four segments, both families: each gives the known inclination."""
    p, a, bd = UNSTRUCTURED
    lines = [line(-0.11, 53), line(-0.11, 53, -1), line(0.04, 53), line(0.04, 53, -1)]
    res = measure(p, a, field(p, np.random.default_rng(3), lines, 0.012), bd)
    good = [s for s in res.segments if s.resolved]
    assert len(good) == 4
    assert all(abs(s.inclination_deg - 53.0) < 2.0 for s in good)
    directions = sorted(round(s.direction_deg) for s in good)
    assert directions[0] < 90 < directions[-1]                  # both families


def test_smooth_field_has_no_band():
    """A broad bump on a trend with corner and platen wedges: no band."""
    p, a, bd = UNSTRUCTURED
    rng = np.random.default_rng(5)
    bump = EXCESS * np.exp(-((p[:, 0] / 0.08) ** 2 + ((p[:, 1] - H / 2) / 0.04) ** 2))
    res = measure(p, a, field(p, rng, traps=[trend, corner_wedges, platen_wedges]) + bump, bd)
    assert not res.resolved
    assert res.reason
    assert math.isnan(res.thickness) and math.isnan(res.inclination_deg)


def test_band_too_narrow_for_its_cells_is_not_resolved():
    """A band 2.5 element sizes thick is found but not resolved."""
    p, a, bd = UNSTRUCTURED
    h = float(np.median(element_sizes(a)))
    res = measure(p, a, field(p, np.random.default_rng(2), [line(0.0, 53)], 2.5 * h), bd)
    assert not res.resolved
    assert "element sizes" in res.reason
    # the same band on cells half as large is resolved
    p2, a2, bd2 = layout(0.001)
    res2 = measure(p2, a2, field(p2, np.random.default_rng(2), [line(0.0, 53)], 2.5 * h), bd2)
    assert res2.resolved, res2.reason
    assert res2.thickness == pytest.approx(2.5 * h, rel=0.2)


def test_profile_width_over_a_sloping_background():
    """1D: full width at half the excess over a linear background, two-sided in the
    interior, one-sided (not doubled) on the profile end."""
    s = np.linspace(0.0, 0.04, 401)
    w = 0.004
    bg = 3.0 + 25.0 * s
    v = bg + np.exp(-4 * math.log(2) * ((s - 0.02) / w) ** 2)
    pw = half_excess_width(s, v)
    assert pw.width == pytest.approx(w, rel=0.01)
    assert pw.centre == pytest.approx(0.02, abs=1e-4)
    assert pw.excess == pytest.approx(1.0, rel=0.01)
    assert pw.closed == (True, True)
    edge = half_excess_width(s, bg + np.exp(-4 * math.log(2) * (s / w) ** 2))
    assert edge.width == pytest.approx(w / 2, rel=0.02)
    assert edge.closed == (False, True)
    flat = half_excess_width(s, bg)
    assert math.isnan(flat.width)


def test_bad_input():
    with pytest.raises(ValueError, match="areas"):
        measure(np.zeros((3, 2)), np.ones(2), np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match="ascending"):
        half_excess_width([0.0, 2.0, 1.0], [0.0, 1.0, 0.0])


def test_a_band_lost_when_measured_again_is_reported(monkeypatch):
    """A candidate whose ridge is found on the first pass but not when the bands are
    measured again without each other's cells: the measure says why, the lost band
    among its segments (it had dropped it, and with no other candidate left it raised
    an IndexError at the end of a soilbag run at sigma_limit)."""
    import dataclasses

    from soilbag_fenicsx import shear_bands

    p, a, bd = UNSTRUCTURED
    values = field(p, np.random.default_rng(7), [line(0.0, 60)], 0.010, [])
    candidates, measure_segment = shear_bands._line_candidates, shear_bands._measure_segment
    monkeypatch.setattr(shear_bands, "_line_candidates",
                        lambda *args: candidates(*args)[:1])     # the band's line only
    first = []

    def lost_when_measured_again(*args):
        seg = measure_segment(*args)
        if not first:
            first.append(seg)
            return seg
        return dataclasses.replace(seg, thickness=math.nan, resolved=False,
                                   reason="no ridge when measured again")

    monkeypatch.setattr(shear_bands, "_measure_segment", lost_when_measured_again)
    res = measure(p, a, values, bd)
    assert math.isfinite(first[0].thickness)              # found on the first pass
    assert not res.resolved
    assert res.reason == "no ridge when measured again"
    assert len(res.segments) == 1
