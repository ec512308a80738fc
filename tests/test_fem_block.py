"""FE core on the homogeneous block: the FE twin of the element test."""

import sys
from pathlib import Path

import pytest

from mpi_run import needs_mpirun, run_on_ranks

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE / "mpi"))
from block_vs_element_test import compare  # noqa: E402


@pytest.mark.parametrize("e0,polar", [(0.60, True), (0.80, False)])
def test_block_reproduces_biaxial_element_test(e0, polar):
    """With every iterate adapting its sub-steps (as the element test does) the block is
    the element test to round-off; with the schedule of an increment's first iterate kept
    (the default) the two integrate on different sub-steps, and differ within the law's
    error control (tolerance 1e-4; measured 7.0e-5 in the stress)."""
    r = compare(e0, 100e3, 0.03, 15, polar, reuse_schedule=False)
    assert r["stress_rel"] < 1e-6
    assert r["e_rel"] < 1e-6
    assert r["spread_rel"] < 1e-6          # the FE state is homogeneous
    assert max(r["iterations"]) <= 6
    kept = compare(e0, 100e3, 0.03, 15, polar)
    assert kept["stress_rel"] < 2e-4
    assert kept["e_rel"] < 1e-5            # through the strain of the converged state: 1.8e-6
    assert kept["spread_rel"] < 1e-6
    assert max(kept["iterations"]) <= max(r["iterations"])


def test_block_newton_converges_quadratically():
    r = compare(0.60, 100e3, 0.02, 4, True)
    for row in r["log"]:
        assert row["last"] < 1e-8 * row["first"]
    assert max(r["iterations"]) <= 6


@needs_mpirun
def test_block_on_two_ranks_equals_serial():
    args = ["0.6", "100000", "0.03", "15", "polar"]
    par = run_on_ranks([str(HERE / "mpi" / "block_vs_element_test.py"), *args], timeout=600)
    assert par["ranks"] == 2
    assert par["stress_rel"] < 2e-4 and par["e_rel"] < 1e-5   # as the serial block
    ser = compare(0.6, 100e3, 0.03, 15, True)
    assert abs(par["F_v"] - ser["F_v"]) < 1e-8 * abs(ser["F_v"])
