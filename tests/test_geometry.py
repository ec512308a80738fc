"""Soilbag cross-section (thesis section 4.2): gmsh model, dolfinx mesh, tags, CLI, MPI.

Polygonal-approximation bounds used below. An arc of radius r meshed with chords whose
arc length is at most h (gmsh splits a curve into equal parameter steps no longer than
the local size) subtends angles theta <= h/r; each chord is shorter than its arc by
r theta - 2 r sin(theta/2) <= r theta^3 / 24 and cuts off a segment of area
r^2 (theta - sin theta)/2 <= r^2 theta^3 / 12. Summed over the four quarter arcs (a full
circle, 2 pi / theta chords):

    0 < L0 - L_h <= 2 pi r (h/r)^2 / 24     (relative error of the arcs ~ h^2/(24 r^2))
    0 < A0 - A_h <= pi h^2 / 6

The straight pieces are exact.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
from soilbag_fenicsx import mesh_soilbag as ms
from mpi_run import needs_mpirun, run_on_ranks

import dolfinx  # noqa: E402
from mpi4py import MPI  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
CLI = REPO / "geometry" / "soilbag.py"

B0, H0, R = 0.40, 0.10, 0.02
L0_THESIS = 2 * (B0 - 2 * R) + 2 * (H0 - 2 * R) + 2 * math.pi * R   # 0.96566 m
A0_THESIS = B0 * H0 - (4 - math.pi) * R ** 2


def length_bound(h, r):
    return 2 * math.pi * r * (h / r) ** 2 / 24


def area_bound(h):
    return math.pi * h ** 2 / 6


_cache = {}


def mesh(kind="rounded", **kw):
    key = (kind, tuple(sorted(kw.items())))
    if key not in _cache:
        _cache[key] = ms.build_mesh(kind, **kw)
    return _cache[key]


def test_exact_values():
    geo = ms.rounded_rectangle_geometry()
    assert geo.L0 == pytest.approx(L0_THESIS, rel=1e-15)
    assert round(geo.L0 * 100, 1) == 96.6                      # thesis: L0 = 96.6 cm
    assert geo.A0 == pytest.approx(A0_THESIS, rel=1e-15)
    assert sum(geo.lengths.values()) == pytest.approx(geo.L0, rel=1e-14)
    st = ms.stadium_geometry(0.30, 0.10)
    assert (st.B0, st.r, st.B0_star) == pytest.approx((0.40, 0.05, 0.30))
    assert st.L0 == pytest.approx(2 * 0.30 + math.pi * 0.10, rel=1e-14)
    assert st.A0 == pytest.approx(0.30 * 0.10 + math.pi * 0.10 ** 2 / 4, rel=1e-14)
    # platens: wider than the most a bag stretched to its tensile limit can spread
    pl = geo.platens
    assert (pl.bottom_x2, pl.top_x2, pl.friction) == (0.0, H0, 0.0)
    assert pl.half_width == pytest.approx(0.75 * B0)
    assert pl.half_width > geo.L0 * (1 + 70 / 533) / 4
    assert pl.top_at(0.019) == pytest.approx(H0 - 0.019)


@pytest.mark.parametrize("h,quad", [(0.005, False), (0.002, False), (0.005, True)])
def test_rounded_perimeter_area_pieces(h, quad):
    sm = mesh(h=h, quad=quad)
    assert sm.mesh.topology.cell_name() == ("quadrilateral" if quad else "triangle")
    assert (sm.B0, sm.H0, sm.r) == (B0, H0, R)
    assert sm.L0 == pytest.approx(L0_THESIS, rel=1e-15)
    L = sm.length("bag")
    assert 0 < sm.L0 - L <= length_bound(h, R)
    assert sm.L0 - L > 0.2 * length_bound(h, R)               # not over-refined either
    assert L == pytest.approx(sm.length(None), rel=1e-14)     # "bag" is all of ds
    A = sm.area()
    assert 0 < sm.A0 - A <= area_bound(h)
    for flat in ("bag_bottom_flat", "bag_top_flat"):
        assert sm.length(flat) == pytest.approx(B0 - 2 * R, rel=1e-12)
    for side in ("bag_side_right", "bag_side_left"):
        assert sm.length(side) == pytest.approx(H0 - 2 * R, rel=1e-12)
    corners = [sm.length(n) for n in ("bag_corner_bottom_right", "bag_corner_top_right",
                                      "bag_corner_top_left", "bag_corner_bottom_left")]
    assert np.ptp(corners) < 1e-12 and corners[0] < 0.5 * math.pi * R
    assert sm.length("bag_right") == pytest.approx(sm.length("bag_left"), rel=1e-12)


def test_finer_boundary_size():
    h, hb = 0.005, 0.001
    sm = mesh(h=h, h_boundary=hb)
    L = sm.length("bag")
    assert 0 < sm.L0 - L <= length_bound(hb, R)
    coarse = mesh(h=h)
    assert sm.statistics()["boundary_facets"] > coarse.statistics()["boundary_facets"]
    # the flats far from the corners keep the coarse size
    assert sm.statistics()["cells"] < 3 * coarse.statistics()["cells"]


@pytest.mark.parametrize("quad", [False, True])
def test_stadium(quad):
    Bs, h = 0.30, 0.005
    sm = mesh("stadium", B0_star=Bs, H0=H0, h=h, quad=quad)
    assert sm.L0 == pytest.approx(2 * Bs + math.pi * H0, rel=1e-14)
    assert sm.A0 == pytest.approx(Bs * H0 + math.pi * H0 ** 2 / 4, rel=1e-14)
    assert "bag_side_right" not in sm.tags and 13 not in sm.tags["bag"]
    assert not np.isin(sm.facet_tags.values, [13, 14]).any()
    L = sm.length("bag")
    assert 0 < sm.L0 - L <= length_bound(h, H0 / 2)
    assert 0 < sm.A0 - sm.area() <= area_bound(h)
    assert sm.length("bag_bottom_flat") == pytest.approx(Bs, rel=1e-12)
    assert sm.length("bag_top_flat") == pytest.approx(Bs, rel=1e-12)


@pytest.mark.parametrize("kind,quad", [("rounded", False), ("rounded", True), ("stadium", False)])
def test_tags_are_boundary_facets(kind, quad):
    sm = mesh(kind, h=0.005, quad=quad)
    m = sm.mesh
    tdim = m.topology.dim
    m.topology.create_connectivity(tdim - 1, tdim)
    exterior = dolfinx.mesh.exterior_facet_indices(m.topology)
    ft = sm.facet_tags
    assert ft.dim == tdim - 1
    assert np.array_equal(np.sort(ft.indices), exterior)      # each boundary facet once
    assert set(np.unique(ft.values)) <= set(sm.tags["bag"])
    # facet coordinates lie on their piece
    x = m.geometry.x
    f2v = dolfinx.mesh.entities_to_geometry(m, tdim - 1, ft.indices)
    mid = x[f2v].mean(axis=1)
    a = sm.B0 / 2 - sm.r
    on = {11: np.isclose(mid[:, 1], 0.0), 12: np.isclose(mid[:, 1], sm.H0),
          13: np.isclose(mid[:, 0], sm.B0 / 2), 14: np.isclose(mid[:, 0], -sm.B0 / 2),
          15: (mid[:, 0] > a) & (mid[:, 1] < sm.r), 16: (mid[:, 0] > a) & (mid[:, 1] > sm.H0 - sm.r),
          17: (mid[:, 0] < -a) & (mid[:, 1] > sm.H0 - sm.r), 18: (mid[:, 0] < -a) & (mid[:, 1] < sm.r)}
    for tag in np.unique(ft.values):
        assert on[tag][ft.values == tag].all(), tag
    # cells all tagged "soil"; the two centre vertices
    assert np.all(sm.cell_tags.values == sm.tags["soil"])
    assert sm.cell_tags.indices.size == m.topology.index_map(tdim).size_local
    vt = sm.vertex_tags
    assert vt.dim == 0
    comm = m.comm
    assert comm.allreduce(vt.indices.size) >= 2
    v2g = dolfinx.mesh.entities_to_geometry(m, 0, vt.indices)[:, 0]
    for tag, y in ((21, 0.0), (22, sm.H0)):
        pts = x[v2g[vt.values == tag]]
        assert np.allclose(pts[:, :2], [0.0, y])


def test_bag_piece_lengths_statistics():
    sm = mesh(h=0.005)
    s = sm.statistics()
    assert s["ranks"] == MPI.COMM_WORLD.size
    assert s["perimeter"] == pytest.approx(sum(s["lengths"].values()), rel=1e-13)
    assert s["vertices"] == sm.mesh.geometry.index_map().size_global   # no orphan nodes
    assert s["boundary_facets"] == sm.comm.allreduce(sm.facet_tags.indices.size)


@pytest.mark.parametrize("kwargs,name", [
    (dict(r=0.06), "r"),                     # r > H0/2
    (dict(r=-0.01), "r"),
    (dict(h=0.0), "h"),
    (dict(h=-0.002), "h"),
    (dict(h=float("nan")), "h"),
    (dict(B0=-0.4), "B0"),
    (dict(H0=0.0), "H0"),
    (dict(h_boundary=0.0), "h_boundary"),
    (dict(h=0.002, h_boundary=0.004), "h_boundary"),
    (dict(platen_factor=0.9), "platen_factor"),
])
def test_bad_inputs(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name} "):
        ms.rounded_rectangle_geometry(**kwargs)
    with pytest.raises(ValueError, match=rf"^{name} "):
        ms.build_mesh("rounded", **kwargs)


def test_bad_inputs_stadium_kind_and_gmsh_cleanup():
    import gmsh

    with pytest.raises(ValueError, match=r"^B0_star "):
        ms.build_mesh("stadium", B0_star=-0.1)
    with pytest.raises(ValueError, match=r"^H0 "):
        ms.stadium_geometry(H0=-1)
    with pytest.raises(ValueError, match=r"^kind "):
        ms.build_mesh("square")
    with pytest.raises(ValueError, match=r"^r "):
        with ms.gmsh_session():
            ms.rounded_rectangle(r=0.3)
    assert not gmsh.isInitialized()                           # finalised on error too
    mesh(h=0.005)
    ms.build_mesh(h=0.02)
    assert not gmsh.isInitialized()


def test_cli_writes_msh(tmp_path):
    import gmsh

    out = tmp_path / "stadium.msh"
    r = subprocess.run([sys.executable, str(CLI), "--kind", "stadium", "--h", "0.01",
                        "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout.strip().splitlines()[-1])
    assert info["kind"] == "stadium" and info["cells"] > 0 and out.exists()
    assert info["L0"] == pytest.approx(2 * 0.30 + math.pi * 0.10)
    with ms.gmsh_session():
        gmsh.open(str(out))
        groups = {gmsh.model.getPhysicalName(d, t): (d, t) for d, t in gmsh.model.getPhysicalGroups()}
    assert groups["soil"] == (2, 1) and groups["bag"] == (1, 10)
    assert groups["bag_bottom_flat"] == (1, 11) and groups["bag_corner_top_left"] == (1, 17)
    assert "bag_side_right" not in groups
    bad = subprocess.run([sys.executable, str(CLI), "--r", "0.06", "--out", str(tmp_path / "x.msh")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "r must be" in bad.stderr


def test_cli_msh_without_bag_group_reads_in_dolfinx(tmp_path):
    from dolfinx.io.gmsh import read_from_msh

    out = tmp_path / "rounded.msh"
    r = subprocess.run([sys.executable, str(CLI), "--h", "0.01", "--no-bag-group",
                        "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    data = read_from_msh(out, MPI.COMM_SELF, gdim=2)
    assert set(np.unique(data.facet_tags.values)) == set(range(11, 19))


@needs_mpirun
@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="spawns its own ranks")
def test_two_ranks_same_perimeter():
    par = run_on_ranks(["-m", "soilbag_fenicsx.mesh_soilbag", "--h", "0.005"], timeout=300, cwd=REPO)
    ser = mesh(h=0.005).statistics()
    assert par["ranks"] == 2
    assert (par["cells"], par["vertices"], par["boundary_facets"]) == \
        (ser["cells"], ser["vertices"], ser["boundary_facets"])
    assert par["perimeter"] == pytest.approx(ser["perimeter"], rel=1e-13)
    assert par["area"] == pytest.approx(ser["area"], rel=1e-13)
    assert 0 < par["L0"] - par["perimeter"] <= length_bound(0.005, R)
    for name, length in ser["lengths"].items():
        assert par["lengths"][name] == pytest.approx(length, rel=1e-12)
