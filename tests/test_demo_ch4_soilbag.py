"""Smoke test of the frictionless soilbag demo on a very coarse mesh."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "demos"))
import ch4_soilbag_frictionless as demo  # noqa: E402


def test_demo_defaults_are_the_scene_file_defaults():
    """The demo builds its run through the same scene as `soilbag run`: with no options
    it is the default scene (the defaults live in `scene_file.SCHEMA` only)."""
    from soilbag_fenicsx.scene_file import resolve_scene

    assert demo.scene_of(demo.parse([])) == resolve_scene(None)


def test_demo_writes_history_figures_and_summary(tmp_path):
    hist = demo.main(["--h", "0.02", "--u2", "0.001", "--du", "5e-4", "--out", str(tmp_path)])
    for name in ("history.csv", "log.csv", "summary.txt", "fig4_14_bag.png",
                 "fig4_15_pv_volume.png", "deformed_e.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    rows = (tmp_path / "history.csv").read_text().splitlines()
    assert len(rows) == len(hist) + 1
    assert hist[-1].u2 == 0.001 and hist[-1].F_v > 0


def test_interlocked_demo_runs_and_bag_stress_varies(tmp_path):
    import ch4_soilbag_interlocked as inter

    hist = inter.main(["--h", "0.02", "--u2", "0.001", "--du", "5e-4", "--out", str(tmp_path)])
    assert (tmp_path / "bag_stress_along_circumference.png").stat().st_size > 0
    last = hist[-1]
    assert abs(last.F_v_bottom / last.F_v - 1) < 1e-6
    # interlocked: the tension varies along the bag, highest on the loaded flats
    assert last.sigma_bag_max > 2 * last.sigma_bag_min >= 0
    assert last.sigma_bag_min <= last.sigma_bag <= last.sigma_bag_max


def test_compare_demo_from_histories(tmp_path):
    """ch4_compare reads the two demos' histories and writes figures and a table."""
    import ch4_compare
    import ch4_soilbag_frictionless as fr
    import ch4_soilbag_interlocked as inter

    args = ["--h", "0.02", "--u2", "5e-4", "--du", "5e-4"]
    fr.main(args + ["--out", str(tmp_path / "f")])
    inter.main(args + ["--out", str(tmp_path / "i")])
    ch4_compare.main(["--frictionless", str(tmp_path / "f" / "history.csv"),
                      "--interlocked", str(tmp_path / "i" / "history.csv"),
                      "--out", str(tmp_path / "c")])
    for name in ("compare_pv.png", "compare_bag.png", "compare.csv"):
        assert (tmp_path / "c" / name).stat().st_size > 0
    rows = (tmp_path / "c" / "compare.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 2          # header + (initial, 1 increment) per run


def test_demo_runs_under_mpirun_on_two_ranks(tmp_path):
    """Regression: the demo called the collective mesh statistics on rank 0 only and hung
    under mpirun."""
    import os
    import subprocess

    mpirun = Path(sys.executable).parent / "mpirun"
    if not mpirun.exists():
        import pytest
        pytest.skip("mpirun of the MPICH wheel not found")
    script = Path(demo.__file__)
    out = subprocess.run([str(mpirun), "-n", "2", sys.executable, str(script), "--h", "0.02",
                          "--u2", "5e-4", "--du", "5e-4", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300,
                         env=dict(os.environ, NUMBA_NUM_THREADS="1"))
    assert out.returncode == 0, out.stderr[-2000:]
    assert len((tmp_path / "history.csv").read_text().splitlines()) == 3
