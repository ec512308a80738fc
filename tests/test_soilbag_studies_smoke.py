"""Smoke tests of the soilbag accuracy and stability studies (benchmarks/): each
runs its ``--quick`` version (8 cm meshes, u2 of 1-2 mm) so that the scripts cannot rot.
No accuracy or timing figures are asserted here beyond sanity; those are in the docs."""

import csv
import math
import runpy
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _quick(tmp_path, script):
    module = runpy.run_path(str(BENCH / script), run_name="study_smoke")
    assert module["main"](["--quick", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "run_info.txt").stat().st_size > 0


def _rows(file):
    with open(file, newline="") as f:
        return list(csv.DictReader(f))


def test_step_control_study(tmp_path):
    _quick(tmp_path, "accuracy/step_control.py")
    assert (tmp_path / "error_vs_time.png").stat().st_size > 0
    rows = _rows(tmp_path / "step_control.csv")
    assert len(rows) == 4 and all(r["outcome"] != "failed" for r in rows)
    for r in rows:
        assert 0 <= float(r["err_F_v"]) < 0.1, r
    ref = _rows(tmp_path / "reference.csv")[0]
    assert math.isfinite(float(ref["check_0.5mm_err_F_v"]))


def test_stability_table(tmp_path):
    _quick(tmp_path, "stability/extreme_cases.py")
    rows = _rows(tmp_path / "stability.csv")
    assert len(rows) == 23
    for r in rows:
        # nothing silently wrong: a case either reaches its u2 with finite results, or
        # fails with a message and keeps its converged increments
        assert r["all_finite"] == "True", r
        if r["outcome"] in ("failed", "rejected"):
            assert r["message"], r
        else:
            assert float(r["u2_reached_cm"]) == pytest.approx(float(r["u2_end_cm"])), r


def test_fluid_stadium_study(tmp_path):
    _quick(tmp_path, "accuracy/fluid_stadium.py")
    (row,) = _rows(tmp_path / "fluid_stadium.csv")
    assert not row["failed"] and float(row["u2_mm"]) == pytest.approx(3.0)
    # h = 2 cm, the coarsest row of the full study (measured: T -10.9 %, dV/V0 -5.2e-3)
    for key in ("err_T", "err_dL", "err_p_fill"):
        assert 0 < float(row[key]) < 0.15, (key, row)
    assert 0 < float(row["dV_over_V0"]) < 1e-2


def test_thesis_resolution_study(tmp_path):
    _quick(tmp_path, "accuracy/thesis_resolution.py")
    assert (tmp_path / "error_vs_cpu_time.png").stat().st_size > 0
    rows = {r["name"]: r for r in _rows(tmp_path / "runs.csv")}
    assert set(rows) == {"reference_frictionless", "frictionless_P2P1_h80mm",
                         "frictionless_P2P1_h40mm", "frictionless_P1P1_h40mm",
                         "frictionless_du1mm", "frictionless_tol0.001"}
    # every run is a `soilbag run` folder with its resolved scene and its timing
    for name, r in rows.items():
        assert (tmp_path / name / "scene.toml").is_file()
        assert r["outcome"] == "reached the final displacement", r
        assert float(r["wall_s"]) > 0
    assert float(rows["reference_frictionless"]["err_F_v"]) == 0.0
    for name, r in rows.items():
        if name != "reference_frictionless":
            assert 0 < float(r["err_F_v"]) < 0.5, r
    # the reference's own error is estimated from the 8 and 4 cm runs and itself
    ref = {r["quantity"]: r for r in _rows(tmp_path / "reference.csv")}
    assert math.isfinite(float(ref["F_v@0.2cm"]["own_error"]))
    assert "cheapest run" in (tmp_path / "tables.md").read_text()


def test_extrapolated_reference_recovers_a_quadratic_limit():
    module = runpy.run_path(str(BENCH / "accuracy/thesis_resolution.py"), run_name="study_unit")

    def q(h):          # a quantity converging at order 2 to 100
        return 100.0 + 3e4 * h ** 2

    keys = ("p_v@1cm", "F_v@1cm", "u2_limit", "dV_limit")
    rows = [{"name": f"run{h}", "interface": "interlocked", "knob": "element",
             "setting": "P2/P1", "h": h, "ranks": 1, **{k: q(h) for k in keys}}
            for h in (0.01, 0.005, 0.004)]
    ref = module["extrapolated_reference"](rows, "interlocked", (0.005, 0.004), (0.01,))
    for k in keys:
        assert ref[k] == pytest.approx(100.0, rel=1e-12)
    assert [r.get("in_reference", False) for r in rows] == [False, True, True]
    own = module["reference_error"](rows + [ref], "interlocked", (0.01,))
    assert {r["quantity"]: r["own_error"] for r in own}["u2_limit"] == pytest.approx(
        q(0.004) / 100.0 - 1.0)
