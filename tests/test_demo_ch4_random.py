"""Smoke test of the random-void-ratio demo on a very coarse mesh."""

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from mpi_run import MPIRUN, needs_mpirun

DEMO = Path(__file__).parents[1] / "demos" / "ch4_random_void_ratio.py"
sys.path.insert(0, str(DEMO.parent))
import ch4_random_void_ratio as demo  # noqa: E402


def test_demo_writes_figures_tables_and_one_realization(tmp_path):
    res = demo.main(["--h", "0.02", "--u2", "0.001", "--every", "5e-4", "--snapshots",
                     "5e-4", "--interfaces", "frictionless", "--realizations", "1",
                     "--u2-fixed", "7e-4", "--out", str(tmp_path)])
    for name in ("fig4_38_distribution.png", "fig4_39_initial_e.png",
                 "fig4_40_e_frictionless.png", "fig4_41_dev_rate_frictionless.png",
                 "localization.png", "localization.csv", "realizations.csv",
                 "realizations.png", "summary.txt", "history_frictionless_random.csv"):
        assert (tmp_path / name).stat().st_size > 0, name
    hom, ran = res["frictionless", "homogeneous"], res["frictionless", "random"]
    # the homogeneous run starts uniform, the random one with the drawn field
    e_hom, e_ran = (r["snaps"]["initial"].cell_data["e"] for r in (hom, ran))
    assert e_hom.min() == e_hom.max() == 0.6
    assert 0.57 < e_ran.min() < 0.59 and 0.61 < e_ran.max() < 0.63
    assert [r["u2"] for r in ran["rows"]] == [5e-4, 1e-3]
    # drawn with pyvista on the curved cells: 6-node triangles (VTK 69), every soil cell
    last = ran["snaps"]["last"]["grid"]
    assert set(last.celltypes) == {69} and last.n_cells == e_ran.size
    assert np.all(np.isfinite(last.cell_data["ddev_rate"]))
    assert all(0 < r["A50"] < 1 for r in ran["rows"])
    rows = list(csv.DictReader((tmp_path / "realizations.csv").open()))
    assert [int(r["seed"]) for r in rows] == [1, 2]
    # another seed: another field, nearly the same platen force at small u2
    p1, p2 = (float(r["p_v_fixed"]) for r in rows)
    # (within 5 % with the confinement kept; 5.7 % apart since it is released over the
    # first 1 mm, at whose end this is compared: bound 10 %)
    assert p1 != p2 and math.isclose(p1, p2, rel_tol=0.10)


def test_the_onset_of_localization_is_not_the_dip_of_the_release():
    """A50 dips below the threshold at the end of the start pressure's release and
    recovers (h = 1 cm: 0.233 at u2 = 1 mm); the onset is the later crossing."""
    rows = [dict(u2=u * 1e-3, A50=a) for u, a in
            ((0.5, 0.45), (1.0, 0.233), (1.5, 0.367), (2.0, 0.374), (4.0, 0.32), (4.5, 0.22))]
    assert demo.onset(rows, 0.25) == 5e-4 + (0.45 - 0.25) / (0.45 - 0.233) * 5e-4
    assert math.isclose(demo.onset(rows, 0.25, after=1e-3), 4e-3 + 0.07 / 0.10 * 5e-4)
    assert demo.onset(rows, 0.2, after=1e-3) is None


@needs_mpirun
def test_the_demo_ends_on_two_ranks_without_realizations(tmp_path):
    """Regression: with ``--realizations 0`` rank 1 went to exit while rank 0 drew the
    figures, and rank 0's collector freed the last run's solver there, a collective the
    exiting rank never joined: the demo hung (without the collective free before the
    ranks part ways it times out here). Its summary is written and both runs are in it."""
    out = subprocess.run(
        [str(MPIRUN), "-n", "2", sys.executable, str(DEMO), "--h", "0.04", "--u2", "0.002",
         "--every", "5e-4", "--snapshots", "5e-4", "--interfaces", "frictionless",
         "--realizations", "0", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120,
        env=dict(os.environ, NUMBA_NUM_THREADS="1"))
    assert out.returncode == 0, out.stderr[-2000:]
    summary = (tmp_path / "summary.txt").read_text()
    assert "frictionless homogeneous" in summary and "frictionless random" in summary
