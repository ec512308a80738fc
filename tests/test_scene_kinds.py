"""Scene kinds other than the soilbag: ``soilbag run`` on an element-test and a
shear-layer scene file gives exactly the run of the underlying module called directly,
and a scene names its kind (unknown kinds and sections of another kind are refused)."""

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from soilbag_fenicsx import cli, element_test
from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.material import QUARTZ_SAND
from soilbag_fenicsx.scene_file import SceneError, dumps_scene, loads_scene

ROOT = Path(__file__).resolve().parents[1]


def _history(directory):
    with (Path(directory) / "history.csv").open(newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_element_test_scene_equals_the_element_test(tmp_path):
    out = tmp_path / "tri"
    assert cli.main(["run", str(ROOT / "scenes" / "ch2_triaxial.toml"), "--out", str(out)]) == 0
    cols, data = _history(out)
    rec = element_test.run("triaxial", 0.60, 1.0e5, 0.15, steps=300,
                           params=dataclasses.replace(QUARTZ_SAND, p_cut=0.0), polar=False)
    ref_cols, ref = rec.as_table()
    assert cols == ref_cols
    assert np.array_equal(data, ref)                       # every digit
    assert (out / "history.units.csv").is_file()
    assert "reached the end" in (out / "summary.txt").read_text()
    assert 'kind = "element_test"' in (out / "scene.toml").read_text()
    assert (out / "history.png").stat().st_size > 10_000      # the figure of the kind


SHEAR = 'kind = "shear_layer"\n[material]\nd50 = 1.0e-3\n[loading]\nu1B_end = 0.002\ndu_max = 4.0e-4\n'


def test_shear_layer_scene_equals_the_shear_column(tmp_path):
    from soilbag_fenicsx.scenes.shear_layer import ShearColumn, thesis_law

    scene = tmp_path / "layer.toml"
    scene.write_text(SHEAR)
    out = tmp_path / "layer"
    assert cli.main(["run", str(scene), "--out", str(out)]) == 0
    cols, data = _history(out)
    column = ShearColumn(thesis_law(1e-3), 0.60, 1.0e5, h0=0.04, element_size=1.25e-3)
    column.run(0.002, StepControl(4e-4, 0.04 * 1e-7, 4e-4))
    ref = column.history.arrays()
    for i, c in enumerate(cols):
        assert np.array_equal(data[:, i], ref[c], equal_nan=True), c
    assert data[-1, cols.index("u1B")] == pytest.approx(0.002)
    assert (out / "history.png").stat().st_size > 10_000


def test_every_kind_has_its_figure_columns():
    from soilbag_fenicsx.scenes.kinds import (ELEMENT_TEST_UNITS, FIGURES, RUNNERS,
                                              SHEAR_LAYER_UNITS)

    assert set(FIGURES) == set(RUNNERS)
    units = {"element_test": ELEMENT_TEST_UNITS, "shear_layer": SHEAR_LAYER_UNITS}
    for kind, (x, ys) in FIGURES.items():
        assert {x, *ys} <= set(units[kind]), kind


def test_a_scene_names_its_kind_and_its_sections():
    scene = loads_scene(SHEAR)
    assert scene["kind"] == "shear_layer" and scene["layer"]["h0"] == 0.04
    assert loads_scene(dumps_scene(scene)) == scene
    assert scene["material"]["p_cut"] == 0.0 and scene["material"]["p_init"] == 1e5
    with pytest.raises(SceneError, match="kind must be one of"):
        loads_scene('kind = "column"\n')
    with pytest.raises(SceneError, match=r"unknown section \[bag\] of a shear_layer scene"):
        loads_scene(SHEAR + "[bag]\nE = 1.0\n")
    with pytest.raises(SceneError, match=r"unknown section \[layer\] of a soilbag scene"):
        loads_scene("[layer]\nh0 = 0.04\n")


def test_other_kinds_run_on_one_rank_without_restart(tmp_path, capsys):
    scene = tmp_path / "layer.toml"
    scene.write_text(SHEAR)
    assert cli.main(["run", str(scene), "--out", str(tmp_path / "o"), "--np", "2"]) \
        == cli.BAD_INPUT
    assert "runs on one rank and without restart" in capsys.readouterr().err
