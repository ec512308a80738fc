"""Smoke test of the frictional-interface demo on a very coarse mesh: it builds every case
through the scene spec (as `soilbag run`), runs it and writes its tables and figure."""

import csv
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "demos"))
import ch4_soilbag_frictional as demo  # noqa: E402

from soilbag_fenicsx.scene_file import resolve_scene  # noqa: E402


def test_cases_are_scene_files():
    for case, interface in (("frictionless", "frictionless"), ("interlocked", "interlocked"),
                            ("delta_20", "frictional")):
        scene = resolve_scene(demo.scene_sections(case, 0.02, 1e4, 5e-3))
        assert scene["bag"]["interface"] == interface
        assert scene["platens"]["contact"] == "penalty"
        assert scene["loading"]["confinement_release"] == 5e-3
    assert resolve_scene(demo.scene_sections("delta_20", 0.02, 1e4, 1e-3))["bag"][
        "friction_angle"] == 20.0
    assert resolve_scene(demo.scene_sections("delta_20", 0.02, 1e4, 1e-3, 1e11))["platens"][
        "penalty"] == 1e11


def test_demo_writes_histories_summary_and_figure(tmp_path):
    demo.main(["--h", "0.04", "--u2", "0.0005", "--u2-compare", "0.00025",
               "--deltas", "20", "--references", "frictionless", "--out", str(tmp_path)])
    for case in ("frictionless", "delta_20"):
        rows = list(csv.DictReader((tmp_path / case / "history.csv").open()))
        assert float(rows[-1]["u2"]) == 0.0005 and float(rows[-1]["F_v"]) > 0
        assert json.loads((tmp_path / case / "summary.json").read_text())["stopped"] == "no"
    # the interface values at the points are read on the moved mesh: the stick indicator
    # is exactly 0 or 1 there (it read 0.996-1.0003 while the weights of the points
    # were those of the initial mesh)
    points = list(csv.DictReader((tmp_path / "delta_20" / "interface.csv").open()))
    assert points and {float(r["stick"]) for r in points} <= {0.0, 1.0}
    stress = list(csv.DictReader((tmp_path / "delta_20" / "bag_stress.csv").open()))
    assert stress and max(float(r["sigma_bag"]) for r in stress) > 0   # pulled somewhere
    assert not (tmp_path / "frictionless" / "bag_stress.csv").exists()  # uniform tension
    summary = list(csv.DictReader((tmp_path / "summary.csv").open()))
    assert sorted(r["case"] for r in summary) == ["delta_20", "frictionless"]
    table = (tmp_path / "table.md").read_text().splitlines()
    assert [line.split(" | ")[0] for line in table[2:]] == ["| delta_20", "| frictionless"]
    assert (tmp_path / "frictional_study.png").stat().st_size > 0
