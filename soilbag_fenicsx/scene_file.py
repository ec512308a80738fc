"""Scene files: a TOML description of one soilbag FE run.

Sections and keys (SI units: m, Pa); every key has a default, so an empty file (or no
file) is the frictionless soilbag of thesis section 4.2.1 on the demo mesh (h = 5 mm,
u2_end = 2.5 cm)::

    [geometry]  kind = "rounded"|"stadium", B0, H0, r, h, degree
    [material]  e0, e0_std, e0_seed, p_init, p_min, p_cut, polar,
                preset, phi_c, h_s, n, e_d0, e_c0, e_i0, alpha, beta, d50, a_m, hi
    [bag]       E, t, sigma_limit, rupture_strain, update_section,
                interface = "frictionless"|"interlocked"|"frictional",
                coupling = "lagrange"|"penalty", rotation_tie = "lagrange"|"penalty",
                friction_angle (degrees, 0..90, frictional interface; 90 = full stick),
                rotation_penalty (N/m, 0 = 100 E t), stick_stiffness (Pa/m, frictional),
                slip_rotation = "tied"|"free", cycling_points = "stick"|"blend"
                (frictional)
    [platens]   contact = "vi"|"penalty", penalty, tangential_penalty,
                friction = "frictionless"|"coulomb"|"rough", friction_angle
    [loading]   u2_end, du_first, du_max, steady_growth, limit_step,
                residual_tolerance, confinement_release, keep_confinement
    [[loading.stages]]  u2 | F_v, u1, du_first, du_max   (a load program, in order)
    [output]    fields_every, checkpoint_every

Without ``[[loading.stages]]`` the run is one vertical compression to ``loading.u2_end``.
With them the top platen follows the stages (`soilbag_fenicsx.fem.load_program`): ``u2``
and ``u1`` (m) are displacement targets, ``F_v`` (N/m) alone compresses until the
vertical force reaches it, ``F_v`` with ``u1`` holds that force while the platen moves
sideways (force control: needs ``platens.contact = "penalty"``); ``loading.u2_end`` is
then the deepest u2 a compress-to-force stage may reach. Platen friction needs penalty
contact and the interlocked interface (a frictionless bag carries no tangential load).

The material card: ``material.preset`` names a parameter set of
`soilbag_fenicsx.material.PRESETS` (default the thesis quartz sand); each constant of
the law left out takes the preset's value, each one given replaces it. The resolved
scene lists every constant.

For ``kind = "stadium"`` ``B0`` is the total width (flat part ``B0* = B0 - H0`` plus two
semicircles of diameter ``H0``) and ``r`` is ``H0/2`` (leave it out or give exactly that).

:func:`load_scene` reads and validates a file, :func:`resolve_scene` validates a dict,
:func:`write_scene` / :func:`dumps_scene` write the resolved scene back as TOML,
:func:`material_parameters` gives the law's constants of a resolved scene and
:func:`warnings` the plausibility warnings of a resolved scene. Every problem raises
:class:`SceneError` (a ValueError) naming the key, e.g.
``bag.interface must be one of ['frictionless', 'interlocked', 'frictional'], got 'glued'``.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from pathlib import Path
from typing import Any

from .material.parameters import HI_OPTIONS, PRESETS, QUARTZ_SAND, HypoplasticParameters


class SceneError(ValueError):
    """An invalid scene file or value; the message names the offending key."""


#: Constants of the law on the material card: taken from ``material.preset`` unless given
#: (the ranges are those of `HypoplasticParameters`).
CARD = ("phi_c", "h_s", "n", "e_d0", "e_c0", "e_i0", "alpha", "beta", "d50", "a_m", "hi")

#: Plausibility limits of `warnings` (not thesis values): the platen travel u2_end as a
#: fraction of H0, and the band resolution: a shear band of the thesis thickness
#: (at most BAND_D50 d50) must span at least BAND_CELLS elements.
MAX_TRAVEL = 0.4
BAND_D50 = 16.0
BAND_CELLS = 3

# (default, kind, constraint): kind is "float", "int", "bool" or "str";
# constraint: "positive" (> 0), "nonneg" (>= 0), None (checked elsewhere), or a tuple
# of allowed values.
SCHEMA: dict[str, dict[str, tuple[Any, str, Any]]] = {
    "geometry": {
        "kind": ("rounded", "str", ("rounded", "stadium")),
        "B0": (0.40, "float", "positive"),
        "H0": (0.10, "float", "positive"),
        "r": (0.02, "float", "nonneg"),
        "h": (0.005, "float", "positive"),
        "degree": (2, "int", (1, 2)),
    },
    "discretization": {
        "u_degree": (2, "int", (1, 2)),
        "w_degree": (1, "int", (1, 2)),
        "quadrature_degree": (2, "int", (1, 2, 3, 4)),
        "law_tolerance": (1.0e-4, "float", "positive"),
    },
    "material": {
        "e0": (0.60, "float", "positive"),
        "e0_std": (0.0, "float", "nonneg"),
        "e0_seed": (0, "int", "nonneg"),
        "p_init": (1.0e4, "float", "positive"),
        "p_min": (0.0, "float", "nonneg"),
        "p_cut": (100.0, "float", "nonneg"),
        "polar": (True, "bool", None),
        "preset": ("quartz_sand", "str", tuple(PRESETS)),
        **{k: (getattr(QUARTZ_SAND, k), "str" if k == "hi" else "float",
               HI_OPTIONS if k == "hi" else None) for k in CARD},
    },
    "bag": {
        "E": (533.0e6, "float", "positive"),
        "t": (0.3e-3, "float", "positive"),
        "sigma_limit": (70.0e6, "float", "positive"),
        "rupture_strain": (0.2, "float", "positive"),
        "update_section": (True, "bool", None),
        "interface": ("frictionless", "str", ("frictionless", "interlocked", "frictional")),
        "friction_angle": (30.0, "float", "nonneg"),
        "coupling": ("lagrange", "str", ("lagrange", "penalty")),
        "rotation_tie": ("lagrange", "str", ("lagrange", "penalty")),
        "rotation_penalty": (0.0, "float", "nonneg"),
        "stick_stiffness": (1.0e11, "float", "positive"),
        "slip_rotation": ("tied", "str", ("tied", "free")),
        "cycling_points": ("stick", "str", ("stick", "blend")),
    },
    "platens": {
        "contact": ("vi", "str", ("vi", "penalty")),
        "penalty": (1.0e12, "float", "positive"),
        "tangential_penalty": (1.0e10, "float", "positive"),
        "friction": ("frictionless", "str", ("frictionless", "coulomb", "rough")),
        "friction_angle": (0.0, "float", "nonneg"),
    },
    "loading": {
        "u2_end": (0.025, "float", "positive"),
        "du_first": (5.0e-4, "float", "positive"),
        "du_max": (5.0e-4, "float", "positive"),
        "steady_growth": (0, "int", "nonneg"),
        "limit_step": (0.0, "float", "nonneg"),
        "residual_tolerance": (1.0e-6, "float", "nonneg"),
        "confinement_release": (1.0e-3, "float", "positive"),
        "keep_confinement": (False, "bool", None),
    },
    "output": {
        "fields_every": (5, "int", "nonneg"),
        "checkpoint_every": (1, "int", "nonneg"),
    },
}

#: The scene kinds: the key ``kind`` at the top of a scene file names one (default
#: "soilbag"); each has its sections (`KIND_SCHEMAS`; the material card is shared, with
#: the kind's own defaults in `KIND_MATERIAL_DEFAULTS`) and its runner in
#: `soilbag_fenicsx.scenes.kinds`.
KINDS = ("soilbag", "element_test", "shear_layer")
KIND_SCHEMAS: dict[str, dict[str, dict[str, tuple[Any, str, Any]]]] = {
    "soilbag": SCHEMA,
    "element_test": {
        # material.e0 and material.p_init are the initial void ratio and isotropic stress
        "material": SCHEMA["material"],
        "test": {
            "type": ("triaxial", "str", ("isotropic", "oedometer", "triaxial", "biaxial",
                                         "simple_shear")),
            "strain": (0.1, "float", "positive"),
            "steps": (200, "int", "positive"),
        },
    },
    "shear_layer": {
        # material.e0 and material.p_init are the initial void ratio and the vertical
        # pressure on the top of the layer (thesis chapter 3)
        "material": SCHEMA["material"],
        "layer": {
            "h0": (0.04, "float", "positive"),
            "element_size": (1.25e-3, "float", "positive"),
            "K0": (0.0, "float", "nonneg"),
            "base": ("free", "str", ("free", "locked")),
        },
        "loading": {
            "u1B_end": (0.056, "float", "positive"),
            "du_max": (4.0e-5, "float", "positive"),
        },
    },
}
KIND_MATERIAL_DEFAULTS = {
    "soilbag": {},
    # thesis sections 2.3 and 3.2: the law without a cut-off, at 100 kPa
    "element_test": {"p_init": 1.0e5, "p_cut": 0.0, "polar": False},
    "shear_layer": {"p_init": 1.0e5, "p_cut": 0.0, "d50": 1.0e-3},
}

DESCRIPTIONS = {
    "geometry.kind": "cross-section shape",
    "geometry.B0": "width (m); total width for a stadium",
    "geometry.H0": "height (m)",
    "geometry.r": "corner radius (m), <= min(B0, H0)/2; H0/2 for a stadium",
    "geometry.h": "element size (m); thesis 0.002",
    "geometry.degree": "cell geometry: 2 curved (the mesh follows the P2 displacement "
                       "exactly), 1 straight (loses volume every increment)",
    "discretization.u_degree": "Lagrange degree of the displacement",
    "discretization.w_degree": "Lagrange degree of the Cosserat rotation",
    "discretization.quadrature_degree": "degree of the cell quadrature of the law "
                                        "(2: 3 points per triangle, 4: 6 points)",
    "discretization.law_tolerance": "relative local error tolerance of the law's "
                                    "adaptive point integrator (rk23)",
    "material.e0": "initial void ratio (the mean e_m if e0_std > 0)",
    "material.e0_std": "standard deviation d of a random initial void ratio per cell "
                       "(beta distribution on [e_d0, e_i0], Eq. 4.42; thesis 0.0078); "
                       "0 = homogeneous",
    "material.e0_seed": "seed of the random initial void ratio",
    "material.p_init": "initial isotropic pressure (Pa), > p_cut",
    "material.p_min": "stiffness floor of f_s (Pa); 0 = the thesis law",
    "material.p_cut": "tension cut-off: apex stress -p_cut 1 (Pa); 0 = the law as written",
    "material.polar": "micro-polar law (false: non-polar, Eq. 2.44)",
    "material.preset": "named parameter set of the law; the constants below default to it",
    "material.phi_c": "critical friction angle (degrees)",
    "material.h_s": "granular hardness (Pa)",
    "material.n": "exponent of the compression law (dimensionless)",
    "material.e_d0": "densest void ratio at zero pressure",
    "material.e_c0": "critical void ratio at zero pressure",
    "material.e_i0": "loosest void ratio at zero pressure",
    "material.alpha": "exponent of the density factor f_d",
    "material.beta": "exponent of the stiffness factor f_e",
    "material.d50": "mean grain diameter (m), the micro-polar length",
    "material.a_m": "micro-polar constant of the couple-stress rate (dimensionless)",
    "material.hi": "factor h_i of Eq. 2.39: 'thesis' as printed or 'consistent'",
    "bag.E": "plane-strain modulus of the bag (Pa)",
    "bag.t": "bag thickness (m)",
    "bag.sigma_limit": "bag tensile strength (Pa)",
    "bag.rupture_strain": "bag strain dL/L0 at rupture: a larger strain at the strength "
                          "(sigma_limit/E) or in the run is a warning",
    "bag.update_section": "incompressible thickness update t = t0 / stretch (the thesis FE "
                          "model); false keeps t0",
    "bag.interface": "bag-soil interface",
    "bag.friction_angle": "frictional interface: Coulomb friction angle delta (degrees; "
                          "90 = full stick; the platens are then penalty contacts)",
    "bag.coupling": "frictionless bag: Lagrange multiplier or lagged penalty",
    "bag.rotation_tie": "interlocked bag: tie of the Cosserat rotation to the bag "
                        "rotation, penalty (k = 100 E t) or a Lagrange multiplier on the "
                        "bag facets; not used by a frictionless bag",
    "bag.rotation_penalty": "stiffness k (N/m) of the penalty tie of the Cosserat rotation "
                            "(interlocked bag with rotation_tie = 'penalty', frictional bag "
                            "in stick, and in slip with slip_rotation = 'tied'); 0 = 100 E t",
    "bag.stick_stiffness": "frictional interface: stick and normal-tie stiffness k_t (Pa/m); "
                           "a sticking point slips elastically by tau / k_t",
    "bag.slip_rotation": "frictional interface: the Cosserat rotation of slipping grains, "
                         "tied to the boundary's rotation as in stick (no rolling on the "
                         "bag) or free (couple-stress free, as the frictionless bag)",
    "bag.cycling_points": "frictional interface: a point that keeps switching between stick "
                          "and slip within an increment is kept in stick (its friction may "
                          "exceed the limit) or blended (friction from 0.9 times the limit "
                          "smoothly into it, never above)",
    "platens.contact": "normal contact: exact SNES VI bounds (frictionless, displacement "
                       "control) or a penalty (friction, force control)",
    "platens.penalty": "normal contact penalty stiffness (Pa/m)",
    "platens.tangential_penalty": "stick stiffness of platen friction (Pa/m): the elastic "
                                  "slip before sliding is tan(delta) p over it",
    "platens.friction": "platen-bag friction: none, Coulomb, or rough (no slip)",
    "platens.friction_angle": "Coulomb friction angle of the platens (degrees)",
    "loading.u2_end": "final platen displacement (m); with stages the deepest u2 of a "
                      "compress-to-force stage",
    "loading.du_first": "first increment (m)",
    "loading.du_max": "largest increment (m); the load-step error grows with it",
    "loading.steady_growth": "grow the step also after this many converged increments in "
                             "a row at one step that were not easy (more than 4 Newton "
                             "iterations in a pass or more than 2 active-set passes); "
                             "0 = only after easy ones",
    "loading.limit_step": "the increment that first takes the bag to sigma_limit is "
                          "retried with half its step until it is at most this long (m), "
                          "so that u2 at sigma_limit is located to it; 0 = any step",
    "loading.residual_tolerance": "Newton's absolute residual tolerance relative to the "
                                  "platen force F_v",
    "loading.confinement_release": "platen travel (m) over which the confining pressure "
                                   "p_init of the start is ramped to zero",
    "loading.keep_confinement": "keep the confining pressure for the whole run (a "
                                "comparison only: it loads the bag); needed when p_cut = 0",
    "output.fields_every": "write the fields (fields.pvd, VTX) every N increments, with "
                           "the initial state, the thesis u2 states, sigma_limit and "
                           "the last increment (0 = never)",
    "output.checkpoint_every": "write checkpoint.npz every N increments (0 = only when "
                               "stopped by a signal)",
}


#: keys of one ``[[loading.stages]]`` table (m, N/m), all optional
STAGE_KEYS = ("u2", "u1", "F_v", "du_first", "du_max")


def defaults(kind: str = "soilbag") -> dict[str, Any]:
    """The default scene of a kind (of "soilbag": the frictionless thesis soilbag,
    h = 5 mm); a kind other than "soilbag" is named by the key ``kind``."""
    scene: dict[str, Any] = {sec: {k: spec[0] for k, spec in keys.items()}
                             for sec, keys in KIND_SCHEMAS[kind].items()}
    scene["material"].update(KIND_MATERIAL_DEFAULTS[kind])
    if kind != "soilbag":
        scene["kind"] = kind
    return scene


def kind_of(scene: dict) -> str:
    """The kind of a resolved scene."""
    return scene.get("kind", "soilbag")


def _check_value(name: str, value: Any, kind: str, constraint: Any) -> Any:
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"{name} must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise SceneError(f"{name} must be finite, got {value!r}")
    elif kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{name} must be an integer, got {value!r}")
    elif kind == "bool":
        if not isinstance(value, bool):
            raise SceneError(f"{name} must be true or false, got {value!r}")
    elif kind == "str":
        if not isinstance(value, str):
            raise SceneError(f"{name} must be a string, got {value!r}")
    if constraint == "positive" and not value > 0:
        raise SceneError(f"{name} must be > 0, got {value!r}")
    if constraint == "nonneg" and not value >= 0:
        raise SceneError(f"{name} must be >= 0, got {value!r}")
    if isinstance(constraint, tuple) and value not in constraint:
        raise SceneError(f"{name} must be one of {list(constraint)}, got {value!r}")
    return value


def resolve_scene(data: dict | None = None) -> dict[str, dict[str, Any]]:
    """Validate ``data`` (as parsed from TOML) and return the full scene with defaults."""
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise SceneError(f"a scene must be a table, got {type(data).__name__}")
    kind = _check_value("kind", data.get("kind", "soilbag"), "str", KINDS)
    schema = KIND_SCHEMAS[kind]
    scene = defaults(kind)
    for sec, values in data.items():
        if sec == "kind":
            continue
        if sec not in schema:
            raise SceneError(f"unknown section [{sec}] of a {kind} scene; allowed: "
                             f"{list(schema)}")
        if not isinstance(values, dict):
            raise SceneError(f"{sec} must be a section [{sec}], got {values!r}")
        for key, value in values.items():
            if sec == "loading" and key == "stages":
                scene["loading"]["stages"] = _check_stages(value)
                continue
            if key not in schema[sec]:
                raise SceneError(f"unknown key {sec}.{key}; allowed in [{sec}]: "
                                 f"{list(schema[sec])}")
            _, vkind, constraint = schema[sec][key]
            scene[sec][key] = _check_value(f"{sec}.{key}", value, vkind, constraint)
    given = data.get("material", {})
    preset = PRESETS[scene["material"]["preset"]]
    for key in CARD:
        if key not in given and key not in KIND_MATERIAL_DEFAULTS[kind]:
            scene["material"][key] = getattr(preset, key)
    _material_checks(scene)
    if kind == "soilbag":
        _cross_checks(scene, data)
    return scene


def _check_stages(value) -> list[dict[str, float]]:
    """The ``[[loading.stages]]`` tables, each checked by `load_program.Stage`."""
    from .fem.load_program import Stage

    if not isinstance(value, list) or not value:
        raise SceneError(f"loading.stages must be a non-empty array of tables "
                         f"([[loading.stages]]), got {value!r}")
    stages = []
    for i, table in enumerate(value, 1):
        name = f"loading.stages[{i}]"
        if not isinstance(table, dict):
            raise SceneError(f"{name} must be a table, got {table!r}")
        for key, v in table.items():
            if key not in STAGE_KEYS:
                raise SceneError(f"unknown key {name}.{key}; allowed: {list(STAGE_KEYS)}")
            _check_value(f"{name}.{key}", v, "float", None)
        stage = {k: float(v) for k, v in table.items()}
        try:
            Stage(**stage)
        except ValueError as err:
            raise SceneError(f"{name}: {err}") from None
        stages.append(stage)
    return stages


def load_program(scene: dict):
    """The `load_program.LoadProgram` of a resolved scene."""
    from .fem.load_program import LoadProgram, Stage

    ld = scene["loading"]
    if "stages" not in ld:
        return LoadProgram.compression(ld["u2_end"])
    return LoadProgram([Stage(**st) for st in ld["stages"]], ld["u2_end"])


def holds_force(scene: dict) -> bool:
    """Whether a stage of a resolved scene holds F_v (force control)."""
    return any(st.kind == "hold_force" for st in load_program(scene).stages)


def material_parameters(scene: dict) -> HypoplasticParameters:
    """The constants of the law of a resolved scene: its material card, p_min and p_cut
    (SceneError naming the first invalid constant, e.g. material.e_c0)."""
    m = scene["material"]
    values = {k: m[k] for k in CARD + ("p_min", "p_cut")}
    try:
        return HypoplasticParameters.from_dict(values, m["preset"])
    except ValueError as err:
        raise SceneError(f"material.{err}") from None


def _material_checks(scene):
    """The checks of the material card shared by every kind (SceneError naming the key)."""
    m = scene["material"]
    params = material_parameters(scene)
    if m["p_init"] <= m["p_cut"]:
        # every point would start at the cut-off apex, where the soil has no stiffness
        raise SceneError(f"material.p_init must be > material.p_cut = {m['p_cut']!r} Pa, "
                         f"got {m['p_init']!r}")
    if m["e0_std"] > 0:
        from .material.random_void_ratio import BetaVoidRatio

        try:
            BetaVoidRatio.from_parameters(m["e0"], m["e0_std"], params)
        except ValueError as err:
            raise SceneError(f"material.e0_std / material.e0: {err}") from None
    ei, _, ed = params.limit_void_ratios(-3.0 * m["p_init"])
    if not ed <= m["e0"] <= ei:
        raise SceneError(f"material.e0 = {m['e0']!r} is outside [e_d, e_i] = [{ed:.4f}, "
                         f"{ei:.4f}] at p_init = {m['p_init']!r} Pa (Eq. 2.41)")


def _cross_checks(scene, data):
    """The checks of a soilbag scene across its sections."""
    g = scene["geometry"]
    if not g["B0"] > g["H0"]:
        # the flats on the platens and the analytical models need a bag wider than high
        raise SceneError(f"geometry.B0 must be > geometry.H0 = {g['H0']!r} (a bag wider "
                         f"than high, with flat top and bottom), got {g['B0']!r}")
    if g["kind"] == "stadium":
        given = data.get("geometry", {}).get("r")
        if given is not None and not math.isclose(float(given), 0.5 * g["H0"]):
            raise SceneError(f"geometry.r must be H0/2 = {0.5 * g['H0']!r} for a stadium "
                             f"(or left out), got {given!r}")
        g["r"] = 0.5 * g["H0"]
    elif g["r"] > 0.5 * min(g["B0"], g["H0"]) * (1 + 1e-12):
        raise SceneError(f"geometry.r must be <= min(B0, H0)/2 = "
                         f"{0.5 * min(g['B0'], g['H0'])!r}, got {g['r']!r}")
    if g["h"] > min(g["B0"], g["H0"]):
        raise SceneError(f"geometry.h must be <= min(B0, H0) = {min(g['B0'], g['H0'])!r}, "
                         f"got {g['h']!r}")
    m = scene["material"]
    if m["p_cut"] == 0 and not scene["loading"]["keep_confinement"]:
        # released, the confinement leaves the free flat sides at zero stress, where the
        # law without a cut-off is singular
        raise SceneError("loading.keep_confinement must be true when material.p_cut = 0 "
                         "(the confinement cannot be released without a tension cut-off)")
    pl, b = scene["platens"], scene["bag"]
    if pl["contact"] == "vi" and (pl["friction"] != "frictionless" or holds_force(scene)):
        raise SceneError("platens.contact must be 'penalty' for platen friction or a stage "
                         "that holds F_v (the VI contact is frictionless and "
                         "displacement-driven)")
    if pl["friction"] == "coulomb" and not 0 < pl["friction_angle"] < 90:
        raise SceneError(f"platens.friction_angle must lie in (0, 90) degrees for "
                         f"Coulomb friction, got {pl['friction_angle']!r}")
    if b["interface"] == "frictional" and pl["contact"] != "penalty":
        raise SceneError("platens.contact must be 'penalty' for bag.interface = "
                         "'frictional' (the platen pressure presses the bag on the soil)")
    if b["interface"] == "frictional" and not b["friction_angle"] <= 90.0:
        raise SceneError(f"bag.friction_angle must be <= 90 degrees, got "
                         f"{b['friction_angle']!r}")
    if pl["friction"] != "frictionless" and b["interface"] == "frictionless":
        raise SceneError("platens.friction needs bag.interface = 'interlocked' (a "
                         "frictionless bag interface carries no tangential load)")
    ld = scene["loading"]
    if ld["du_first"] > ld["u2_end"]:
        raise SceneError(f"loading.du_first must be <= loading.u2_end = {ld['u2_end']!r}, "
                         f"got {ld['du_first']!r}")
    if ld["u2_end"] >= g["H0"]:
        raise SceneError(f"loading.u2_end must be < geometry.H0 = {g['H0']!r}, "
                         f"got {ld['u2_end']!r}")


def warnings(scene: dict) -> list[str]:
    """Plausibility warnings of a resolved scene (one line each; empty if none): a bag
    that ruptures before its strength (sigma_limit/E > rupture_strain), a platen travel
    beyond MAX_TRAVEL H0, and a mesh too coarse for a shear band (h > BAND_D50 d50 /
    BAND_CELLS: the band estimate is then not resolved)."""
    g, m, b, ld = scene["geometry"], scene["material"], scene["bag"], scene["loading"]
    out = []
    strain = b["sigma_limit"] / b["E"]
    if strain > b["rupture_strain"]:
        out.append(f"bag: the strain at the strength, sigma_limit/E = {strain:.3g}, exceeds "
                   f"bag.rupture_strain = {b['rupture_strain']:.3g}")
    if ld["u2_end"] > MAX_TRAVEL * g["H0"]:
        out.append(f"loading: u2_end = {ld['u2_end']!r} m is {ld['u2_end'] / g['H0']:.0%} "
                   f"of H0, beyond {MAX_TRAVEL:.0%}")
    h_max = BAND_D50 * m["d50"] / BAND_CELLS
    if g["h"] > h_max:
        out.append(f"mesh: h = {g['h'] / m['d50']:.1f} d50 > {h_max / m['d50']:.1f} d50: a "
                   f"shear band of at most {BAND_D50:g} d50 spans fewer than {BAND_CELLS} "
                   "elements, so the band estimate is not resolved")
    return out


def band_resolved(scene: dict) -> bool:
    """Whether the mesh of a resolved scene resolves a shear band (see `warnings`)."""
    return scene["geometry"]["h"] <= BAND_D50 * scene["material"]["d50"] / BAND_CELLS


def loads_scene(text: str) -> dict[str, dict[str, Any]]:
    """Parse and validate TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"not valid TOML: {err}") from None
    return resolve_scene(data)


def load_scene(path: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """Read and validate a scene file; ``None`` gives the default scene."""
    if path is None:
        return resolve_scene({})
    path = Path(path)
    if path.is_dir():
        inside = path / "scene.toml"
        hint = f" (its resolved scene: {inside})" if inside.is_file() else ""
        raise SceneError(f"{path} is a folder, not a scene file{hint}")
    if not path.is_file():
        raise SceneError(f"scene file not found: {path}")
    try:
        return loads_scene(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a text file (TOML must be UTF-8)") from None
    except OSError as err:
        raise SceneError(f"{path}: cannot read the scene file ({err.strerror})") from None
    except SceneError as err:
        raise SceneError(f"{path}: {err}") from None


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)   # a valid TOML basic string for these values
    raise TypeError(f"cannot write {value!r} as TOML")


def dumps_scene(scene: dict, header: str | None = None) -> str:
    """The scene as TOML text (``key = value`` lines, one table per section)."""
    lines = []
    if header:
        lines += [f"# {line}" for line in header.splitlines()] + [""]
    kind = kind_of(scene)
    if kind != "soilbag":
        lines += [f"kind = {_toml_value(kind)}", ""]
    for sec in KIND_SCHEMAS[kind]:
        if sec not in scene:
            continue
        lines.append(f"[{sec}]")
        for key, value in scene[sec].items():
            if key != "stages":
                lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
        for stage in scene[sec].get("stages", ()):
            lines.append(f"[[{sec}.stages]]")
            lines += [f"{key} = {_toml_value(value)}" for key, value in stage.items()]
            lines.append("")
    return "\n".join(lines)


def write_scene(path: str | Path, scene: dict, header: str | None = None) -> Path:
    """Write the (resolved) scene to ``path`` as TOML; returns the path."""
    path = Path(path)
    path.write_text(dumps_scene(copy.deepcopy(scene), header))
    return path
