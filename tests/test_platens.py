"""Rigid platens with friction and force control, on the coarse interlocked soilbag
(h = 2 cm, curved cells): compressed to a vertical force F_v, then sheared sideways with
F_v held (`fem.platens`, `fem.load_program`).

Exact checks: with the nodal rule of the frictional forms the horizontal force can never
exceed tan(delta) F_v, and equals it once every contact node slides; frictionless platens
carry no horizontal force at all, whatever u1; force control holds F_v to the Newton
tolerance; each platen's horizontal force is balanced by the other's."""

import math
import re

import pytest

from soilbag_fenicsx.fem.load_program import FORCE_TOLERANCE, LoadProgram, Stage
from soilbag_fenicsx.fem.platens import RigidPlatens
from soilbag_fenicsx.scene_file import SceneError, dumps_scene, loads_scene, resolve_scene
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag

F_V = 2.0e4          # N/m: reached at u2 of about 0.75 mm
RESIDUAL_TOLERANCE = 1.0e-6   # Newton's absolute tolerance relative to F_v (the default)


def _run(friction, angle=0.0, u1=0.005):
    data = {"geometry": {"h": 0.02}, "bag": {"interface": "interlocked"},
            "platens": {"contact": "penalty", "friction": friction, "friction_angle": angle},
            "loading": {"u2_end": 0.004,
                        "stages": [{"F_v": F_V}, {"F_v": F_V, "u1": u1, "du_first": 1e-4}]}}
    run = build_soilbag(resolve_scene(data))
    hist, _ = run.scene.run(run.program, run.control)
    assert run.scene.finished
    return hist


@pytest.fixture(scope="module")
def coulomb():
    return _run("coulomb", 10.0)


def test_compress_to_force_lands_on_the_force(coulomb):
    compressed = [st for st in coulomb if st.stage == 0]
    assert compressed[-1].F_v == pytest.approx(F_V, rel=FORCE_TOLERANCE)
    assert all(st.F_v < F_V * (1 + FORCE_TOLERANCE) for st in compressed)
    assert all(st.u1 == 0.0 for st in compressed)


def test_force_control_holds_the_vertical_force(coulomb):
    sheared = [st for st in coulomb if st.stage == 1]
    assert sheared[-1].u1 == pytest.approx(0.005)
    for st in sheared:
        # the force equation is one row of the Newton residual (N/m)
        assert abs(st.F_v - F_V) <= 2 * RESIDUAL_TOLERANCE * F_V
        assert st.F_v_bottom == pytest.approx(st.F_v, rel=1e-5)
    # the platen sinks as the bag is sheared under the held force
    assert sheared[-1].u2 > sheared[0].u2


def test_coulomb_bound_holds_and_is_reached_when_the_bag_slides(coulomb):
    mu = math.tan(math.radians(10.0))
    for st in coulomb:
        assert abs(st.F_h) <= mu * st.F_v * (1 + 1e-9)
        assert st.F_h_bottom == pytest.approx(-st.F_h, rel=1e-4, abs=1e-3 * F_V * mu)
    sheared = [st for st in coulomb if st.stage == 1]
    assert 0 < sheared[0].sliding_top < 1            # stick and slip at the start
    end = sheared[-1]
    assert end.sliding_top == 1.0 and end.sliding_bottom == 1.0
    assert end.F_h == pytest.approx(mu * end.F_v, rel=1e-9)
    # before the bag slides, the ratio grows with u1
    ratios = [st.F_h / st.F_v for st in sheared]
    assert ratios[0] < 0.5 * mu


def test_frictionless_platens_carry_no_horizontal_force():
    hist = _run("frictionless", u1=0.003)
    sheared = [st for st in hist if st.stage == 1]
    assert all(st.F_h == 0.0 and st.F_h_bottom == 0.0 for st in hist)
    # u1 moves nothing: after the first increment of the stage (which lands on F_v from
    # the compress-to-force tolerance) the state is the same at every u1, to the Newton
    # tolerance (a residual of 1e-6 F_v; measured drift of u2 6e-7 relative)
    first = sheared[0]
    for st in sheared[1:]:
        assert st.u2 == pytest.approx(first.u2, rel=1e-5)
        assert st.sigma_bag_max == pytest.approx(first.sigma_bag_max, rel=1e-5)


def test_scene_file_stages_and_platens_round_trip():
    text = ("[bag]\ninterface = 'interlocked'\n[platens]\ncontact = 'penalty'\n"
            "friction = 'coulomb'\nfriction_angle = 25.0\n[loading]\nu2_end = 0.02\n"
            "[[loading.stages]]\nF_v = 1e5\n[[loading.stages]]\nF_v = 1e5\nu1 = 0.05\n")
    scene = loads_scene(text)
    assert scene["loading"]["stages"] == [{"F_v": 1e5}, {"F_v": 1e5, "u1": 0.05}]
    assert loads_scene(dumps_scene(scene)) == scene


@pytest.mark.parametrize("text, message", [
    ("[platens]\nfriction = 'rough'\n[bag]\ninterface = 'interlocked'\n",
     "platens.contact must be 'penalty'"),
    ("[platens]\ncontact = 'penalty'\nfriction = 'rough'\n",
     "platens.friction needs bag.interface = 'interlocked'"),
    ("[platens]\ncontact = 'penalty'\nfriction = 'coulomb'\n[bag]\ninterface = "
     "'interlocked'\n", "platens.friction_angle must lie in (0, 90)"),
    ("[[loading.stages]]\nF_v = 1e5\nu1 = 0.01\n", "platens.contact must be 'penalty'"),
    ("[[loading.stages]]\nu2 = 0.01\nF_v = 1e5\n", "either u2 or F_v"),
    ("[[loading.stages]]\nu3 = 0.01\n", "unknown key loading.stages[1].u3"),
    ("[[loading.stages]]\ndu_max = 0.01\n", "a stage needs a target"),
    ("[[loading.stages]]\nF_v = -1.0\n", "F_v must be > 0"),
])
def test_scene_file_refuses_what_cannot_run(text, message):
    with pytest.raises(SceneError, match=re.escape(message)):
        loads_scene(text)


def test_a_stage_that_moves_nothing_is_refused():
    program = LoadProgram([Stage(u2=0.001), Stage(u2=0.001)], 0.002)
    with pytest.raises(ValueError, match="stage 2 moves nothing"):
        program.segment(1, 0.001, 0.0, 0.001)


def test_platen_options_are_checked():
    with pytest.raises(ValueError, match="need contact='penalty'"):
        RigidPlatens(None, [], None, 0.1, contact="vi", friction="rough")


def test_rough_platens_do_not_slip():
    """Regression: the rest state stored the rough platens' stick anchors at 0 instead of
    at the points' own x1, so the flats started with a friction stress k x1 and the
    equilibration failed."""
    hist = _run("rough", u1=0.002)
    sheared = [st for st in hist if st.stage == 1]
    assert all(st.sliding_top == 0.0 and st.sliding_bottom == 0.0 for st in hist)
    F_h = [st.F_h for st in sheared]
    assert all(b > a for a, b in zip(F_h, F_h[1:]))     # stiffening, no slip
    assert sheared[-1].F_h_bottom == pytest.approx(-sheared[-1].F_h, rel=1e-4)


def test_a_segment_says_where_it_crosses_a_platen_position():
    """`Segment.crosses_u2`: the lam at which a compressing segment passes u2, strictly
    inside it; None where it does not get there, or while the force is held."""
    program = LoadProgram.compression(0.02)
    seg = program.segment(0, 0.0, 0.0, 0.0)
    lam = seg.crosses_u2(1e-3)
    assert lam is not None and seg.u2_at(lam) == pytest.approx(1e-3)
    assert seg.crosses_u2(0.03) is None and seg.crosses_u2(0.0) is None
    held = LoadProgram([Stage(F_v=1e4), Stage(F_v=1e4, u1=1e-3)], 0.02).segment(1, 0.0,
                                                                                 0.0, 0.005)
    assert held.force_held and held.crosses_u2(0.006) is None
