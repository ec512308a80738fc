"""The capacity and failure mode of a sheared run from its history (`shear_report`), on
synthetic histories that include the traps of real ones: a compression part before the
shear (with larger forces than the shear part), a peak followed by a plateau within the
drop, a stress at the bag strength and full sliding at the same time."""

import pytest

from soilbag_fenicsx.shear_report import DROP, capacity, shear_figure

SIGMA_LIMIT = 70e6


def _row(stage, u1, F_h, F_v=5e4, top=0.0, bottom=0.0, sigma=10e6):
    return dict(stage=stage, u1=u1, F_h=F_h, F_v=F_v, sliding_top=top,
                sliding_bottom=bottom, sigma_bag_max=sigma)


COMPRESSION = [_row(0, 0.0, 0.0, F_v=f) for f in (0.0, 2e4, 5e4)]


def test_a_vertical_compression_has_no_capacity():
    assert capacity(COMPRESSION, SIGMA_LIMIT) is None


def test_sliding_at_the_platens_wins_over_the_bag_strength():
    hist = COMPRESSION + [_row(1, 1e-3, 1e4, top=0.6), _row(1, 2e-3, 2.9e4, top=1.0,
                                                            sigma=SIGMA_LIMIT)]
    cap = capacity(hist, SIGMA_LIMIT)
    assert cap.mode == "sliding at the platens"
    assert cap.F_h == 2.9e4 and cap.u1 == 2e-3 and cap.ratio == pytest.approx(0.58)


def test_bag_at_its_strength():
    hist = COMPRESSION + [_row(1, 1e-3, 1e4), _row(1, 2e-3, 2e4, sigma=SIGMA_LIMIT)]
    assert capacity(hist, SIGMA_LIMIT).mode == "bag at its strength"


def test_a_fall_after_the_peak_is_a_failure_through_the_fill():
    hist = COMPRESSION + [_row(1, 1e-3, 1e4), _row(1, 2e-3, 2e4), _row(1, 3e-3, 1.9e4)]
    cap = capacity(hist, SIGMA_LIMIT)
    assert cap.mode == "through the fill" and cap.u1 == 2e-3


def test_a_plateau_within_the_drop_is_not_yet_a_failure():
    hist = COMPRESSION + [_row(1, 1e-3, 1e4), _row(1, 2e-3, 2e4),
                          _row(1, 3e-3, 2e4 * (1 - 0.5 * DROP))]
    assert capacity(hist, SIGMA_LIMIT).mode == "not reached"


def test_the_figure_is_drawn_only_for_a_shear(tmp_path):
    assert shear_figure(tmp_path / "a.png", COMPRESSION, "t") is None
    hist = COMPRESSION + [_row(1, 1e-3, 1e4), _row(1, 2e-3, 2e4)]
    assert shear_figure(tmp_path / "b.png", hist, "t").stat().st_size > 1000
