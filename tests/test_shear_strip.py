"""The 2D periodic shear strip (thesis sections 3.1, 3.3): the periodic
prolongation and reduced Newton of `fem.periodic` against the 1D column (case 1), the
periodic constraint, 2 ranks against serial, and the bit-by-bit locking (cases 2, 3).
Coarse meshes (2.5-5 mm elements) and few increments keep the fast target near 45 s."""

import sys
from pathlib import Path

import numpy as np
import pytest

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx; also when run under mpirun)
from mpi4py import MPI

from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.scenes.shear_layer import ShearColumn, stratified_e0, thesis_law
from soilbag_fenicsx.scenes.shear_strip import ShearStrip
from mpi_run import needs_mpirun, print_result, run_on_ranks

H0, P0 = 0.04, 100e3
STEPS = StepControl(H0 / 250, H0 * 1e-7, H0 / 250)


def strip(base, size, b, end, comm=MPI.COMM_WORLD, h0=H0):
    scene = ShearStrip(thesis_law(1e-3), 0.6, P0, b=b, h0=h0, element_size=size, base=base,
                       comm=comm)
    return scene, scene.run(end * H0, STEPS)


def test_case1_strip_equals_the_column():
    """Homogeneous base (mu32 = 0): the strip is x1-independent and equals the column
    pointwise (same x2 levels of Q2/P2 nodes and Gauss points), to solver tolerance."""
    size, end = 5e-3, 0.1
    col = ShearColumn(thesis_law(1e-3), 0.6, P0, element_size=size)
    rc = col.run(end * H0, STEPS)
    scene, rs = strip("case1", size, 2 * size, end)
    hc, hs = rc.history.arrays(), rs.history.arrays()
    assert hc["phi_m"].shape == hs["phi_m"].shape
    assert hc["phi_m"].max() > 25.0                        # well into the hardening
    for key in ("phi_m", "h", "omega_B", "sigma12", "sigma22"):
        scale = max(1.0, np.abs(hc[key]).max())
        assert np.abs(hc[key] - hs[key]).max() < 1e-8 * scale, key
    pc, ps = rc.profiles[-1], rs.profiles[-1]
    assert np.abs(pc.omega).max() > 1e-3                  # a non-trivial rotation field
    for a, c in ((pc.u1, ps.u1), (pc.u2, ps.u2), (pc.omega, ps.omega), (pc.e, ps.e),
                 (pc.x2_q, ps.x2_q)):
        assert np.abs(a - c).max() < 1e-10 * max(1e-3, np.abs(a).max())
    assert np.abs(pc.S - ps.S).max() < 1e-8 * P0
    # pointwise: every node of the strip (not only the x1 average) equals the column
    # (the column's P2 nodes, sorted, sit initially at equal spacing in [0, h0])
    x_u, x_w = np.linspace(0, H0, pc.x2_u.size), np.linspace(0, H0, pc.x2_w.size)
    for name, ref_x, ref in (("u1", x_u, pc.u1), ("u2", x_u, pc.u2),
                             ("omega", x_w, pc.omega)):
        _, x2, v = scene.nodal(name)
        assert np.abs(v - np.interp(x2, ref_x, ref)).max() < 1e-10 * np.abs(ref).max(), name
    assert scene.band(ps).location == pytest.approx(col.band(pc).location, abs=1e-12)


def _left_right(scene, name):
    x1, x2, v = scene.nodal(name)
    tol = 1e-9 * scene.b
    left, right = np.flatnonzero(np.abs(x1) < tol), np.flatnonzero(np.abs(x1 - scene.b) < tol)
    left, right = left[np.argsort(x2[left])], right[np.argsort(x2[right])]
    assert left.size == right.size > 0
    assert np.abs(x2[left] - x2[right]).max() < 1e-12
    return v[left], v[right], v


def test_periodic_constraint_holds_to_round_off():
    """Small bit-by-bit locking: the fields depend on x1, the sides stay equal, the
    deformed mesh stays periodic and omega = 0 on the locked pieces of the base."""
    scene, _ = strip("case2", 5e-3, 0.025, 0.1)
    for name in ("u1", "u2", "omega"):
        a, c, v = _left_right(scene, name)
        assert np.abs(a - c).max() <= 1e-14 * np.abs(v).max(), name
    # the locking makes the base rotation vary along x1 (so the check above is not void)
    x1, x2, w = scene.nodal("omega")
    base = np.abs(x2) < 1e-12
    locked = base & (np.mod(x1 + 1e-9, 0.025) <= 5e-3 + 2e-9)
    assert np.all(w[locked] == 0.0)
    assert np.abs(w[base & ~locked]).max() > 1e-3
    # the moved mesh stays periodic: right nodes = left nodes + (b, 0) (serial test)
    V = scene.problem.Vu
    X0 = V.tabulate_dof_coordinates()[:V.dofmap.index_map.size_local, :2]
    X0_ref = scene._X_ref[id(V)]
    tol = 1e-9 * scene.b
    L, R = (np.flatnonzero(np.abs(X0_ref[:, 0] - s) < tol) for s in (0.0, scene.b))
    L, R = L[np.argsort(X0_ref[L, 1])], R[np.argsort(X0_ref[R, 1])]
    assert np.abs(X0[R] - X0[L] - [scene.b, 0.0]).max() < 1e-15
    assert np.abs(X0[L, 0]).max() > 1e-3                   # the sides have moved


def test_bit_by_bit_locking_lifts_the_band_off_the_base():
    """Case 2 (2.5 mm elements, u1B/h0 = 0.3): the locked rotation moves the band away
    from the interface (case 1: peak rate on the base), band about 10 d50 (thesis:
    10 d50), dilating, and phi_m with a peak."""
    scene, res = strip("case2", 2.5e-3, 0.025, 0.3)
    b = res.band
    h = res.history.arrays()
    assert not b.on_base and 5e-3 < b.location < 15e-3
    assert 7.0 < b.thickness_d50 < 15.0
    assert b.e_center > 0.64                                # dilated from e0 = 0.6
    assert 31.0 < h["phi_m"].max() < 34.0 and h["phi_m"][-1] < h["phi_m"].max() - 0.3
    assert h["iterations"].max() <= 6


@pytest.mark.slow
def test_large_locking_puts_the_band_higher():
    """Case 3 against case 2 (same resolution): the thesis has the case 3 band closer to
    the middle of the layer, the case 2 band closer to the interface."""
    _, r2 = strip("case2", 2.5e-3, 0.025, 0.3)
    _, r3 = strip("case3", 2.5e-3, 0.025, 0.3)
    assert r3.band.location > r2.band.location


@pytest.mark.slow
def test_looser_layer_attracts_the_band():
    """Stratified layer (section 3.4: e0 = 0.62 in 3.75-5 mm, case 2 base) against the
    homogeneous case 2 at u1B/h0 = 0.5: the band centre is closer to the looser layer
    (measured 4.7 against 5.8 mm on 2.5 mm elements)."""
    def run(e0):
        scene = ShearStrip(thesis_law(1e-3), e0, P0, b=0.025, element_size=2.5e-3,
                           base="case2")
        return scene.run(0.5 * H0, STEPS).band

    homogeneous, stratified = run(0.6), run(stratified_e0())
    layer = 0.5 * (3.75e-3 + 5e-3)
    assert abs(stratified.location - layer) < abs(homogeneous.location - layer) - 0.5e-3


def _mpi_summary(comm):
    # a wide, low strip: the partition cuts across x1, so masters and slaves are owned
    # by different ranks
    scene, res = strip("case2", 5e-3, 0.05, 0.05, comm=comm, h0=0.02)
    h = res.history.arrays()
    pr = res.profiles[-1]
    x1, x2, w = scene.nodal("omega")
    order = np.lexsort((np.round(x1, 9), np.round(x2, 9)))
    return dict(ranks=comm.size, off_rank=scene.problem.periodic.off_rank_pairs,
                phi_m=h["phi_m"].tolist(), h=h["h"].tolist(), e=pr.e.tolist(),
                omega=pr.omega.tolist(), omega_nodes=w[order].tolist(),
                iterations=h["iterations"].tolist())


@needs_mpirun
def test_strip_on_two_ranks_equals_serial():
    par = run_on_ranks([__file__], timeout=300)
    assert par["ranks"] == 2
    assert par["off_rank"] > 0          # some masters live on the other rank
    ser = _mpi_summary(MPI.COMM_SELF)
    assert par["iterations"] == ser["iterations"]
    for key in ("phi_m", "h", "e", "omega", "omega_nodes"):
        a, b = np.array(par[key]), np.array(ser[key])
        assert a.shape == b.shape, key
        assert np.abs(a - b).max() < 1e-8 * max(1.0, np.abs(b).max()), key


def _elastic_periodic(nx=4, ny=2):
    from dolfinx import mesh

    from soilbag_fenicsx.fem.periodic import PeriodicCosseratProblem
    from soilbag_fenicsx.material import LinearCosseratElastic

    msh = mesh.create_rectangle(MPI.COMM_WORLD, [[0.0, 0.0], [0.02, 0.01]], [nx, ny],
                                mesh.CellType.quadrilateral)
    law = LinearCosseratElastic(lam=10e6, G=10e6, Gc=5e6, B=10e6 * (2e-3) ** 2)
    return msh, PeriodicCosseratProblem(msh, law, np.zeros(7), 0.6, w_degree=2,
                                        large=False)


def test_prolongation_structure_and_unmatched_sides():
    """P has one 1 per full row; P^T P counts 2 on the masters and 1 elsewhere; sides
    without matching nodes are a clear error."""
    from soilbag_fenicsx.fem.periodic import PeriodicMap

    msh, prob = _elastic_periodic()
    pm = prob.periodic
    ones = pm.P.createVecRight()
    ones.set(1.0)
    rows = pm.P.createVecLeft()
    pm.P.mult(ones, rows)
    assert np.all(rows.getArray() == 1.0)
    counts = pm.P.createVecRight()
    pm.P.multTranspose(rows, counts)
    c = counts.getArray()
    assert set(np.unique(c)) == {1.0, 2.0}
    assert MPI.COMM_WORLD.allreduce(int((c == 2.0).sum())) == pm.pairs
    # Q2 u1, u2 and omega at the 5 nodes of a 2-cell-high side: 3 x 5 pairs
    assert pm.pairs == 3 * (2 * 2 + 1)
    # move one node of the right side in x2: no master any more
    X = msh.geometry.x
    right = np.flatnonzero((np.abs(X[:, 0] - 0.02) < 1e-12) & (np.abs(X[:, 1] - 0.005) < 1e-12))
    X[right, 1] += 1e-4
    with pytest.raises(ValueError, match="matching"):
        PeriodicMap(prob.W)


def test_non_periodic_dirichlet_values_are_an_error():
    """u1 = 1 x lambda on the left base corner but 2 x lambda on the right one."""
    from dolfinx import fem

    msh, prob = _elastic_periodic()
    U1 = prob.u_space(0)
    for x1, rate in ((0.0, 1.0), (0.02, 2.0)):
        dofs = fem.locate_dofs_geometrical(
            (U1, U1.collapse()[0]), lambda x, a=x1: np.isclose(x[0], a) & np.isclose(x[1], 0))
        prob.add_bc(U1, dofs[0], rate=rate)
    with pytest.raises(ValueError, match="periodic"):
        prob.solve_increment(0.0, 1e-5)


def test_bad_input_names_the_parameter():
    law = thesis_law()
    for kwargs, name in [(dict(base="rough"), "base"), (dict(b=0.03, base="case2"), "b ="),
                         (dict(element_size=3e-3), "element_size"),
                         (dict(base=(4e-3, 21e-3)), "piece"), (dict(p0=-1.0), "p0")]:
        args = dict(dict(e0=0.6, p0=P0, b=0.025, element_size=5e-3), **kwargs)
        with pytest.raises(ValueError, match=name):
            ShearStrip(law, **args)


def test_demo_2d_quick_writes_tables_and_figures(tmp_path):
    sys.path.insert(0, str(Path(__file__).parents[1] / "demos"))
    import ch3_shear_layer as demo

    results = demo.main(["--quick", "--cases", "2d", "--end", "0.01", "--strip-end", "0.01",
                         "--out", str(tmp_path)])
    for f in ("summary.md", "fig3_10_strip_void_ratio.png", "fig3_11_13_strip_profiles.png",
              "history_strip_case2.csv", "profile_strip_stratified.csv"):
        assert (tmp_path / f).stat().st_size > 0, f
    assert set(demo.STUDY_2D) <= set(results)
    assert "strip_case3" in (tmp_path / "summary.md").read_text()


if __name__ == "__main__":    # run under mpirun by test_strip_on_two_ranks_equals_serial
    summary = _mpi_summary(MPI.COMM_WORLD)
    if MPI.COMM_WORLD.rank == 0:
        print_result(summary)
