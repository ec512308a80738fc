"""Shear-band inclination and thickness measured on a cell field (pure numpy/scipy).

Definitions (the same in 1D and 2D): a band is a ridge of a scalar localization field
(by default the norm of the deviatoric strain rate of the last increment, as the thesis;
or the accumulated deviatoric strain, or the void ratio). Its **thickness** is the full
width of the zone where the field's excess over a locally fitted background is at least
half the excess at the ridge (`half_excess_width`). Its **inclination** is the angle of
its centreline to the platens (the x1 axis), folded into [0, 90] degrees, so both
families of a zig-zag pattern count alike; the centreline is the straight line through
the band's mid-points at the top and at the bottom of the interior strip, as the thesis
measures it.

1D profile (`half_excess_width`; positions s, values v, optional weights):

1. the ridge starts at the largest value, the zone at the half-range zone around it;
2. the background is a straight line fitted (weighted least squares) to the flanks, the
   points between ``flank[0]`` and ``flank[1]`` times the current width (twice the width
   of a one-sided zone) from the ridge;
3. the ridge moves to the largest excess (v - background) in the zone, and the width is
   the length of the connected zone around it where the excess is at least half its
   value at the ridge (linear between points; a zone that reaches an end of the
   profile, a band on a boundary, is one-sided and not doubled);
4. steps 2-3 repeat until the width settles.

2D (`measure`; cell centroids in the current configuration, cell areas, the field per
cell and each cell's distance to the nearest boundary):

1. **Boundary layer.** Cells closer than ``boundary_layer`` to the boundary (default a
   tenth of the height of the body, raised to 1.5 band widths once the band is measured)
   are left out: the thin wedges along the platens and the loosened corner wedges lie
   there. The interior strip runs from that distance above the lowest to that distance
   below the highest centroid.
2. **Ridge search (a Radon transform of the strip).** The field is sampled on a square
   raster (pixel half the smallest-quartile element size; a pixel takes the value of the
   nearest centroid, so raster statistics are per unit area, and it is void outside the
   cells and in the boundary layer). Every straight line from a point on the bottom to a
   point on the top of the strip, at least ``min_angle`` off the platens, is scored by
   the ``line_quantile`` of the field along it (lines more than a tenth void are
   skipped). A band covers its whole line; a wedge, a crossing band or a platen layer
   covers a part and does not raise the quantile. For each direction, the score minus
   its running median across the strip (window: the strip height) is the line's excess,
   which removes a background trend. Lines are taken greedily by excess, each
   suppressing the lines that share its band, down to ``min_relative_excess`` of the
   first.
3. **Centreline and profile per segment, on the cells.** The candidates are measured
   strongest first; one that runs within 30 degrees of a band already found and within
   two of its thicknesses over half its length is that band. The profile of a segment
   uses the cells of the strip within 4.2 widths of its centreline and more than two
   thicknesses away from the centreline of every other band found (band crossings).
   The background is a plane in (along, across) fitted by area-weighted least squares
   to the flank cells (1.5 to 4 widths off the centreline), refitted without the cells
   more than three robust standard deviations off it; outside the band core those
   cells (wedges) are left out of the profile too. The excess over the plane, binned by
   the distance across (bins of a tenth of the width, area-weighted means), gives the
   width by `half_excess_width`, first on a window of half the strip height, then on
   its own 4.2 widths until it settles. The centreline is then refitted until it
   settles (at most six times): 4 to 12 pieces about two widths long give their zone
   mid-points at their area-weighted mean position along the band, and a weighted
   straight-line fit of these moves and turns it. Once all are found, every band is measured again
   twice without the cells of all the others.
4. **Resolved** (reason otherwise): a segment is a band if its half-excess zone is closed
   on both sides inside the window, its excess is at least ``min_snr`` times the
   scatter of the background fit, and it is at least ``min_aspect`` times longer (inside
   the strip) than thick; it is resolved if it is also at least ``min_elements`` element
   sizes thick. The element size of a cell is the side of the equilateral triangle of its
   area, sqrt(4 A / sqrt 3) (the mesh size h of a triangulation); the band's is the
   area-weighted median over its profile cells. The result gives the median inclination
   and thickness of the resolved segments, and every segment.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class ProfileWidth:
    """Half-excess width of a 1D profile (lengths in the units of the positions)."""

    width: float          # full width at half the excess (nan without a ridge)
    centre: float         # mid-point of the half-excess zone
    peak: float           # position of the ridge (largest value)
    excess: float         # value minus background at the ridge
    background: float     # fitted background at the ridge
    scatter: float        # weighted rms of the background fit on the flanks
    closed: tuple         # (lower side, upper side): the zone ends inside the profile


@dataclass(frozen=True)
class Segment:
    """One straight band segment: centreline through ``centre`` (m) at
    ``direction_deg`` to the x1 axis (0-180, before folding), thickness (m)."""

    centre: tuple
    direction_deg: float
    inclination_deg: float    # folded into [0, 90]
    thickness: float
    excess: float             # field units
    background: float
    element_size: float       # m
    length: float             # m, inside the interior strip
    resolved: bool
    reason: str


@dataclass(frozen=True)
class ShearBands:
    """Result of `measure`: median inclination (degrees, [0, 90]) and thickness (m) of
    the resolved segments (nan if none), ``reason`` why not resolved ('' if resolved)."""

    resolved: bool
    reason: str
    inclination_deg: float
    thickness: float
    element_size: float       # m, of the segments reported (median)
    boundary_layer: float     # m, left out
    segments: tuple           # every candidate `Segment`, strongest first

    def describe(self, d50=None) -> str:
        """One line for summaries (thickness also in d50 if ``d50`` (m) is given)."""
        if not self.resolved:
            return f"not resolved: {self.reason}"
        t = f"{self.thickness * 1e3:.1f} mm"
        if d50:
            t += f" = {self.thickness / d50:.1f} d50"
        return (f"inclination {self.inclination_deg:.1f} deg, thickness {t} "
                f"({self.element_size * 1e3:.1f} mm elements, "
                f"{sum(s.resolved for s in self.segments)} segments)")


def element_sizes(areas) -> np.ndarray:
    """Element size (m) of cells of area ``areas`` (m^2): the side of the equilateral
    triangle of the same area."""
    return np.sqrt(4.0 * np.asarray(areas, dtype=float) / math.sqrt(3.0))


def _wquantile(values, weights, q):
    order = np.argsort(values)
    c = np.cumsum(weights[order])
    return float(values[order][min(np.searchsorted(c, q * c[-1]), c.size - 1)])


def _zone(s, ex, i, level):
    """Ends of the connected zone around index i where ex >= level (linear between
    points) and whether each end lies inside the profile."""
    below = np.flatnonzero(ex[:i] < level)
    if below.size:
        j = below[-1]
        lo = s[j] + (level - ex[j]) / (ex[j + 1] - ex[j]) * (s[j + 1] - s[j])
    else:
        lo = s[0]
    above = np.flatnonzero(ex[i + 1:] < level)
    if above.size:
        j = i + above[0]
        hi = s[j] + (ex[j] - level) / (ex[j] - ex[j + 1]) * (s[j + 1] - s[j])
    else:
        hi = s[-1]
    return lo, hi, (below.size > 0, above.size > 0)


def half_excess_width(s, v, weights=None, flank=(1.5, 4.0), near=None,
                      iterations=30) -> ProfileWidth:
    """Full width at half the excess of the profile v(s) over a straight background
    fitted to its flanks (definition in the module docstring). ``s`` (n,) ascending,
    ``v`` (n,), ``weights`` (n,) of the background fit (default 1); ``near`` (position,
    radius): the ridge is the largest value within radius of position (default: the
    largest value)."""
    s = np.asarray(s, dtype=float)
    v = np.asarray(v, dtype=float)
    w = np.ones_like(s) if weights is None else np.asarray(weights, dtype=float)
    if s.ndim != 1 or v.shape != s.shape or w.shape != s.shape:
        raise ValueError(f"s, v and weights must be (n,), got {s.shape}, {v.shape}, {w.shape}")
    if s.size > 1 and np.any(np.diff(s) <= 0):
        raise ValueError("s must be strictly ascending")
    nan = math.nan
    if s.size < 3 or not v.max() > v.min():
        return ProfileWidth(nan, nan, nan, 0.0, nan, nan, (False, False))
    if near is None:
        i = int(np.argmax(v))
    else:
        cand = np.flatnonzero(np.abs(s - near[0]) <= near[1])
        if not cand.size:
            return ProfileWidth(nan, nan, nan, 0.0, nan, nan, (False, False))
        i = int(cand[np.argmax(v[cand])])
    lo, hi, closed = _zone(s, v, i, 0.5 * (v.max() + v.min()))
    width = hi - lo
    bg_line = np.zeros(2)
    scatter = nan
    for _ in range(iterations):
        d = np.abs(s - s[i])
        scale = width if closed[0] == closed[1] else 2.0 * width    # one-sided: half a band
        fl = (d >= flank[0] * scale) & (d <= flank[1] * scale)
        if fl.sum() < 3 or np.ptp(s[fl]) == 0:
            return ProfileWidth(nan, nan, float(s[i]), nan, nan, nan, (False, False))
        bg_line = np.polyfit(s[fl], v[fl], 1, w=np.sqrt(w[fl]))
        res = v[fl] - np.polyval(bg_line, s[fl])
        scatter = float(np.sqrt(np.average(res**2, weights=w[fl])))
        ex = v - np.polyval(bg_line, s)
        zone = np.flatnonzero((s >= lo) & (s <= hi))
        if zone.size:
            i = int(zone[np.argmax(ex[zone])])
        if not ex[i] > 0:
            return ProfileWidth(nan, nan, float(s[i]), float(ex[i]),
                                float(np.polyval(bg_line, s[i])), scatter, (False, False))
        lo, hi, closed = _zone(s, ex, i, 0.5 * ex[i])
        new = hi - lo
        if abs(new - width) <= 1e-6 * width:
            width = new
            break
        width = new
    return ProfileWidth(float(width), float(0.5 * (lo + hi)), float(s[i]),
                        float(v[i] - np.polyval(bg_line, s[i])),
                        float(np.polyval(bg_line, s[i])), scatter, closed)


@dataclass(frozen=True)
class _Strip:
    y_b: float
    y_t: float
    valid: np.ndarray     # cells outside the boundary layer


def _raster(points, h, values, valid, pixel):
    lo, hi = points[valid].min(axis=0), points[valid].max(axis=0)
    xs = np.arange(lo[0], hi[0] + pixel, pixel)
    ys = np.arange(lo[1], hi[1] + pixel, pixel)
    X, Y = np.meshgrid(xs, ys)
    d, k = cKDTree(points).query(np.column_stack([X.ravel(), Y.ravel()]))
    img = np.where(valid[k] & (d <= h[k]), values[k], np.nan)
    return xs, ys, img.reshape(ys.size, xs.size)


def _running_median(row, n):
    """Median over a centred window of n entries, ignoring nan (nan where the entry is).

    The windows are sorted with their nan last; the median of the k finite entries of a
    window is then the mean of its entries (k - 1) // 2 and k // 2 (no masked arrays)."""
    half = n // 2
    pad = np.pad(row, half, constant_values=np.nan)
    srt = np.sort(np.lib.stride_tricks.sliding_window_view(pad, 2 * half + 1), axis=1)
    k = np.isfinite(srt).sum(axis=1)
    lo = np.take_along_axis(srt, np.maximum(k - 1, 0)[:, None] // 2, axis=1)[:, 0]
    hi = np.take_along_axis(srt, (k // 2)[:, None], axis=1)[:, 0]
    return np.where(np.isfinite(row), 0.5 * (lo + hi), np.nan)


def _line_candidates(points, h, values, strip, pixel, min_angle, line_quantile,
                     min_relative_excess, max_bands):
    """Candidate lines (x at the bottom, x at the top of the strip, width guess in x1)
    by the raster Radon search of the module docstring, strongest first."""
    xs, ys, img = _raster(points, h, values, strip.valid, pixel)
    rows = np.flatnonzero((ys >= strip.y_b) & (ys <= strip.y_t))
    if rows.size < 3:
        return []
    height = strip.y_t - strip.y_b
    frac = (ys[rows] - strip.y_b) / height - 0.5
    dmax = height / math.tan(math.radians(min_angle))
    dxs = np.arange(-dmax, dmax + pixel / 2, pixel)
    cs = xs
    score = np.full((dxs.size, cs.size), np.nan)
    for j, dx in enumerate(dxs):
        col = np.rint((cs[:, None] + frac[None, :] * dx - xs[0]) / pixel).astype(int)
        inside = (col >= 0) & (col < xs.size)
        vals = np.where(inside, img[rows[None, :], np.clip(col, 0, xs.size - 1)], np.nan)
        n_ok = np.isfinite(vals).sum(axis=1)
        srt = np.sort(vals, axis=1)
        k = np.clip(np.floor(line_quantile * (n_ok - 1)).astype(int), 0, rows.size - 1)
        q = np.take_along_axis(srt, k[:, None], axis=1)[:, 0]
        score[j] = np.where(n_ok >= 0.9 * rows.size, q, np.nan)
    window = max(3, int(round(height / pixel)))
    excess = score - np.array([_running_median(r, window) for r in score])
    excess[~np.isfinite(excess)] = -np.inf
    found = []
    first = None
    while len(found) < max_bands:
        j, i = np.unravel_index(int(np.argmax(excess)), excess.shape)
        top = excess[j, i]
        if not np.isfinite(top) or top <= 0 or (first is not None and
                                                 top < min_relative_excess * first):
            break
        first = top if first is None else first
        row = score[j]
        ok = np.isfinite(row) & (np.abs(cs - cs[i]) <= height / 2)
        prof = half_excess_width(cs[ok], row[ok], near=(cs[i], 2 * pixel))
        wc = prof.width if math.isfinite(prof.width) else 4 * pixel
        wc = max(wc, 3 * pixel)
        xb, xt = cs[i] - dxs[j] / 2, cs[i] + dxs[j] / 2
        found.append((xb, xt, wc))
        XB = cs[None, :] - dxs[:, None] / 2
        XT = cs[None, :] + dxs[:, None] / 2
        excess[(np.abs(XB - xb) < 1.5 * wc) & (np.abs(XT - xt) < 1.5 * wc)] = -np.inf
    return found


def _binned_profile(s, values, areas, width, half_window):
    """Area-weighted means of ``values`` in bins of a tenth of ``width`` of the normal
    distance s within |s| <= half_window: (bin centres, means, bin areas)."""
    nb = max(8, int(math.ceil(2 * half_window / (0.1 * width))))
    edges = np.linspace(-half_window, half_window, nb + 1)
    k = np.digitize(s, edges) - 1
    ok = (k >= 0) & (k < nb)
    a = np.bincount(k[ok], areas[ok], nb)
    av = np.bincount(k[ok], areas[ok] * values[ok], nb)
    filled = a > 0
    centres = 0.5 * (edges[1:] + edges[:-1])
    return centres[filled], av[filled] / a[filled], a[filled]


def _measure_segment(points, areas, h, values, strip, line, others, opts):
    """Refit the centreline and measure the thickness of one candidate line (p0, u,
    width guess) on the cells, leaving out the cells within two widths of the
    centrelines of ``others`` (segments)."""
    p0, u, width = line
    keep = strip.valid & (points[:, 1] >= strip.y_b) & (points[:, 1] <= strip.y_t)
    for o in others:
        keep &= _distance(points, o) > 2.0 * o.thickness
    x, a, f, hc = points[keep], areas[keep], values[keep], h[keep]

    height = strip.y_t - strip.y_b
    reach = opts["flank"][1] * 1.05         # profile half-window, in widths

    def profile(p0, u, width, half_window, sel=None):
        n = np.array([-u[1], u[0]])
        s, along = (x - p0) @ n, (x - p0) @ u
        near = np.abs(s) <= half_window
        if sel is not None:
            near &= sel
        # background plane in (along, s) fitted to the flank cells: the profile bins then
        # hold the excess, whatever part of the band's length each bin covers
        fl = near & (np.abs(s) >= opts["flank"][0] * width) & \
            (np.abs(s) <= opts["flank"][1] * width)
        if fl.sum() < 3:
            return half_excess_width([], [], near=(0.0, width)), near
        coef, spread = _robust_plane(along[fl], s[fl], f[fl], a[fl])
        ex = f - coef[0] - coef[1] * along - coef[2] * s
        # outside the band core, cells far off the plane (wedges) are not background
        near &= (np.abs(s) < opts["flank"][0] * width) | (np.abs(ex) <= 3.0 * spread)
        c, m, wa = _binned_profile(s[near], ex[near], a[near], width, half_window)
        pw = half_excess_width(c, m, wa, opts["flank"], near=(0.0, width))
        return dataclasses.replace(pw, background=pw.background + coef[0]), near

    nan = math.nan
    # first on a wide window (half the strip height), then on the local one
    pw, near = profile(p0, u, width, max(reach * width, height / 2))
    for _ in range(6):
        for _ in range(10):                 # width settles with its window
            if not math.isfinite(pw.width) or abs(pw.width - width) <= 0.01 * width:
                break
            width = pw.width
            pw, near = profile(p0, u, width, reach * width)
        if not math.isfinite(pw.width):
            break
        along = (x - p0) @ u
        length = height / abs(u[1])
        pieces = max(4, min(12, int(length / (2 * width))))
        edges = np.linspace(-length / 2, length / 2, pieces + 1)
        at, off, wt = [], [], []
        for lo, hi in zip(edges[:-1], edges[1:]):
            piece = (along >= lo) & (along < hi)
            pp, sel = profile(p0, u, width, reach * width, piece)
            core = sel & (np.abs((x - p0) @ np.array([-u[1], u[0]])) <= width)
            if math.isfinite(pp.width) and all(pp.closed) and core.any():
                at.append(np.average(along[core], weights=a[core]))
                off.append(pp.centre)
                wt.append(a[core].sum())
        if len(at) < 2:
            break
        slope, shift = np.polyfit(at, off, 1, w=np.sqrt(wt))
        n = np.array([-u[1], u[0]])
        p0 = p0 + shift * n
        u = u + slope * n
        u /= np.linalg.norm(u)
        pw, near = profile(p0, u, width, reach * width)
        if abs(slope) < 1e-3 and abs(shift) < 0.01 * width:
            break
    if not math.isfinite(pw.width):
        return Segment(tuple(p0), nan, nan, nan, nan, nan, nan, nan, False,
                       "no ridge: the excess over the fitted background does not fall to "
                       "half on both sides inside the profile window")
    if u[1] < 0:
        u = -u
    direction = math.degrees(math.atan2(u[1], u[0]))
    incl = min(direction, 180.0 - direction)
    length = height / abs(u[1])
    hb = _wquantile(hc[near], a[near], 0.5) if near.any() else nan
    t = pw.width
    if not math.isfinite(t) or not all(pw.closed):
        reason = ("no ridge: the excess over the fitted background does not fall to half "
                  "on both sides inside the profile window")
    elif not pw.excess >= opts["min_snr"] * pw.scatter:
        reason = (f"no ridge: excess {pw.excess:.3g} is below {opts['min_snr']:g} times the "
                  f"background scatter {pw.scatter:.3g}")
    elif length < opts["min_aspect"] * t:
        reason = (f"no band: {t * 1e3:.1f} mm thick over {length * 1e3:.0f} mm, less than "
                  f"{opts['min_aspect']:g} times longer than thick")
    elif t < opts["min_elements"] * hb:
        reason = (f"band {t * 1e3:.2f} mm thick is {t / hb:.2f} element sizes ({hb * 1e3:.2f}"
                  f" mm), fewer than {opts['min_elements']:g}")
    else:
        reason = ""
    if not math.isfinite(t):
        t = nan
    return Segment(tuple(float(c) for c in p0), direction, incl, t, pw.excess,
                   pw.background, hb, length, reason == "", reason)


def _robust_plane(x, y, f, w, clip=3.0, rounds=3):
    """Weighted least-squares plane f = c0 + c1 x + c2 y, refitted without the points
    more than ``clip`` robust standard deviations (1.4826 MAD) off it; returns the
    coefficients and that robust standard deviation of the points kept."""
    use = np.ones(f.size, dtype=bool)
    A = np.column_stack([np.ones(f.size), x, y])
    sw = np.sqrt(w)
    for _ in range(rounds):
        coef = np.linalg.lstsq(A[use] * sw[use, None], f[use] * sw[use], rcond=None)[0]
        r = f - A @ coef
        mad = 1.4826 * float(np.median(np.abs(r[use] - np.median(r[use]))))
        new = np.abs(r) <= clip * mad if mad > 0 else use
        if new.sum() < 3 or np.array_equal(new, use):
            break
        use = new
    return coef, mad


def _share(ends, seg):
    """Whether the line between ``ends`` (2, 2) runs within 30 degrees of ``seg`` and
    within two of its thicknesses of its centreline over at least half its length."""
    e = ends[1] - ends[0]
    turn = abs(math.degrees(math.atan2(e[1], e[0])) - seg.direction_deg)
    if min(turn, 180.0 - turn) >= 30.0:
        return False
    d = math.radians(seg.direction_deg)
    db, dt = (ends - seg.centre) @ np.array([-math.sin(d), math.cos(d)])
    tau = np.linspace(0.0, 1.0, 101)
    return np.mean(np.abs(db + tau * (dt - db)) < 2.0 * seg.thickness) >= 0.5


def _distance(points, seg):
    """Distance (m) of points to the centreline of ``seg``."""
    d = math.radians(seg.direction_deg)
    return np.abs((points - seg.centre) @ np.array([-math.sin(d), math.cos(d)]))


def _segments(points, areas, h, values, strip, lines, opts, rounds=2):
    """Measure the candidate lines strongest first, each without the cells of the bands
    already found; a candidate that runs close to one of them (`_share`) is that band.
    The bands found are then measured again ``rounds`` times, each without the cells of
    all the others (crossings); a band that no longer has a ridge so measured becomes a
    failed candidate, with its reason. Ridges first, then the failed candidates (at
    least one segment per candidate that was measured)."""
    height = strip.y_t - strip.y_b
    mid = 0.5 * (strip.y_b + strip.y_t)
    found, failed = [], []
    for xb, xt, wc in lines:
        ends = np.array([[xb, strip.y_b], [xt, strip.y_t]])
        if any(_share(ends, o) for o in found):
            continue
        u = (ends[1] - ends[0]) / np.linalg.norm(ends[1] - ends[0])
        seg = _measure_segment(points, areas, h, values, strip,
                               (np.array([0.5 * (xb + xt), mid]), u, wc * u[1]), found, opts)
        (found if math.isfinite(seg.thickness) else failed).append(seg)
    for _ in range(rounds):
        again = [_measure_segment(points, areas, h, values, strip,
                                  (np.array(s.centre), _unit(s.direction_deg), s.thickness),
                                  [o for o in found if o is not s], opts) for s in found]
        found = [s for s in again if math.isfinite(s.thickness)]
        failed += [s for s in again if not math.isfinite(s.thickness)]
    return tuple(found) + tuple(failed)


def _unit(direction_deg):
    d = math.radians(direction_deg)
    return np.array([math.cos(d), math.sin(d)])


def measure(points, areas, values, boundary_distance, boundary_layer=None, min_angle=20.0,
            line_quantile=0.5, min_relative_excess=0.3, max_bands=8, min_snr=5.0,
            min_aspect=5.0, min_elements=4.0, flank=(1.5, 4.0)) -> ShearBands:
    """Shear bands of a cell field (method in the module docstring).

    points             (n, 2) cell centroids in the current configuration (m); x1 along
                       the platens
    areas              (n,) cell areas (m^2)
    values             (n,) localization field per cell (any unit)
    boundary_distance  (n,) distance of each cell to the nearest boundary (m)
    boundary_layer     m left out along the boundary (None: a tenth of the height,
                       raised to 1.5 band widths once measured)
    min_angle          degrees: lines flatter than this are not searched
    line_quantile      quantile of the field along a line that scores it
    min_relative_excess  candidates down to this fraction of the strongest line excess
    max_bands          at most this many candidate segments
    min_snr, min_aspect, min_elements, flank   the criteria of the module docstring
    """
    points = np.asarray(points, dtype=float)
    areas = np.asarray(areas, dtype=float)
    values = np.asarray(values, dtype=float)
    bd = np.asarray(boundary_distance, dtype=float)
    n = values.size
    if points.shape != (n, 2) or areas.shape != (n,) or bd.shape != (n,) or values.ndim != 1:
        raise ValueError(f"points must be (n, 2) and areas, values, boundary_distance (n,); "
                         f"got {points.shape}, {areas.shape}, {values.shape}, {bd.shape}")
    if not (np.all(np.isfinite(values)) and np.all(areas > 0)):
        raise ValueError("values must be finite and areas positive")
    opts = dict(min_snr=min_snr, min_aspect=min_aspect, min_elements=min_elements,
                flank=flank)
    h = element_sizes(areas)
    y_lo, y_hi = points[:, 1].min(), points[:, 1].max()
    layer = 0.1 * (y_hi - y_lo) if boundary_layer is None else float(boundary_layer)
    result = _measure_with_layer(points, areas, h, values, bd, layer, y_lo, y_hi, min_angle,
                                 line_quantile, min_relative_excess, max_bands, opts)
    if boundary_layer is None and result.resolved and 1.5 * result.thickness > layer:
        result = _measure_with_layer(points, areas, h, values, bd, 1.5 * result.thickness,
                                     y_lo, y_hi, min_angle, line_quantile,
                                     min_relative_excess, max_bands, opts)
    return result


def _measure_with_layer(points, areas, h, values, bd, layer, y_lo, y_hi, min_angle,
                        line_quantile, min_relative_excess, max_bands, opts):
    nan = math.nan
    strip = _Strip(y_lo + layer, y_hi - layer, bd >= layer)
    if not strip.y_t > strip.y_b or strip.valid.sum() < 10:
        return ShearBands(False, f"no interior left inside a boundary layer of "
                          f"{layer * 1e3:.1f} mm", nan, nan, nan, layer, ())
    hv = h[strip.valid]
    pixel = 0.5 * _wquantile(hv, areas[strip.valid], 0.25)
    lines = _line_candidates(points, h, values, strip, pixel, min_angle, line_quantile,
                             min_relative_excess, max_bands)
    if not lines:
        return ShearBands(False, "no line across the interior strip stands out of its "
                          "neighbours", nan, nan, nan, layer, ())
    segments = _segments(points, areas, h, values, strip, lines, opts)
    good = [s for s in segments if s.resolved]
    if not good:
        ridges = [s for s in segments if math.isfinite(s.thickness)]
        reason = (ridges or segments)[0].reason
        return ShearBands(False, reason, nan, nan, nan, layer, segments)
    return ShearBands(True, "", float(np.median([s.inclination_deg for s in good])),
                      float(np.median([s.thickness for s in good])),
                      float(np.median([s.element_size for s in good])), layer, segments)
