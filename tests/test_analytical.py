"""Tests of soilbag_fenicsx.analytical against independent evaluations and the thesis table.

Equation numbers refer to section 4.1 of the thesis. Every closed form is checked
against a relation written out here independently (volume, perimeter, equilibrium,
the quadratic the flow state solves), and the table of section 4.1.1 row by row.
"""

import dataclasses
import math

import numpy as np
import pytest

from soilbag_fenicsx import analytical as an

E, T_BAG, SIG = 533e6, 0.3e-3, 70e6
S = SIG / E  # (dL/L0)_flow, Eq. 4.10
K3 = 3.0
L0_TABLE = 1.0  # m, "initial perimeter of L0 = 100 cm"


def dims(ratio, L0=L0_TABLE):
    """B0, H0 [m] of the M&L rectangle with perimeter L0 and B0/H0 = ratio (Eq. 4.1)."""
    H0 = L0 / (2.0 * (1.0 + ratio))
    return ratio * H0, H0


U_FRAC = np.linspace(0.0, 0.95, 40)  # u2/H0


# --------------------------------------------------------------------------- stress ratio


@pytest.mark.parametrize("K, phi_deg", [(1, 0.00), (2, 19.50), (3, 30.00), (4, 36.87), (5, 41.81)])
def test_K_table_section_411(K, phi_deg):
    # The table prints phi_c to 0.01 deg except 19.50: asin(1/3) = 19.47 deg. The thesis
    # value is off by 0.03 deg (a rounding slip: 19.47 rounded to 19.5 then padded), so
    # for K = 2 the tolerance is 0.05 deg, elsewhere half a unit of the last digit.
    tol = 0.05 if K == 2 else 0.005
    assert an.critical_friction_angle(K) == pytest.approx(phi_deg, abs=tol)
    assert an.stress_ratio(an.critical_friction_angle(K)) == pytest.approx(K, rel=1e-12)
    # and the printed angle gives back K to the printed precision
    assert an.stress_ratio(phi_deg) == pytest.approx(K, abs=0.01)


def test_K2_angle_is_19_47_not_19_50():
    assert an.critical_friction_angle(2) == pytest.approx(math.degrees(math.asin(1 / 3)))
    assert abs(an.critical_friction_angle(2) - 19.50) > 0.005  # thesis prints 19.50


def test_default_K_is_3():
    assert an.stress_ratio() == pytest.approx(3.0, rel=1e-12)
    B0, H0 = dims(4)
    a = an.matsuoka_liu(0.01, B0, H0)
    b = an.matsuoka_liu(0.01, B0, H0, K=3.0)
    assert a.K == pytest.approx(3.0) and a.p_v == pytest.approx(b.p_v, rel=1e-12)
    c = an.matsuoka_liu(0.01, B0, H0, phi_c=36.869897645844)  # K = 4
    assert c.K == pytest.approx(4.0, rel=1e-9)


def test_force_ratio_eq_4_24():
    r = np.linspace(1, 5, 9)
    for K in (1, 2, 3, 4, 5):
        assert np.allclose(an.force_ratio(r, K), 2 * (K * r - 1))
    # F_v / T of the model equals Eq. 4.24 at its current B/H
    B0, H0 = dims(4)
    res = an.matsuoka_liu(U_FRAC[1:10] * H0, B0, H0)
    assert np.allclose(res.F_v / res.T, an.force_ratio(res.B / res.H, 3.0))


# --------------------------------------------------------------------------- M&L geometry and stresses


@pytest.mark.parametrize("ratio", [1, 3, 4, 5])
def test_ml_volume_and_perimeter(ratio):
    B0, H0 = dims(ratio)
    u2 = U_FRAC * H0
    r = an.matsuoka_liu(u2, B0, H0)
    assert np.allclose(r.H, H0 - u2)  # Eq. 4.2
    assert np.allclose(r.B * r.H, B0 * H0)  # Eq. 4.3
    assert np.allclose(r.perimeter, 2 * (r.B + r.H))  # L = 2(B+H)
    assert r.L0 == pytest.approx(2 * (B0 + H0))
    assert np.allclose(r.dL, r.perimeter - 2 * (B0 + H0))  # Eq. 4.6 = L - L0
    expected = u2 * (B0 - H0 + u2) / ((H0 - u2) * (B0 + H0))  # Eq. 4.7
    assert np.allclose(r.dL_over_L0, expected)
    assert np.all(np.diff(r.dL_over_L0) > 0)


@pytest.mark.parametrize("ratio", [1, 3, 4, 5])
def test_ml_elastic_stresses_eq_4_14_to_4_23(ratio):
    B0, H0 = dims(ratio)
    uf = an.matsuoka_liu_flow(B0, H0).u2
    u2 = np.linspace(0, uf, 30)[:-1]  # elastic range only
    r = an.matsuoka_liu(u2, B0, H0)
    assert not np.any(r.yielded)
    assert np.allclose(r.sigma_bag, E * r.dL_over_L0)  # Eq. 4.8
    assert np.allclose(r.T, E * r.dL_over_L0 * T_BAG)  # Eq. 4.8, l = 1
    assert np.allclose(r.sigma_h * r.H, 2 * r.T)  # Eq. 4.14
    assert np.allclose(r.sigma_v * r.B - r.p_v * r.B, 2 * r.T)  # Eq. 4.15
    assert np.allclose(r.sigma_v, K3 * r.sigma_h)  # K = sigma_v / sigma_h
    g = u2 * (B0 - H0 + u2)
    assert np.allclose(r.sigma_h, 2 * E * T_BAG * g / ((B0 + H0) * (H0 - u2) ** 2))  # Eq. 4.18
    assert np.allclose(r.sigma_v, r.p_v + 2 * E * T_BAG * g / (B0 * H0 * (B0 + H0)))  # Eq. 4.19
    p423 = 2 * E * T_BAG * g / (B0 * H0 * (B0 + H0)) * (B0 * H0 / (H0 - u2) ** 2 * K3 - 1)
    assert np.allclose(r.p_v, p423, rtol=1e-12, atol=1e-9)  # Eq. 4.23
    assert np.allclose(r.F_v, r.p_v * r.B)  # Eq. 4.24
    assert np.all(np.diff(r.p_v) > 0)


@pytest.mark.parametrize("ratio", [1, 3, 4, 5])
def test_ml_flow_u2_is_root_of_eq_4_11_and_matches_eq_4_12(ratio):
    B0, H0 = dims(ratio)
    f = an.matsuoka_liu_flow(B0, H0)
    x = f.u2 / H0
    r = B0 / H0
    # plug back into Eq. 4.11
    assert x * (r - 1 + x) / ((1 + r) * (1 - x)) == pytest.approx(S, rel=1e-12)
    # Eq. 4.12 as printed
    x412 = 0.5 * (1 - r - (1 + r) * S) + 0.5 * math.sqrt((1 - r) ** 2 + (1 + r) ** 2 * (2 + S) * S)
    assert x == pytest.approx(x412, rel=1e-12)
    assert 0 < x < 1
    # Eq. 4.13, 4.25, 4.26
    assert f.H == pytest.approx(H0 - f.u2)
    assert f.B == pytest.approx(H0 * B0 / (H0 - f.u2))
    assert f.T == pytest.approx(SIG * T_BAG)  # Eq. 4.10
    assert f.p_v == pytest.approx(2 * SIG * T_BAG / f.B * (f.B / f.H * K3 - 1), rel=1e-12)
    assert f.F_v == pytest.approx(f.p_v * f.B, rel=1e-12)


@pytest.mark.parametrize("ratio", [1, 4])
def test_ml_continued_loading_eq_4_27(ratio):
    B0, H0 = dims(ratio)
    f = an.matsuoka_liu_flow(B0, H0)
    u2 = np.linspace(f.u2 * 1.0001, 0.9 * H0, 50)
    r = an.matsuoka_liu(u2, B0, H0)
    assert np.all(r.yielded)
    assert np.all(r.sigma_bag == SIG)
    assert np.all(r.T == SIG * T_BAG)
    pbar = 2 * SIG * T_BAG / r.B * (r.B / r.H * K3 - 1)  # Eq. 4.27
    assert np.allclose(r.p_v, pbar, rtol=1e-12)
    assert np.allclose(r.F_v, pbar * r.B)  # Eq. 4.28
    assert np.all(np.diff(r.p_v) > 0) and np.all(np.diff(r.F_v) > 0)
    assert np.all(r.p_v > f.p_v)
    # the bag keeps stretching (Fig. 4.7a) while the stress stays at the limit
    assert np.all(np.diff(r.dL_over_L0) > 0) and r.dL_over_L0[0] > S
    # continuity at the flow state
    assert an.matsuoka_liu(f.u2, B0, H0).p_v == pytest.approx(f.p_v, rel=1e-9)


def test_scalar_in_scalar_out():
    B0, H0 = dims(4)
    r = an.matsuoka_liu(0.01, B0, H0)
    assert isinstance(r.p_v, float) and isinstance(r.yielded, bool)
    ra = an.matsuoka_liu(np.array([0.01]), B0, H0)
    assert isinstance(ra.p_v, np.ndarray) and ra.p_v[0] == pytest.approx(r.p_v)
    s = an.semicircle(0.01, 0.3, 0.1)
    assert isinstance(s.F_v, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.p_v = 0.0


def test_zero_compression_is_stress_free():
    r = an.matsuoka_liu(0.0, 0.4, 0.1)
    s = an.semicircle(0.0, 0.3, 0.1)
    for x in (r, s):
        assert x.dL == 0 and x.T == 0 and x.p_v == 0 and x.F_v == 0


# --------------------------------------------------------------------------- semicircle model


@pytest.mark.parametrize("B0s", [0.0, 0.1, 0.3214])
def test_semicircle_volume_and_perimeter(B0s):
    H0 = 0.1
    u2 = U_FRAC * H0
    r = an.semicircle(u2, B0s, H0)
    V0 = B0s * H0 + math.pi * H0**2 / 4  # Eq. 4.29
    assert np.allclose(r.B * r.H + math.pi * r.H**2 / 4, V0)  # volume conserved
    assert np.allclose(r.perimeter, 2 * r.B + math.pi * r.H)  # L* = 2B* + pi H
    assert r.L0 == pytest.approx(2 * B0s + math.pi * H0)
    assert np.allclose(r.dL, r.perimeter - r.L0)  # Eq. 4.33 = L* - L0*
    assert np.allclose(r.dL_over_L0, u2 * (math.pi * u2 + 4 * B0s) / (2 * (H0 - u2) * (2 * B0s + math.pi * H0)))


@pytest.mark.parametrize("B0s", [0.0, 0.1, 0.3214])
def test_semicircle_stresses_eq_4_35_to_4_39(B0s):
    H0 = 0.1
    uf = an.semicircle_flow(B0s, H0).u2
    u2 = np.linspace(0, uf, 20)[:-1]
    r = an.semicircle(u2, B0s, H0)
    assert np.allclose(r.sigma_h * r.H, 2 * r.sigma_bag * T_BAG)  # Eq. 4.35
    assert np.array_equal(r.sigma_v, r.p_v)  # Eq. 4.37
    # Eq. 4.36 with sigma_v2* = sigma_h* (K = 1 in the semicircles)
    assert np.allclose(r.p_v * r.B - r.sigma_v * r.B - 2 * r.sigma_h * r.H / 2 + 2 * r.sigma_bag * T_BAG, 0,
                       atol=1e-6)
    L0s = 2 * B0s + math.pi * H0
    # Eq. 4.38, first line (the second line of Eq. 4.38 carries a spurious factor 2,
    # contradicting the first line and Eq. 4.39; see docs/analytical.md)
    s438 = 2 * T_BAG * E / (H0 - u2) * u2 * (math.pi * u2 + 4 * B0s) / (2 * (H0 - u2) * L0s)
    assert np.allclose(r.sigma_h, s438)
    p439 = K3 * E * T_BAG * u2 * (math.pi * u2 + 4 * B0s) / ((H0 - u2) ** 2 * L0s)  # Eq. 4.39
    assert np.allclose(r.p_v, p439, rtol=1e-12, atol=1e-9)
    assert np.allclose(r.F_v, r.p_v * r.B)  # contact width B*


@pytest.mark.parametrize("B0s", [0.0, 0.05, 0.3214, 2.0])
def test_semicircle_flow_solves_eq_4_34(B0s):
    H0 = 0.1
    f = an.semicircle_flow(B0s, H0)
    u = f.u2
    assert 0 < u < H0
    eq434 = u * (math.pi * u + 4 * B0s) / (2 * (H0 - u) * (2 * B0s + math.pi * H0))
    assert eq434 == pytest.approx(S, rel=1e-12)
    r = an.semicircle(u, B0s, H0)
    assert f.B == pytest.approx(r.B) and f.H == pytest.approx(H0 - u)
    assert f.p_v == pytest.approx(K3 * 2 * SIG * T_BAG / f.H, rel=1e-9)
    assert f.F_v == pytest.approx(f.p_v * f.B)


def test_semicircle_continued_loading():
    H0, B0s = 0.1, 0.3
    f = an.semicircle_flow(B0s, H0)
    u2 = np.linspace(f.u2 * 1.0001, 0.9 * H0, 40)
    r = an.semicircle(u2, B0s, H0)
    assert np.all(r.sigma_bag == SIG) and np.all(r.T == SIG * T_BAG)
    assert np.allclose(r.p_v, K3 * 2 * SIG * T_BAG / r.H)  # Eq. 4.39 with sigma_bag* = limit
    assert np.all(np.diff(r.p_v) > 0) and np.all(r.p_v > f.p_v)


# --------------------------------------------------------------------------- initial states A, B, C


@pytest.mark.parametrize("ratio", [1, 4, 5])
def test_initial_states_abc(ratio):
    B0, H0 = dims(ratio)
    A = an.semicircle_initial_state(B0, H0, "A")
    B = an.semicircle_initial_state(B0, H0, "B")
    C = an.semicircle_initial_state(B0, H0, "C")
    assert A.B0_star * H0 + math.pi * H0**2 / 4 == pytest.approx(B0 * H0)  # same volume
    assert A.V0_star == pytest.approx(B0 * H0)
    assert 2 * B.B0_star + math.pi * H0 == pytest.approx(2 * (B0 + H0))  # same perimeter
    assert B.L0_star == pytest.approx(2 * (B0 + H0))
    assert C.B0_star + H0 == pytest.approx(B0)  # same total width
    for st in (A, B, C):
        assert st.L0_star == pytest.approx(2 * st.B0_star + math.pi * H0)
        assert st.V0_star == pytest.approx(st.B0_star * H0 + math.pi * H0**2 / 4)
        assert st.H0 == H0
    assert C.B0_star < A.B0_star < B.B0_star  # Fig. 4.10: B has the longest perimeter


def test_fig_4_10_ordering():
    """Section 4.1.2: at equal u2, bag stress and p_v are higher for B than for A and C,
    and all semicircle models are above M&L (B0 = 40 cm, H0 = 10 cm)."""
    B0, H0 = 0.4, 0.1
    u2 = np.linspace(0.001, 0.015, 10)
    ml = an.matsuoka_liu(u2, B0, H0)
    res = {k: an.semicircle(u2, an.semicircle_initial_state(B0, H0, k).B0_star, H0) for k in "ABC"}
    for k in "ABC":
        assert np.all(res[k].p_v > ml.p_v) and np.all(res[k].sigma_bag > ml.sigma_bag)
    assert np.all(res["B"].p_v > res["A"].p_v) and np.all(res["B"].p_v > res["C"].p_v)


# --------------------------------------------------------------------------- thesis table, section 4.1.1

# (B0/H0, B0 cm, H0 cm, u2flow cm, Hflow cm, Bflow cm, pvflow kPa, Fvflow kN)
TABLE = {
    5: (41.7, 8.3, 1.3, 7.0, 49.6, 1714, 849),
    4: (40.0, 10.0, 1.7, 8.3, 48.3, 1434, 692),
    3: (37.5, 12.5, 2.4, 10.1, 46.5, 1159, 538),
    1: (25.0, 25.0, 6.4, 18.7, 38.0, 565, 214),
}
# half a unit of the printed last digit; B0, H0 enter exactly (they follow from
# L0 = 100 cm and B0/H0, so the table's rounding of B0, H0 adds nothing here)
TOL = (0.05, 0.05, 0.05, 0.05, 0.05, 0.5, 0.5)


def ours_cm_kpa_kn(ratio):
    B0, H0 = dims(ratio)
    f = an.matsuoka_liu_flow(B0, H0, K=3.0)
    return (B0 * 100, H0 * 100, f.u2 * 100, f.H * 100, f.B * 100, f.p_v / 1e3, f.F_v / 1e3)


# every entry of rows 5, 4, 3 except F_vflow of row 3 (see test_table_row3_Fv_slip)
TABLE_CELLS = [(r, c) for r in (5, 4, 3) for c in range(7) if (r, c) != (3, 6)]


@pytest.mark.parametrize("ratio, col", TABLE_CELLS)
def test_table_411_rows_5_4_3(ratio, col):
    ours, thesis = ours_cm_kpa_kn(ratio)[col], TABLE[ratio][col]
    assert ours == pytest.approx(thesis, abs=TOL[col])


def test_table_row3_Fv_slip():
    """Row B0/H0 = 3: Eq. 4.26 gives F_vflow = 538.76 kN/m, the table prints 538.

    The difference (0.76 kN/m) exceeds the printed rounding. The table's own p_vflow and
    B_flow give 1159 kPa x 0.465 m = 538.9 kN/m as well (538.1-539.8 with their rounding),
    so the 538 is a slip in the last digit (truncated instead of rounded, or computed
    from rounded intermediates), not a different definition of F_v.
    """
    ours = ours_cm_kpa_kn(3)
    assert ours[6] == pytest.approx(538.76, abs=0.005)
    assert ours[6] == pytest.approx(ours[5] * ours[4] / 100, rel=1e-12)  # F_v = p_v B, kN/m
    thesis = TABLE[3]
    assert 0.5 < ours[6] - thesis[6] < 1.0  # explicit: outside rounding, below 1 kN/m
    assert round(thesis[5] * thesis[4] / 100) == 539  # table's own p_v * B_flow (538.9)


@pytest.mark.parametrize("ratio", [5, 4, 3, 1])
def test_table_Fv_is_pv_times_Bflow_per_metre(ratio):
    """F_vflow of the table is p_vflow x B_flow with l = 1 m (kPa x m = kN per metre):
    the interval of p_v B allowed by the printed rounding of p_v and B_flow overlaps the
    interval of the printed F_v (row 1 prints B_flow as "38", i.e. to 0.5 cm)."""
    _, _, _, _, Bf, pv, Fv = TABLE[ratio]
    dB = 0.5 if ratio == 1 else 0.05
    lo = (pv - 0.5) * (Bf - dB) / 100
    hi = (pv + 0.5) * (Bf + dB) / 100
    assert lo <= Fv + 0.5 and hi >= Fv - 0.5
    # and it is not, e.g., p_v times the initial width B0
    assert abs(pv * TABLE[ratio][0] / 100 - Fv) > 10


@pytest.mark.parametrize("ratio", [5, 4, 3])
def test_table_pv_is_eq_4_25_not_sigma_v(ratio):
    """The table's p_vflow is Eq. 4.25, not e.g. sigma_v = K sigma_h = 2 K T_limit / H_flow."""
    f = an.matsuoka_liu_flow(*dims(ratio))
    pv_t = TABLE[ratio][5]
    assert f.p_v / 1e3 == pytest.approx(pv_t, abs=0.5)
    assert abs(2 * K3 * SIG * T_BAG / f.H / 1e3 - pv_t) > 50


def test_table_row1_disagrees_with_eqs_4_12_4_13():
    """Row B0/H0 = 1 (B0 = H0 = 25 cm) of the thesis table does not follow Eq. 4.12-4.26.

    Eq. 4.12 gives (u2/H0)_flow = 0.3977, i.e. u2 = 9.94 cm, H = 15.06 cm, B = 41.51 cm,
    p_v = 735.7 kPa, F_v = 305.4 kN/m; the table prints 6.4, 18.7, 38, 565, 214.
    """
    ours = ours_cm_kpa_kn(1)
    expected = (25.0, 25.0, 9.943, 15.057, 41.510, 735.66, 305.37)
    assert ours == pytest.approx(expected, abs=0.005)
    thesis = TABLE[1]
    for col in range(2, 7):
        assert abs(ours[col] - thesis[col]) > 10 * TOL[col]
    # the table's (B_flow, H_flow) violate volume conservation (Eq. 4.3): B H = 711 cm^2
    # against B0 H0 = 625 cm^2, far beyond the rounding range [699, 722] cm^2 ...
    Bf, Hf = thesis[4], thesis[3]
    assert (Bf - 0.5) * (Hf - 0.05) > 1.1 * 625.0
    # ... but they do satisfy the flow perimeter 2(B + H) = L0 (1 + sigma_limit/E) within
    # rounding (B printed to 0.5 cm as "38", H to 0.05 cm)
    assert 2 * (Bf + Hf) == pytest.approx(100 * (1 + S), abs=2 * (0.5 + 0.05))


def test_table_row1_reconstruction():
    """What row 1 of the table used: u2 from Eq. 4.12 with (1 + s) instead of (2 + s)
    under the root (s = sigma_limit/E), i.e. the root of x^2 + 2 s x - s = 0 instead of
    Eq. 4.11's x^2 + 2 s x - 2 s = 0 at B0 = H0, and B_flow from the flow perimeter
    2(B + H) = L0 (1 + s). Then B H = (1 + s) B0 H0 (area grown like the perimeter), and
    Eq. 4.25-4.26 with these B, H reproduce the printed p_v, F_v. This is a
    reconstruction, not a statement of the thesis; our code follows the equations.
    """
    H0 = 0.25
    x = -S + math.sqrt(S * S + S)
    u2 = x * H0
    H = H0 - u2
    B = 1.0 * (1 + S) / 2 - H
    assert B * H == pytest.approx((1 + S) * H0 * H0, rel=1e-12)
    pv = 2 * SIG * T_BAG / B * (B / H * K3 - 1)
    u2_t, H_t, B_t, pv_t, Fv_t = TABLE[1][2:]
    assert u2 * 100 == pytest.approx(u2_t, abs=0.05)  # 6.353 -> 6.4
    assert B * 100 == pytest.approx(B_t, abs=0.5)  # 37.92 -> "38"
    assert pv / 1e3 == pytest.approx(pv_t, abs=0.5)  # 564.96 -> 565
    assert pv * B / 1e3 == pytest.approx(Fv_t, abs=0.5)  # 214.23 -> 214
    # H = 18.647 cm would print 18.6; the table's 18.7 lies 0.003 cm past the rounding
    # boundary (e.g. s rounded to 0.131 gives 18.652), hence 0.05 + 0.005 here.
    assert H * 100 == pytest.approx(H_t, abs=0.055)


# --------------------------------------------------------------------------- bad input

B0_, H0_ = 0.4, 0.1
BAD = [
    (an.matsuoka_liu, (0.01, B0_, 0.0), {}, "H0"),
    (an.matsuoka_liu, (0.01, -0.4, H0_), {}, "B0"),
    (an.matsuoka_liu, (0.01, 0.05, H0_), {}, "B0"),  # B0 < H0 excluded by M&L
    (an.matsuoka_liu, (-0.01, B0_, H0_), {}, "u2"),
    (an.matsuoka_liu, (0.1, B0_, H0_), {}, "u2 must be < H0"),
    (an.matsuoka_liu, (np.array([0.0, 0.2]), B0_, H0_), {}, "u2"),
    (an.matsuoka_liu, (np.nan, B0_, H0_), {}, "u2"),
    (an.matsuoka_liu, (0.01, B0_, H0_), {"K": 0.5}, "K"),
    (an.matsuoka_liu, (0.01, B0_, H0_), {"K": 3.0, "phi_c": 30.0}, "K"),
    (an.matsuoka_liu, (0.01, B0_, H0_), {"phi_c": 95.0}, "phi_c"),
    (an.matsuoka_liu, (0.01, B0_, H0_), {"E": 0.0}, "E"),
    (an.matsuoka_liu, (0.01, B0_, H0_), {"t": -1e-3}, "t"),
    (an.matsuoka_liu, (0.01, B0_, H0_), {"sigma_limit": 0.0}, "sigma_limit"),
    (an.matsuoka_liu_flow, (0.05, H0_), {}, "B0"),
    (an.matsuoka_liu_flow, (B0_, H0_), {"K": 0.99}, "K"),
    (an.matsuoka_liu_flow, (B0_, H0_), {"E": -1.0}, "E"),
    (an.semicircle, (0.01, -0.1, H0_), {}, "B0_star"),
    (an.semicircle, (0.01, 0.3, -0.1), {}, "H0"),
    (an.semicircle, (0.1, 0.3, H0_), {}, "u2 must be < H0"),
    (an.semicircle, (-1e-3, 0.3, H0_), {}, "u2"),
    (an.semicircle, (0.01, 0.3, H0_), {"K": 0.0}, "K"),
    (an.semicircle_flow, (0.3, 0.0), {}, "H0"),
    (an.semicircle_flow, (0.3, H0_), {"t": 0.0}, "t"),
    (an.semicircle_flow, (0.3, H0_), {"sigma_limit": -5.0}, "sigma_limit"),
    (an.semicircle_initial_state, (B0_, H0_, "D"), {}, "kind"),
    (an.semicircle_initial_state, (0.0, H0_, "A"), {}, "B0"),
    (an.semicircle_initial_state, (B0_, -1.0, "B"), {}, "H0"),
    (an.semicircle_initial_state, (0.07, H0_, "A"), {}, "B0_star"),  # B0 < pi H0 / 4
    (an.semicircle_initial_state, (0.05, H0_, "B"), {}, "B0_star"),  # B0 < (pi/2 - 1) H0
    (an.semicircle_initial_state, (0.09, H0_, "C"), {}, "B0_star"),  # B0 < H0
    (an.force_ratio, (0.0, 3.0), {}, "B_over_H"),
    (an.force_ratio, (2.0, 0.5), {}, "K"),
    (an.critical_friction_angle, (0.9,), {}, "K"),
]


@pytest.mark.parametrize("func, args, kwargs, match", BAD, ids=[f"{f.__name__}-{m}-{i}" for i, (f, _, _, m) in
                                                                 enumerate(BAD)])
def test_bad_input(func, args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        func(*args, **kwargs)


def test_circle_and_square_limits_allowed():
    # B0* = 0 (state C for a square bag: a circular section) and B0 = H0 are admitted
    C = an.semicircle_initial_state(0.25, 0.25, "C")
    assert C.B0_star == 0.0
    assert an.semicircle_flow(C.B0_star, 0.25).u2 > 0
    assert an.matsuoka_liu_flow(0.25, 0.25).u2 > 0


# --------------------------------------------------------------------------- demo smoke test


def test_demo_smoke(tmp_path):
    """The package module behind `soilbag analytic` and demos/ch4_analytical.py."""
    import csv

    from soilbag_fenicsx import analytic_report

    analytic_report.main(["--out", str(tmp_path)])
    pngs = sorted(tmp_path.glob("*.png"))
    csvs = sorted(tmp_path.glob("*.csv"))
    names = {p.stem for p in pngs}
    for fig, tables in (("fig4_2", [""]), ("fig4_5", ["a", "b"]), ("fig4_6", [""]), ("fig4_7", [""]),
                        ("fig4_10", [""])):
        assert fig in names
        for suffix in tables:
            data = np.loadtxt(tmp_path / f"{fig}{suffix}.csv", delimiter=",", skiprows=1)
            assert data.ndim == 2 and data.shape[0] > 10 and np.all(np.isfinite(data))
    for p in pngs + csvs:
        assert p.stat().st_size > 0
    with open(tmp_path / "table_4_1_1.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
    assert {r["B0_over_H0"] for r in rows} == {"5", "4", "3", "1"}
    for r in rows:
        ours = ours_cm_kpa_kn(int(r["B0_over_H0"]))
        assert float(r["p_vflow_kPa"]) == pytest.approx(ours[5], rel=1e-5)
        assert float(r["F_vflow_kN_thesis"]) == TABLE[int(r["B0_over_H0"])][6]
