"""Results of a run whose top platen moves sideways: capacity, failure mode, F_h-u1 figure.

Reads only history rows (`scenes.soilbag.SoilbagState` or the dicts of history.csv). The
shear part of a run is every increment with u1 != 0 or in a stage after the first. The
peak is the largest F_h there; its failure mode is named from what the history shows at
the peak, in this order:

* ``"sliding at the platens"``: a whole contact length slides (sliding share 1 on the top
  or the bottom platen), so F_h = tan(delta) F_v there (`fem.platens`);
* ``"bag at its strength"``: the largest bag stress is at sigma_limit;
* ``"through the fill"``: F_h fell after the peak by more than ``DROP`` with neither of the
  above (the soil's own capacity; the band measurement of the run says where);
* ``"not reached"``: F_h still grows at the end of the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

#: relative fall of F_h after its peak that marks a failure through the fill
DROP = 0.01
#: the bag stress is at its strength from this fraction of sigma_limit (as the report)
LIMIT_FRACTION = 0.999


@dataclass(frozen=True)
class Capacity:
    """The peak of F_h (N/m) in the shear part of a run, at u1 (m) with F_v (N/m), and
    its failure mode (module docstring)."""

    F_h: float
    F_v: float
    u1: float
    mode: str
    sliding_top: float
    sliding_bottom: float

    @property
    def ratio(self) -> float:
        return self.F_h / self.F_v if self.F_v else math.nan

    def describe(self) -> str:
        return (f"peak F_h = {self.F_h / 1e3:.2f} kN/m at u1 = {self.u1 * 100:.2f} cm, "
                f"F_h/F_v = {self.ratio:.3f} (F_v = {self.F_v / 1e3:.1f} kN/m), failure "
                f"mode: {self.mode} (sliding share top {self.sliding_top:.2f}, bottom "
                f"{self.sliding_bottom:.2f})")


def _get(row, key):
    return float(row[key] if isinstance(row, dict) else getattr(row, key))


def shear_rows(hist) -> list:
    """The rows of the shear part of a history (empty for a vertical compression)."""
    return [r for r in hist if _get(r, "u1") != 0.0 or _get(r, "stage") > 0]


def capacity(hist, sigma_limit: float) -> Capacity | None:
    """The `Capacity` of a history (None if it has no shear part)."""
    rows = shear_rows(hist)
    if not rows:
        return None
    F_h = [_get(r, "F_h") for r in rows]
    i = max(range(len(rows)), key=lambda k: F_h[k])
    peak = rows[i]
    top, bottom = _get(peak, "sliding_top"), _get(peak, "sliding_bottom")
    if top >= 1.0 or bottom >= 1.0:
        mode = "sliding at the platens"
    elif _get(peak, "sigma_bag_max") >= LIMIT_FRACTION * sigma_limit:
        mode = "bag at its strength"
    elif F_h[-1] < (1.0 - DROP) * F_h[i]:
        mode = "through the fill"
    else:
        mode = "not reached"
    return Capacity(F_h[i], _get(peak, "F_v"), _get(peak, "u1"), mode, top, bottom)


def shear_figure(path: Path, hist, title: str) -> Path | None:
    """F_h and F_v against u1, and the sliding shares of the contacts (PNG); None if the
    history has no shear part."""
    rows = shear_rows(hist)
    if not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    u1 = [_get(r, "u1") * 100 for r in rows]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(u1, [_get(r, "F_h") / 1e3 for r in rows], "k-o", ms=3, label="F_h (top)")
    ax[0].plot(u1, [_get(r, "F_v") / 1e3 for r in rows], "b--", label="F_v")
    ax[0].set(xlabel="u1 (cm)", ylabel="force (kN/m)", title="(a) platen forces")
    ax[1].plot(u1, [_get(r, "sliding_top") for r in rows], "k-", label="top")
    ax[1].plot(u1, [_get(r, "sliding_bottom") for r in rows], "r--", label="bottom")
    ax[1].set(xlabel="u1 (cm)", ylabel="sliding share of the contact", ylim=(-0.05, 1.05),
              title="(b) slip at the platens")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
