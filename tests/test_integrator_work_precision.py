"""Smoke test of benchmarks/integrator_work_precision.py on a coarse soilbag.

Beyond running, it checks what the benchmark's figures rest on: the kernel's rk23 and
scipy's integration of the same rate equations (the benchmark's own wrapping of
`objective_rate` and Eq. 2.70) converge to the same end stresses, and the implicit
methods' errors fall with their step count.
"""

import csv
import runpy
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("work_precision") / "wp.csv"
    sys.path.insert(0, str(BENCH))
    try:
        module = runpy.run_path(str(BENCH / "integrator_work_precision.py"),
                                run_name="integrator_work_precision_smoke")
        assert module["main"](["--h", "0.02", "--u2", "0.002", "--calls", "3", "--points",
                               "40", "--tol", "1e-3", "1e-5", "--steps", "1", "4",
                               "--out", str(out)]) == 0
    finally:
        sys.path.remove(str(BENCH))
    with open(out, newline="") as f:
        return {(r["method"], r["setting"].split(" (")[0]): r for r in csv.DictReader(f)}


def test_kernel_converges_to_the_scipy_reference(rows):
    loose = float(rows[("kernel rk23", "tol 1e-03")]["error_median"])
    tight = float(rows[("kernel rk23", "tol 1e-05")]["error_median"])
    assert tight < 1e-4
    assert tight < 0.1 * loose


def test_every_method_costs_evaluations(rows):
    assert len(rows) == 2 + 3 * 2 + 3 * 2
    assert all(float(r["rate_evaluations"]) >= 1.0 for r in rows.values())


@pytest.mark.parametrize("method", ["backward Euler", "trapezoidal", "SDIRK2"])
def test_implicit_error_falls_with_steps(rows, method):
    assert (float(rows[(method, "4 steps")]["error_median"])
            < 0.6 * float(rows[(method, "1 steps")]["error_median"]))
