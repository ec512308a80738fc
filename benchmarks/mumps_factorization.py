"""MUMPS numeric factorization of the soilbag Jacobian with other MUMPS controls, side by
side in one process.

Builds the default scene (the frictionless thesis soilbag, `scenes.soilbag_build`, as
``soilbag run``) at element size ``--h``, runs its first increment (u2 = 0.5 mm) and
takes the Jacobian of its last Newton iteration. Each variant is a set of MUMPS controls
added to the solver's own (ICNTL(14) = 200, ICNTL(7) = 4 PORD), written
``name=icntl35:2,cntl7:1e-8`` (ICNTL(35) = 2 with CNTL(7) = 1e-8: the block low-rank
factorization with its dropping tolerance); ``full`` is the solver's own. Per variant and
round (the variants alternate, ``--rounds`` times): the wall seconds of the analysis with
the first factorization, the best of ``--reps`` numeric refactorizations of the same
matrix (what a Newton iteration pays, the analysis being reused), one solve, the
residual of that solve and its distance to the solution of ``full``. One BLAS thread.

Run: ``NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/mumps_factorization.py --h 0.002
--variants full blr8=icntl35:2,cntl7:1e-8 blr10=icntl35:2,cntl7:1e-10``
"""

from __future__ import annotations

import argparse
import os
import re
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
import soilbag_fenicsx  # noqa: E402,F401  (MPI before dolfinx)
from petsc4py import PETSc  # noqa: E402

from soilbag_fenicsx.fem.law_snes import DEFAULT_PETSC_OPTIONS  # noqa: E402
from soilbag_fenicsx.scene_file import resolve_scene  # noqa: E402
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag  # noqa: E402

U2_FIRST = 0.0005   # m: the first increment of the default scene


def parse_variant(text: str) -> tuple[str, dict[str, float]]:
    """``name=icntl35:2,cntl7:1e-8`` -> (name, {"icntl35": 2, "cntl7": 1e-8});
    ``full`` -> ("full", {})."""
    name, _, spec = text.partition("=")
    controls = {}
    for item in filter(None, spec.split(",")):
        key, _, value = item.partition(":")
        if not re.fullmatch(r"i?cntl\d+", key):
            raise SystemExit(f"variant {text!r}: {key!r} is not icntlN or cntlN")
        controls[key] = int(value) if key.startswith("icntl") else float(value)
    return name, controls


def jacobian(h: float):
    """The Jacobian (PETSc Mat) of the last Newton iteration of the first increment."""
    built = build_soilbag(resolve_scene({"geometry": {"h": h},
                                         "output": {"fields_every": 0,
                                                    "checkpoint_every": 0}}))
    built.scene.run(U2_FIRST, built.control)
    return built.scene.problem._snes_problem.A


def factorize(A, controls: dict, reps: int):
    """(analysis and first factorization s, best refactorization s, solve s, solution)."""
    ksp = PETSc.KSP().create(A.getComm())
    ksp.setOperators(A)
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("lu")
    pc.setFactorSolverType("mumps")
    pc.setFactorSetUpSolverType()
    F = pc.getFactorMatrix()
    F.setMumpsIcntl(14, DEFAULT_PETSC_OPTIONS["mat_mumps_icntl_14"])
    F.setMumpsIcntl(7, DEFAULT_PETSC_OPTIONS["mat_mumps_icntl_7"])
    for key, value in controls.items():
        if key.startswith("icntl"):
            F.setMumpsIcntl(int(key[5:]), value)
        else:
            F.setMumpsCntl(int(key[4:]), value)
    t = time.perf_counter()
    ksp.setUp()
    first = time.perf_counter() - t
    refactor = []
    for _ in range(reps):
        A.assemble()          # a new state of the same matrix: numeric factorization only
        ksp.setOperators(A)
        t = time.perf_counter()
        ksp.setUp()
        refactor.append(time.perf_counter() - t)
    b = A.createVecLeft()
    b.set(1.0)
    x = A.createVecRight()
    t = time.perf_counter()
    ksp.solve(b, x)
    solve = time.perf_counter() - t
    r = b.duplicate()
    A.mult(x, r)
    r.axpy(-1.0, b)
    ksp.destroy()
    return first, min(refactor), solve, x, r.norm() / b.norm()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.005, help="element size (m)")
    ap.add_argument("--variants", nargs="+", default=["full", "blr8=icntl35:2,cntl7:1e-8"])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--reps", type=int, default=3)
    args = ap.parse_args(argv)
    variants = dict(parse_variant(v) for v in args.variants)
    variants = {"full": variants.pop("full", {}), **variants}   # the reference first
    A = jacobian(args.h)
    print(f"h = {args.h * 100:g} cm: {A.getSize()[0]} unknowns, "
          f"{int(A.getInfo()['nz_used'])} nonzeros", flush=True)
    print("round | variant | analysis + first (s) | refactorization (s) | solve (s) | "
          "residual | distance to full", flush=True)
    for rnd in range(args.rounds):
        reference = None
        for name, controls in variants.items():
            first, refactor, solve, x, residual = factorize(A, controls, args.reps)
            if name == "full":
                reference = x
            d = x.copy()
            d.axpy(-1.0, reference)
            print(f"{rnd} | {name} | {first:.3f} | {refactor:.3f} | {solve:.3f} | "
                  f"{residual:.1e} | {d.norm() / reference.norm():.1e}", flush=True)


if __name__ == "__main__":
    main()
