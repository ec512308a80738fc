# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # The frictionless soilbag, built from its parts
#
# This demo assembles the FE soilbag of thesis section 4.2.1 from the public parts of
# `soilbag_fenicsx`, one at a time, instead of calling `scenes.soilbag.Soilbag`, which
# composes the same parts. It runs a coarse bag (h = 2 cm) to u2 = 2 mm in a few seconds
# and gives the same numbers as the scene (`tests/test_literate_demo.py` checks every
# digit). It doubles as the guide to extending the code: each part is where a new one of
# its kind goes.
#
# Run: `python demos/literate_soilbag.py` (or open it as a notebook with jupytext).

# %%
import dataclasses

import numpy as np

import soilbag_fenicsx  # noqa: F401  (the MPI library before dolfinx)
from dolfinx import fem  # noqa: E402
from soilbag_fenicsx.fem.bag import UniformTensionBag
from soilbag_fenicsx.fem.load_program import LoadProgram, Segment, Stage
from soilbag_fenicsx.fem.platens import RigidPlatens
from soilbag_fenicsx.fem.problem import CosseratProblem
from soilbag_fenicsx.fem.stepping import StepLog, run_steps
from soilbag_fenicsx.material import QUARTZ_SAND, HypoplasticLaw, IntegratorSettings
from soilbag_fenicsx.material.truss import BagParameters
from soilbag_fenicsx.mesh_soilbag import build_mesh
from soilbag_fenicsx.scenes.soilbag import step_control

# %% [markdown]
# ## 1. Geometry
#
# A rounded rectangle B0 x H0 = 40 x 10 cm with corner radius r = 2 cm, meshed by gmsh
# with curved (P2) cells, so that the mesh follows the P2 displacement exactly. The
# physical groups name the bag curve, the flats and the bottom-centre vertex
# (`mesh_soilbag`; a new geometry goes into `geometry/`).

# %%
sm = build_mesh("rounded", B0=0.40, H0=0.10, r=0.02, h=0.02, geometry_degree=2)

# %% [markdown]
# ## 2. The soil's law
#
# The micro-polar hypoplastic law of thesis Eq. 2.70-2.74, integrated at each quadrature
# point by the Numba kernel (`material`; it knows nothing of dolfinx). The objective
# stress rate is
#
# $$\mathring{\sigma} = f_s\,[\,L(\sigma, \mu, D, K) + f_d\,N(\sigma, \mu)\,\|D, K\|\,],$$
#
# and a tension cut-off p_cut = 100 Pa keeps the law defined where the released soil
# reaches zero stress. A new law is any object with
# `update(S, e, dE, dW, tangent) -> PointUpdate` (`material/laws.py`).

# %%
law = HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, p_cut=100.0),
                     IntegratorSettings(polar=True))

# %% [markdown]
# ## 3. The Cosserat continuum
#
# Plane strain, updated Lagrangian: the unknowns of an increment are du (P2) and the
# rotation d omega (P1). Newton (PETSc SNES) solves
#
# $$\int_{\Omega_n} \sigma : \delta\varepsilon + \mu \cdot \delta\kappa \, d\Omega = W_{ext},$$
#
# with the stress from the law at the quadrature points and its consistent tangent in
# the Jacobian (`fem/problem.py`; it knows nothing of hypoplasticity). The initial state
# is isotropic, sigma = -p_init 1 with p_init = 10 kPa, and the void ratio e0 = 0.60.

# %%
p_init = 1.0e4
S0 = np.zeros(7)
S0[:3] = -p_init
problem = CosseratProblem(sm.mesh, law, lambda x: np.tile(S0, (x.shape[0], 1)), 0.60)

# %% [markdown]
# ## 4. The bag
#
# With a frictionless soil-bag interface the bag force T is uniform. It acts on the soil
# through the work T dL(u) of the perimeter L(u) = int |F tau| ds, and the truss law
# T = T_bag(L) closes the system. T and L are two real-space unknowns (Lagrange
# multiplier coupling, `fem/bag.py`). A new component is a `fem.coupling.Coupling`: its
# residual terms, its own unknowns and its hooks (prepare, update_iterate, commit).

# %%
bag_law = BagParameters()          # E = 533 MPa, t = 0.3 mm, sigma_limit = 70 MPa
bag = UniformTensionBag(problem, sm.ds("bag"), bag_law)

# %% [markdown]
# ## 5. The platens and the start
#
# The platens are rigid and frictionless. Every boundary node is a unilateral contact
# candidate of both, through variable bounds of the SNES VI solver on du2
# (`fem/platens.py`). A confining pressure p_init on the bag holds the soil at the start;
# it is ramped to zero over the first 1 mm of platen travel. The horizontal sliding mode
# is removed by u1 = 0 at the bottom-centre vertex.

# %%
platens = RigidPlatens(problem, sm.facet_tags.indices, sm.ds("bag"), sm.H0)
platens.set_segment(Segment(-1, Stage(u2=0.0), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))   # at rest
release = 1.0e-3
problem.add_pressure(
    lambda lam: p_init * max(0.0, 1.0 - platens.u2_prescribed(lam) / release), sm.ds("bag"))
U1 = problem.u_space(0)
pin = sm.vertex_tags.find(sm.tags["bottom_centre"])
problem.add_bc(U1, fem.locate_dofs_topological(U1, 0, pin))

# %% [markdown]
# Newton stops when the residual (N/m) is below 1e-6 of the last platen force F_v, with a
# floor of 1e-9 E t.

# %%
F_v = [0.0]
problem.absolute_tolerance = lambda: max(1e-6 * abs(F_v[-1]), 1e-9 * bag_law.E * bag_law.t)

# %% [markdown]
# ## 6. Equilibrium at rest, then the load program
#
# One increment at u2 = 0 checks the initial equilibrium. The load program is one
# compression stage to u2 = 2 mm (`fem/load_program.py`; a shear on top is a second
# stage). `run_steps` advances the load parameter lambda = u2 with cut-back on failure.
# The first Newton guess of an increment is the last increment scaled to the step; at
# the start, after a cut-back and where the pressure's ramp ends (a kink of the loading:
# the last increment followed the ramp) it is the homogeneous compression
# du2 = -d lambda x2 / H.

# %%
record = problem.solve_increment(0.0, 0.0)
assert record.converged, record.message
problem.commit()

program = LoadProgram.compression(0.002)
platens.set_segment(program.segment(0, 0.0, 0.0, 0.0))
rows = []


def before_commit(lam, rec):
    """Platen forces from the converged iterate (before the mesh moves)."""
    reactions = platens.reactions(lam)
    F_v.append(reactions["F_v"])
    rows.append((lam, reactions["F_v"], reactions["contact_top"]))


def on_commit(lam, rec):
    """The bag after the commit."""
    rows[-1] += (bag.state()["T"],)


run_steps(problem, 0.002, step_control(), on_commit=on_commit, log=StepLog(),
          before_commit=before_commit, predictor=platens.predictor, kinks=(release,))

# %% [markdown]
# ## 7. Results
#
# The platen force F_v, the mean contact pressure p_v = F_v / contact width, and the bag
# tension T, per increment. History files, fields and reports are the run pipeline's
# (`Soilbag.run`, `soilbag_report`, `cli`); a new output goes there.

# %%
if sm.mesh.comm.rank == 0:
    for u2, force, width, T in rows:
        print(f"u2 = {u2 * 1e3:.2f} mm: F_v = {force / 1e3:.2f} kN/m, "
              f"p_v = {force / width / 1e3:.1f} kPa, T = {T:.1f} N/m")
