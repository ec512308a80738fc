"""The pictures of the shear-layer demo: the contour plots of the deformed 2D strip
(pyvista, `pictures.problem_grid`) and the profiles across the layer, on a coarse strip
sheared a little."""

import sys
from pathlib import Path

import numpy as np
import pytest

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.scenes.shear_layer import thesis_law
from soilbag_fenicsx.scenes.shear_strip import ShearStrip

sys.path.insert(0, str(Path(__file__).parents[1] / "demos"))
import ch3_shear_layer as demo  # noqa: E402

H0 = 0.04


@pytest.fixture(scope="module")
def strip():
    scene = ShearStrip(thesis_law(1e-3), 0.6, 100e3, b=0.025, h0=H0, element_size=5e-3,
                       base="case2")
    result = scene.run(0.02 * H0, StepControl(H0 / 250, H0 * 1e-7, H0 / 250))
    return scene, scene.history.arrays(), result.profiles[-1]


def test_strip_grid_holds_the_deformed_strip(strip):
    scene, hist, _ = strip
    grid = demo.strip_grid(scene, hist)
    assert grid.n_cells == 5 * 8                  # 2.5 cm x 4 cm in 5 mm squares
    assert set(grid.celltypes) == {70}                 # Lagrange quadrilaterals (VTK 70)
    # the current configuration: the base has moved by u1B
    base = grid.points[np.abs(grid.points[:, 1]) < 1e-9]
    assert base[:, 0].min() == pytest.approx(hist["u1B"][-1], abs=1e-12)
    e, rate = grid.cell_data["e"], grid.cell_data["ddev_rate"]
    assert np.all(np.isfinite(rate)) and rate.max() > 0 and np.ptp(e) > 0


def test_strip_contour_and_layer_profiles_are_drawn(strip, tmp_path):
    import matplotlib.image

    from soilbag_fenicsx.pictures import BACKGROUND, contour_figure

    scene, hist, profile = strip
    assert BACKGROUND == "white"
    path = contour_figure(tmp_path / "strip.png", [(demo.strip_grid(scene, hist), "case2")],
                          "e", "strip")
    image = matplotlib.image.imread(path)[..., :3]
    drawn = np.any(image < 0.95, axis=2)               # not the white background
    assert drawn.mean() > 0.05                         # the strip and its colour bar
    out = demo.layer_profiles(tmp_path / "profiles.png", profile, "strip_case2")
    assert out.stat().st_size > 20_000
