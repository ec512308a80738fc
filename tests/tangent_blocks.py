"""Block-by-block comparison of a tangent with a reference (e.g. finite differences).

The entries of the hypoplastic tangent differ by six orders of magnitude between its
physical blocks (d sigma/d eps ~ 3e7 Pa, d mu/d kappa ~ 35 N at d50 = 0.5 mm), so an error
normalised by the largest entry cannot see the small blocks. Each block is compared with
its own largest reference entry instead.
"""

import numpy as np

#: Blocks of the 7x7 kernel tangent dS/dD, S = [s11, s22, s33, s12, s21, m31, m32],
#: D = [d11, d22, d33, d12, d21, k31, k32] (see `soilbag_fenicsx.material.hypoplastic`).
KERNEL_BLOCKS = {
    "dsigma/deps (Pa)": (slice(0, 5), slice(0, 5)),
    "dsigma/dkappa (Pa m)": (slice(0, 5), slice(5, 7)),
    "dmu/deps (N/m)": (slice(5, 7), slice(0, 5)),
    "dmu/dkappa (N)": (slice(5, 7), slice(5, 7)),
}

#: Blocks of the 7-vector dS/d(dW) of the kernel (C_spin).
KERNEL_SPIN_BLOCKS = {
    "dsigma/dW (Pa)": (slice(0, 5),),
    "dmu/dW (N/m)": (slice(5, 7),),
}


def assert_blocks_close(C, C_ref, blocks, rtol, zero=None):
    """Assert max|C_b - C_ref_b| <= rtol max|C_ref_b| for every block b of ``blocks``.

    ``blocks`` maps a name to the index tuple of the block. ``zero`` maps the names of
    blocks that are genuinely zero for the case at hand to an absolute floor (in the
    block's units): there both max|C_b| and max|C_ref_b| must stay below it. A block with
    an all-zero reference that is not declared in ``zero`` is an error, so a relative
    check can never pass vacuously.
    """
    C, C_ref = np.asarray(C), np.asarray(C_ref)
    zero = {} if zero is None else zero
    unknown = set(zero) - set(blocks)
    assert not unknown, f"zero names unknown blocks {sorted(unknown)}"
    failed = []
    for name, idx in blocks.items():
        got, ref = C[idx], C_ref[idx]
        if name in zero:
            size = max(np.abs(got).max(), np.abs(ref).max())
            if not size <= zero[name]:
                failed.append(f"{name}: declared zero, max entry {size:.3g} > {zero[name]:.3g}")
            continue
        scale = np.abs(ref).max()
        assert scale > 0.0, f"{name}: reference block is zero; declare it in `zero`"
        err = np.abs(got - ref).max() / scale
        if not err <= rtol:
            failed.append(f"{name}: relative error {err:.3g} > {rtol:.3g} (max|ref| {scale:.3g})")
    assert not failed, "; ".join(failed)
