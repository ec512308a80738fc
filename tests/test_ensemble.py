"""Ensembles on sub-communicators (`soilbag_fenicsx.ensemble`): the split, the order of
the results, failures kept per case, and the same realizations whatever the grouping."""

import sys
from pathlib import Path

import pytest
from mpi4py import MPI

from mpi_run import needs_mpirun, run_on_ranks
from soilbag_fenicsx.ensemble import CaseFailure, run_ensemble, split

HERE = Path(__file__).parent


def test_cases_are_dealt_round_robin_and_returned_in_order():
    g = split(MPI.COMM_WORLD, 1)
    try:
        assert (g.index, g.count, g.size, g.comm.size) == (0, 1, 1, 1)
        assert g.cases(3) == [0, 1, 2]
    finally:
        g.comm.Free()
    seen = []
    out = run_ensemble(["a", "b", "c"], lambda case, comm: case * 2 + str(comm.size),
                       on_result=lambda i, v: seen.append((i, v)))
    assert out == ["aa1", "bb1", "cc1"] and seen == [(0, "aa1"), (1, "bb1"), (2, "cc1")]


def test_a_failing_case_is_kept_in_its_slot_and_the_others_run():
    def run(case, comm):
        if case == 2:
            raise RuntimeError("no equilibrium")
        return case

    out = run_ensemble([1, 2, 3], run)
    assert out[0] == 1 and out[2] == 3
    assert out[1] == CaseFailure(2, "RuntimeError: no equilibrium")


@pytest.mark.parametrize("size", [0, 2, 1.5])
def test_a_group_size_that_does_not_divide_the_ranks_is_refused(size):
    with pytest.raises(ValueError, match="group_size"):
        split(MPI.COMM_WORLD, size)


@needs_mpirun
def test_realizations_are_the_same_whatever_the_grouping():
    """Three random soilbags (h = 4 cm, to 1 mm): in this process one after the other,
    on 2 ranks in 2 groups of 1 (each a serial run: bitwise the same) and in 1 group of
    2 (parallel runs: the same to solver tolerance, 1e-6 of F_v)."""
    sys.path.insert(0, str(HERE / "mpi"))
    from ensemble_realizations import SEEDS, realization

    serial = [realization(seed, MPI.COMM_SELF) for seed in SEEDS]
    singles = run_on_ranks([HERE / "mpi" / "ensemble_realizations.py", 1])["values"]
    pairs = run_on_ranks([HERE / "mpi" / "ensemble_realizations.py", 2])["values"]
    assert [v["ranks"] for v in singles] == [1, 1, 1]
    assert [v["ranks"] for v in pairs] == [2, 2, 2]
    for s, one, two in zip(serial, singles, pairs):
        assert one == {**s, "ranks": 1}
        assert two["u2"] == s["u2"]
        assert two["F_v"] == pytest.approx(s["F_v"], rel=1e-6, abs=1e-6 * max(s["F_v"]))
    # the seeds give different fields, hence different forces
    assert len({round(s["F_v"][-1], 6) for s in serial}) == len(SEEDS)
