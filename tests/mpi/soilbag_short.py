"""Run under mpirun: a short soilbag compression; prints JSON on rank 0.

``python soilbag_short.py [KEY=VALUE ...]``: extra `Soilbag` keywords (strings, numbers
where they parse as one), e.g. ``interface=interlocked rotation_tie=lagrange``; none: the
frictionless soilbag. ``reanchor_fraction=F`` sets the frictional bag's
`REANCHOR_FRACTION` for the run (0: re-anchored at every commit after any slip)."""

import sys
from pathlib import Path

from mpi4py import MPI

from soilbag_fenicsx.fem import frictional_bag
from soilbag_fenicsx.fem.stepping import StepControl
from soilbag_fenicsx.material import HypoplasticLaw, IntegratorSettings
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import Soilbag

sys.path.insert(0, str(Path(__file__).parents[1]))   # tests/ (mpi_run), also under mpirun
from mpi_run import print_result  # noqa: E402


def run(**scene):
    fraction = scene.pop("reanchor_fraction", None)
    kept = frictional_bag.REANCHOR_FRACTION
    if fraction is not None:
        frictional_bag.REANCHOR_FRACTION = fraction
    try:
        sm = build_mesh("rounded", h=0.02)
        fe = Soilbag(sm, HypoplasticLaw(settings=IntegratorSettings(polar=True)),
                     p_init=1e4, confinement_release=None, **scene)
        hist, log = fe.run(0.001, StepControl(2.5e-4, 1e-6, 2.5e-4))
    finally:
        frictional_bag.REANCHOR_FRACTION = kept
    return {k: v for k, v in hist[-1].__dict__.items() if k not in ("seconds",)} | {
        "ranks": MPI.COMM_WORLD.size, "iterations": [r["iterations"] for r in log.rows],
        "bag": {k: float(v) for k, v in fe.bag.state().items()},
        "reanchored": getattr(fe.bag, "reanchored", 0)}


def _value(text):
    try:
        return float(text)
    except ValueError:
        return text


if __name__ == "__main__":
    out = run(**{k: _value(v) for k, v in (arg.split("=", 1) for arg in sys.argv[1:])})
    if MPI.COMM_WORLD.rank == 0:
        print_result(out)
