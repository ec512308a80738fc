"""The material-point state (`fem.material_points.MaterialPoints`): the law declares its
variables, one object keeps the committed and the trial state by those names.

Checks that can fail: the declarations of the laws match the arrays their update returns;
a failed update leaves the trial state alone; revert goes back to the committed state;
commit keeps the increment; a checkpoint round trip through `arrays`/`load` is exact; an
unknown variable name or a saved state without one of the law's variables is refused; the
failure message is the law's description of the point."""

import numpy as np
import pytest

import soilbag_fenicsx  # noqa: F401
from soilbag_fenicsx.fem.material_points import MaterialPoints
from soilbag_fenicsx.material import HypoplasticLaw, LinearCosseratElastic

N = 5
NEAR = 1.01   # a second iterate 1 % away: adaptive sub-steps switch at some points


def _laws():
    return [HypoplasticLaw(), LinearCosseratElastic(lam=1e7, G=1e7, Gc=1e7, B=1.0)]


def _start():
    S = np.tile([-1e4, -1e4, -1e4, 0.0, 0.0, 0.0, 0.0], (N, 1))
    return {"stress": S, "void_ratio": 0.6}


def _increment(scale=1e-4):
    """[dE, dW] (N, 7) of a compression, away from the cut-off."""
    rng = np.random.default_rng(1)
    dE = scale * rng.standard_normal((N, 6))
    dE[:, :2] -= 2 * scale
    return np.column_stack([dE, np.zeros(N)])


@pytest.mark.parametrize("law", _laws(), ids=["hypoplastic", "elastic"])
def test_declared_variables_match_the_update(law):
    mp = MaterialPoints(law, N, _start())
    res = mp.update(_increment(), tangent=True)
    assert res.ok
    for var in law.state_variables:
        assert mp.trial[var.name].reshape(N, -1).shape == (N, var.size)
        assert mp.committed[var.name].reshape(N, -1).shape == (N, var.size)
    tangent, spin = law.tangent_blocks
    assert res.C.reshape(N, -1).shape[1] == tangent.size
    assert res.C_spin.shape == (N, spin.size)
    assert [v.size for v in law.increments] == [6, 1]


def test_trial_commit_revert_and_round_trip():
    law = HypoplasticLaw()
    mp = MaterialPoints(law, N, _start())
    start = {k: v.copy() for k, v in mp.committed.items()}
    inc = _increment()
    mp.update(inc, tangent=False)
    assert not np.array_equal(mp.trial["stress"], start["stress"])
    np.testing.assert_array_equal(mp.committed["stress"], start["stress"])   # not yet
    mp.revert()
    np.testing.assert_array_equal(mp.trial["stress"], start["stress"])
    assert mp.last_increment is None
    mp.update(inc, tangent=False)
    trial = {k: v.copy() for k, v in mp.trial.items()}
    mp.commit()
    for k in trial:
        np.testing.assert_array_equal(mp.committed[k], trial[k])
    np.testing.assert_array_equal(mp.last_increment, inc)
    other = MaterialPoints(law, N, {})
    assert other.committed["void_ratio"][0] == law.state_variables[1].initial
    other.load(mp.arrays())
    for k in mp.committed:
        np.testing.assert_array_equal(other.committed[k], mp.committed[k])
        assert other.committed[k].shape == mp.committed[k].shape
    np.testing.assert_array_equal(other.last_increment, mp.last_increment)


def test_failed_update_keeps_the_trial_state_and_the_law_describes_the_point():
    law = HypoplasticLaw()
    mp = MaterialPoints(law, N, _start())
    before = mp.trial["stress"].copy()
    inc = _increment()
    inc[2, :2] = np.nan                          # one point cannot be integrated
    res = mp.update(inc, tangent=False)
    assert not res.ok
    np.testing.assert_array_equal(mp.trial["stress"], before)
    msg = mp.failure_message(res, inc, rank=0)
    assert "at quadrature point 2 (rank 0, 1 points failed; S = [" in msg
    assert "e = 0.6000" in msg


def test_unknown_or_missing_variables_are_refused():
    law = HypoplasticLaw()
    with pytest.raises(ValueError, match="intergranular_strain"):
        MaterialPoints(law, N, {"intergranular_strain": 0.0})
    mp = MaterialPoints(law, N, _start())
    with pytest.raises(ValueError, match="void_ratio"):
        mp.load({"stress": mp.committed["stress"]})


def test_the_schedule_is_kept_within_an_increment_and_forgotten_after_it():
    """Within an increment each update follows the schedule of the last one (what the law
    gives for that schedule); after commit or revert the next update adapts afresh."""
    law = HypoplasticLaw()
    big, near = _increment(3e-3), _increment(3e-3) * NEAR
    mp = MaterialPoints(law, N, _start())
    start = {k: v.copy() for k, v in mp.committed.items()}
    res_big = mp.update(big, tangent=True)
    assert res_big.ok and res_big.schedule[:, 0].min() > 0
    followed = law.integrate(start, near[:, :6], near[:, 6], schedule=res_big.schedule)
    adaptive = law.integrate(start, near[:, :6], near[:, 6])
    assert not np.array_equal(followed.S, adaptive.S)   # the schedules differ there
    np.testing.assert_array_equal(mp.update(near, tangent=True).S, followed.S)
    mp.revert()
    np.testing.assert_array_equal(mp.update(near, tangent=True).S, adaptive.S)
    mp.update(big, tangent=True)
    mp.commit()
    after = law.integrate(mp.committed, near[:, :6], near[:, 6])
    np.testing.assert_array_equal(mp.update(near, tangent=True).S, after.S)
    off = MaterialPoints(law, N, _start(), reuse_schedule=False)
    off.update(big, tangent=True)
    np.testing.assert_array_equal(off.update(near, tangent=True).S, adaptive.S)
