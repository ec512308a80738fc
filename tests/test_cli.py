"""The ``soilbag`` command line, the scene files, the results folder and the material card."""

import csv
import dataclasses
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import soilbag_fenicsx
from soilbag_fenicsx import cli, run_folder
from soilbag_fenicsx.material import PRESETS, QUARTZ_SAND
from soilbag_fenicsx.scene_file import (CARD, SCHEMA, SceneError, band_resolved, defaults,
                                        dumps_scene, kind_of, load_scene, loads_scene,
                                        material_parameters, resolve_scene, warnings)

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "scenes").glob("*.toml"))
SMOKE = ROOT / "scenes" / "coarse_smoke.toml"


def test_shipped_scenes_exist_and_validate():
    names = {p.name for p in SCENES}
    assert {"frictionless.toml", "interlocked.toml", "coarse_smoke.toml"} <= names
    for path in SCENES:
        scene = load_scene(path)
        assert set(scene) == set(defaults(kind_of(scene)))
    assert load_scene(ROOT / "scenes" / "interlocked.toml")["bag"]["interface"] == "interlocked"
    smoke = load_scene(SMOKE)
    assert smoke["geometry"]["h"] == 0.02 and smoke["loading"]["u2_end"] == 0.001


def test_the_written_out_scene_has_every_key():
    """scenes/frictionless.toml writes every key of the soilbag schema but the constants
    of the material card, which come from material.preset (d50 written out too)."""
    raw = tomllib.loads((ROOT / "scenes" / "frictionless.toml").read_text())
    card = set(CARD) - {"d50"}
    for section, keys in SCHEMA.items():
        want = set(keys) - (card if section == "material" else set())
        assert set(raw[section]) == want, section
        for key in want:                       # each with its default
            assert raw[section][key] == keys[key][0], f"{section}.{key}"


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


def test_bag_penalties_reach_the_bag():
    from soilbag_fenicsx.scenes.soilbag_build import build_soilbag

    base = {"geometry": {"h": 0.04}, "platens": {"contact": "penalty"}}
    frictional = build_soilbag(resolve_scene({**base, "bag": {
        "interface": "frictional", "friction_angle": 20.0, "rotation_penalty": 3.0e6,
        "stick_stiffness": 2.0e10}})).scene.bag
    assert float(frictional._k_w.value) == 3.0e6 and float(frictional._k_t.value) == 2.0e10
    tied = build_soilbag(resolve_scene({**base, "bag": {
        "interface": "interlocked", "rotation_tie": "penalty",
        "rotation_penalty": 3.0e6}})).scene.bag
    assert float(tied._k.value) == 3.0e6
    # 0: the default 100 E t of both ties
    default = build_soilbag(resolve_scene({**base, "bag": {
        "interface": "interlocked", "rotation_tie": "penalty"}})).scene.bag
    assert float(default._k.value) == pytest.approx(100 * 533.0e6 * 0.3e-3)


def test_discretization_section_reaches_the_problem():
    from soilbag_fenicsx.scenes.soilbag_build import build_soilbag

    scene = resolve_scene({"geometry": {"h": 0.04},
                           "discretization": {"u_degree": 1, "quadrature_degree": 1,
                                              "law_tolerance": 1e-3}})
    P = build_soilbag(scene).scene.problem
    assert P.rule.degree == 1 and P.rule.n_per_cell == 1
    assert [P.W.sub(i).ufl_element().embedded_superdegree for i in range(2)] == [1, 1]
    assert P.law.settings.tol == 1e-3
    default = build_soilbag(resolve_scene({"geometry": {"h": 0.04}})).scene.problem
    assert default.rule.n_per_cell == 3 and default.law.settings.tol == 1e-4
    assert [default.W.sub(i).ufl_element().embedded_superdegree for i in range(2)] == [2, 1]


@pytest.mark.parametrize("text, message", [
    ("[bag]\ninterface = 'glued'\n",
     "bag.interface must be one of ['frictionless', 'interlocked', 'frictional'], got "
     "'glued'"),
    ("[bag]\ncolour = 'red'\n", "unknown key bag.colour"),
    ("[bag]\nrotation_tie = 'glue'\n",
     "bag.rotation_tie must be one of ['lagrange', 'penalty'], got 'glue'"),
    ("[lighting]\nx = 1\n", "unknown section [lighting]"),
    ("[geometry]\ndegree = 3\n", "geometry.degree must be one of [1, 2], got 3"),
    ("[discretization]\nquadrature_degree = 5\n",
     "discretization.quadrature_degree must be one of [1, 2, 3, 4], got 5"),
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
    ("[material]\ne0 = 0.3\n", "material.e0 = 0.3 is outside [e_d, e_i]"),
    ("[material]\ne0 = 1.19\n", "material.e0 = 1.19 is outside [e_d, e_i]"),
    ("[material]\np_init = 0\n", "material.p_init must be > 0"),
    ("[material]\np_init = 50.0\n", "material.p_init must be > material.p_cut = 100.0"),
    ("[material]\np_cut = 0.0\n", "loading.keep_confinement must be true when"),
    ("[geometry]\nkind = 'stadium'\nB0 = 0.1\n", "geometry.B0 must be > geometry.H0"),
    ("[geometry]\nB0 = 0.08\nr = 0.01\n", "geometry.B0 must be > geometry.H0"),
    ("[material]\ne_c0 = 0.4\n", "material.e_c0 must be > e_d0 = 0.51, got 0.4"),
    ("[material]\nphi_c = 95\n", "material.phi_c must lie in (0, 90)"),
    ("[material]\nhi = 'x'\n", "material.hi must be one of ['thesis', 'consistent']"),
    ("[material]\npreset = 'moon_dust'\n", "material.preset must be one of"),
    ("[bag]\nE = 0\n", "bag.E must be > 0"),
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
    assert cli.main(["run", str(tmp_path)]) == 2          # a folder given for the scene
    assert "is a folder, not a scene file" in capsys.readouterr().err
    assert cli.main(["report", str(tmp_path)]) == 2
    assert "has no history.csv" in capsys.readouterr().err


def test_no_subcommand_prints_help_and_fails(capsys):
    assert cli.main([]) == cli.BAD_INPUT
    err = capsys.readouterr().err
    for command in ("run", "check", "analytic", "element-test", "mesh", "report"):
        assert command in err


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"soilbag {soilbag_fenicsx.__version__}"


def test_every_option_has_help_without_issue_words():
    ap = cli.parser()
    subs = next(a for a in ap._actions if a.choices and "run" in a.choices).choices
    for name, sub in [("soilbag", ap)] + list(subs.items()):
        for action in sub._actions:
            assert action.help, f"{name} {action.option_strings or action.dest} has no help"
            assert "issue" not in action.help.lower(), (name, action.help)
        assert "issue" not in (sub.description or "").lower()


def test_negative_option_value_reaches_the_check(capsys):
    assert cli.main(["element-test", "biaxial", "--e0", "0.6", "--p0", "-1e5",
                     "--strain", "0.01"]) == cli.BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err == "soilbag element-test: error: p0 must be a positive pressure in Pa, " \
                  "got -100000.0"


def test_binary_scene_file_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bin.toml"
    bad.write_bytes(bytes(range(256)))
    assert cli.main(["check", str(bad)]) == cli.BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert "not a text file" in err and len(err.splitlines()) == 1


def test_check_command_reports_warnings(tmp_path, capsys):
    assert cli.main(["check", str(SMOKE)]) == 0
    out = capsys.readouterr().out
    assert "valid; material quartz_sand" in out and "warning: mesh: h = 40.0 d50" in out
    bad = tmp_path / "bad.toml"
    bad.write_text("[material]\ne0 = 0.3\n")
    assert cli.main(["check", str(bad)]) == cli.BAD_INPUT
    assert "material.e0 = 0.3 is outside" in capsys.readouterr().err


@pytest.mark.parametrize("values, start", [
    ({"bag": {"E": 1.0}}, "bag: the strain at the strength"),
    ({"loading": {"u2_end": 0.05}}, "loading: u2_end = 0.05 m is 50% of H0"),
    ({"geometry": {"h": 0.005}}, "mesh: h = 10.0 d50 > 5.3 d50"),
])
def test_plausibility_warnings(values, start):
    fine = {"geometry": {"h": 0.002}}
    assert warnings(resolve_scene(fine)) == []
    assert band_resolved(resolve_scene(fine))
    found = warnings(resolve_scene({**fine, **values}))
    assert len(found) == 1 and found[0].startswith(start)


def test_material_card_presets_and_custom_constants():
    assert resolve_scene({})["material"]["h_s"] == QUARTZ_SAND.h_s
    ka = resolve_scene({"material": {"preset": "karlsruhe_sand"}})
    assert material_parameters(ka) == dataclasses.replace(PRESETS["karlsruhe_sand"],
                                                          p_cut=100.0)
    custom = resolve_scene({"material": {"preset": "karlsruhe_sand", "phi_c": 33.0,
                                         "hi": "consistent", "a_m": 2.0}})
    p = material_parameters(custom)
    assert (p.phi_c, p.hi, p.a_m, p.h_s) == (33.0, "consistent", 2.0, 5800.0e6)
    assert loads_scene(dumps_scene(custom)) == custom   # the resolved card round-trips


@pytest.mark.parametrize("card, preset", [
    ("[material]\npreset = 'karlsruhe_sand'\n", "karlsruhe_sand"),
    ("[material]\nphi_c = 34.0\nalpha = 0.2\ne_i0 = 1.1\n", "quartz_sand"),
])
def test_element_test_of_a_card_matches_the_reference(tmp_path, capsys, card, preset):
    from test_element_tests import P0, _reference

    from soilbag_fenicsx import element_test as et

    path = tmp_path / "card.toml"
    path.write_text(card)
    params = material_parameters(load_scene(path))
    assert params.p_cut == 100.0 and load_scene(path)["material"]["preset"] == preset
    csv_path = tmp_path / "bx.csv"
    steps, strain = 80, 0.06
    assert cli.main(["element-test", "biaxial", "--e0", "0.62", "--p0", str(P0), "--strain",
                     str(strain), "--steps", str(steps), "--material", str(path), "--out",
                     str(csv_path)]) == 0
    data = np.loadtxt(csv_path, delimiter=",", skiprows=1)
    S_ref, _ = _reference("biaxial", 0.62, strain, steps, par=params)
    phi_ref = et.mobilized_friction_angle(S_ref).max()
    assert abs(data[:, -1].max() - phi_ref) < 0.05
    default = et.run("biaxial", 0.62, P0, strain, steps=steps)
    assert abs(default.peak_phi_m - phi_ref) > 0.5   # the card changes the result
    units = (tmp_path / "bx.units.csv").read_text().splitlines()
    assert [u.split(",")[0] for u in units[1:]] == et.ElementTestRecord.as_table(
        default)[0]


def test_element_test_failing_part_way_keeps_its_rows(tmp_path, capsys):
    path = tmp_path / "oed.csv"
    assert cli.main(["element-test", "oedometer", "--e0", "0.6", "--p0", "1e5",
                     "--strain", "0.6", "--steps", "3", "--out", str(path)]) == \
        cli.STOPPED_SHORT
    err = capsys.readouterr().err.strip()
    assert err.startswith("soilbag element-test: stopped at strain 0.4 of 0.6: step 3:")
    assert len(err.splitlines()) == 1
    assert len(path.read_text().splitlines()) == 1 + 3   # header, strains 0, 0.2, 0.4


def test_history_units_cover_every_column():
    from soilbag_fenicsx.fem.stepping import StepLog
    from soilbag_fenicsx.scenes.soilbag import HISTORY_COLUMNS

    assert list(cli.HISTORY_UNITS) == list(HISTORY_COLUMNS)

    class Rec:
        converged, iterations, residuals, seconds, message = True, 1, [1.0], 0.1, "ok"
        timers = {"law": 0, "residual": 0, "jacobian": 0}
        points_below_e_d_far = 0
        pass_iterations = [1]

    log = StepLog()
    log.add(0.0, 1e-4, Rec())
    assert list(cli.LOG_UNITS) == list(log.rows[0])


def test_report_of_a_frictional_run_names_the_thesis_limits(tmp_path):
    """The thesis computes no frictional interface: the summary and the report give its two
    limits instead of a thesis value (they once compared a frictional run with the
    frictionless thesis, and `soilbag report` stopped with a KeyError)."""
    scene = tmp_path / "frictional.toml"
    scene.write_text('[geometry]\nh = 0.04\n[bag]\ninterface = "frictional"\n'
                     'friction_angle = 20.0\n[platens]\ncontact = "penalty"\n'
                     '[loading]\nu2_end = 5.0e-4\n[output]\nfields_every = 0\n')
    out = tmp_path / "run"
    assert cli.main(["run", str(scene), "--out", str(out)]) == 0
    # the interface along the bag: the first increment beyond 0.2 cm is not reached here,
    # so the last one only, every point of the bag
    with (out / "interface_along_bag.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert {r["state"] for r in rows} == {"end, u2 = 0.05 cm"}
    assert rows and len(rows) % 3 == 0       # the 3 Gauss-Lobatto points of each bag facet
    assert {float(r["stick"]) for r in rows} <= {0.0, 1.0}
    assert max(abs(float(r["tau"])) for r in rows) > 0
    assert (out / "interface_along_bag.png").stat().st_size > 0
    # the largest point stress of the history is that of the points written for the same
    # increment, and no facet mean exceeds it
    with (out / "history.csv").open() as f:
        last = list(csv.DictReader(f))[-1]
    point_max = max(float(r["sigma_bag"]) for r in rows)
    assert float(last["sigma_bag_point_max"]) == pytest.approx(point_max, rel=1e-12)
    assert float(last["sigma_bag_max"]) <= point_max * (1 + 1e-12)
    limits = "not computed in the thesis; its limits: frictionless 1.9 cm, interlocked 1.4 cm"
    assert limits in (out / "summary.txt").read_text()
    assert cli.main(["report", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "| thesis (frictionless and interlocked FE only) |" in report
    assert limits in report and "not computed (interlocked: at mid-length)" in report


def test_run_smoke_scene_and_report(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", str(SMOKE), "--out", str(out)]) == 0
    for name in ("history.csv", "scene.toml", cli.VERSIONS_FILE, "summary.txt",
                 "fig4_14_bag.png", "console.log", "history.units.csv", "log.units.csv"):
        assert (out / name).stat().st_size > 0, name
    assert load_scene(out / "scene.toml") == load_scene(SMOKE)
    versions = (out / cli.VERSIONS_FILE).read_text()
    for key in ("python", "dolfinx", "numba", "numpy"):
        assert f"\n{key} = " in "\n" + versions
    printed = capsys.readouterr().out
    assert "reached the final displacement" in printed
    assert printed.strip().splitlines()[-1] in (out / "console.log").read_text()
    summary = (out / "summary.txt").read_text()
    assert "warning: mesh: h = 40.0 d50" in summary

    assert cli.main(["report", str(out)]) == 0
    report = (out / "report.md").read_text()
    summary = summary.splitlines()
    assert summary[0] in report and "last u2 = 0.100 cm" in report
    assert "![fig4_14_bag](fig4_14_bag.png)" in report
    assert "| u2 |" in report or "| u2" in report
    assert "| shear band at end of run (u2 = " in report and "| not resolved: " in report
    assert "## Plausibility warnings" in report

    # a second run into the folder is refused and changes nothing
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    capsys.readouterr()
    assert cli.main(["run", str(SMOKE), "--out", str(out)]) == cli.BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err == f"soilbag run: error: {out} holds another run; --replace clears it, " \
                  "--restart continues it, or choose another --out"
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before

    # a folder in use by a running run: refused at once
    lock = run_folder.Lock(out)
    try:
        t0 = time.perf_counter()
        assert cli.main(["run", "--restart", str(out)]) == cli.BAD_INPUT
        assert time.perf_counter() - t0 < 5
        assert f"{out} is in use by another run (pid {os.getpid()})" in capsys.readouterr().err
    finally:
        lock.release()

    # a truncated or corrupt checkpoint: one line
    ckpt = out / "checkpoint.npz"
    data = ckpt.read_bytes()
    for broken in (data[: len(data) // 2], b"not a zip file"):
        ckpt.write_bytes(broken)
        assert cli.main(["run", "--restart", str(out)]) == cli.BAD_INPUT
        err = capsys.readouterr().err.strip()
        assert "checkpoint.npz is corrupt or truncated" in err and len(err.splitlines()) == 1

    # --replace clears the earlier run (stale files included) and runs again
    (out / "stale.bp").mkdir()
    assert cli.main(["run", str(SMOKE), "--out", str(out), "--replace"]) == 0
    assert not (out / "stale.bp").exists() and not (out / "report.md").exists()
    rows = (out / "history.csv").read_text().splitlines()
    assert len(rows) == 1 + 3   # header, equilibrium, two increments: not mixed


def test_results_folder_refusals(tmp_path, capsys):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("keep me")
    for extra in ([], ["--replace"]):
        assert cli.main(["run", str(SMOKE), "--out", str(foreign)] + extra) == cli.BAD_INPUT
        assert "is not empty and holds no soilbag run" in capsys.readouterr().err
    assert (foreign / "thesis.tex").read_text() == "keep me"
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert cli.main(["run", str(SMOKE), "--out", str(a_file / "out")]) == cli.BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert "cannot create the results folder" in err and len(err.splitlines()) == 1


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_results_folder(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert cli.main(["run", str(SMOKE), "--out", str(ro)]) == cli.BAD_INPUT
        assert "cannot write into the results folder" in capsys.readouterr().err
    finally:
        ro.chmod(0o700)


def test_run_that_stops_short_exits_3_and_keeps_its_results(tmp_path, capsys):
    """A stiff bag (E = 1e30 Pa) ends at the minimum step before u2_end."""
    scene = tmp_path / "stiff.toml"
    scene.write_text("[geometry]\nh = 0.02\n[bag]\nE = 1.0e30\n"
                     "[loading]\nu2_end = 0.002\n")
    out = tmp_path / "run"
    assert cli.main(["run", str(scene), "--out", str(out)]) == cli.STOPPED_SHORT
    err = capsys.readouterr().err.strip()
    assert err.startswith("soilbag run: stopped short at u2 = ") and "of 0.200 cm" in err
    assert "step size" in err and len(err.splitlines()) == 1
    summary = (out / "summary.txt").read_text()
    assert summary.startswith("run: stopped: step size")
    rows = (out / "history.csv").read_text().splitlines()
    assert len(rows) > 2 and (out / "checkpoint.npz").is_file()


def test_failed_initial_equilibrium_is_one_line(tmp_path, capsys):
    """A bag of E = 1 Pa: a warning before the run, no initial equilibrium, exit 3."""
    scene = tmp_path / "soft.toml"
    scene.write_text("[geometry]\nh = 0.02\n[bag]\nE = 1.0\n[loading]\nu2_end = 0.001\n")
    out = tmp_path / "run"
    assert cli.main(["run", str(scene), "--out", str(out)]) == cli.STOPPED_SHORT
    captured = capsys.readouterr()
    assert "warning: bag: the strain at the strength" in captured.out
    err = captured.err.strip()
    assert err.startswith("soilbag run: stopped at u2 = 0 of 0.100 cm: initial equilibrium "
                          "failed") and len(err.splitlines()) == 1
    summary = (out / "summary.txt").read_text()
    assert summary.startswith("run: stopped at u2 = 0 cm after 0 increments: initial "
                              "equilibrium failed")
    assert "warning: bag: the strain at the strength" in summary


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


def _watched_pair(rank_code: str, grace: float):
    """A stand-in launcher (``sleep``), a stand-in rank running ``rank_code`` and the
    rank's watchdog (`launcher_watchdog`, polling every 0.05 s); ``rank_code`` prints
    "ready" once its signal handlers are in place."""
    from soilbag_fenicsx import launcher_watchdog

    launcher = subprocess.Popen(["sleep", "60"])
    # the rank says when its handlers are in place: a fixed wait (0.3 s) was not always
    # enough for the interpreter to start on a loaded machine
    rank = subprocess.Popen([sys.executable, "-c", rank_code], stdout=subprocess.PIPE,
                            text=True)
    assert rank.stdout.readline().strip() == "ready"
    dog = subprocess.Popen([sys.executable, "-S", launcher_watchdog.__file__,
                            str(launcher.pid), str(rank.pid), str(grace), "0.05"],
                           start_new_session=True)
    return launcher, rank, dog


def test_watchdog_kills_a_rank_that_ignores_the_stop_request():
    """Launcher gone: SIGTERM to the rank, SIGKILL after the grace time if it stays."""
    launcher, rank, dog = _watched_pair(
        "import signal, time\nsignal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
        "print('ready', flush=True)\ntime.sleep(60)",
        grace=1.0)
    time.sleep(0.3)
    assert rank.poll() is None and dog.poll() is None   # nothing happens while it lives
    for signum in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):   # what a launcher that
        dog.send_signal(signum)                     # stops sends to its ranks' groups
    time.sleep(0.3)
    assert dog.poll() is None and rank.poll() is None
    launcher.kill()
    launcher.wait()
    start = time.monotonic()
    assert rank.wait(timeout=10) == -signal.SIGKILL
    assert time.monotonic() - start >= 0.9   # the grace time was given
    assert dog.wait(timeout=5) == 0


def test_watchdog_gives_the_graceful_stop_and_ends_with_its_rank():
    """A rank that stops on SIGTERM ends by itself; a rank that ends leaves no watchdog."""
    stopping = ("import signal, sys, time\n"
                "signal.signal(signal.SIGTERM, lambda *a: sys.exit(3))\n"
                "print('ready', flush=True)\ntime.sleep(60)")
    launcher, rank, dog = _watched_pair(stopping, grace=30.0)
    launcher.kill()
    launcher.wait()
    assert rank.wait(timeout=10) == 3   # its own graceful stop, not the SIGKILL
    assert dog.wait(timeout=5) == 0
    launcher, rank, dog = _watched_pair("import time\nprint('ready', flush=True)\n"
                                        "time.sleep(0.5)", grace=30.0)
    assert rank.wait(timeout=10) == 0
    assert dog.wait(timeout=5) == 0
    assert launcher.poll() is None   # the watchdog never touches its launcher
    launcher.kill()
    launcher.wait()


def _ranks_of(out: Path) -> list[int]:
    """Pids of the processes whose command line names ``out``."""
    pids = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if str(out) in cmdline:
                pids.append(int(proc.name))
    return pids


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG")
def test_killed_launcher_leaves_no_ranks(tmp_path):
    """SIGKILL of the ``--np 2`` launcher stops mpirun and the ranks within seconds."""
    scene = tmp_path / "long.toml"
    scene.write_text("[geometry]\nh = 0.02\n[loading]\nu2_end = 0.02\n"
                     "du_first = 1.0e-4\ndu_max = 1.0e-4\n")
    out = tmp_path / "run"
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    launcher = subprocess.Popen([sys.executable, "-m", "soilbag_fenicsx.cli", "run",
                                 str(scene), "--out", str(out), "--np", "2"], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    history = out / "history.csv"
    deadline = time.time() + 240
    while time.time() < deadline and not (history.is_file()
                                          and len(history.read_text().splitlines()) > 2):
        time.sleep(0.2)
    assert launcher.poll() is None, "the run ended before the test could kill it"
    assert len(_ranks_of(out)) >= 3   # launcher, mpirun, ranks
    launcher.send_signal(signal.SIGKILL)
    launcher.wait()
    # measured: gone within about 1 s alone; in the full suite mpirun and the ranks once
    # stayed past LAUNCHER_GRACE + 10 s while the watch was a thread of the rank (it needs
    # the GIL to act); each rank now has a watchdog process that kills it LAUNCHER_GRACE s
    # after the launcher at most
    deadline = time.time() + cli.LAUNCHER_GRACE + 10
    while time.time() < deadline and _ranks_of(out):
        time.sleep(0.2)
    left = _ranks_of(out)
    for pid in left:   # do not leave them behind if the test fails
        os.kill(pid, signal.SIGKILL)
    assert not left
    rows = len(history.read_text().splitlines())
    time.sleep(1)
    assert len(history.read_text().splitlines()) == rows   # nothing writes any more


def test_analytic_writes_figures(tmp_path):
    assert cli.main(["analytic", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig4_10.png").stat().st_size > 0


def test_largest_step_below_the_first_caps_it():
    from soilbag_fenicsx.scenes.soilbag_build import bag_and_control

    _, control = bag_and_control(resolve_scene({"loading": {"du_max": 2.5e-4}}))
    assert control.d_max == 2.5e-4 and control.d_lambda == 2.5e-4
    _, control = bag_and_control(resolve_scene({"loading": {"du_first": 1e-4}}))
    assert control.d_lambda == 1e-4 and control.d_max == 5e-4


def test_console_log_follows_the_run_line_by_line(tmp_path):
    """A line printed without a flush is in console.log before the run ends: the file of
    a long run follows it (before, it lagged behind the screen by the file's buffer)."""
    from soilbag_fenicsx import run_folder

    path = tmp_path / "console.log"
    with run_folder.ConsoleLog(path):
        print("u2 = 0.100 cm (5%): progress")
        seen = path.read_text()
    assert "u2 = 0.100 cm (5%): progress\n" in seen
