"""Coulomb friction at the points of an interface: the return map's active set (stick,
slip and its direction, blended points) and the blended friction of a point that keeps
switching (numpy arrays, or UFL expressions through ``ops``; no FE knowledge).

The friction stress tau (Pa) of a point against its trial value tau_trial = k_t (g_T - s_n)
and its limit L = tan(delta) <p_n> (Pa): stick |tau_trial| <= L, tau = tau_trial; slip,
tau = L sign(tau_trial) (Simo & Laursen 1992, Wriggers 2006 ch. 5). `FrictionalBag`
solves an increment on a fixed set and checks it here at the converged iterate.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import ufl

#: the return map's check of an active set (`FrictionalBag.accept`) accepts a stick point
#: up to |tau_trial| = limit + tol and a slip point down to tau_trial sign = limit - tol,
#: tol = 1e-2 max(limit, tan(delta) 1 kPa), so Coulomb's law holds to 1 % at the points:
#: without it the set cycled between two states at a few points of an advancing slip
#: front (stick overshooting the limit by 0.6 %, slip then reversing), even at 1 um
#: steps (h = 2 cm, u2 = 0.29 mm)
ACTIVE_SET_TOLERANCE = 1.0e-2
#: switches of one point within one increment before the rule of ``cycling_points``
#: takes it (`CYCLING_RULES`): the set still cycled at h = 1 cm, delta = 20 (u2 = 0.5 mm)
#: with the tolerance alone. Kept in slip instead (tau = limit whatever the motion, tried),
#: delta = 40 stopped at the end of the release of the start pressure (h = 1 cm, 0.996 mm)
MAX_SWITCHES = 2
#: what becomes of a point that keeps cycling (module docstring)
CYCLING_RULES = ("stick", "blend")
#: a point that cycles between stick and slip within an increment is "blended": its
#: friction follows the trial friction up to BLEND_ONSET times the limit and then tends
#: smoothly to the limit, tau = sign(tau_trial) L (a + (1 - a) tanh((|tau_trial| / L - a)
#: / (1 - a))), a = BLEND_ONSET (C1, monotone in the trial, never above the limit), so
#: that Newton solves it without a switch; its slip starts at a L
BLEND_ONSET = 0.9
#: a blended point rejoins stick or slip at a commit where its friction is exactly the
#: stick one (|tau_trial| <= a L) or within 2e-5 L of the limit (the tanh argument past
#: BLEND_SATURATION), so that the next increment starts without a jump of its friction
BLEND_SATURATION = 4.6


def switch_active_set(stick, sign, blend, trial, limit, tol, switches,
                      max_switches=MAX_SWITCHES, cycling="stick"):
    """The return map's check of an active set at the points (arrays, Pa): a stick point
    (``stick`` True) whose trial friction |trial| exceeds limit + tol slips in the
    direction of trial; a slip point of direction ``sign`` (+-1) sticks again when
    trial * sign falls below limit - tol (reversal included), unless the limit vanishes
    (limit <= tol: it slips freely whatever the direction). A blended point (``blend``
    True) satisfies its law by construction and stays blended. A point that has switched
    ``max_switches`` times (``switches``, this increment) and would switch again is, by
    ``cycling`` (`CYCLING_RULES`), kept in stick or blended (`BLEND_ONSET`), and not
    counted as switched. Returns the new stick set, slip directions (0 where stick or
    blended) and blended set, and the points that switched (bool)."""
    new_stick = np.where(stick, np.abs(trial) <= limit + tol,
                         (trial * sign < limit - tol) & (limit > tol)) & ~blend
    new_sign = np.where(new_stick | blend, 0.0, np.sign(trial))
    flips = (new_stick != stick) & ~blend
    cycles = flips & (switches >= max_switches)
    blended = cycling == "blend"
    new_stick[cycles] = not blended
    new_sign[cycles] = 0.0
    return new_stick, new_sign, blend | (cycles & blended), flips & ~cycles


def committed_active_set(stick, sign, blend, trial, limit):
    """The active set a committed state passes to the next increment (arrays, Pa): a
    blended point becomes stick where its friction is the stick one (|trial| <= a
    limit, a = `BLEND_ONSET`), slip in the direction of trial where its friction is
    within 2e-5 of the limit (`BLEND_SATURATION`), and stays blended in between."""
    excess = blend_excess(trial, limit)
    to_stick = blend & (excess <= 0.0)
    to_slip = blend & (excess >= BLEND_SATURATION)
    new_stick = stick | to_stick
    new_sign = np.where(to_slip, np.sign(trial), sign)
    return new_stick, new_sign, blend & ~(to_stick | to_slip)


#: the operations `blended_friction` needs, on arrays and on UFL expressions
NUMPY_OPS = SimpleNamespace(sign=np.sign, tanh=np.tanh, abs=np.abs, where=np.where,
                            maximum=np.maximum, minimum=np.minimum)
UFL_OPS = SimpleNamespace(sign=ufl.sign, tanh=ufl.tanh, abs=abs, where=ufl.conditional,
                          maximum=ufl.max_value, minimum=ufl.min_value)
#: the tanh argument is capped there (tanh = 1 in double precision): UFL's derivative of
#: tanh, 4 cosh(x)^2 / (cosh(2x) + 1)^2, is inf / inf past x = 355
BLEND_CAP = 20.0


def blend_excess(trial, limit, ops=NUMPY_OPS):
    """(|trial| - a L) / ((1 - a) L), a = `BLEND_ONSET`: where the blend of a point
    stands (<= 0 on the stick line); trial and L in Pa, on arrays or (``ops=UFL_OPS``)
    UFL expressions. The width (1 - a) L has a floor of 1 uPa, so that where the limit
    vanishes the form and its derivative stay finite."""
    a = BLEND_ONSET
    return (ops.abs(trial) - a * limit) / ops.maximum((1.0 - a) * limit, 1e-6)


def blended_friction(trial, limit, ops=NUMPY_OPS):
    """Friction (Pa) of a blended point (`BLEND_ONSET`) for the trial friction and the
    limit (Pa), on arrays or (``ops=UFL_OPS``) UFL expressions (zero where the limit
    vanishes)."""
    a = BLEND_ONSET
    excess = blend_excess(trial, limit, ops)
    return ops.where(excess <= 0.0, trial,
                     ops.sign(trial) * (a * limit + (1.0 - a) * limit
                                        * ops.tanh(ops.minimum(excess, BLEND_CAP))))
