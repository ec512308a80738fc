"""Build the FE soilbag of a resolved scene: the one place where a scene becomes a run.

The command line (`soilbag run`) and the soilbag demos describe a run by a scene (the
sections of a scene file, `soilbag_fenicsx.scene_file`; every key has its default there)
and build it here, so the defaults live in one place (`scene_file.SCHEMA`) and a scene
means the same run whichever way it is started.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..fem.load_program import LoadProgram
from ..fem.parallel import free_finished_runs
from ..fem.stepping import StepControl
from ..material import HypoplasticLaw, IntegratorSettings
from ..material.truss import BagParameters
from ..mesh_soilbag import SoilbagMesh, build_mesh
from ..scene_file import SceneError, holds_force, load_program, material_parameters
from .soilbag import Soilbag, step_control


@dataclass
class SoilbagRun:
    """What a resolved scene builds: the mesh, the scene, its step control, its load
    program and field interval (increments)."""

    mesh: SoilbagMesh
    scene: Soilbag
    control: StepControl
    program: LoadProgram
    fields_every: int


def bag_and_control(scene: dict) -> tuple[BagParameters, StepControl]:
    """The bag law and the step control of a resolved scene, validated before anything
    is built (a bad value raises `SceneError` naming it)."""
    b, ld = scene["bag"], scene["loading"]
    try:
        bag = BagParameters(E=b["E"], t=b["t"], sigma_limit=b["sigma_limit"],
                            update_section=b["update_section"])
        return bag, step_control(ld["du_first"], ld["du_max"], ld["steady_growth"],
                                 ld["limit_step"])
    except ValueError as err:
        raise SceneError(str(err)) from None


def build_mesh_of(scene: dict, comm=None) -> SoilbagMesh:
    """The gmsh section of ``scene["geometry"]`` (collective on ``comm``)."""
    g = scene["geometry"]
    if g["kind"] == "stadium":
        return build_mesh("stadium", comm=comm, B0_star=g["B0"] - g["H0"], H0=g["H0"],
                          h=g["h"], geometry_degree=g["degree"])
    return build_mesh("rounded", comm=comm, B0=g["B0"], H0=g["H0"], r=g["r"], h=g["h"],
                      geometry_degree=g["degree"])


def build_soilbag(scene: dict, comm=None, mesh: SoilbagMesh | None = None,
                  petsc_options: dict | None = None) -> SoilbagRun:
    """The soilbag run of a resolved scene (`scene_file.resolve_scene`): mesh (or the
    given ``mesh``), hypoplastic law of the material card, initial void ratio (uniform,
    or random per cell for ``material.e0_std`` > 0, thesis section 4.2.4), elements and
    quadrature of ``discretization``, bag, interface, platens, load program and load
    stepping. ``petsc_options`` are passed to the Newton solver.

    Collective on ``comm`` (the mesh's communicator): it first frees the runs of this
    process that are no longer referenced, on every rank at once
    (`fem.parallel.free_finished_runs`), so that several scenes can be run one after the
    other in one process on several ranks."""
    free_finished_runs()
    m, b, ld = scene["material"], scene["bag"], scene["loading"]
    params = material_parameters(scene)
    bag, control = bag_and_control(scene)
    sm = mesh if mesh is not None else build_mesh_of(scene, comm)
    d = scene["discretization"]
    law = HypoplasticLaw(params, IntegratorSettings(polar=m["polar"], tol=d["law_tolerance"]))
    e0 = m["e0"]
    if m["e0_std"] > 0:
        from ..fem.random_field import RandomVoidRatio
        from ..material.random_void_ratio import BetaVoidRatio

        e0 = RandomVoidRatio(BetaVoidRatio.from_parameters(e0, m["e0_std"], params),
                             m["e0_seed"])
    interlocked = b["interface"] == "interlocked"
    frictional = b["interface"] == "frictional"
    pl = scene["platens"]
    fe = Soilbag(sm, law, e0=e0, p_init=m["p_init"], bag=bag, interface=b["interface"],
                 bag_coupling=b["coupling"],
                 rotation_tie=b["rotation_tie"] if interlocked else None,
                 friction_angle=b["friction_angle"] if frictional else None,
                 rotation_penalty=b["rotation_penalty"] or None,
                 stick_stiffness=b["stick_stiffness"], slip_rotation=b["slip_rotation"],
                 cycling_points=b["cycling_points"],
                 confinement_release=(None if ld["keep_confinement"]
                                      else ld["confinement_release"]),
                 contact=pl["contact"], contact_penalty=pl["penalty"],
                 platen_friction=pl["friction"], platen_friction_angle=pl["friction_angle"],
                 force_control=holds_force(scene),
                 tangential_penalty=pl["tangential_penalty"],
                 residual_tolerance=ld["residual_tolerance"], u_degree=d["u_degree"],
                 w_degree=d["w_degree"], quad_degree=d["quadrature_degree"],
                 petsc_options=petsc_options)
    return SoilbagRun(sm, fe, control, load_program(scene), scene["output"]["fields_every"])
