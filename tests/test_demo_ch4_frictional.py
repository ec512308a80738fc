"""Smoke test of the frictional-interface demo on a very coarse mesh: it builds every case
through the scene spec (as `soilbag run`), runs it and writes its tables and figure."""

import csv
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "demos"))
import ch4_soilbag_frictional as demo  # noqa: E402

import pytest  # noqa: E402

from soilbag_fenicsx.scene_file import resolve_scene, write_scene  # noqa: E402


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
    # the same table and a figure from `soilbag run` folders: each names its case by its
    # resolved scene.toml (here written next to the demo's histories)
    for case in ("frictionless", "delta_20"):
        write_scene(tmp_path / case / "scene.toml",
                    resolve_scene(demo.scene_sections(case, 0.04, 1e4, 1e-3)))
    gathered = tmp_path / "gathered"
    demo.main(["--runs", str(tmp_path / "delta_20"), str(tmp_path / "frictionless"),
               "--out", str(gathered)])
    assert (gathered / "table.md").read_text() == (tmp_path / "table.md").read_text()
    assert (gathered / "frictional_study.png").stat().st_size > 0
    with pytest.raises(SystemExit, match="already given"):
        demo.main(["--runs", str(tmp_path / "delta_20"), str(tmp_path / "delta_20"),
                   "--out", str(gathered)])
    write_scene(tmp_path / "frictionless" / "scene.toml",
                resolve_scene(demo.scene_sections("frictionless", 0.02, 1e4, 1e-3)))
    with pytest.raises(SystemExit, match="different element sizes"):
        demo.main(["--runs", str(tmp_path / "delta_20"), str(tmp_path / "frictionless"),
                   "--out", str(gathered)])


def test_the_interface_along_the_bag_is_read_at_sigma_limit_or_at_the_end(tmp_path):
    rows = ["state,u2,x1,x2,g_T,tau,p_n,stick,sigma_bag",
            "\"u2 = 0.20 cm\",0.002,0.1,0.0,1e-5,0,0,1,1e6",
            "\"sigma_limit, u2 = 1.32 cm\",0.0132,0.1,0.0,2e-4,5,0,0,7e7",
            "\"sigma_limit, u2 = 1.32 cm\",0.0132,0.2,0.05,3e-4,6,0,1,6e7",
            "\"end, u2 = 1.40 cm\",0.014,0.1,0.0,5e-4,7,0,0,6.5e7"]
    (tmp_path / "interface_along_bag.csv").write_text("\n".join(rows) + "\n")
    at_limit = demo.interface_along_bag(tmp_path, reached=True)
    assert at_limit["x1"].tolist() == [0.1, 0.2] and at_limit["x2"].tolist() == [0.0, 0.05]
    assert at_limit["g_T"].tolist() == [2e-4, 3e-4] and at_limit["tau"].tolist() == [5, 6]
    assert at_limit["sigma_bag"].tolist() == [7e7, 6e7]
    at_end = demo.interface_along_bag(tmp_path, reached=False)
    assert at_end["g_T"].tolist() == [5e-4] and at_end["sigma_bag"].tolist() == [6.5e7]
    assert demo.interface_along_bag(tmp_path / "missing", reached=True) is None
    # the demo's own interface.csv (one state) is taken before a run's file
    demo.write_csv(tmp_path / "interface.csv", demo.INTERFACE_COLUMNS,
                   [[0.3, 0.1, 1e-3, 9, 1e5, 0, 5e7]])
    assert demo.interface_along_bag(tmp_path, reached=True)["x1"].tolist() == [0.3]
    demo.write_csv(tmp_path / "interface.csv", demo.INTERFACE_COLUMNS, [])   # a reference
    assert demo.interface_along_bag(tmp_path, reached=True) is None


def test_the_table_takes_u2_at_sigma_limit_as_the_summary_does():
    """u2 at sigma_limit is the run summary's (`limit_u2`: the crossing within the first
    increment at the limit, from the slope of the one before), not the end of that
    increment, and F_v there is interpolated (synthetic history, sigma_limit = 70 MPa)."""
    import numpy as np

    sigma_limit = demo.SIGMA_LIMIT
    h = {"u2": np.array([0.0, 0.01, 0.02, 0.03]),
         "sigma_bag_max": sigma_limit * np.array([0.0, 3.0, 6.0, 7.0]) / 7.0,
         "F_v": np.array([0.0, 1e5, 2e5, 4e5]), "p_v": np.zeros(4),
         "sigma_bag": sigma_limit * np.array([0.0, 3.0, 6.0, 7.0]) / 7.0}
    values = demo.limit_values(h)
    assert values["u2_limit"] == pytest.approx(0.02 + 0.01 / 3)
    assert values["F_v_limit"] == pytest.approx(2e5 + 2e5 / 3)
    h["sigma_bag_max"] = h["sigma_bag_max"] * 0.9
    assert all(np.isnan(v) for v in demo.limit_values(h).values())
