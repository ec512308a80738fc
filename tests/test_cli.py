"""The ``soilbag`` command line and the scene files (issue 9)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from soilbag_fenicsx import cli
from soilbag_fenicsx.scene_file import (SceneError, defaults, dumps_scene, load_scene,
                                        loads_scene, resolve_scene)

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "scenes").glob("*.toml"))
SMOKE = ROOT / "scenes" / "coarse_smoke.toml"


def test_shipped_scenes_exist_and_validate():
    names = {p.name for p in SCENES}
    assert {"frictionless.toml", "interlocked.toml", "coarse_smoke.toml"} <= names
    for path in SCENES:
        scene = load_scene(path)
        assert set(scene) == set(defaults())
    assert load_scene(ROOT / "scenes" / "interlocked.toml")["bag"]["interface"] == "interlocked"
    smoke = load_scene(SMOKE)
    assert smoke["geometry"]["h"] == 0.02 and smoke["loading"]["u2_end"] == 0.001


def test_empty_scene_is_the_default_thesis_soilbag():
    scene = loads_scene("")
    assert scene == load_scene(None) == defaults()
    assert scene["geometry"]["h"] == 0.005 and scene["loading"]["u2_end"] == 0.025
    assert scene["bag"]["interface"] == "frictionless"
    assert load_scene(ROOT / "scenes" / "frictionless.toml") == scene


def test_resolved_scene_round_trips_through_toml():
    scene = resolve_scene({"geometry": {"kind": "stadium", "B0": 0.4, "h": 0.01},
                           "material": {"polar": False}, "output": {"fields_every": 3}})
    assert scene["geometry"]["r"] == 0.05   # H0/2 for a stadium
    assert loads_scene(dumps_scene(scene, header="a\nb")) == scene


@pytest.mark.parametrize("text, message", [
    ("[bag]\ninterface = 'glued'\n",
     "bag.interface must be one of ['frictionless', 'interlocked'], got 'glued'"),
    ("[bag]\ncolour = 'red'\n", "unknown key bag.colour"),
    ("[bag]\nrotation_tie = 'glue'\n",
     "bag.rotation_tie must be one of ['lagrange', 'penalty'], got 'glue'"),
    ("[lighting]\nx = 1\n", "unknown section [lighting]"),
    ("[geometry]\ndegree = 3\n", "geometry.degree must be one of [1, 2], got 3"),
    ("[bag]\nupdate_section = 'no'\n", "bag.update_section must be true or false"),
    ("[loading]\ndu_max = 0\n", "loading.du_max must be > 0"),
    ("[geometry]\nh = -0.01\n", "geometry.h must be > 0, got -0.01"),
    ("[geometry]\nB0 = 'wide'\n", "geometry.B0 must be a number, got 'wide'"),
    ("[material]\npolar = 1\n", "material.polar must be true or false, got 1"),
    ("[output]\nfields_every = 1.5\n", "output.fields_every must be an integer"),
    ("[output]\ncheckpoint_every = -1\n", "output.checkpoint_every must be >= 0, got -1"),
    ("[geometry]\nr = 0.2\n", "geometry.r must be <="),
    ("[geometry]\nkind = 'stadium'\nr = 0.01\n", "geometry.r must be H0/2"),
    ("[loading]\ndu_first = 0.1\nu2_end = 0.01\n", "loading.du_first must be <="),
    ("[geometry\n", "not valid TOML"),
])
def test_bad_scene_names_the_key(tmp_path, capsys, text, message):
    with pytest.raises(SceneError, match=None) as exc:
        loads_scene(text)
    assert message in str(exc.value)
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert cli.main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_missing_files_exit_2(tmp_path, capsys):
    assert cli.main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "scene file not found" in capsys.readouterr().err
    assert cli.main(["report", str(tmp_path)]) == 2
    assert "has no history.csv" in capsys.readouterr().err


def test_no_subcommand_prints_help(capsys):
    assert cli.main([]) == 0
    out = capsys.readouterr().out
    for command in ("run", "analytic", "element-test", "mesh", "report"):
        assert command in out


def test_run_smoke_scene_and_report(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", str(SMOKE), "--out", str(out)]) == 0
    for name in ("history.csv", "scene.toml", cli.VERSIONS_FILE, "summary.txt",
                 "fig4_14_bag.png"):
        assert (out / name).stat().st_size > 0, name
    assert load_scene(out / "scene.toml") == load_scene(SMOKE)
    versions = (out / cli.VERSIONS_FILE).read_text()
    for key in ("python", "dolfinx", "numba", "numpy"):
        assert f"\n{key} = " in "\n" + versions
    assert "reached the final displacement" in capsys.readouterr().out

    assert cli.main(["report", str(out)]) == 0
    report = (out / "report.md").read_text()
    summary = (out / "summary.txt").read_text().splitlines()
    assert summary[0] in report and "last u2 = 0.100 cm" in report
    assert "![fig4_14_bag](fig4_14_bag.png)" in report
    assert "| u2 |" in report or "| u2" in report


def test_element_test_writes_csv(tmp_path):
    path = tmp_path / "x.csv"
    assert cli.main(["element-test", "biaxial", "--e0", "0.6", "--p0", "1e5", "--strain",
                     "0.01", "--steps", "10", "--out", str(path)]) == 0
    rows = path.read_text().splitlines()
    assert rows[0].startswith("strain,s11") and len(rows) == 12


def test_element_test_bad_value_exits_2(capsys):
    assert cli.main(["element-test", "biaxial", "--e0", "5", "--p0", "1e5",
                     "--strain", "0.01", "--steps", "5"]) == 2
    assert "e0" in capsys.readouterr().err


def test_mesh_writes_msh(tmp_path, capsys):
    path = tmp_path / "m.msh"
    assert cli.main(["mesh", "--h", "0.02", "--out", str(path)]) == 0
    assert path.read_text().startswith("$MeshFormat")
    assert '"cells"' in capsys.readouterr().out


def test_run_np2_subprocess(tmp_path):
    """``--np 2`` re-launches itself under the venv's mpirun."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    script = Path(sys.executable).parent / "soilbag"
    cmd = ([str(script)] if script.exists() else [sys.executable, "-m", "soilbag_fenicsx.cli"])
    res = subprocess.run(cmd + ["run", str(SMOKE), "--out", str(tmp_path), "--np", "2"],
                         env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "mpi_ranks = 2" in (tmp_path / cli.VERSIONS_FILE).read_text()
    assert (tmp_path / "history.csv").stat().st_size > 0
    assert res.stdout.count("reached the final displacement") == 1   # rank 0 only


def test_analytic_writes_figures(tmp_path):
    assert cli.main(["analytic", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig4_10.png").stat().st_size > 0
