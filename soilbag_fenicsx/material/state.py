"""The named blocks of a material point: what a law declares about itself.

A law (`laws.HypoplasticLaw`, `laws.LinearCosseratElastic`) lists its state variables,
the components of the increment it takes and the blocks of its tangent as `Variable`s,
so that the FE layer can store, write and checkpoint the state of any law by name
(`soilbag_fenicsx.fem.material_points.MaterialPoints`) without knowing what the names
mean. Units are SI.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Variable:
    """One named block of a material point.

    name        key of the block (state dicts, checkpoint files)
    components  names of its components (output fields); their number is its size
    unit        unit of the components
    description what it is (the thesis equation where there is one)
    initial     value of every component when a caller gives none
    """

    name: str
    components: tuple[str, ...]
    unit: str
    description: str
    initial: float = 0.0

    @property
    def size(self) -> int:
        return len(self.components)


#: the stress state of a micro-polar point (Eq. 2.34): the in-plane and out-of-plane
#: normal stresses, the two shear stresses and the two couple stresses
STRESS = Variable("stress", ("s11", "s22", "s33", "s12", "s21", "m31", "m32"),
                  "Pa (the couple stresses m31, m32 in N/m)",
                  "Cauchy stress and couple stress, S = [s11, s22, s33, s12, s21, m31, m32]")
#: the void ratio (Eq. 2.41-2.43), carried by the volumetric strain (Eq. 2.70)
VOID_RATIO = Variable("void_ratio", ("e",), "-", "void ratio e", initial=0.6)

#: the generalized plane-strain increment of the weak form (d33 = 0)
STRAIN_INCREMENT = Variable("dE", ("d11", "d22", "d12", "d21", "k31", "k32"),
                            "- (the curvatures k31, k32 in 1/m)",
                            "strain and curvature increment dE")
#: the macro-spin increment W12 dt
SPIN_INCREMENT = Variable("dW", ("dW",), "rad", "macro-spin increment")

#: the consistent tangent of the six stresses of the weak form with respect to dE (6 x 6,
#: row by row) and with respect to dW (6)
TANGENT = Variable("C", tuple(f"C{i}{j}" for i in range(6) for j in range(6)),
                   "Pa (Pa m, N, N/m for the couple-stress rows and curvature columns)",
                   "d[s11, s22, s12, s21, m31, m32] / d dE")
SPIN_TANGENT = Variable("C_spin", tuple(f"C{i}w" for i in range(6)), "Pa (N/m)",
                        "d[s11, s22, s12, s21, m31, m32] / d dW")
