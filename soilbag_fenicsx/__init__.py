"""soilbag-fenicsx: micro-polar hypoplastic FE model of a soilbag under vertical compression.

Reference: Tantono, "The Mechanical Behavior of a Soilbag under Vertical Compression"
(doctoral thesis; equation numbers in docstrings refer to it).

Sub-packages
------------
analytical    closed-form soilbag models of thesis section 4.1 (no FE)
material      hypoplastic point kernels (Numba) and parameters (no dolfinx)
element_test  homogeneous element tests driven straight on the kernel

``dolfinx_solver`` is imported here so that ``import dolfinx`` works afterwards: the
binary wheel must load its MPI library before dolfinx is imported.
"""

import dolfinx_solver  # noqa: F401  (must precede any dolfinx import; cheap, ~0.2 s)

__version__ = "0.1.0"
