"""UFL kinematics of the incremental plane-strain Cosserat continuum (no material law here).

Unknown of an increment: dw = (du, domega) on the mesh of the last converged state
(coordinates x_n); updated-Lagrangian with equilibrium at the end of the increment:

* incremental deformation gradient F = I + grad_n du, J = det F;
* gradients on the end configuration grad_{n+1} v = grad_n v F^-1;
* strain increment measure on the mid-point configuration (second-order accurate and
  objective with the Hughes-Winget rotation of the kernel):
  L = grad_n du (I + grad_n du / 2)^-1, dE = [L11, L22, L12 + domega, L21 - domega,
  d(domega)/dx1, d(domega)/dx2] (Eq. 2.13, 2.20, 2.56 without the d50 of Eq. 2.49: the
  curvature pairs with mu, see DESIGN 4.3), macro spin dW = (L12 - L21)/2.

With ``large=False`` everything is evaluated on x_n (small-strain option, F = I). Without
rotation unknowns (a non-polar law) omega and its test function are None.
"""

from __future__ import annotations

import ufl

#: Order of the six stress components that enter the weak form, in the 7-component S.
WEAK_FORM_COMPONENTS = (0, 1, 3, 4, 5, 6)


def increment_gradient(du, large: bool):
    I2 = ufl.Identity(2)
    return I2 + ufl.grad(du) if large else I2


def midpoint_gradient(du, large: bool):
    """L = grad_n du (I + grad_n du / 2)^-1 (large) or grad_n du (small)."""
    G = ufl.grad(du)
    if not large:
        return G
    return G * ufl.inv(ufl.Identity(2) + 0.5 * G)


def generalized_strain_increment(du, dom, large: bool):
    """(dE, dW): the 6-vector of DESIGN section 3 and the macro-spin increment (UFL).

    ``dom`` None: no Cosserat rotation (classical continuum), omega = kappa = 0.
    """
    L = midpoint_gradient(du, large)
    if dom is None:
        dE = ufl.as_vector([L[0, 0], L[1, 1], L[0, 1], L[1, 0], 0.0, 0.0])
        return dE, 0.5 * (L[0, 1] - L[1, 0])
    if large:
        gw = ufl.dot(ufl.grad(dom), ufl.inv(ufl.Identity(2) + 0.5 * ufl.grad(du)))
    else:
        gw = ufl.grad(dom)
    dE = ufl.as_vector([L[0, 0], L[1, 1], L[0, 1] + dom, L[1, 0] - dom, gw[0], gw[1]])
    dW = 0.5 * (L[0, 1] - L[1, 0])
    return dE, dW


def stress_vector_work(stress6, v, eta, du, large: bool):
    """Virtual work density on x_n of the six stress components (Eq. 2.47):

    (d eps^c_ij sigma_ij + d kappa_3j mu_3j) J, with d eps^c_ij = grad_{n+1}(v)_ij +
    e_ij3 eta and d kappa_3j = grad_{n+1}(eta)_j; ``stress6`` = [s11, s22, s12, s21, m31,
    m32] (any UFL vector: the stress itself, or its directional derivative).
    """
    F = increment_gradient(du, large)
    Finv = ufl.inv(F)
    J = ufl.det(F)
    gv = ufl.grad(v) * Finv
    sig = ufl.as_matrix([[stress6[0], stress6[2]], [stress6[3], stress6[1]]])
    if eta is None:   # classical continuum: no rotation test function
        return ufl.inner(gv, sig) * J
    ge = ufl.dot(ufl.grad(eta), Finv)
    mu = ufl.as_vector([stress6[4], stress6[5]])
    eps = gv + eta * ufl.as_matrix([[0.0, 1.0], [-1.0, 0.0]])
    return (ufl.inner(eps, sig) + ufl.dot(ge, mu)) * J


def follower_pressure_work(p, v, du, n, large: bool):
    """Work of a pressure p (Pa, positive in compression) on the end configuration,
    pulled back to x_n by Nanson's formula: -p J F^-T N . v dS_n."""
    F = increment_gradient(du, large)
    J = ufl.det(F)
    return -p * J * ufl.dot(ufl.dot(ufl.inv(F).T, n), v)
