"""Field output of a coarse soilbag run read with pyvista (`soilbag_fenicsx.results`):
the named fields at the initial, the sigma_limit and the last frame."""

import numpy as np
import pytest

from soilbag_fenicsx import cli
from soilbag_fenicsx.fem.output import CELL_FIELDS
from soilbag_fenicsx.results import FieldSeries
from soilbag_fenicsx.soilbag_report import read_history

# curved cells (the default degree 2); a low sigma_limit is reached at the second of
# three increments (0.25, 0.375, 0.375 mm); fields_every keeps its default
SCENE = ("[geometry]\nh = 0.02\n[bag]\nsigma_limit = 0.8e6\n"
         "[loading]\nu2_end = 0.001\ndu_first = 2.5e-4\n")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    base = tmp_path_factory.mktemp("fields")
    (base / "scene.toml").write_text(SCENE)
    assert cli.main(["run", str(base / "scene.toml"), "--out", str(base / "run")]) == 0
    return base / "run"


def test_field_series_has_initial_limit_and_final_frames(run):
    series = FieldSeries(run)
    hist = read_history(run / "history.csv")
    assert [f.labels for f in series.frames] == [("initial",), ("sigma_limit",), ("final",)]
    assert [f.increment for f in series.frames] == [0, 2, 3]
    np.testing.assert_array_equal(series.u2, hist["u2"][[0, 2, 3]])
    assert series.at(0.0009) == 2 and series.labelled("sigma_limit") == 1
    for i in range(len(series)):
        grid = series.mesh(i)
        assert set(CELL_FIELDS) <= set(grid.cell_data), i
        assert {"u", "omega"} <= set(grid.point_data), i
        assert set(grid.celltypes) == {69}       # 6-node Lagrange triangles (VTK 69)
    first, last = series.mesh(0), series.mesh(2)
    assert np.allclose(first.point_data["u"], 0.0)
    # the frames are the deformed configuration: x = X + u, the top at H0 - u2
    reference = last.points[:, :2] - last.point_data["u"][:, :2]
    assert np.allclose(reference, first.points[:, :2], atol=1e-12)
    assert last.points[:, 1].max() == pytest.approx(0.10 - hist["u2"][-1], abs=1e-9)
    assert np.all(last.cell_data["p"] > 0) and np.all(np.isfinite(last.cell_data["ddev_rate"]))
