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
    from soilbag_fenicsx.scene_file import KINDS as SCENE_KINDS
    from soilbag_fenicsx.scenes.kinds import KINDS

    assert set(KINDS) == set(SCENE_KINDS) - {"soilbag"}
    for name, kind in KINDS.items():
        x, ys = kind.figure
        assert {x, *ys} <= set(kind.columns), name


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


def test_shear_layer_writes_its_profile(tmp_path):
    """The last state across the height: u1 is u1B at the base and 0 on top, the node
    heights end at the current height h, the points lie inside; the figure is drawn."""
    scene = tmp_path / "layer.toml"
    scene.write_text(SHEAR)
    out = tmp_path / "layer"
    assert cli.main(["run", str(scene), "--out", str(out)]) == 0
    cols, hist = _history(out)
    last = dict(zip(cols, hist[-1]))
    with (out / "profile_nodes.csv").open(newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["x2", "u1", "u2", "omega"]
    nodes = np.array(rows[1:], dtype=float)
    assert nodes[0, 0] == pytest.approx(0.0, abs=1e-15)   # the base, moved by round-off
    assert nodes[0, 1] == pytest.approx(last["u1B"], rel=1e-12)
    assert nodes[-1, 0] == pytest.approx(last["h"], rel=1e-12)
    assert nodes[-1, 1] == pytest.approx(0.0, abs=1e-15)
    assert np.all(np.diff(nodes[:, 0]) > 0)
    with (out / "profile_points.csv").open(newline="") as f:
        rows = list(csv.reader(f))
    points = np.array(rows[1:], dtype=float)
    assert rows[0][:3] == ["x2", "e", "e_c"]
    assert len(points) == len(nodes) - 1   # 2 points per cell, 2 n + 1 nodes of P2
    assert 0 < points[:, 0].min() and points[:, 0].max() < last["h"]
    assert last["e_max"] == pytest.approx(points[:, 1].max(), rel=1e-12)
    assert (out / "profile_points.units.csv").is_file()
    assert (out / "profile.png").stat().st_size > 10_000


def test_an_interrupted_shear_layer_keeps_every_state_done(tmp_path):
    """SIGINT during a long shear: exit 128 + 2 after the current increment, history.csv
    holds every state up to it (streamed), the summary says why, the profile is there."""
    import os
    import signal
    import subprocess
    import sys
    import time

    scene = tmp_path / "long.toml"
    scene.write_text(SHEAR.replace("u1B_end = 0.002", "u1B_end = 0.05")
                     .replace("du_max = 4.0e-4", "du_max = 2.0e-5"))
    out = tmp_path / "long"
    proc = subprocess.Popen([sys.executable, "-m", "soilbag_fenicsx.cli", "run", str(scene),
                             "--out", str(out)], env=dict(os.environ, NUMBA_NUM_THREADS="1"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    history = out / "history.csv"
    deadline = time.time() + 240
    while time.time() < deadline and not (history.is_file()
                                          and len(history.read_text().splitlines()) > 4):
        time.sleep(0.1)
    assert proc.poll() is None, "the run ended before the test could stop it"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGINT, err
    assert "stopped by SIGINT" in err and "run it again" in err
    cols, data = _history(out)
    assert len(data) >= 4 and data[-1, cols.index("u1B")] < 0.05
    assert np.all(np.diff(data[:, cols.index("u1B")]) > 0)
    assert "stopped by SIGINT" in (out / "summary.txt").read_text()
    assert (out / "profile_nodes.csv").is_file()
