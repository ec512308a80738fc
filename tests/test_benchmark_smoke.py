"""Smoke test of the point-integrator accuracy benchmark (benchmarks/accuracy/)."""

import csv
import runpy
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "accuracy" / "point_integrator.py"

COLUMNS = {"path", "knob", "scheme", "N", "increment_norm", "tol", "theta", "eps_tol", "err_S",
           "err_S_end", "err_m", "err_m_end", "substeps_per_increment", "substeps_per_path",
           "time_us", "time_us_total", "time_us_repeats", "n_points", "status"}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("point_integrator")
    module = runpy.run_path(str(SCRIPT), run_name="point_integrator_smoke")
    assert module["main"](["--quick", "--out", str(out)]) == 0
    with open(out / "path_errors.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return out, rows


def test_outputs_exist_with_expected_columns(quick_run):
    # no wall-time assertion: timings belong to benchmarks, and a cold Numba compile on a
    # busy CI machine took 38 s here
    out, rows = quick_run
    for name in ("path_errors.csv", "reference.csv", "fe_increment.csv", "error_vs_time.png"):
        assert (out / name).stat().st_size > 0, name
    assert rows and COLUMNS <= set(rows[0])
    assert all(r["status"] == "ok" for r in rows)
    assert all(float(r["time_us"]) > 0 and float(r["err_S"]) >= 0 for r in rows)
    with open(out / "reference.csv", newline="") as f:
        ref = list(csv.DictReader(f))
    # the non-polar reference is converged far below every error it is used to measure
    a = next(r for r in ref if r["path"] == "a_nonpolar")
    assert float(a["diff_S_N400"]) < 1e-8


def test_error_decreases_with_rk23_tolerance(quick_run):
    _, rows = quick_run
    sweep = sorted(((float(r["tol"]), float(r["err_S"])) for r in rows
                    if r["path"] == "a_nonpolar" and r["knob"] == "rk23_tol_N10"), reverse=True)
    assert len(sweep) >= 3
    errors = [err for _, err in sweep]
    assert all(fine < coarse for coarse, fine in zip(errors, errors[1:])), sweep
    # tolerance proportionality: two decades of tol buy at least one decade of error
    assert errors[-1] < 0.1 * errors[0]
    # the accurate end is within a modest factor of the requested relative tolerance
    assert errors[-1] < 20 * sweep[-1][0]


def test_theta_midpoint_beats_backward_euler(quick_run):
    _, rows = quick_run
    err = {(r["knob"], int(r["N"])): float(r["err_S"]) for r in rows if r["path"] == "a_nonpolar"}
    assert err[("theta0.5_N", 10)] < err[("theta1.0_N", 10)]
