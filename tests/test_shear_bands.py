"""Shear-band estimates on a synthetic band pattern with a known answer."""

import numpy as np
import pytest

from soilbag_fenicsx.shear_bands import estimate


@pytest.mark.parametrize("angle", [35.0, 53.0, 70.0])
def test_estimates_of_a_synthetic_zigzag_band(angle):
    rng = np.random.default_rng(0)
    x = rng.uniform([-0.2, 0.0], [0.2, 0.1], size=(40000, 2))
    w, A, e0 = 0.008, 0.04, 0.58
    a = np.radians(angle)
    e = np.full(len(x), e0)
    g = np.zeros((len(x), 2))
    for sign, x0 in ((1, -0.06), (-1, 0.06)):           # two band families (zig-zag)
        n = np.array([-np.sin(a) * sign, np.cos(a)])    # unit normal of the band line
        d = (x - [x0, 0.05]) @ n
        inside = np.abs(d) < w / 2
        e[inside] += A * (1 - np.abs(d[inside]) / (w / 2))
        g[inside] += -A / (w / 2) * np.sign(d[inside])[:, None] * n
    est = estimate(e, g)
    assert abs(est.inclination_deg - angle) < 1.0
    assert est.thickness == pytest.approx(w / 2, rel=0.15)   # full width at half excess


def test_bad_input():
    with pytest.raises(ValueError, match="grad_cells"):
        estimate(np.zeros(3), np.zeros((2, 2)))
