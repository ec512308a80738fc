"""Demos that run several scenes in one process, on 2 ranks, with Python's collector made
unlucky on purpose (`mpi/collector_on_rank0.py`: off on rank 1, a full collection on rank
0 before every figure is saved and every mesh distributed). A demo that leaves a run to
the collector hangs there every time: rank 0 destroys the run's solver, a collective,
while rank 1 is in the next scene's mesh or in petsc4py's collective clean-up at exit.
One that writes each rank's points into the same file writes half of them or a torn
file."""

import csv
import sys
from pathlib import Path

import numpy as np

from mpi_run import needs_mpirun, run_on_ranks

HERE = Path(__file__).parent
DEMOS = HERE.parent / "demos"
UNLUCKY = HERE / "mpi" / "collector_on_rank0.py"

sys.path.insert(0, str(DEMOS))
import ch4_soilbag_frictional as frictional_demo  # noqa: E402


def _columns(path):
    """Each column of a demo CSV sorted on its own ((rows, columns) array). Points on a
    facet's ends are there once per facet with the same coordinates and other values, so
    rows cannot be matched between two runs by their coordinates; sorted columns hold
    the same values if the two files hold the same points."""
    with path.open() as f:
        rows = np.array([[float(v) for v in r] for r in list(csv.reader(f))[1:]])
    return np.sort(rows, axis=0)


@needs_mpirun
def test_frictional_demo_on_two_ranks_writes_every_point_once(tmp_path):
    """Without the gather on rank 0 the 2-rank files held one rank's points, or a torn
    file (checked: the demo failed here in `np.loadtxt` on a row of one column). The
    runs are freed on every rank before rank 0 alone writes and draws."""
    args = ["--h", "0.04", "--u2", "0.0005", "--u2-compare", "0.00025", "--deltas", "20",
            "--references", "interlocked"]
    out = run_on_ranks([UNLUCKY, DEMOS / "ch4_soilbag_frictional.py", *args,
                        "--out", tmp_path / "np2"], timeout=180)
    assert out["ranks"] == 2
    frictional_demo.main([*args, "--out", str(tmp_path / "np1")])
    for case, name in (("delta_20", "interface.csv"), ("delta_20", "bag_stress.csv"),
                       ("interlocked", "bag_stress.csv")):
        one, two = (_columns(tmp_path / run / case / name) for run in ("np1", "np2"))
        assert len(one) > 0 and two.shape == one.shape, (case, name)
        scale = np.abs(one).max(axis=0)
        assert (scale > 0).sum() >= 3, (case, name)           # values, not only zeros
        # each column to its own scale: the two runs agree to Newton's tolerance (seen:
        # 1.6e-5 of g_T), a point of another rank or another column is off by its order
        for j in range(one.shape[1]):
            np.testing.assert_allclose(two[:, j], one[:, j], rtol=0,
                                       atol=1e-3 * max(scale[j], 1e-30), err_msg=f"{name} {j}")
    for case in ("delta_20", "interlocked"):
        F_v = [np.loadtxt(tmp_path / run / case / "history.csv", delimiter=",", skiprows=1,
                          usecols=1, ndmin=1) for run in ("np1", "np2")]
        np.testing.assert_allclose(F_v[1], F_v[0], rtol=1e-6)
    assert (tmp_path / "np2" / "frictional_study.png").stat().st_size > 0


@needs_mpirun
def test_shear_capacity_demo_runs_two_cases_on_two_ranks(tmp_path):
    """Two cases one after the other (`cli.run_scene` each), then rank 0 alone draws.
    Without the runs freed on every rank before rank 0 alone draws, or without the first
    case freed before the second one's collectives (`run_scene` has a barrier and the
    mesh before `build_soilbag`), this hung until its timeout (both checked)."""
    out = run_on_ranks([UNLUCKY, DEMOS / "shear_capacity.py", "--h", "0.04", "--fv", "25000",
                        "50000", "--u1", "0.001", "--angles", "30", "--no-rough",
                        "--out", tmp_path], timeout=180)
    assert out["ranks"] == 2
    rows = list(csv.DictReader((tmp_path / "capacity.csv").open()))
    assert [r["case"] for r in rows] == ["coulomb30_Fv25k", "coulomb30_Fv50k"]
    assert all(float(r["F_h"]) > 0 for r in rows)
    for name in ("capacity_envelope.png", "Fh_u1.png"):
        assert (tmp_path / name).stat().st_size > 0

