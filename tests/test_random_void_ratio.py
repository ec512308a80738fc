"""Random initial void ratio (thesis section 4.2.4, Eq. 4.40-4.47)."""

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, special

from soilbag_fenicsx.material import QUARTZ_SAND
from soilbag_fenicsx.material.random_void_ratio import BetaVoidRatio
from mpi_run import needs_mpirun, run_on_ranks

HERE = Path(__file__).parent

THESIS = BetaVoidRatio.from_relative_std(0.6, 0.013)            # d = 0.0078
WIDE = BetaVoidRatio(0.7, 0.25)                                  # p, q < 1: U-shaped, skewed


def eq_4_42(dist, e):
    """Eq. 4.42 written out on a < e < b, with B(p, q) of Eq. 4.44 (in logarithms: p and q
    of the thesis case are ~100-800, B(p, q) underflows)."""
    p, q = dist.pq
    a, b = dist.a, dist.b
    return np.exp((p - 1) * np.log(e - a) + (q - 1) * np.log(b - e) - special.betaln(p, q)
                  - (p + q - 1) * np.log(b - a))


def test_bounds_default_to_the_zero_pressure_limits():
    assert (THESIS.a, THESIS.b) == (QUARTZ_SAND.e_d0, QUARTZ_SAND.e_i0)
    assert THESIS.d == pytest.approx(0.0078)


@pytest.mark.parametrize("dist", [THESIS, WIDE, BetaVoidRatio(0.55, 0.02, 0.5, 0.9)])
def test_p_q_of_eq_4_43_give_the_mean_and_variance(dist):
    assert dist.frozen.mean() == pytest.approx(dist.e_m, rel=1e-13)
    assert dist.frozen.var() == pytest.approx(dist.s, rel=1e-12)
    e = np.linspace(dist.a + 1e-3, dist.b - 1e-3, 101)
    np.testing.assert_allclose(dist.pdf(e), eq_4_42(dist, e), rtol=1e-8)


@pytest.mark.parametrize("dist", [THESIS, WIDE])
def test_large_draw_matches_mean_and_variance_and_stays_in_bounds(dist):
    n = 400_000
    e = dist.sample(n, seed=11)
    # 5 standard errors of the sample mean and of the sample variance
    m4 = dist.frozen.moment(4) - 4 * dist.e_m * dist.frozen.moment(3) \
        + 6 * dist.e_m**2 * dist.frozen.moment(2) - 3 * dist.e_m**4
    assert abs(e.mean() - dist.e_m) < 5 * dist.d / np.sqrt(n)
    assert abs(e.var() - dist.s) < 5 * np.sqrt((m4 - dist.s**2) / n)
    assert e.min() >= dist.a and e.max() <= dist.b


def test_fig_4_38_density_and_cumulative_curves():
    for dist in (THESIS, WIDE):
        area, _ = integrate.quad(dist.pdf, dist.a, dist.b, points=[dist.e_m], limit=200)
        assert area == pytest.approx(1.0, abs=1e-8)        # Eq. 4.41
        e = np.linspace(dist.a, dist.b, 20001)
        F = dist.cdf(e)
        assert F[0] == 0.0 and F[-1] == pytest.approx(1.0, abs=1e-14)
        assert np.all(np.diff(F) >= 0.0)                     # Eq. 4.45 monotone
        assert np.all(dist.pdf(e) >= 0.0)                    # Eq. 4.40
    # F is the integral of f (Eq. 4.45) and F^-1 inverts it (Eq. 4.47)
    e = np.linspace(0.57, 0.63, 7)
    F = [integrate.quad(THESIS.pdf, THESIS.a, x, limit=200)[0] for x in e]
    np.testing.assert_allclose(THESIS.cdf(e), F, atol=1e-9)
    np.testing.assert_allclose(THESIS.ppf(THESIS.cdf(e)), e, rtol=1e-10)


def test_sampling_is_seeded_and_prefix_stable():
    a = THESIS.sample(1000, seed=3)
    np.testing.assert_array_equal(a, THESIS.sample(1000, seed=3))
    np.testing.assert_array_equal(a[:10], THESIS.sample(10, seed=3))
    assert not np.array_equal(a, THESIS.sample(1000, seed=4))


@pytest.mark.parametrize("kwargs, name", [
    (dict(e_m=0.5, d=0.01), "e_m"),              # e_m <= a
    (dict(e_m=1.3, d=0.01), "e_m"),              # e_m >= b
    (dict(e_m=0.6, d=0.0), "d"),
    (dict(e_m=0.6, d=-0.01), "d"),
    (dict(e_m=0.6, d=0.3), "variance s"),        # s = 0.09 >= 0.09 * 0.6 = 0.054
    (dict(e_m=0.6, d=np.sqrt(0.09 * 0.6)), "variance s"),   # s exactly at the limit
    (dict(e_m=0.6, d=0.01, a=1.3), "b must be > a"),
    (dict(e_m=float("nan"), d=0.01), "e_m"),
])
def test_bad_parameters_name_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        BetaVoidRatio(**kwargs)


def test_bad_sample_arguments():
    with pytest.raises(ValueError, match="seed"):
        THESIS.sample(10, seed=-1)
    with pytest.raises(ValueError, match="n must"):
        THESIS.sample(2.5, seed=1)


def test_field_reaches_the_quadrature_states_serial():
    """Cell means of e in the soilbag and the column at t = 0 are the drawn values of the
    cells' input indices, every quadrature point of a cell the same."""
    sys.path.insert(0, str(HERE / "mpi"))
    from random_field_cells import FIELD, run
    from mpi4py import MPI

    out = run(MPI.COMM_SELF)
    e_bag = np.array(out["e_bag"])
    np.testing.assert_allclose(e_bag, FIELD.global_values(e_bag.size), rtol=1e-15)
    assert out["spread_bag"] == 0.0            # all points of a cell carry the cell value
    e_col = np.array(out["e_col"])
    n_cells = e_col.size // 2                  # 2 Gauss points per cell of the column
    drawn = FIELD.global_values(n_cells)
    # create_interval numbers its cells from the base: sorted points are pairs per cell
    np.testing.assert_array_equal(e_col, np.repeat(drawn, 2))


@needs_mpirun
def test_same_field_on_one_and_two_ranks():
    sys.path.insert(0, str(HERE / "mpi"))
    from random_field_cells import run
    from mpi4py import MPI

    serial = run(MPI.COMM_SELF)
    par = run_on_ranks([str(HERE / "mpi" / "random_field_cells.py")], timeout=600)
    assert par["ranks"] == 2
    for key in ("e_bag", "x2_col", "e_col"):
        np.testing.assert_array_equal(np.array(par[key]), np.array(serial[key]), err_msg=key)


def test_inadmissible_random_field_is_rejected_by_the_column():
    from soilbag_fenicsx.fem.random_field import RandomVoidRatio
    from soilbag_fenicsx.scenes.shear_layer import ShearColumn, thesis_law

    # bounds above e_i at 100 kPa (e_i = 1.20 exp[-(0.3 MPa / 190 MPa)^0.4] = 1.126)
    loose = RandomVoidRatio(BetaVoidRatio(1.15, 0.01, 1.13, 1.20), seed=1)
    with pytest.raises(ValueError, match="e0 .* outside"):
        ShearColumn(thesis_law(), loose, 1e5, element_size=4e-3)


@pytest.mark.parametrize("text, message", [
    ("[material]\ne0_std = 0.3\n", "material.e0_std / material.e0: d: the variance s"),
    ("[material]\ne0 = 1.3\ne0_std = 0.01\n", "material.e0_std / material.e0: e_m must"),
    ("[material]\ne0_std = -0.01\n", "material.e0_std must be >= 0"),
    ("[material]\ne0_seed = 1.5\n", "material.e0_seed must be an integer"),
])
def test_scene_file_random_keys_are_validated(text, message):
    from soilbag_fenicsx.scene_file import SceneError, loads_scene

    with pytest.raises(SceneError) as exc:
        loads_scene(text)
    assert message in str(exc.value)


def test_scene_file_random_keys_round_trip():
    from soilbag_fenicsx.scene_file import dumps_scene, loads_scene

    scene = loads_scene("[material]\ne0_std = 0.0078\ne0_seed = 5\n")
    assert scene["material"]["e0_std"] == 0.0078 and scene["material"]["e0_seed"] == 5
    assert loads_scene(dumps_scene(scene)) == scene


def test_cli_runs_a_random_scene(tmp_path, monkeypatch):
    """The shipped random scene on the coarse smoke mesh: soilbag run draws the field."""
    from soilbag_fenicsx import cli
    from soilbag_fenicsx.fem.random_field import RandomVoidRatio
    from soilbag_fenicsx.scene_file import load_scene
    from soilbag_fenicsx.scenes.soilbag import Soilbag

    seen = {}
    init = Soilbag.__init__

    def spy(self, sm, law, **kwargs):
        seen.update(kwargs)
        init(self, sm, law, **kwargs)

    monkeypatch.setattr(Soilbag, "__init__", spy)

    scene = load_scene(HERE.parent / "scenes" / "frictionless_random.toml")
    assert scene["material"]["e0_std"] == 0.0078 and scene["material"]["e0_seed"] == 1
    scene["geometry"]["h"] = 0.02
    scene["loading"].update(u2_end=5e-4, du_first=5e-4)
    hist = cli.run_scene(scene, tmp_path).history
    assert hist[-1].u2 == 5e-4 and hist[-1].F_v > 0
    assert (tmp_path / "deformed_e.png").stat().st_size > 0
    field = seen["e0"]
    assert isinstance(field, RandomVoidRatio) and field.seed == 1
    assert (field.distribution.e_m, field.distribution.d) == (0.6, 0.0078)
