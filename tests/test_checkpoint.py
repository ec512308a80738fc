"""Checkpoint and restart of `soilbag run`: an interrupted and restarted coarse
run equals the uninterrupted one; a restart that does not fit fails with a named error;
the report has the table against the thesis."""

import csv
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from soilbag_fenicsx import checkpoint, cli
from soilbag_fenicsx.results import FieldSeries
from soilbag_fenicsx.soilbag_report import thesis_table

ROOT = Path(__file__).resolve().parents[1]
# coarse scene with five increments (0.25, 0.25, 0.375, 0.375 and 0.25 mm; the
# confinement is released over the first 1 mm). The counts of checkpoints and increments
# below are those of straight cells (degree 1).
# The interlocked restart runs on curved cells.
SCENE = "[geometry]\nh = 0.02\ndegree = 1\n[loading]\nu2_end = 0.0015\ndu_first = 2.5e-4\n"
STOP_AFTER = 2   # checkpoints before the simulated SIGTERM
#: how far apart two 2-rank runs of one scene may be, relative to a column's largest
#: magnitude: round-off of the linear solves carried through Newton (measured 2.5e-13)
TWO_RANK_RTOL = 1.0e-9


def _rows(directory):
    """history.csv as text rows without the timing column."""
    with (Path(directory) / "history.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def _arrays(directory):
    with np.load(Path(directory) / checkpoint.FILE) as data:
        return {k: data[k] for k in data.files if k != "meta"}


def _run_interrupted_and_restarted(base, text, stop_after=STOP_AFTER):
    """An uninterrupted run of the scene ``text``, and one stopped by SIGTERM after
    ``stop_after`` checkpoints (copied to ``interrupted`` before the restart), then
    restarted."""
    scene = base / "scene.toml"
    scene.write_text(text)
    full, part = base / "full", base / "part"
    assert cli.main(["run", str(scene), "--out", str(full)]) == 0

    write = checkpoint.Checkpointer.write

    def write_then_signal(self, state, log):
        path = write(self, state, log)
        if self.count == stop_after:
            os.kill(os.getpid(), signal.SIGTERM)   # handled by checkpoint.StopRequest
        return path

    mp = pytest.MonkeyPatch()
    mp.setattr(checkpoint.Checkpointer, "write", write_then_signal)
    try:
        rc = cli.main(["run", str(scene), "--out", str(part)])
    finally:
        mp.undo()
    interrupted = base / "interrupted"
    shutil.copytree(part, interrupted)
    rc_restart = cli.main(["run", "--restart", str(part)])
    return dict(base=base, full=full, part=part, interrupted=interrupted, rc=rc,
                rc_restart=rc_restart)


def _assert_same_run(full, part):
    assert _rows(part) == _rows(full)                   # every digit of every column
    a, b = _arrays(full), _arrays(part)
    assert set(a) == set(b)
    for key in a:                                       # state, mesh, increment, fields
        assert np.array_equal(a[key], b[key]), key


def _numbers(value):
    try:
        return float(value)
    except ValueError:
        return None


def _assert_same_run_within(full, part, rtol):
    """The runs in ``full`` and ``part`` took the same steps (every u2, every text
    column to its digits) and agree in every number to ``rtol`` of that column's (or
    checkpoint array's) largest magnitude; integer arrays exactly."""
    rows_f, rows_p = _rows(full), _rows(part)
    assert [r["u2"] for r in rows_p] == [r["u2"] for r in rows_f]
    for key in rows_f[0]:
        f = [_numbers(r[key]) for r in rows_f]
        p = [_numbers(r[key]) for r in rows_p]
        if None in f or None in p:
            assert [r[key] for r in rows_p] == [r[key] for r in rows_f], key
            continue
        f, p = np.array(f), np.array(p)
        scale = np.nanmax(np.abs(f)) if np.isfinite(f).any() else 0.0
        assert np.array_equal(np.isnan(f), np.isnan(p)), key
        ok = ~np.isnan(f)
        assert np.all(np.abs(f[ok] - p[ok]) <= rtol * scale), key
    a, b = _arrays(full), _arrays(part)
    assert set(a) == set(b)
    for key in a:
        assert a[key].shape == b[key].shape, key
        if not np.issubdtype(a[key].dtype, np.floating):
            assert np.array_equal(a[key], b[key]), key
            continue
        scale = np.max(np.abs(a[key]), initial=0.0)
        assert np.allclose(a[key], b[key], rtol=0.0, atol=rtol * scale), key


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return _run_interrupted_and_restarted(tmp_path_factory.mktemp("ckpt"), SCENE)


def test_interrupted_run_keeps_history_and_checkpoint(runs):
    assert runs["rc"] == 128 + signal.SIGTERM
    rows = _rows(runs["interrupted"])
    assert len(rows) == 1 + STOP_AFTER                 # equilibration + increments
    assert rows == _rows(runs["full"])[: len(rows)]
    meta = checkpoint.read_meta(runs["interrupted"])
    assert meta["stepper"]["lam"] == float(rows[-1]["u2"])
    assert not (runs["interrupted"] / (checkpoint.FILE + ".tmp")).exists()
    # the results of the increments done, as for a run that stopped short
    summary = (runs["interrupted"] / "summary.txt").read_text().splitlines()
    assert summary[0].startswith(f"run: stopped by SIGTERM after the increment to u2 = "
                                 f"{float(rows[-1]['u2']) * 100:.3f} cm")
    assert summary[0].endswith(f"soilbag run --restart {runs['part']}")
    for name in ("fig4_14_bag.png", "key_results.json", "log.csv"):
        assert (runs["interrupted"] / name).stat().st_size > 0, name


def _frames(directory):
    return [(f.u2, f.increment, f.labels) for f in FieldSeries(directory).frames]


def test_restart_equals_uninterrupted_bitwise(runs):
    assert runs["rc_restart"] == 0
    full, part = runs["full"], runs["part"]
    _assert_same_run(full, part)
    assert _frames(runs["interrupted"]) == [(0.0, 0, ("initial",))]
    assert _frames(part) == _frames(full)                 # one series across the restart
    with (part / "log.csv").open() as f, (full / "log.csv").open() as g:
        assert len(f.readlines()) == len(g.readlines())   # the log of both parts
    assert "# restart" in (part / cli.VERSIONS_FILE).read_text()


@pytest.mark.parametrize("tie", ["penalty", "lagrange"])
def test_interlocked_restart_equals_uninterrupted_bitwise(tmp_path, tie):
    """The interlocked bag has its own state (plastic strain per boundary cell; with the
    multiplier tie also the committed tie moment, the next increment's start)."""
    r = _run_interrupted_and_restarted(
        tmp_path, SCENE.replace("degree = 1", "degree = 2")
        + f'[bag]\ninterface = "interlocked"\nrotation_tie = "{tie}"\n')
    assert r["rc"] == 128 + signal.SIGTERM and r["rc_restart"] == 0
    arrays = _arrays(r["part"])
    assert "functions.bag.eps_p" in arrays
    assert ("functions.bag.tie_moment" in arrays) == (tie == "lagrange")
    _assert_same_run(r["full"], r["part"])


FRICTIONAL_SCENE = (SCENE.replace("degree = 1", "degree = 2")
                    + '[bag]\ninterface = "frictional"\nfriction_angle = 20.0\n'
                    + '[platens]\ncontact = "penalty"\n')


@pytest.fixture(scope="module")
def frictional_runs(tmp_path_factory):
    return _run_interrupted_and_restarted(tmp_path_factory.mktemp("frictional"),
                                          FRICTIONAL_SCENE)


def test_frictional_restart_equals_uninterrupted_bitwise(frictional_runs):
    """The frictional bag keeps its history on a facet submesh (committed slip, external
    pressure of the friction limit, active set), stored point by point; its relative
    displacement G and plastic strain per cell."""
    r = frictional_runs
    assert r["rc"] == 128 + signal.SIGTERM and r["rc_restart"] == 0
    arrays = _arrays(r["part"])
    for key in ("functions.bag.G", "functions.bag.G_rate", "functions.bag.eps_p",
                "facet_points.bag.keys",
                "facet_points.bag.bag_committed_slip", "facet_points.bag.bag_stick_set"):
        assert key in arrays, key
    # the interface moved and partly slipped before the stop: a state worth restoring
    assert np.abs(_arrays(r["interrupted"])["facet_points.bag.bag_committed_slip"]).max() > 0
    _assert_same_run(r["full"], r["part"])


@pytest.fixture(scope="module")
def reanchored_runs(tmp_path_factory):
    """delta = 0 (rotation free in slip) with the bag re-anchored at every commit at
    which any point has slid (`REANCHOR_FRACTION` 0: the module's default re-anchors
    only after half a facet of slip, which this coarse run does not reach)."""
    from soilbag_fenicsx.fem import frictional_bag

    mp = pytest.MonkeyPatch()
    mp.setattr(frictional_bag, "REANCHOR_FRACTION", 0.0)
    text = FRICTIONAL_SCENE.replace("friction_angle = 20.0",
                                    'friction_angle = 0.0\nslip_rotation = "free"')
    try:
        return _run_interrupted_and_restarted(tmp_path_factory.mktemp("reanchored"), text)
    finally:
        mp.undo()


def test_a_restart_across_reanchoring_equals_uninterrupted_bitwise(reanchored_runs):
    """The re-anchored bag's reference coordinates (as their shift from the start) and
    the slip carried from before each re-anchoring are in the checkpoint."""
    r = reanchored_runs
    assert r["rc"] == 128 + signal.SIGTERM and r["rc_restart"] == 0
    stopped = _arrays(r["interrupted"])
    assert np.abs(stopped["functions.bag.X0_shift"]).max() > 0
    assert np.abs(stopped["facet_points.bag.bag_carried_slip"]).max() > 0
    _assert_same_run(r["full"], r["part"])


@pytest.fixture(scope="module")
def yielded_runs(tmp_path_factory):
    """delta = 0 (rotation free in slip) with a bag of sigma_limit 0.1 MPa, reached at
    u2 = 0.22 mm, stopped after it (the fourth checkpoint, 0.23 mm) and run to 0.3 mm."""
    text = (FRICTIONAL_SCENE.replace("friction_angle = 20.0",
                                     'friction_angle = 0.0\nslip_rotation = "free"\n'
                                     "sigma_limit = 1.0e5")
            .replace("u2_end = 0.0015", "u2_end = 0.0003"))
    return _run_interrupted_and_restarted(tmp_path_factory.mktemp("yielded"), text,
                                          stop_after=4)


def test_a_restart_of_a_yielded_bag_equals_uninterrupted_bitwise(yielded_runs):
    """The facets whose truss law is capped (the yield set) and their plastic strain are
    in the checkpoint."""
    r = yielded_runs
    assert r["rc"] == 128 + signal.SIGTERM and r["rc_restart"] == 0
    stopped = _arrays(r["interrupted"])
    assert stopped["facet_points.bag.bag_yield_set"].max() == 1.0
    assert stopped["functions.bag.eps_p"].max() > 0
    _assert_same_run(r["full"], r["part"])


def test_frictional_checkpoint_without_the_predictor_restarts(frictional_runs, tmp_path):
    """A checkpoint written before the bag's predictor existed (no G_rate) restarts: the
    next increment starts the bag from dG = 0, so the run ends with the same increments,
    its forces to Newton's tolerance."""
    r = frictional_runs
    old = tmp_path / "old"
    shutil.copytree(r["interrupted"], old)
    path = old / checkpoint.FILE
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k != "functions.bag.G_rate"}
    np.savez(path, **arrays)
    assert cli.main(["run", "--restart", str(old)]) == 0
    full, restarted = _rows(r["full"]), _rows(old)
    assert [row["u2"] for row in restarted] == [row["u2"] for row in full]
    F_full = np.array([float(row["F_v"]) for row in full])
    F_old = np.array([float(row["F_v"]) for row in restarted])
    assert np.allclose(F_old, F_full, rtol=1e-6, atol=1e-6 * np.abs(F_full).max())


# coarse interlocked bag on Coulomb platens: compressed to F_v = 20 kN/m (3 increments),
# then sheared to u1 = 2 mm with F_v held (13 increments)
SHEAR_SCENE = """[geometry]
h = 0.02
[bag]
interface = "interlocked"
[platens]
contact = "penalty"
friction = "coulomb"
friction_angle = 20.0
[loading]
u2_end = 0.004
[[loading.stages]]
F_v = 2.0e4
[[loading.stages]]
F_v = 2.0e4
u1 = 0.002
du_first = 1.0e-4
"""


@pytest.fixture(scope="module")
def shear_runs(tmp_path_factory):
    return _run_interrupted_and_restarted(tmp_path_factory.mktemp("shear"), SHEAR_SCENE,
                                          stop_after=6)


def test_restart_in_the_shear_stage_equals_uninterrupted_bitwise(shear_runs):
    """The platens' own state: position, the rate of the held u2, friction anchors."""
    r = shear_runs
    assert r["rc"] == 128 + signal.SIGTERM and r["rc_restart"] == 0
    stages = [row["stage"] for row in _rows(r["interrupted"])]
    assert stages[-1] == "1" and "0" in stages          # stopped inside the shear stage
    assert "functions.platens.anchor_top" in _arrays(r["part"])
    _assert_same_run(r["full"], r["part"])


def test_shear_on_two_ranks_equals_one_rank(shear_runs, tmp_path):
    """The same run on two ranks: the same increments and Newton iterations, the same
    results to the Newton tolerance."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    d = tmp_path / "np2"
    res = subprocess.run([sys.executable, "-m", "soilbag_fenicsx.cli", "run",
                          str(shear_runs["base"] / "scene.toml"), "--out", str(d), "--np", "2"],
                         env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    one, two = _rows(shear_runs["full"]), _rows(d)
    assert len(two) == len(one)
    worst = 0.0
    for r, s in zip(one, two):
        assert r["iterations"] == s["iterations"]
        for k in ("u2", "u1", "F_v", "F_h", "sigma_bag_max", "dV_over_V0"):
            a, b = float(r[k]), float(s[k])
            worst = max(worst, abs(a - b) / max(abs(a), 1e-30) if a else abs(b))
    # to the Newton tolerance (residual 1e-6 F_v); measured 7.9e-8
    assert worst < 1e-6, worst


@pytest.mark.parametrize("fixture, rel, skip", [
    ("runs", 1e-9, ()),
    # the frictional bag's active set: the Newton iterations may differ by one
    ("frictional_runs", 1e-6, ("iterations",))])
def test_restart_on_two_ranks_from_a_serial_checkpoint(fixture, rel, skip, tmp_path, request):
    """The checkpoint does not depend on the partition: continue on 2 ranks (the
    frictional bag's points are found again by their keys)."""
    runs = request.getfixturevalue(fixture)
    d = tmp_path / "p"
    shutil.copytree(runs["interrupted"], d)
    env = dict(os.environ, NUMBA_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    res = subprocess.run([sys.executable, "-m", "soilbag_fenicsx.cli", "run", "--restart",
                          str(d), "--np", "2"], env=env, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.count("restart from") == 1        # rank 0 prints
    full, mine = _rows(runs["full"]), _rows(d)
    assert len(mine) == len(full)
    for r, s in zip(full, mine):
        for k in r:
            if k not in skip:
                assert float(s[k]) == pytest.approx(float(r[k]), rel=rel, abs=1e-9,
                                                    nan_ok=True), k   # NaN: interface


def test_restart_errors_name_the_problem(runs, tmp_path, capsys):
    d = tmp_path / "edited"
    shutil.copytree(runs["interrupted"], d)
    text = (d / "scene.toml").read_text().replace("h = 0.02", "h = 0.025")
    (d / "scene.toml").write_text(text)
    assert cli.main(["run", "--restart", str(d)]) == 2
    err = capsys.readouterr().err
    assert "geometry.h = 0.025 (checkpoint: 0.02)" in err and "Traceback" not in err

    (d / checkpoint.FILE).unlink()
    assert cli.main(["run", "--restart", str(d)]) == 2
    assert "no checkpoint in" in capsys.readouterr().err
    assert cli.main(["run", str(d / "scene.toml"), "--restart", str(d)]) == 2
    assert "not both" in capsys.readouterr().err
    assert cli.main(["run", "--restart", str(tmp_path / "missing")]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_crash_keeps_history_and_restart_drops_rows_after_the_checkpoint(runs, tmp_path,
                                                                         capsys):
    """checkpoint_every = 2 and an exception after the third increment: history.csv has
    three increments, the checkpoint two; the restart repeats the third and ends equal to
    the uninterrupted run (the [output] keys may differ). At every committed increment
    log.csv on disk already holds every attempt so far (a SIGKILL would not lose them)."""
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE + "[output]\ncheckpoint_every = 2\nfields_every = 1\n")
    d = tmp_path / "crash"
    call = checkpoint.Checkpointer.__call__
    logged = []

    def crash_at_third(self, state, log):
        with (d / "log.csv").open() as f:
            logged.append((len(list(csv.DictReader(f))), len(log.rows)))
        call(self, state, log)
        if len(self.scene.history) - 1 == 3:
            raise RuntimeError("simulated crash")

    mp = pytest.MonkeyPatch()
    mp.setattr(checkpoint.Checkpointer, "__call__", crash_at_third)
    try:
        assert cli.main(["run", str(scene), "--out", str(d)]) == cli.STOPPED_SHORT
    finally:
        mp.undo()
    err = capsys.readouterr().err.strip()
    assert "simulated crash" in err and err.endswith(f"soilbag run --restart {d}")
    assert (d / "summary.txt").read_text().startswith("run: stopped at u2 = 0.088 cm")
    assert len(_rows(d)) == 1 + 3
    assert len(checkpoint.read_meta(d)["history"]) == 1 + 2
    assert (d / "log.csv").is_file()
    assert [n for n, _ in logged] == [n for _, n in logged] and len(logged) == 3
    assert [f.increment for f in FieldSeries(d).frames] == [0, 1, 2, 3]
    assert cli.main(["run", "--restart", str(d)]) == 0
    assert _rows(d) == _rows(runs["full"])
    for key, value in _arrays(runs["full"]).items():
        assert np.array_equal(_arrays(d)[key], value), key
    # one field series: the frame after the checkpoint is written once more, not twice
    series = FieldSeries(d)
    assert [f.increment for f in series.frames] == list(range(6))
    assert [float(r["u2"]) for r in _rows(d)] == list(series.u2)
    assert series.frames[0].labels == ("initial",) and series.frames[-1].labels == ("final",)
    final = FieldSeries(runs["full"])
    assert final.frames[-1].increment == 5
    assert np.array_equal(series.mesh(5).cell_data["e"], final.mesh(-1).cell_data["e"])


def test_restart_on_another_mesh_is_refused(runs):
    from soilbag_fenicsx.material import HypoplasticLaw
    from soilbag_fenicsx.mesh_soilbag import build_mesh
    from soilbag_fenicsx.scene_file import load_scene
    from soilbag_fenicsx.scenes.soilbag import Soilbag

    d = runs["interrupted"]
    scene = load_scene(d / "scene.toml")
    other = Soilbag(build_mesh("rounded", h=0.03), HypoplasticLaw(), p_init=1e4,
                    confinement_release=None)
    with pytest.raises(checkpoint.CheckpointError, match="rebuilt mesh"):
        checkpoint.load(d, other, scene)


def test_report_has_the_thesis_table(runs, capsys):
    assert cli.main(["report", str(runs["full"])]) == 0
    report = (runs["full"] / "report.md").read_text()
    assert "## Key results against the thesis" in report
    assert "| u2 at which sigma_bag (max) reaches sigma_limit | not reached (run ended at " \
           "u2 = 0.15 cm) | 1.90 cm |" in report
    for text in ("| shear band at end of run (u2 = 0.15 cm) |", "12.5-16 d50", "< 1 %",
                 "close to the analytical model",
                 "checkpoints: 5 written"):
        assert text in report, text


def test_thesis_table_interlocked_reached_and_against():
    u2 = np.array([0.0, 0.005, 0.01, 0.015])
    hist = dict(u2=u2, sigma_bag_max=np.array([0.0, 30e6, 70e6, 70e6]),
                dV_over_V0=np.array([0.0, -0.004, -0.006, 0.01]),
                p_v=np.array([0.0, 300e3, 900e3, 1200e3]))
    friction = dict(u2=np.array([0.0, 0.006]), p_v=np.array([0.0, 200e3]))
    key = dict(B0=0.4, H0=0.1, d50=5e-4, h=0.005, bands=None,
               sigma_bag_max_at=dict(x1=0.01, x2=0.1, sigma_bag=70e6))
    text = "\n".join(thesis_table(hist, key, 70e6, "interlocked", friction))
    assert "| 1.00 cm | 1.40 cm |" in text
    assert "x1 = 1.00 cm" in text and "at mid-length" in text
    assert "frictionless at u2 = 0.60 cm (higher)" in text
    text = "\n".join(thesis_table(hist, key, 70e6, "frictionless"))
    assert "-0.60 % | < 1 %" in text          # up to sigma_limit only


def _cli(*args, **popen):
    env = dict(os.environ, NUMBA_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen([sys.executable, "-m", "soilbag_fenicsx.cli", *map(str, args)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **popen)


@pytest.mark.slow
def test_sigterm_under_mpirun_then_restart_on_two_ranks_to_round_off(tmp_path):
    """A real SIGTERM to `soilbag run --np 2` once the first checkpoint exists: exit 143
    with the restart hint; the restart on 2 ranks equals an uninterrupted 2-rank run to
    round-off (`TWO_RANK_RTOL`), as two uninterrupted 2-rank runs do: not bitwise, because
    MUMPS on 2 ranks is not bitwise reproducible from one process to the next (measured:
    one of three 2-rank runs of this kind of scene differed at 1e-13 relative after its
    first increment's linear solves, while the first residual of every increment, the
    assembly of one state, had the same bits; a restart on 1 rank is bitwise, tests
    above)."""
    import time

    scene = tmp_path / "long.toml"
    scene.write_text("[geometry]\nh = 0.02\n[loading]\nu2_end = 0.004\ndu_first = 2.5e-4\n")
    part, full = tmp_path / "part", tmp_path / "full"
    proc = _cli("run", scene, "--out", part, "--np", 2)
    t0 = time.time()
    while not (part / checkpoint.FILE).exists():
        assert proc.poll() is None and time.time() - t0 < 600, "no checkpoint appeared"
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 128 + signal.SIGTERM, err[-2000:]
    assert f"soilbag run --restart {part}" in err
    stopped = _rows(part)
    assert 2 <= len(stopped) and float(stopped[-1]["u2"]) < 0.004

    restart = _cli("run", "--restart", part, "--np", 2)
    whole = _cli("run", scene, "--out", full, "--np", 2)
    for p in (restart, whole):
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err[-2000:]
    assert _rows(part)[: len(stopped)] == stopped
    _assert_same_run_within(full, part, TWO_RANK_RTOL)


def test_a_key_newer_than_the_checkpoint_is_accepted_at_its_default(tmp_path):
    """A checkpoint written before a scene key existed restarts if the key is at its
    default (the value the writing code used); any other value is refused by name."""
    from soilbag_fenicsx.scene_file import resolve_scene

    scene = resolve_scene({})
    old = {sec: dict(keys) for sec, keys in scene.items() if isinstance(keys, dict)}
    del old["bag"]["stick_stiffness"]
    checkpoint.check_scene({"scene": old}, scene, tmp_path)          # no error
    changed = resolve_scene({"bag": {"stick_stiffness": 2.0e10}})
    with pytest.raises(checkpoint.CheckpointError,
                       match=r"bag.stick_stiffness = 20000000000.0 is not in the checkpoint"):
        checkpoint.check_scene({"scene": old}, changed, tmp_path)
